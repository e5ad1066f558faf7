// safehull mesh: the bounding mesh of one mesh file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/bounding_parts.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"

namespace safehull {
namespace {

bool ends_with_stl(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".stl";
}

int run_mesh(int argc, char** argv) {
  cli::Args args(argc, argv, {"--vertices", "--ratio", "--epsilon", "--metric", "--weld"},
                 {"--inner", "--json", "--quiet"});
  if (args.positional().size() != 2) throw cli::UsageError{"expected INPUT and OUTPUT"};
  const std::string input = args.positional()[0], output = args.positional()[1];

  BoundingMeshOptions options;
  options.side = args.flag("--inner") ? Side::inner : Side::outer;
  const std::string metric = args.get("--metric", "modified");
  if (metric == "modified")
    options.metric = Metric::modified;
  else if (metric == "classic")
    options.metric = Metric::classic;
  else
    throw cli::UsageError{"--metric must be modified or classic"};
  // 0 is the library's "no vertex stop": given alone it would pass the stop check below and
  // simplify as far as the shape allows, so a 0 the user typed is refused.
  const long vertices = args.get_int("--vertices", 0);
  if (args.has("--vertices") && vertices < 1) throw cli::UsageError{"--vertices must be positive"};
  options.target_vertices = std::size_t(vertices);
  options.target_ratio = args.get_double("--ratio", 0.0);
  if (args.has("--ratio") && !(options.target_ratio > 0 && options.target_ratio <= 1))
    throw cli::UsageError{"--ratio must lie in (0, 1]"};
  if (!args.has("--vertices") && !args.has("--ratio") && !args.has("--epsilon"))
    throw cli::UsageError{"give a stop: --vertices N, --ratio R or --epsilon D"};

  LoadOptions load;
  load.weld_tolerance = args.get_double("--weld", load.weld_tolerance);
  // Welding moves vertices by up to the tolerance before anything is bounded, and the result
  // contains the welded mesh only: beyond the containment tolerance (1e-6 of the diagonal, the
  // default) the file itself would stick out of it.
  if (load.weld_tolerance > 1e-6)
    throw cli::UsageError{
        "--weld must be at most 1e-6 (welding further moves the surface out of "
        "the result); 0 welds equal positions only, a negative value none"};
  const Mesh mesh = load_mesh(input, load);
  const double diag = diagonal(mesh);
  if (args.has("--epsilon"))
    options.epsilon = cli::parse_length("--epsilon", args.get("--epsilon"), diag);

  options.float_vertices = ends_with_stl(output);
  // Real-world input first becomes closed manifold parts that contain it; each part is bounded
  // on its own and the parts are written together (their union contains the input).
  RepairOptions repair_options;
  repair_options.weld_tolerance = load.weld_tolerance;
  if (args.has("--epsilon")) repair_options.wrapper_distance = 0.5 * options.epsilon;
  RepairResult repaired;
  try {
    repaired = make_closed(mesh, repair_options);
  } catch (const Error& e) {
    throw Error(input, e.problem());
  }
  const std::size_t opened = repaired.report.components_wrapped + repaired.report.components_capped;
  if (options.side == Side::inner && opened > 0)
    throw Error(input, "an inner bounding mesh needs a closed input, but " +
                           std::to_string(opened) +
                           " component(s) are open or broken (an open surface has no inside)");
  // The parts share one vertex budget by cost (bounding_parts.hpp). --ratio counts the input's
  // vertices, not the parts' (a thin shell doubles an open surface's).
  BoundingMeshOptions parts_options = options;
  if (options.target_ratio > 0) {
    parts_options.target_ratio = 0.0;
    parts_options.target_vertices =
        std::max(options.target_vertices,
                 std::size_t(std::ceil(options.target_ratio * double(mesh.vertices.size()))));
  }
  // Certified to within 1e-6 of the whole input's diagonal (the containment tolerance).
  parts_options.certify_tolerance = 1e-6 * diag;
  BoundingPartsResult result;
  try {
    result = bounding_parts(repaired, parts_options);
  } catch (const Error& e) {
    throw Error(input, e.problem());
  }
  double rounding = 0.0;
  if (ends_with_stl(output)) {
    try {
      rounding = round_to_float(result.mesh, options.side);
    } catch (const Error& e) {
      throw Error(output, e.problem());
    }
  }
  save_mesh(output, result.mesh);
  const double bound = result.distance_bound + rounding;
  // Not progress: said even with --quiet.
  if (!result.warning.empty())
    std::fprintf(stderr, "warning: %s: %s\n", input.c_str(), result.warning.c_str());

  if (args.flag("--json")) {
    cli::Json j;
    j.begin_object()
        .value("input", input)
        .value("output", output)
        .value("side", options.side == Side::outer ? "outer" : "inner")
        .value("metric", metric)
        .value("input_vertices", mesh.vertices.size())
        .value("input_triangles", mesh.triangles.size())
        .value("output_vertices", result.mesh.vertices.size())
        .value("output_triangles", result.mesh.triangles.size())
        .value("contractions", result.contractions)
        .value("stop_reason", result.stop_reason)
        .value("target_vertices", result.target_vertices)
        .value("minimum_vertices", result.minimum_vertices)
        .value("warning", result.warning)
        .value("diagonal", diag)
        .value("distance_bound", bound)
        .value("distance_bound_percent", 100.0 * bound / diag)
        .value("quadric_distance", result.max_cost_distance)
        .value("budget_distance", result.budget_distance)
        .value("rejected_infeasible", result.rejected_infeasible)
        .value("rejected_topology", result.rejected_topology)
        .value("rejected_geometry", result.rejected_geometry)
        .value("seconds", result.seconds)
        .value("budget_seconds", result.budget_seconds)
        .begin_array("part_results");
    for (std::size_t i = 0; i < result.parts.size(); ++i) {
      const BoundingMeshResult& r = result.parts[i];
      j.begin_object()
          .value("input_vertices", r.input_vertices)
          .value("output_vertices", r.mesh.vertices.size())
          .value("stop_reason", r.stop_reason)
          .value("repair_distance", repaired.part_extra[i])
          .value("distance_bound", r.distance_bound + repaired.part_extra[i])
          .end_object();
    }
    j.end_array()
        .begin_object("repair")
        .value("vertices_welded", repaired.report.vertices_welded)
        .value("degenerate_removed", repaired.report.degenerate_removed)
        .value("duplicates_removed", repaired.report.duplicates_removed)
        .value("unreferenced_removed", repaired.report.unreferenced_removed)
        .value("components", repaired.report.components)
        .value("components_closed", repaired.report.components_closed)
        .value("components_wrapped", repaired.report.components_wrapped)
        .value("components_thickened", repaired.report.components_thickened)
        .value("shells", repaired.report.shells)
        .value("orientation_flips", repaired.report.orientation_flips)
        .value("nonmanifold_splits", repaired.report.nonmanifold_splits)
        .value("components_capped", repaired.report.components_capped)
        .value("holes_capped", repaired.report.holes_capped)
        .value("wrapped_triangles", repaired.report.wrapped_triangles)
        .value("voxel_size", repaired.report.voxel_size)
        .value("cavities", repaired.report.cavities)
        .value("nested_dropped", repaired.report.nested_dropped)
        .value("parts", repaired.parts.size())
        .value("extra_distance", repaired.report.extra_distance)
        .value("seconds", repaired.report.seconds)
        .end_object()
        .end_object();
    std::fputs(j.str().c_str(), stdout);
  } else if (!args.flag("--quiet")) {
    std::printf(
        "%s: %zu -> %zu vertices (%s), %s distance to the input <= %.6g (%.3f%% of the diagonal), "
        "%.3f s\n",
        output.c_str(), mesh.vertices.size(), result.mesh.vertices.size(),
        result.stop_reason.c_str(), options.side == Side::outer ? "outer" : "inner", bound,
        100.0 * bound / diag, result.seconds);
  }
  return 0;
}

}  // namespace

SAFEHULL_COMMAND(
    registered_mesh, "mesh",
    "INPUT OUTPUT [--vertices N | --ratio R | --epsilon D[%]] [--inner] [--metric "
    "modified|classic] [--weld F] [--json] [--quiet]",
    "bounding mesh: one-sided simplification that contains (or, --inner, is contained "
    "by) the input",
    run_mesh,
    "Stops at the first of the given targets. OUTPUT: .obj, .off, .ply (exact\n"
    "doubles) or .stl (float32, placed so the floats still contain the input).\n"
    "Open or broken input is repaired, or wrapped, conservatively first.\n\n"
    "  --vertices N            stop at N vertices (all parts together: a split\n"
    "                          input's parts share N where it lowers the bound most)\n"
    "  --ratio R               stop at R times the input's vertices (the same)\n"
    "  --epsilon D[%]          stop before a contraction costing more than D\n"
    "                          (mesh units or % of the diagonal)\n"
    "  --inner                 inner bounding mesh (needs a closed input)\n"
    "  --metric modified|classic  the paper's edge quadric (default) or\n"
    "                          Garland-Heckbert's\n"
    "  --weld F                weld tolerance, fraction of the diagonal (default 1e-6,\n"
    "                          the most; 0: equal positions only; < 0: none)\n"
    "  --json                  vertices, certified distance bound, repair report\n"
    "  --quiet                 no progress\n");

}  // namespace safehull
