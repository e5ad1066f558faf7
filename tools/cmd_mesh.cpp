// safehull mesh: the bounding mesh of one mesh file.
#include <algorithm>
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"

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
  const long vertices = args.get_int("--vertices", 0);
  if (vertices < 0) throw cli::UsageError{"--vertices must be positive"};
  options.target_vertices = std::size_t(vertices);
  options.target_ratio = args.get_double("--ratio", 0.0);
  if (options.target_ratio < 0 || options.target_ratio > 1)
    throw cli::UsageError{"--ratio must lie in [0, 1]"};
  if (!args.has("--vertices") && !args.has("--ratio") && !args.has("--epsilon"))
    throw cli::UsageError{"give a stop: --vertices N, --ratio R or --epsilon D"};

  LoadOptions load;
  load.weld_tolerance = args.get_double("--weld", load.weld_tolerance);
  const Mesh mesh = load_mesh(input, load);
  const double diag = diagonal(mesh);
  if (args.has("--epsilon"))
    options.epsilon = cli::parse_length("--epsilon", args.get("--epsilon"), diag);

  BoundingMeshResult result;
  try {
    result = bounding_mesh(mesh, options);
  } catch (const Error& e) {
    throw Error(input, e.problem());
  }
  double rounding = 0.0;
  if (ends_with_stl(output)) rounding = round_to_float(result.mesh, options.side);
  save_mesh(output, result.mesh);
  const double bound = result.distance_bound + rounding;

  if (args.flag("--json")) {
    cli::Json j;
    j.begin_object()
        .value("input", input)
        .value("output", output)
        .value("side", options.side == Side::outer ? "outer" : "inner")
        .value("metric", metric)
        .value("input_vertices", result.input_vertices)
        .value("input_triangles", mesh.triangles.size())
        .value("output_vertices", result.mesh.vertices.size())
        .value("output_triangles", result.mesh.triangles.size())
        .value("contractions", result.contractions)
        .value("stop_reason", result.stop_reason)
        .value("diagonal", diag)
        .value("distance_bound", bound)
        .value("distance_bound_percent", 100.0 * bound / diag)
        .value("quadric_distance", result.max_cost_distance)
        .value("rejected_infeasible", result.rejected_infeasible)
        .value("rejected_topology", result.rejected_topology)
        .value("rejected_geometry", result.rejected_geometry)
        .value("seconds", result.seconds)
        .end_object();
    std::fputs(j.str().c_str(), stdout);
  } else if (!args.flag("--quiet")) {
    std::printf(
        "%s: %zu -> %zu vertices (%s), %s distance to the input <= %.6g (%.3f%% of the diagonal), "
        "%.3f s\n",
        output.c_str(), result.input_vertices, result.mesh.vertices.size(),
        result.stop_reason.c_str(), options.side == Side::outer ? "outer" : "inner", bound,
        100.0 * bound / diag, result.seconds);
  }
  return 0;
}

}  // namespace

SAFEHULL_COMMAND(registered_mesh, "mesh",
                 "INPUT OUTPUT [--vertices N | --ratio R | --epsilon D[%]] [--inner] [--metric "
                 "modified|classic] [--weld F] [--json] [--quiet]",
                 "bounding mesh: one-sided simplification that contains (or, --inner, is contained "
                 "by) the input",
                 run_mesh);

}  // namespace safehull
