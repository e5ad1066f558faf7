// End to end: `safehull mesh --vertices N` on input of several closed parts keeps the total
// within N, contains every input sample (independent winding number) and reports a bound that
// holds (independent distances); where the parts cannot get below N it says so.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "checkers.hpp"
#include "cli_run.hpp"
#include "safehull/io.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"
#include "temp_dir.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

// Runs `safehull ARGS`, returns the exit code, stdout and stderr.
int run(const std::string& args, const TempDir& dir, std::string& out, std::string& err) {
  return run_safehull(args, out, dir / "stderr.txt", &err);
}

bool json_has(const std::string& json, const std::string& key, const std::string& value) {
  return json.find("\"" + key + "\": \"" + value + "\"") != std::string::npos;
}

// Containment of input samples and the reported bound, checked on the file written.
void check_output(const Mesh& input, const std::string& out_path, const std::string& json) {
  // The vertices written: thin shells cut from one surface share positions, so OBJ is read
  // unwelded; STL (a corner triple per triangle) welds exactly equal positions only.
  LoadOptions exact;
  const bool stl = out_path.size() >= 4 && out_path.compare(out_path.size() - 4, 4, ".stl") == 0;
  exact.weld_tolerance = stl ? 0.0 : -1.0;
  const Mesh out = load_mesh(out_path, exact);
  CHECK(double(out.vertices.size()) == json_number(json, "output_vertices"));
  CHECK(check_topology(out).ok());
  const double diag = json_number(json, "diagonal");
  CHECK(max_distance_outside(out, sample_surface(input, 3000, 3)) <= 2e-6 * diag);
  // Brute force: a result far out (the parts at their smallest) would send the grid search of
  // max_distance_to through a great many empty cells.
  const double bound = json_number(json, "distance_bound");
  double farthest = 0.0;
  for (const Vec3& p : sample_surface(out, 500, 4))
    farthest = std::max(farthest, point_mesh_distance(input, p));
  CHECK(farthest <= bound * (1 + 1e-6));
}

}  // namespace

TEST_CASE("cli: --vertices N over parts of very different sizes", "[cli][parts]") {
  TempDir dir("safehull_test_cli_parts");
  const Mesh input =
      merged(merged(icosphere(4, 1.0), translated(icosphere(3, 0.05), Vec3(1.5, 0.0, 0.0))),
             translated(box(Vec3(0.3, 0.2, 0.1), 4), Vec3(0.0, 1.5, 0.0)));
  const std::string in = dir / "parts.obj";
  write_obj(in, input);
  for (const std::string vertices : {"200", "40"}) {
    INFO("--vertices " << vertices);
    const std::string out_path = dir / "out.obj";
    std::string json, err;
    REQUIRE(run("mesh '" + in + "' '" + out_path + "' --vertices " + vertices + " --json", dir,
                json, err) == 0);
    INFO(json);
    CHECK(json_number(json, "parts") == 3);
    CHECK(json_number(json, "output_vertices") <= std::stod(vertices));
    CHECK(json_has(json, "stop_reason", "target"));
    CHECK(err.empty());
    check_output(input, out_path, json);
  }
  // Three closed parts cannot share 8 vertices (4 each at least): said on stderr and in the JSON.
  const std::string out_path = dir / "out.stl";
  std::string json, err;
  REQUIRE(run("mesh '" + in + "' '" + out_path + "' --vertices 8 --json", dir, json, err) == 0);
  INFO(json);
  CHECK(json_number(json, "output_vertices") > 8);
  CHECK(json_number(json, "output_vertices") == json_number(json, "minimum_vertices"));
  CHECK(json_has(json, "stop_reason", "minimum above target"));
  CHECK(err.find("warning") != std::string::npos);
  CHECK(json.find("\"warning\": \"8 vertices") != std::string::npos);
  check_output(input, out_path, json);
}

TEST_CASE("cli: Wuson.stl (52 parts) at --vertices 1000 and --ratio", "[cli][parts][shared]") {
  const std::string in = shared_path("meshes/assimp_testmodels/models/STL/Wuson.stl");
  if (in.empty()) return;
  TempDir dir("safehull_test_cli_wuson");
  const Mesh input = load_mesh(in);
  for (const std::string stop : {"--vertices 1000", "--ratio 0.2"}) {
    INFO(stop);
    const std::string out_path = dir / "wuson.obj";
    std::string json, err;
    REQUIRE(run("mesh '" + in + "' '" + out_path + "' " + stop + " --json", dir, json, err) == 0);
    INFO(json);
    const double target = json_number(json, "target_vertices");
    CHECK(target == (stop == "--vertices 1000"
                         ? 1000.0
                         : std::ceil(0.2 * json_number(json, "input_vertices"))));
    CHECK(json_number(json, "output_vertices") <= target);
    CHECK(json_has(json, "stop_reason", "target"));
    CHECK(json_number(json, "distance_bound_percent") > 0);
    check_output(input, out_path, json);
  }
}
