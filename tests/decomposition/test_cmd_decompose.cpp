// End to end: `safehull decompose` writes hulls that contain the file it read.
#include <sys/wait.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "checkers.hpp"
#include "cli_run.hpp"
#include "hull_file.hpp"
#include "safehull/io.hpp"
#include "shapes.hpp"
#include "temp_dir.hpp"

using namespace safehull;
using namespace safehull::test;
namespace fs = std::filesystem;

namespace {

std::string binary() {
  const char* env = std::getenv("SAFEHULL_BINARY");
  return env && *env ? env : SAFEHULL_BINARY;
}

int run(const std::string& args) {
  return std::system((binary() + " decompose " + args + " >/dev/null 2>&1").c_str());
}

}  // namespace

TEST_CASE("safehull decompose: the written hulls contain the input file", "[decomposition][cli]") {
  const TempDir temp("safehull_test_cmd_decompose");  // per process: runs may overlap
  const fs::path& dir = temp.path;
  const Mesh input = u_shape(1.0, 1.0, 2);
  save_mesh((dir / "u.obj").string(), input);
  const std::string out = (dir / "hulls.obj").string();
  REQUIRE(run((dir / "u.obj").string() + " " + out + " --max-hulls 8 --max-hull-vertices 12") == 0);
  const std::vector<Mesh> hulls = read_hulls(out);
  REQUIRE(!hulls.empty());
  REQUIRE(hulls.size() <= 8);
  for (const Mesh& h : hulls) {
    REQUIRE(h.vertices.size() <= 12);
    REQUIRE(check_topology(h).ok());
  }
  const double tol = 1e-9 * diagonal(input);
  std::vector<Vec3> points = input.vertices;
  for (const Vec3& p : sample_surface(input, 2000, 3)) points.push_back(p);
  for (const Vec3& p : sample_interior(input, 1000, 5)) points.push_back(p);
  CHECK(count_outside_hulls(hulls, points, tol) == 0);

  // --split: one file per hull, the same hulls.
  const std::string folder = (dir / "split").string();
  REQUIRE(run((dir / "u.obj").string() + " " + folder +
              " --max-hulls 8 --max-hull-vertices 12 --split") == 0);
  for (std::size_t i = 0; i < hulls.size(); ++i) {
    const std::vector<Mesh> one = read_hulls(folder + "/hull_" + std::to_string(i) + ".obj");
    REQUIRE(one.size() == 1);
    CHECK(one[0].vertices == hulls[i].vertices);
  }

  // A second --split run into the same folder with fewer hulls removes the first run's extra
  // hull_K.obj, which a user loading split/hull_*.obj once got mixed with the new hulls. Files
  // of the same look that --split never writes, and anything outside the folder, stay. The
  // input's name is not UTF-8: --json must still be valid UTF-8, with \ufffd for the byte.
  REQUIRE(hulls.size() >= 2);
  const std::vector<std::string> keep = {"hull_01.obj", "hull_2.obj.bak", "hull_x.obj",
                                         "hull_.obj",   "Hull_3.obj",     "notes.txt"};
  for (const std::string& name : keep) write_text(fs::path(folder) / name, "keep\n");
  fs::create_directories(fs::path(folder) / "hull_9.obj");  // a folder, not a hull file
  write_text(dir / "hull_5.obj", "keep\n");                 // beside the folder, not in it
  const std::string odd = (dir / "b\xff.obj").string();
  save_mesh(odd, box(Vec3(1.0, 1.0, 1.0)));
  std::string json;
  REQUIRE(run_safehull("decompose " + odd + " " + folder + " --max-hulls 1 --split --json", json) ==
          0);
  CHECK(fs::exists(fs::path(folder) / "hull_0.obj"));
  for (std::size_t i = 1; i < hulls.size(); ++i)
    CHECK(!fs::exists(fs::path(folder) / ("hull_" + std::to_string(i) + ".obj")));
  for (const std::string& name : keep) CHECK(fs::exists(fs::path(folder) / name));
  CHECK(fs::is_directory(fs::path(folder) / "hull_9.obj"));
  CHECK(fs::exists(dir / "hull_5.obj"));
  CHECK(json.find("b\\ufffd.obj") != std::string::npos);
  CHECK(json.find('\xff') == std::string::npos);

  // Errors: a missing file fails with no output written.
  const std::string none = (dir / "none.obj").string();
  CHECK(run((dir / "missing.stl").string() + " " + none) != 0);
  CHECK(!fs::exists(none));
  CHECK(run((dir / "u.obj").string() + " " + none + " --max-hulls 0") != 0);
  CHECK(!fs::exists(none));
  // The hulls are OBJ text: "hulls.stl" once got it, and an STL reader would read garbage.
  for (const char* name : {"hulls.stl", "hulls.ply", "hulls"}) {
    const std::string wrong = (dir / name).string();
    CHECK(WEXITSTATUS(run((dir / "u.obj").string() + " " + wrong)) == 2);
    CHECK(!fs::exists(wrong));
  }
  CHECK(run((dir / "u.obj").string() + " " + (dir / "upper.OBJ").string() + " --max-hulls 2") == 0);
}

TEST_CASE("safehull decompose: an open cube's bulge counts its distance to the open surface",
          "[decomposition][cli]") {
  // A unit cube without its top face: ten triangles, one open component, built around a thin
  // shell. The bulge was certified beyond that shell, not the input: it left out the shell's
  // thickness, and proving hull faces inside a shell that thin took 11.9G instructions.
  const TempDir temp("safehull_test_cmd_decompose_open");
  Mesh open;
  open.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0),
                   Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(1, 1, 1), Vec3(0, 1, 1)};
  open.triangles = {{0, 2, 1}, {0, 3, 2}, {0, 1, 5}, {0, 5, 4}, {1, 2, 6},
                    {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  const std::string in = (temp.path / "open_cube.obj").string();
  const std::string out = (temp.path / "hulls.obj").string();
  write_obj(in, open);
  std::string json;
  REQUIRE(run_safehull("decompose '" + in + "' '" + out + "' --json", json) == 0);
  INFO(json);
  CHECK(json.find("\"max_bulge_measured_to\": \"input surface\"") != std::string::npos);
  const std::vector<Mesh> hulls = read_hulls(out);
  REQUIRE(!hulls.empty());
  CHECK(count_outside_hulls(hulls, sample_surface(open, 2000, 3), 1e-9) == 0);
  // The certified bound holds at independent samples of every hull surface, measured to the
  // input's triangles.
  const double bulge = json_number(json, "max_bulge");
  double sampled = 0.0;
  for (std::size_t i = 0; i < hulls.size(); ++i) {
    std::vector<Vec3> points = sample_surface(hulls[i], 2000, 11 + i);
    points.insert(points.end(), hulls[i].vertices.begin(), hulls[i].vertices.end());
    sampled = std::max(sampled, max_distance_to(open, points));
  }
  CHECK(sampled > 0.0);
  CHECK(sampled <= bulge * (1 + 1e-9));
  // Refined to 5% of itself: not far above what the samples attain.
  CHECK(bulge <= 1.25 * sampled);
  CHECK(json_number(json, "max_bulge_percent") <= 0.5);
}
