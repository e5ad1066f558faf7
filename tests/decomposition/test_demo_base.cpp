// The demo robot's base (models/demo_arm/meshes/base_link.stl): a tube around a cable bore of
// radius 22 mm (9.2% of its diagonal), a foot with eight bolt holes, a flange with eight blind
// holes. A hull that bridges the bore leaves the solid by the bore's radius; the segmentation
// used to do that at 16 hulls (9.4%). Checked on the written hulls, independently: containment
// by a half-space test written here, the bulge by winding numbers and surface distances. Two more
// demo links below, checked the same way.
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "checkers.hpp"
#include "cli_run.hpp"
#include "hull_file.hpp"
#include "shared_data.hpp"
#include "temp_dir.hpp"

using namespace safehull;
using namespace safehull::test;
namespace fs = std::filesystem;

namespace {

// Binary STL as a triangle soup (three vertices a triangle), read here so that the check does
// not go through the loader under test.
Mesh read_binary_stl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  char header[80];
  in.read(header, sizeof header);
  std::uint32_t count = 0;
  in.read(reinterpret_cast<char*>(&count), sizeof count);
  Mesh m;
  for (std::uint32_t t = 0; t < count; ++t) {
    char record[50];
    in.read(record, sizeof record);
    REQUIRE(in);
    float f[12];
    std::memcpy(f, record, sizeof f);
    const int base = static_cast<int>(m.vertices.size());
    for (int k = 1; k < 4; ++k) m.vertices.emplace_back(f[3 * k], f[3 * k + 1], f[3 * k + 2]);
    m.triangles.push_back({base, base + 1, base + 2});
  }
  return m;
}

// Decomposes the binary STL `stl` at `cap` hulls of `cap` vertices with the command and checks
// the written hulls: containment of the file's points, and a bulge of at most `limit` of the
// diagonal.
void check_link(const std::string& stl, std::size_t cap, double limit) {
  REQUIRE(fs::exists(stl));
  const Mesh input = read_binary_stl(stl);
  const double D = diagonal(input);
  const TempDir temp("safehull_test_demo_" + fs::path(stl).stem().string());
  const std::string out = (temp.path / "hulls.obj").string();
  const std::string n = std::to_string(cap);
  std::string json;
  REQUIRE(run_safehull("decompose '" + stl + "' '" + out + "' --max-hulls " + n +
                           " --max-hull-vertices " + n + " --json",
                       json) == 0);
  const std::vector<Mesh> hulls = read_hulls(out);
  REQUIRE(!hulls.empty());
  REQUIRE(hulls.size() <= cap);
  for (const Mesh& h : hulls) {
    REQUIRE(h.vertices.size() <= cap);
    REQUIRE(check_topology(h).ok());
  }

  // The promise: every vertex, surface sample and interior sample of the file in some hull.
  const double tol = 1e-9 * D;
  std::vector<Vec3> points = input.vertices;
  for (const Vec3& p : sample_surface(input, 3000, 3)) points.push_back(p);
  for (const Vec3& p : sample_interior(input, 1500, 5)) points.push_back(p);
  CHECK(count_outside_hulls(hulls, points, tol) == 0);

  // The bulge: the command's certified bound, and an independent sample of the hull surfaces
  // (points outside the solid by winding number, their distance to its surface), which no
  // certified bound may undercut.
  const double certified = json_number(json, "max_bulge");
  CHECK(certified <= limit * D);
  std::vector<Vec3> samples;
  for (const Mesh& h : hulls)
    for (const Vec3& p : sample_surface(h, 2000, 7)) samples.push_back(p);
  const std::vector<double> winding = winding_numbers(input, samples);
  std::vector<Vec3> out_points;
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (winding[i] < 0.5) out_points.push_back(samples[i]);
  double sampled = 0.0;
  for (double d : surface_distances(input, out_points)) sampled = std::max(sampled, d);
  CHECK(sampled <= certified + 1e-6 * D);
  CHECK(sampled <= limit * D);
}

// The demo link `link` at 16 hulls of 16 vertices.
void check_demo_link(const std::string& link, double limit) {
  check_link(std::string(SAFEHULL_SOURCE_DIR) + "/models/demo_arm/meshes/" + link + ".stl", 16,
             limit);
}

}  // namespace

TEST_CASE("decompose: the demo base at 16 hulls of 16 vertices does not bridge its bore",
          "[decomposition][cli]") {
  // Issue 4 asks for 3%; the segmentation reaches 4.0% (it was 9.4%, the bore's radius; 4.6%
  // before the merges near the cap were priced by exact bulges; 4.2% while a long bottom
  // triangle of a bore cluster took its hull across the flange's 10 mm overhang, until
  // refine_clusters tried the corners of the worst face): the column's wall still joins the
  // flange, and a cluster of the bore's wall spans 124 degrees of it.
  check_demo_link("base_link", 0.041);
}

// Both end in a fork. A normal ray that runs up free space between walls (a slot between
// cheeks, a blind hole) measures its length, not how far the hull over it lies from the solid;
// capping rays by their points' distance outside (Segmenter::ray_reach) took these from 6.0%
// and 7.3% to 4.7% and 4.2%.
TEST_CASE("decompose: the demo forearm and wrist roll at 16 hulls of 16 vertices",
          "[decomposition][cli]") {
  // The forearm went on to 3.0% with the merges near the cap priced by exact bulges (below).
  check_demo_link("forearm", 0.033);
  // The wrist roll's worst hull is its blind cable bore's drill point, a cone of air 4.1 mm
  // deep that one cluster holds whole (3.74%).
  check_demo_link("wrist_roll", 0.038);
}

// The last merges priced by how far their hulls leave the solid, exactly, rather than by rays
// that run up a slot or over an overhang (Segmenter::exact_bulge): the shoulder went from 6.3%
// to 3.3%, the tool flange from 4.3% to 3.2%.
TEST_CASE("decompose: the demo shoulder and tool flange at 16 hulls of 16 vertices",
          "[decomposition][cli]") {
  check_demo_link("shoulder_link", 0.035);
  check_demo_link("tool_flange", 0.035);
}

// Issue 4 asks for 2% at 64 hulls of 64 vertices. The ATHLETE body is nearly convex: its
// segmentation stops on the concavity threshold at 17 hulls, whose sampled bulge (hull vertices,
// edge midpoints, centroids: 1.6%) stays under the threshold while faces between the samples
// leave the solid by 2.1%; the hulls left under the cap are now spent whenever the certified
// bulge misses (24 hulls, 0.31%).
TEST_CASE("decompose: the ATHLETE body at 64 hulls of 64 vertices spends hulls on its recesses",
          "[decomposition][cli]") {
  const std::string stl = shared_path("robots/jpl_athlete_t12/urdf/T12/meshes/Body.STL");
  if (stl.empty()) return;
  check_link(stl, 64, 0.02);
}

// The gripper palm's four counterbores (radius 5.5 mm, 4.5% of its diagonal) each lay inside
// one cluster at the cap, whose hull bridges it (4.54%); a hole's rim needs three clusters for
// every chord of a cluster's part of it to stay near the wall. refine_clusters moves the
// triangles around the worst one out to the clusters beside it, split among them (3.95%), and
// those around the corners of the worst hull face (3.74%).
TEST_CASE("decompose: the demo gripper palm at 16 hulls of 16 vertices", "[decomposition][cli]") {
  check_demo_link("gripper_palm", 0.038);
}

// At the hull cap the wrist pitch's worst hull came from reducing a large, nearly convex
// cluster to 16 vertices (its exact hull 1.7%, reduced 4.8%), which the segmentation, pricing
// merges by exact hulls, does not see. Rebalancing halves that cluster and merges the two
// neighbours whose reduced union bulges least, kept while the certified bulge falls: 4.2% to
// 2.7%.
TEST_CASE("decompose: the demo wrist pitch at 16 hulls of 16 vertices is rebalanced",
          "[decomposition][cli]") {
  check_demo_link("wrist_pitch", 0.028);
}

// The usual refinement only touches clusters bulging more than 1.75 thresholds (3.5%), above
// the 3% asked for; where the result misses the threshold, a second refinement of the
// segmentation's clusters that goes down to 1.4 thresholds is tried too: 3.49% -> 3.15%.
TEST_CASE("decompose: the demo upper arm at 16 hulls of 16 vertices is refined below the gate",
          "[decomposition][cli]") {
  check_demo_link("upper_arm", 0.032);
}
