// safehull urdf: rewrite a robot's collision geometry as conservative hulls or bounding meshes.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/urdf.hpp"

using namespace safehull;

namespace {

const char* kUsage =
    "INPUT.urdf OUTPUT_DIR [--mode hulls|mesh] [--source collision|visual] "
    "[--package-path NAME=DIR]... [--package NAME] [--epsilon D|D%] "
    "[--max-hulls N] "
    "[--max-hull-vertices K] [--vertex-ratio R] [--jobs N] [--report FILE] [--skip-missing] "
    "[--quiet]";

std::string report_json(const ConversionReport& r, const ConvertOptions& o) {
  cli::Json j;
  j.begin_object();
  j.value("output", r.output_urdf);
  j.value("mode", o.mode == ConvertMode::hulls ? "hulls" : "mesh");
  j.value("source", o.source == ConvertSource::collision ? "collision" : "visual");
  j.value("unique_meshes", r.unique_meshes);
  j.value("seconds", r.seconds);
  j.begin_array("links");
  for (const LinkReport& l : r.links) {
    j.begin_object();
    j.value("link", l.link);
    j.value("input_meshes", l.input_meshes);
    j.value("input_triangles", l.input_triangles);
    j.value("input_vertices", l.input_vertices);
    j.value("hulls", l.hulls);
    j.value("vertices", l.vertices);
    j.value("distance_bound", l.distance_bound);
    j.value("diagonal", l.diagonal);
    j.value("seconds", l.seconds);
    j.value("shared", l.shared);
    j.begin_array("files");
    for (const std::string& f : l.files) j.value("", f);
    j.end_array();
    j.end_object();
  }
  j.end_array();
  j.begin_array("warnings");
  for (const std::string& w : r.warnings) j.value("", w);
  j.end_array();
  j.end_object();
  return j.str();
}

// The report is written after the robot: a report path that cannot be written would fail the
// command with the converted URDF and its meshes already in OUTPUT_DIR. Checked first instead,
// so that a failure leaves no output (a write error after this check stays possible, but rare).
// Its folder may be OUTPUT_DIR or OUTPUT_DIR/meshes, which the conversion creates.
void check_report_path(const std::string& path, const std::string& output_dir) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (target.filename().empty()) throw Error(path, "cannot write the report: not a file name");
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw Error(path, "cannot write the report: it is a folder");
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const auto normal = [](const fs::path& p) { return fs::absolute(p).lexically_normal(); };
  const fs::path out = normal(fs::path(output_dir) / "");
  const fs::path folder = normal(parent / "");
  if (folder == out || folder == normal(fs::path(output_dir) / "meshes" / "")) return;
  if (!fs::is_directory(parent, ec))
    throw Error(path, "cannot write the report: no folder " + parent.string());
  if (::access(parent.c_str(), W_OK) != 0)
    throw Error(path, "cannot write the report: folder " + parent.string() + " is not writable");
}

double percent(double bound, double diagonal) {
  return diagonal > 0 ? 100.0 * bound / diagonal : 0.0;
}

void print_summary(const ConversionReport& r, const ConvertOptions& o) {
  std::size_t triangles = 0, hulls = 0, vertices = 0, input_vertices = 0;
  double seconds = 0;
  const LinkReport* worst = nullptr;
  for (const LinkReport& l : r.links) {
    triangles += l.input_triangles;
    input_vertices += l.input_vertices;
    hulls += l.hulls;
    vertices += l.vertices;
    seconds += l.seconds;
    if (!worst ||
        percent(l.distance_bound, l.diagonal) > percent(worst->distance_bound, worst->diagonal))
      worst = &l;
  }
  const char* unit = o.mode == ConvertMode::hulls ? "hulls" : "meshes";
  // One screen: a row per link for small robots, the totals always.
  if (r.links.size() <= 20) {
    std::printf("%-26s %9s %6s %8s %10s %7s %8s\n", "link", "triangles", unit, "vertices",
                "bound [m]", "[%diag]", "time [s]");
    for (const LinkReport& l : r.links)
      std::printf("%-26.26s %9zu %6zu %8zu %10.5f %7.2f %8.3f%s\n", l.link.c_str(),
                  l.input_triangles, l.hulls, l.vertices, l.distance_bound,
                  percent(l.distance_bound, l.diagonal), l.seconds, l.shared ? " (shared)" : "");
    std::printf("\n");
  }
  std::printf("links converted   %zu (%zu distinct meshes processed)\n", r.links.size(),
              r.unique_meshes);
  std::printf("input             %zu triangles, %zu vertices\n", triangles, input_vertices);
  std::printf("output            %zu %s, %zu vertices\n", hulls, unit, vertices);
  if (worst)
    std::printf("largest bound     %.5f m = %.2f%% of the diagonal (%s)\n", worst->distance_bound,
                percent(worst->distance_bound, worst->diagonal), worst->link.c_str());
  std::printf("time              %.2f s wall, %.2f s processing\n", r.seconds, seconds);
  std::printf("written           %s\n", r.output_urdf.c_str());
  for (const std::string& w : r.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
}

int run(int argc, char** argv) {
  cli::Args args(argc, argv,
                 {"--mode", "--source", "--package-path", "--package", "--epsilon", "--max-hulls",
                  "--max-hull-vertices", "--vertex-ratio", "--jobs", "--report"},
                 {"--skip-missing", "--quiet"});
  if (args.positional().size() != 2) throw cli::UsageError{"expected INPUT.urdf and OUTPUT_DIR"};
  ConvertOptions o;
  const std::string mode = args.get("--mode", "hulls");
  if (mode == "hulls")
    o.mode = ConvertMode::hulls;
  else if (mode == "mesh")
    o.mode = ConvertMode::mesh;
  else
    throw cli::UsageError{"--mode must be hulls or mesh, not '" + mode + "'"};
  const std::string source = args.get("--source", "collision");
  if (source == "collision")
    o.source = ConvertSource::collision;
  else if (source == "visual")
    o.source = ConvertSource::visual;
  else
    throw cli::UsageError{"--source must be collision or visual, not '" + source + "'"};
  for (const std::string& p : args.all("--package-path")) {
    const std::size_t eq = p.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == p.size())
      throw cli::UsageError{"--package-path expects NAME=DIR, not '" + p + "'"};
    o.resolve.package_paths.push_back({p.substr(0, eq), p.substr(eq + 1)});
  }
  o.package = args.get("--package", "");
  if (!o.package.empty() && sanitize_name(o.package) != o.package)
    throw cli::UsageError{"--package: not a package name: '" + o.package + "'"};
  if (args.has("--epsilon")) {
    const std::string e = args.get("--epsilon");
    o.epsilon_relative = !e.empty() && e.back() == '%';
    o.epsilon = cli::parse_length("--epsilon", e, 1.0);
    if (!(o.epsilon > 0)) throw cli::UsageError{"--epsilon must be positive"};
  }
  const long max_hulls = args.get_int("--max-hulls", (long)o.max_hulls);
  const long max_vertices = args.get_int("--max-hull-vertices", (long)o.max_hull_vertices);
  const long jobs = args.get_int("--jobs", 0);
  if (max_hulls < 1) throw cli::UsageError{"--max-hulls must be at least 1"};
  if (max_vertices < 4) throw cli::UsageError{"--max-hull-vertices must be at least 4"};
  if (jobs < 0 || jobs > 1024) throw cli::UsageError{"--jobs must be between 0 and 1024"};
  if (args.has("--vertex-ratio")) {
    const std::string r = args.get("--vertex-ratio");
    char* end = nullptr;
    o.vertex_ratio = std::strtod(r.c_str(), &end);
    if (r.empty() || *end != '\0' || !(o.vertex_ratio >= 0) || o.vertex_ratio > 1e6)
      throw cli::UsageError{"--vertex-ratio must be a number >= 0, not '" + r + "'"};
  }
  o.max_hulls = (std::size_t)max_hulls;
  o.max_hull_vertices = (std::size_t)max_vertices;
  o.jobs = (unsigned)jobs;
  o.skip_missing = args.flag("--skip-missing");
  const bool quiet = args.flag("--quiet");

  std::unique_ptr<cli::Progress> progress;
  o.progress = [&](std::size_t done, std::size_t total) {
    if (!progress) progress = std::make_unique<cli::Progress>("meshes", total, quiet);
    progress->update(done);
  };
  if (args.has("--report")) check_report_path(args.get("--report"), args.positional()[1]);
  ConversionReport report = convert_urdf(args.positional()[0], args.positional()[1], o);
  if (progress) progress->finish();
  if (args.has("--report")) write_file_atomic(args.get("--report"), report_json(report, o));
  if (!quiet) print_summary(report, o);
  return 0;
}

}  // namespace

SAFEHULL_COMMAND(
    cmd_urdf, "urdf", kUsage,
    "convert a robot's collision meshes into conservative hulls "
    "or bounding meshes",
    run,
    "Writes OUTPUT_DIR/NAME.urdf (NAME: the robot's name attribute, made safe as a\n"
    "file name) and OUTPUT_DIR/meshes/; everything but the converted <collision>\n"
    "elements is kept as it was.\n\n"
    "  --mode hulls|mesh        convex hulls (default) or one bounding mesh per mesh\n"
    "  --source collision|visual  convert the collision meshes (default), or make each\n"
    "                          link's collision contain its visual meshes\n"
    "  --package-path NAME=DIR  resolve package://NAME here first (repeatable); then\n"
    "                          ROS_PACKAGE_PATH and an upward search\n"
    "  --package NAME           reference new meshes as package://NAME/meshes/...\n"
    "  --epsilon D|D%           bounding mesh tolerance (default 1%)\n"
    "  --max-hulls N            hulls per mesh at most (default 16)\n"
    "  --max-hull-vertices K    vertices per hull at most (default 32)\n"
    "  --vertex-ratio R         hulls keep at most R times a mesh's vertices, at\n"
    "                          least 48 (default 0.2; 0: no budget)\n"
    "  --jobs N                 threads (default: all cores)\n"
    "  --report FILE            JSON: per link hulls, vertices, distance bound\n"
    "  --skip-missing           keep a collision mesh that is missing as it was\n"
    "  --quiet                  no progress, no summary\n");
