#include "urdf_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <vector>

#include "safehull/bounding_parts.hpp"
#include "safehull/decompose.hpp"
#include "safehull/distance.hpp"
#include "safehull/error.hpp"
#include "safehull/repair.hpp"

namespace safehull::urdf_pipeline {

Result process(const Mesh& original, const ConvertOptions& options, const std::string& name) {
  const auto start = std::chrono::steady_clock::now();
  Result result;
  result.input_triangles = original.triangles.size();
  result.input_vertices = original.vertices.size();
  if (original.triangles.empty()) throw Error(name, "mesh holds no triangles");
  const double diag = diagonal(original);
  result.diagonal = diag;
  if (!(diag > 0)) throw Error(name, "mesh is degenerate (zero-size bounding box)");
  const double epsilon = options.epsilon_relative ? options.epsilon * diag : options.epsilon;
  if (!(epsilon > 0)) throw Error(name, "epsilon must be positive");

  // The wrapper of open parts gets half the budget, as the preprocessing promises for it.
  RepairOptions repair_options;
  repair_options.wrapper_distance = epsilon / 2;
  RepairResult repaired = make_closed(original, repair_options);
  if (repaired.parts.empty()) throw Error(name, "repair produced no closed part");

  // The parts simplified together (bounding_parts.hpp): each within epsilon less its repair
  // distance, a voxel wrapper's huge part reduced to a count. Hulls are certified against the
  // input themselves: the bounding mesh is certified only when it is the output (about half the
  // time of a link, for a number nobody would read), or when the decomposition fails.
  BoundingMeshOptions bm_options;
  bm_options.side = Side::outer;
  bm_options.epsilon = epsilon;
  bm_options.certify_distance = options.mode == ConvertMode::mesh;
  bm_options.certify_tolerance = 1e-6 * diag;  // the containment tolerance
  BoundingPartsResult bounding = bounding_parts(repaired, bm_options);

  if (options.mode == ConvertMode::mesh) {
    // Each part's certified bound plus its part_extra (the triangle inequality), the largest.
    result.distance_bound = bounding.distance_bound;
    result.outputs.push_back(std::move(bounding.mesh));
  } else {
    DecomposeOptions d;
    d.max_hulls = options.max_hulls;
    d.max_hull_vertices = options.max_hull_vertices;
    if (options.vertex_ratio > 0) {
      const std::size_t budget = std::max<std::size_t>(
          48, static_cast<std::size_t>(options.vertex_ratio * double(original.vertices.size())));
      d.max_hulls = std::clamp<std::size_t>(budget / 12, 1, d.max_hulls);
      d.max_hull_vertices = std::clamp<std::size_t>(budget / d.max_hulls, 8, d.max_hull_vertices);
    }
    DecomposeResult dr;
    try {
      dr = decompose(bounding.mesh, d, original);
    } catch (const Error& e) {
      // A decomposition that cannot be verified is refused; the bounding mesh, already
      // certified, still keeps the promise, so the robot converts with that link as a mesh.
      result.warning = "convex decomposition failed (" + e.problem() + "); wrote the bounding mesh";
      certify_parts(repaired, bm_options.certify_tolerance, bounding);
      result.distance_bound = bounding.distance_bound;
      result.outputs.push_back(std::move(bounding.mesh));
      result.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return result;
    }
    if (dr.hulls.empty()) throw Error(name, "decomposition produced no hull");
    // The decomposition's own bulge is sampled, not certified; the bound reported is certified
    // by branch and bound over the hull surfaces.
    result.distance_bound = certified_loss(dr.hulls, repaired, original);
    for (ConvexHull& hull : dr.hulls) result.outputs.push_back(std::move(hull.mesh));
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace safehull::urdf_pipeline
