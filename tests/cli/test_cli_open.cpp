// End to end: `safehull mesh` on an open part gives a light result within the requested bound,
// as OBJ and as STL, that contains the input (independent winding number).
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "cli_run.hpp"
#include "safehull/io.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"
#include "temp_dir.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

// Runs `safehull ARGS`, returns the exit code and stdout.
int run(const std::string& args, std::string& out) {
  return run_safehull(args, out);
}

}  // namespace

TEST_CASE("cli: an open sphere at --epsilon 1% gives few vertices within 1%, OBJ and STL",
          "[cli][shell]") {
  TempDir dir("safehull_test_cli_open");
  // An icosphere (2562 vertices) with a cap cut off: one open component.
  Mesh open = icosphere(4);
  std::vector<Triangle> kept;
  for (const Triangle& t : open.triangles)
    if ((open.vertices[t[0]] + open.vertices[t[1]] + open.vertices[t[2]]).z() < 3 * 0.6)
      kept.push_back(t);
  open.triangles = kept;
  const std::string in = dir / "open.obj";
  write_obj(in, open);
  const std::vector<Vec3> samples = sample_surface(open, 3000, 8);
  for (const std::string ext : {".obj", ".stl"}) {
    INFO(ext);
    const std::string out_path = dir / ("out" + ext);
    std::string json;
    REQUIRE(run("mesh '" + in + "' '" + out_path + "' --epsilon 1% --json", json) == 0);
    const double vertices = json_number(json, "output_vertices");
    const double percent = json_number(json, "distance_bound_percent");
    INFO(json);
    // Before the thin shells: a voxel wrapper whose staircase kept tens of thousands.
    CHECK(vertices >= 50);
    CHECK(vertices <= 4000);
    CHECK(percent <= 1.0);
    CHECK(json_number(json, "components_thickened") == 1);
    const Mesh out = load_mesh(out_path);
    CHECK(check_topology(out).ok());
    CHECK(max_distance_outside(out, samples) <= 1e-9);
    // The bound holds against the input, measured independently.
    const std::vector<Vec3> probes = sample_surface(out, 3000, 9);
    const double diag = json_number(json, "diagonal");
    CHECK(max_distance_to(open, probes) <= percent / 100 * diag * (1 + 1e-6));
  }
}

TEST_CASE("cli: STL output of a voxel-wrapped part", "[cli]") {
  // Three triangles on one edge are wrapped in voxels, whose staircase once had vertices that
  // could not be rounded to float32.
  TempDir dir("safehull_test_cli_fin");
  Mesh fin;
  fin.vertices = {Vec3(0.1, 0.2, 0.3), Vec3(1.3, 0.1, 0.2), Vec3(0.5, 1.1, 0.05),
                  Vec3(0.7, -0.9, 0.3), Vec3(0.6, 0.1, 1.2)};
  fin.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const std::string in = dir / "fin.obj", out_path = dir / "fin.stl";
  write_obj(in, fin);
  std::string json;
  REQUIRE(run("mesh '" + in + "' '" + out_path + "' --epsilon 1% --json", json) == 0);
  INFO(json);
  CHECK(json_number(json, "distance_bound_percent") <= 1.0);
  const Mesh out = load_mesh(out_path);
  CHECK(check_topology(out).ok());
  CHECK(max_distance_outside(out, sample_surface(fin, 2000, 3)) <= 1e-9);
}

TEST_CASE("cli: an STL that float32 cannot hold is refused, saying why and what to write",
          "[cli][shared]") {
  // The duck's node transform moves its vertices off the float32 grid, and at --epsilon 0.5%
  // one that stays has no float32 point near it outside all its triangles. The refusal named
  // only a vertex index; it now says where, why, and which formats keep the promise.
  const std::string duck = shared_path("meshes/assimp_testmodels/models/Collada/duck.dae");
  if (duck.empty()) return;
  TempDir dir("safehull_test_cli_float32");
  const std::string stl = dir / "duck.stl", obj = dir / "duck.obj", err_path = dir / "err.txt";
  std::string out, err;
  CHECK(run_safehull("mesh '" + duck + "' '" + stl + "' --epsilon 0.5% --quiet", out, err_path,
                     &err) == 1);
  INFO(err);
  CHECK(err.find(stl) != std::string::npos);
  CHECK(err.find("float32") != std::string::npos);
  CHECK(err.find("write .obj, .off or .ply") != std::string::npos);
  CHECK_FALSE(std::ifstream(stl).good());
  // What it says to do works, and keeps the promise.
  REQUIRE(run_safehull("mesh '" + duck + "' '" + obj + "' --epsilon 0.5% --quiet", out) == 0);
  const Mesh input = load_mesh(duck);
  CHECK(max_distance_outside(load_mesh(obj), sample_surface(input, 2000, 5)) <= 1e-9);
}
