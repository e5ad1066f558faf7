// safehull decompose: the bounding convex decomposition of one mesh file.
//
// The input is made closed (make_closed), bounded one-sidedly (bounding_mesh), and that closed
// bounding mesh is segmented into hulls; the hulls are then made to contain every triangle of
// the input as loaded, so the promise holds against the file, not only against its repair.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"
#include "safehull/bounding_parts.hpp"
#include "safehull/decompose.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"

namespace safehull {
namespace {

// One OBJ object per hull; %.17g round-trips every double, so the file holds the hulls exactly.
std::string obj_text(const std::vector<ConvexHull>& hulls, std::size_t first) {
  std::string out = "# safehull decompose: convex hulls, faces counter-clockwise from outside\n";
  char line[160];
  std::size_t base = 1;
  for (std::size_t i = 0; i < hulls.size(); ++i) {
    std::snprintf(line, sizeof line, "o hull_%zu\n", first + i);
    out += line;
    for (const Vec3& v : hulls[i].mesh.vertices) {
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
      out += line;
    }
    for (const Triangle& t : hulls[i].mesh.triangles) {
      std::snprintf(line, sizeof line, "f %zu %zu %zu\n", base + t[0], base + t[1], base + t[2]);
      out += line;
    }
    base += hulls[i].mesh.vertices.size();
  }
  return out;
}

// True when `name` is exactly "hull_N.obj" with N written as --split writes it (decimal digits,
// no sign, no leading zero) and N >= `count`. Only names this command could have written are
// matched, so a user's own files in the folder ("hull_01.obj", "hull_2.obj.bak") are never
// touched.
bool is_stale_hull_name(const std::string& name, std::size_t count) {
  const std::string prefix = "hull_", suffix = ".obj";
  if (name.size() <= prefix.size() + suffix.size()) return false;
  if (name.compare(0, prefix.size(), prefix) != 0) return false;
  if (name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) return false;
  const std::string digits =
      name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  for (char c : digits)
    if (c < '0' || c > '9') return false;
  if (digits.size() > 1 && digits[0] == '0') return false;
  // Compared as decimal strings rather than parsed, so that a huge N cannot overflow: with no
  // leading zeros, a longer string is a larger number, and equal lengths compare as text.
  const std::string limit = std::to_string(count);
  return digits.size() > limit.size() || (digits.size() == limit.size() && digits >= limit);
}

// After a --split run writes hull_0 .. hull_{count-1}, hull files of an earlier run with more
// hulls would still sit beside them, and a user loading FOLDER/hull_*.obj would get stale hulls
// mixed with the new ones. They go only once every new file is in place, so a run that fails
// before that removes nothing. Only regular files and symbolic links directly in the folder are
// removed (a link itself, never its target); failing to remove one is an error, since leaving it
// would silently hand out a wrong decomposition.
void remove_stale_hulls(const std::filesystem::path& folder, std::size_t count) {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::file_status st = it->symlink_status(ec);
    if (ec) break;
    if (!fs::is_regular_file(st) && !fs::is_symlink(st)) continue;
    if (is_stale_hull_name(it->path().filename().string(), count)) stale.push_back(it->path());
  }
  if (ec) throw Error(folder.string(), "cannot list the folder: " + ec.message());
  // Directory order is unspecified; sorted, the first failure reported is the same every run.
  std::sort(stale.begin(), stale.end());
  for (const fs::path& p : stale)
    if (!fs::remove(p, ec) && ec)
      throw Error(p.string(), "cannot remove the stale hull file: " + ec.message());
}

// The hulls are written as OBJ text whatever OUTPUT is called, and a reader that goes by the
// extension would take "hulls.stl" for a binary STL and read garbage triangles.
bool is_obj_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".obj";
}

int run_decompose(int argc, char** argv) {
  const auto start = std::chrono::steady_clock::now();
  cli::Args args(argc, argv, {"--max-hulls", "--max-hull-vertices", "--concavity", "--epsilon"},
                 {"--split", "--json", "--quiet"});
  if (args.positional().size() != 2) throw cli::UsageError{"expected INPUT and OUTPUT"};
  const std::string input = args.positional()[0], output = args.positional()[1];
  if (!args.flag("--split") && !is_obj_path(output))
    throw cli::UsageError{
        "OUTPUT must be an .obj file (one object per hull), or a folder with "
        "--split, not '" +
        output + "'"};
  DecomposeOptions options;
  const long hulls = args.get_int("--max-hulls", 16);
  const long verts = args.get_int("--max-hull-vertices", 32);
  if (hulls < 1) throw cli::UsageError{"--max-hulls must be at least 1"};
  if (verts < 4) throw cli::UsageError{"--max-hull-vertices must be at least 4"};
  options.max_hulls = static_cast<std::size_t>(hulls);
  options.max_hull_vertices = static_cast<std::size_t>(verts);

  const Mesh mesh = load_mesh(input);
  const double diag = diagonal(mesh);
  if (args.has("--concavity"))
    options.concavity = cli::parse_length("--concavity", args.get("--concavity"), diag);
  // Robot links: the bounding mesh the hulls are built on stays within about 0.5% of the
  // diagonal (the quadric's estimate; the reported bulge is certified against the input).
  const double epsilon = args.has("--epsilon")
                             ? cli::parse_length("--epsilon", args.get("--epsilon"), diag)
                             : 0.005 * diag;
  if (!(epsilon > 0.0)) throw cli::UsageError{"--epsilon must be positive"};

  RepairOptions repair_options;
  repair_options.wrapper_distance = 0.5 * epsilon;
  RepairResult repaired;
  Mesh closed, bounding;
  double bound = 0.0;
  try {
    repaired = make_closed(mesh, repair_options);
    for (const Mesh& part : repaired.parts) append_mesh(closed, part);
    // Only epsilon stops the bounding mesh (each part's less its repair distance), except on a
    // voxel wrapper's huge part, reduced to a count: see bounding_parts.hpp. Certified after
    // (without certify_distance, so that the count stands for the hulls' input), to within
    // 1e-6 of the diagonal (the containment tolerance): each part's bound plus its repair
    // distance.
    BoundingMeshOptions bm;
    bm.epsilon = epsilon;
    bm.certify_distance = false;
    BoundingPartsResult parts = bounding_parts(repaired, bm);
    certify_parts(repaired, 1e-6 * diag, parts);
    bounding = std::move(parts.mesh);
    bound = parts.distance_bound;
  } catch (const Error& e) {
    throw Error(input, e.problem());
  }
  DecomposeResult result;
  try {
    result = decompose(bounding, options, mesh);
  } catch (const Error& e) {
    throw Error(input, e.problem());
  }
  // The headline is certified over the whole hull surfaces against the input as loaded: for a
  // closed input how far the hulls reach beyond the solid, for an open one (no inside) how far
  // they lie from its triangles, the thin shell they were built around included (see
  // certified_loss). The sample at hull vertices, edge midpoints and face centroids, beyond the
  // input made closed, misses faces that dive into a cavity and is kept beside it.
  const bool open = repaired.report.components_wrapped > 0 || repaired.report.components_capped > 0;
  const double bulge = certified_loss(result.hulls, repaired, mesh);
  const double bulge_sampled = hull_bulge(result.hulls, closed);

  if (args.flag("--split")) {
    std::error_code ec;
    std::filesystem::create_directories(output, ec);
    if (ec) throw Error(output, "cannot create the folder: " + ec.message());
    for (std::size_t i = 0; i < result.hulls.size(); ++i)
      write_file_atomic(
          (std::filesystem::path(output) / ("hull_" + std::to_string(i) + ".obj")).string(),
          obj_text({result.hulls[i]}, i));
    remove_stale_hulls(output, result.hulls.size());
  } else {
    write_file_atomic(output, obj_text(result.hulls, 0));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::size_t total_vertices = 0;
  for (const ConvexHull& h : result.hulls) total_vertices += h.mesh.vertices.size();

  if (args.flag("--json")) {
    cli::Json j;
    j.begin_object()
        .value("input", input)
        .value("output", output)
        .value("input_triangles", mesh.triangles.size())
        .value("bounding_mesh_triangles", bounding.triangles.size())
        .value("diagonal", diag)
        .value("hulls", result.hulls.size())
        .value("vertices", total_vertices);
    j.begin_array("vertices_per_hull");
    for (const ConvexHull& h : result.hulls) j.value("", h.mesh.vertices.size());
    j.end_array()
        .value("max_bulge", bulge)
        .value("max_bulge_percent", 100.0 * bulge / diag)
        .value("max_bulge_measured_to", open ? "input surface" : "input solid")
        .value("max_bulge_sampled", bulge_sampled)
        .value("bounding_mesh_bound", bound)
        .value("volume_ratio", result.volume_ratio)
        .value("interior_voids_filled", result.interior_uncovered)
        .value("original_repairs", result.original_repairs)
        .value("components_wrapped", repaired.report.components_wrapped)
        .value("decompose_seconds", result.seconds)
        .value("seconds", seconds)
        .end_object();
    std::fputs(j.str().c_str(), stdout);
    std::fputc('\n', stdout);
  } else if (!args.flag("--quiet")) {
    std::printf(
        "%s: %zu hulls, %zu vertices, bulge %.3f%% of the diagonal, volume ratio %.3f, "
        "%.3f s\n",
        output.c_str(), result.hulls.size(), total_vertices, 100.0 * bulge / diag,
        result.volume_ratio, seconds);
  }
  return 0;
}

}  // namespace

SAFEHULL_COMMAND(
    registered_decompose, "decompose",
    "INPUT OUTPUT [--max-hulls N] [--max-hull-vertices K] [--concavity D[%]] "
    "[--epsilon D[%]] [--split] [--json] [--quiet]",
    "bounding convex decomposition: convex hulls whose union contains the input", run_decompose,
    "OUTPUT is an OBJ with one object per hull (o hull_0, ...), or with --split a\n"
    "folder of one OBJ per hull. Open or broken input is first repaired or wrapped.\n\n"
    "  --max-hulls N           at most N hulls (default 16)\n"
    "  --max-hull-vertices K   at most K vertices per hull (default 32)\n"
    "  --concavity D[%]        below the hull cap, merge while the concavity stays under D\n"
    "                          (mesh units or % of the diagonal; default 2%)\n"
    "  --epsilon D[%]          bounding mesh tolerance the hulls are built on\n"
    "                          (default 0.5%)\n"
    "  --split                 one file per hull\n"
    "  --json                  hull count, vertices, bulge, volume ratio, time\n"
    "  --quiet                 no progress\n"
    "\nThe bulge is certified: no hull surface point lies farther outside the input's solid,\n"
    "or, for open input (no inside), farther from its triangles, thin shell included.\n");

}  // namespace safehull
