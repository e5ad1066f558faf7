#include "urdf_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <vector>

#include "safehull/bounding_mesh.hpp"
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

  BoundingMeshOptions bm_options;
  bm_options.side = Side::outer;
  bm_options.epsilon = epsilon;
  // Hulls are certified against the input themselves: the bounding mesh is certified only when
  // it is the output (about half the time of a link, for a number nobody would read).
  bm_options.certify_distance = false;
  Mesh bounding;
  std::vector<Mesh> bounding_parts;
  for (std::size_t i = 0; i < repaired.parts.size(); ++i) {
    const Mesh& part = repaired.parts[i];
    // A voxel wrapper of an open part is reduced to a vertex count, not stopped on epsilon (see
    // options_for_part); the bound below is certified either way.
    BoundingMeshOptions part_options =
        options_for_part(bm_options, part.vertices.size(), original.vertices.size());
    // A thin shell's side strips weigh more, so the open edge does not flare out.
    part_options.plane_weights = repaired.part_plane_weights[i];
    BoundingMeshResult bm = bounding_mesh(part, part_options);
    append_mesh(bounding, bm.mesh);
    bounding_parts.push_back(std::move(bm.mesh));
  }
  // Each bounding mesh part's surface within its certified bound of its part's surface, which
  // lies within part_extra of the input triangles: the triangle inequality certifies the sum.
  auto certify_bounding_mesh = [&] {
    double bound = 0.0;
    for (std::size_t i = 0; i < bounding_parts.size(); ++i)
      bound = std::max(bound, repaired.part_extra[i] +
                                  one_sided_distance(bounding_parts[i], repaired.parts[i], 0.05, {},
                                                     1e-6 * diag)  // the containment tolerance
                                      .upper);
    return bound;
  };

  if (options.mode == ConvertMode::mesh) {
    result.distance_bound = certify_bounding_mesh();
    result.outputs.push_back(std::move(bounding));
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
      dr = decompose(bounding, d, original);
    } catch (const Error& e) {
      // A decomposition that cannot be verified is refused; the bounding mesh, already
      // certified, still keeps the promise, so the robot converts with that link as a mesh.
      result.warning = "convex decomposition failed (" + e.problem() + "); wrote the bounding mesh";
      result.distance_bound = certify_bounding_mesh();
      result.outputs.push_back(std::move(bounding));
      result.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return result;
    }
    if (dr.hulls.empty()) throw Error(name, "decomposition produced no hull");
    // The decomposition's own bulge is sampled, not certified; the bound reported is certified
    // by branch and bound over the hull surfaces.
    if (repaired.report.components_wrapped == 0 && repaired.report.components_capped == 0) {
      // A closed input: a probe outside it can only lose what the hulls reach beyond the solid
      // (the parts are the input's own surfaces, welded; the weld is within extra_distance).
      Mesh solid;
      for (const Mesh& part : repaired.parts) append_mesh(solid, part);
      result.distance_bound = repaired.report.extra_distance + certified_bulge(dr.hulls, solid);
    } else {
      // Open input: it has no inside, every hull point's distance to its triangles counts.
      Mesh surfaces;
      for (const ConvexHull& hull : dr.hulls) append_mesh(surfaces, hull.mesh);
      result.distance_bound = one_sided_distance(surfaces, original).upper;
    }
    for (ConvexHull& hull : dr.hulls) result.outputs.push_back(std::move(hull.mesh));
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace safehull::urdf_pipeline
