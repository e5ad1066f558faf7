// make_closed: closed manifold parts whose union contains every input triangle, checked with the
// independent checkers (winding numbers, brute-force-exact distances, own topology count).
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

double own_volume(const Mesh& m) {
  double six = 0.0;
  for (const Triangle& t : m.triangles)
    six += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]]));
  return six / 6.0;
}

struct Verdict {
  std::size_t points = 0;
  std::size_t outside = 0;      ///< input points farther than 1e-6 diag outside every part
  double worst_outside = 0.0;   ///< relative to the diagonal
  std::size_t bad_parts = 0;    ///< not closed, manifold, oriented, with positive volume
  double measured_extra = 0.0;  ///< largest distance of a part surface sample to the input
  std::size_t output_triangles = 0;
};

// Every referenced input vertex and a random point on every input triangle (a stride of them
// beyond `cap`), plus area-weighted surface samples.
std::vector<Vec3> input_points(const Mesh& m, std::size_t cap) {
  std::vector<Vec3> pts;
  std::vector<char> used(m.vertices.size(), 0);
  for (const Triangle& t : m.triangles)
    for (int v : t) used[v] = 1;
  std::vector<Vec3> verts;
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    if (used[i]) verts.push_back(m.vertices[i]);
  const std::size_t vs = std::max<std::size_t>(1, verts.size() / cap);
  for (std::size_t i = 0; i < verts.size(); i += vs) pts.push_back(verts[i]);
  Random rng(12345);
  const std::size_t ts = std::max<std::size_t>(1, m.triangles.size() / cap);
  for (std::size_t i = 0; i < m.triangles.size(); i += ts) {
    double u = rng.uniform(), v = rng.uniform();
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    const Triangle& t = m.triangles[i];
    pts.push_back(m.vertices[t[0]] + u * (m.vertices[t[1]] - m.vertices[t[0]]) +
                  v * (m.vertices[t[2]] - m.vertices[t[0]]));
  }
  const std::vector<Vec3> s = sample_surface(m, 2000, 777);
  pts.insert(pts.end(), s.begin(), s.end());
  return pts;
}

Verdict verify(const Mesh& input, const RepairResult& r, std::size_t cap = 20000) {
  Verdict out;
  const double diag = used_diagonal(input);
  const double tol = 1e-6 * diag;
  for (const Mesh& part : r.parts) {
    const TopologyCheck topo = check_topology(part);
    if (!topo.ok() || !(own_volume(part) > 0.0)) ++out.bad_parts;
    out.output_triangles += part.triangles.size();
  }
  const std::vector<Vec3> pts = input_points(input, cap);
  out.points = pts.size();
  std::vector<std::vector<double>> winding;
  for (const Mesh& part : r.parts) winding.push_back(winding_numbers(part, pts));
  std::vector<std::size_t> uncovered;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    bool in = false;
    for (const auto& w : winding) in = in || w[i] >= 0.5;
    if (!in) uncovered.push_back(i);
  }
  if (!uncovered.empty()) {
    std::vector<Vec3> rest;
    for (std::size_t i : uncovered) rest.push_back(pts[i]);
    std::vector<double> nearest(rest.size(), INFINITY);
    for (const Mesh& part : r.parts) {
      const std::vector<double> d = surface_distances(part, rest);
      for (std::size_t i = 0; i < rest.size(); ++i) nearest[i] = std::min(nearest[i], d[i]);
    }
    for (double d : nearest)
      if (d > tol) {
        ++out.outside;
        out.worst_outside = std::max(out.worst_outside, d / diag);
      }
  }
  // The parts' surfaces beyond the input: samples on every part and its vertices.
  std::vector<Vec3> probes;
  for (const Mesh& part : r.parts) {
    const std::size_t n = std::max<std::size_t>(200, 4000 / r.parts.size());
    const std::vector<Vec3> s = sample_surface(part, n, 99);
    probes.insert(probes.end(), s.begin(), s.end());
    const std::size_t step = std::max<std::size_t>(1, part.vertices.size() / 2000);
    for (std::size_t i = 0; i < part.vertices.size(); i += step) probes.push_back(part.vertices[i]);
  }
  for (double d : surface_distances(input, probes))
    out.measured_extra = std::max(out.measured_extra, d);
  return out;
}

void require_promise(const Mesh& input, const RepairResult& r) {
  const Verdict v = verify(input, r);
  const double diag = used_diagonal(input);
  INFO("parts " << r.parts.size() << ", bad " << v.bad_parts << ", outside " << v.outside
                << " (worst " << v.worst_outside << " diag), extra " << v.measured_extra
                << " reported " << r.report.extra_distance);
  REQUIRE(!r.parts.empty());
  CHECK(v.bad_parts == 0);
  CHECK(v.outside == 0);
  CHECK(v.measured_extra <= r.report.extra_distance + 1e-9 * diag);
}

Mesh remove_if_centroid(const Mesh& m, bool (*drop)(const Vec3&)) {
  Mesh out = m;
  out.triangles.clear();
  for (const Triangle& t : m.triangles) {
    const Vec3 c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
    if (!drop(c)) out.triangles.push_back(t);
  }
  return out;
}

int vertex_at(const Mesh& m, const Vec3& p) {
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    if ((m.vertices[i] - p).norm() < 1e-12) return int(i);
  return -1;
}

}  // namespace

TEST_CASE("repair: a closed cube passes through unchanged", "[repair]") {
  const Mesh cube = box(Vec3(1, 2, 3), 2);
  const RepairResult r = make_closed(cube);
  REQUIRE(r.parts.size() == 1);
  CHECK(r.parts[0].triangles.size() == cube.triangles.size());
  CHECK(r.report.components_closed == 1);
  CHECK(r.report.components_wrapped == 0);
  CHECK(r.report.extra_distance == 0.0);
  CHECK(own_volume(r.parts[0]) == Approx(6.0));
  require_promise(cube, r);
}

TEST_CASE("repair: an open box is wrapped within the distance budget", "[repair]") {
  const Mesh open =
      remove_if_centroid(box(Vec3(1, 1, 1), 4), [](const Vec3& c) { return c.z() > 0.49; });
  const double diag = used_diagonal(open);
  const RepairResult r = make_closed(open);
  CHECK(r.report.components_wrapped == 1);
  CHECK(r.report.extra_distance <= 0.005 * diag * 1.1);
  require_promise(open, r);
  // With an explicit budget the wrapper follows it.
  RepairOptions coarse;
  coarse.wrapper_distance = 0.05 * diag;
  const RepairResult rc = make_closed(open, coarse);
  CHECK(rc.report.extra_distance <= 0.05 * diag * 1.1);
  CHECK(rc.report.extra_distance > 5.0 * r.report.extra_distance);  // ten times the budget
  require_promise(open, rc);
}

TEST_CASE("repair: a small hole is capped within the budget, a large one wrapped", "[repair]") {
  Mesh holed = icosphere(3);
  holed.triangles.erase(holed.triangles.begin() + 7);
  RepairOptions loose;
  loose.wrapper_distance = 0.2;
  const RepairResult r = make_closed(holed, loose);
  CHECK(r.report.components_capped == 1);
  CHECK(r.report.holes_capped == 1);
  CHECK(r.report.components_wrapped == 0);
  REQUIRE(r.parts.size() == 1);
  CHECK(r.parts[0].triangles.size() == holed.triangles.size() + 3);
  CHECK(r.report.extra_distance <= 0.2);
  require_promise(holed, r);
  const RepairResult tight = make_closed(holed);  // 0.5% of the diagonal: too small a cap
  CHECK(tight.report.components_capped == 0);
  CHECK(tight.report.components_wrapped == 1);
  require_promise(holed, tight);
}

TEST_CASE("repair: overlapping cubes stay two closed parts", "[repair]") {
  const Mesh a = box(Vec3(1, 1, 1), 2);
  const Mesh both = merged(a, translated(a, Vec3(0.5, 0.3, 0.2)));
  const RepairResult r = make_closed(both);
  CHECK(r.parts.size() == 2);
  CHECK(r.report.components_wrapped == 0);
  CHECK(r.report.nested_dropped == 0);
  require_promise(both, r);
}

TEST_CASE("repair: duplicated faces are removed, in either orientation", "[repair]") {
  Mesh cube = box(Vec3(1, 1, 1), 1);
  cube.triangles.push_back(cube.triangles[0]);
  const Triangle t = cube.triangles[1];
  cube.triangles.push_back({t[1], t[2], t[0]});  // same orientation, rotated
  cube.triangles.push_back({t[0], t[2], t[1]});  // reversed
  const RepairResult r = make_closed(cube);
  CHECK(r.report.duplicates_removed == 3);
  REQUIRE(r.parts.size() == 1);
  CHECK(r.parts[0].triangles.size() == 12);
  CHECK(r.report.components_wrapped == 0);
  require_promise(cube, r);
}

TEST_CASE("repair: a fin on a cube edge is split off and wrapped", "[repair]") {
  Mesh cube = box(Vec3(1, 1, 1), 1);
  const int a = vertex_at(cube, Vec3(0.5, 0.5, -0.5)), b = vertex_at(cube, Vec3(0.5, 0.5, 0.5));
  REQUIRE(a >= 0);
  REQUIRE(b >= 0);
  cube.vertices.emplace_back(1.2, 1.2, 0.0);
  cube.triangles.push_back({a, b, int(cube.vertices.size()) - 1});
  const RepairResult r = make_closed(cube);
  CHECK(r.report.nonmanifold_splits >= 1);
  CHECK(r.report.components_closed == 1);
  CHECK(r.report.components_wrapped == 1);
  CHECK(r.parts.size() == 2);
  require_promise(cube, r);
}

TEST_CASE("repair: cubes sharing only a vertex become two closed parts", "[repair]") {
  const Mesh a = box(Vec3(1, 1, 1), 1);
  const Mesh both = merged(a, translated(a, Vec3(1, 1, 1)));
  const RepairResult r = make_closed(both);
  CHECK(r.report.vertices_welded == 1);
  CHECK(r.report.nonmanifold_splits == 1);
  CHECK(r.parts.size() == 2);
  CHECK(r.report.components_wrapped == 0);
  require_promise(both, r);
}

TEST_CASE("repair: orientation is made consistent and outward", "[repair]") {
  const Mesh sphere = icosphere(2);
  const double volume = own_volume(sphere);
  SECTION("inconsistent") {
    Mesh messy = sphere;
    for (std::size_t i = 0; i < messy.triangles.size(); i += 3)
      std::swap(messy.triangles[i][1], messy.triangles[i][2]);
    const RepairResult r = make_closed(messy);
    REQUIRE(r.parts.size() == 1);
    CHECK(r.report.orientation_flips > 0);
    CHECK(own_volume(r.parts[0]) == Approx(volume));
    require_promise(messy, r);
  }
  SECTION("inverted") {
    const Mesh inside_out = inverted(sphere);
    const RepairResult r = make_closed(inside_out);
    REQUIRE(r.parts.size() == 1);
    CHECK(r.report.orientation_flips == sphere.triangles.size());
    CHECK(own_volume(r.parts[0]) == Approx(volume));
    require_promise(inside_out, r);
  }
}

TEST_CASE("repair: a single triangle and a two-sided sheet are wrapped", "[repair]") {
  Mesh tri;
  tri.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.3, 0.8, 0.1)};
  tri.triangles = {{0, 1, 2}};
  const RepairResult r = make_closed(tri);
  CHECK(r.report.components_wrapped == 1);
  CHECK(r.report.extra_distance <= 0.005 * used_diagonal(tri) * 1.1);
  require_promise(tri, r);

  Mesh sheet;
  sheet.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
  sheet.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 2, 1}, {0, 3, 2}};
  const RepairResult rs = make_closed(sheet);
  CHECK(rs.report.duplicates_removed == 2);
  CHECK(rs.report.components_wrapped == 1);
  require_promise(sheet, rs);
}

TEST_CASE("repair: the wrapper contains needles, slivers and axis-aligned triangles", "[repair]") {
  // The voxel marking narrows its search by the triangle's plane; needles (nearly segments) and
  // triangles in axis planes are where that could miss a cell.
  Mesh soup;
  Random rng(4242);
  auto add = [&](const Vec3& a, const Vec3& b, const Vec3& c) {
    const int base = int(soup.vertices.size());
    soup.vertices.insert(soup.vertices.end(), {a, b, c});
    soup.triangles.push_back({base, base + 1, base + 2});
  };
  const Vec3 lo(0, 0, 0), hi(1, 1, 1);
  for (int i = 0; i < 80; ++i) {
    const Vec3 a = rng.in_box(lo, hi), b = rng.in_box(lo, hi);
    const Vec3 off = (b - a).cross(Vec3(0.3, 0.5, 0.8)).normalized();
    add(a, b, a + rng.uniform() * (b - a) + std::pow(10.0, -rng.uniform(3, 12)) * off);
  }
  for (int i = 0; i < 60; ++i) {  // in planes x, y or z = const, some at round coordinates
    const int axis = i % 3;
    Vec3 a = rng.in_box(lo, hi), b = rng.in_box(lo, hi), c = rng.in_box(lo, hi);
    const double level = i % 2 ? rng.uniform() : 0.125 * (i % 8);
    a[axis] = b[axis] = c[axis] = level;
    add(a, b, c);
  }
  for (int i = 0; i < 60; ++i) {  // small ones
    const Vec3 a = rng.in_box(lo, hi);
    add(a, a + 0.01 * rng.in_box(lo, hi), a + 0.01 * rng.in_box(lo, hi));
  }
  RepairOptions options;
  options.wrapper_distance = 0.02;
  const RepairResult r = make_closed(soup, options);
  CHECK(r.report.components_wrapped > 0);
  CHECK(r.report.extra_distance <= 0.02);
  require_promise(soup, r);
  // The edges and vertices themselves (the per-triangle samples rarely hit a needle's tip).
  std::vector<Vec3> pts;
  for (const Triangle& t : soup.triangles)
    for (int k = 0; k < 3; ++k)
      for (int s = 0; s <= 8; ++s)
        pts.push_back(soup.vertices[t[k]] +
                      (s / 8.0) * (soup.vertices[t[(k + 1) % 3]] - soup.vertices[t[k]]));
  std::vector<std::vector<double>> winding;
  for (const Mesh& part : r.parts) winding.push_back(winding_numbers(part, pts));
  std::vector<Vec3> missed;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    bool in = false;
    for (const auto& w : winding) in = in || w[i] >= 0.5;
    if (!in) missed.push_back(pts[i]);
  }
  double worst = 0.0;  // on the surface (rounding) is fine
  if (!missed.empty()) {
    std::vector<double> nearest(missed.size(), INFINITY);
    for (const Mesh& part : r.parts) {
      const std::vector<double> d = surface_distances(part, missed);
      for (std::size_t i = 0; i < d.size(); ++i) nearest[i] = std::min(nearest[i], d[i]);
    }
    for (double d : nearest) worst = std::max(worst, d);
  }
  CHECK(worst <= 1e-9);
}

TEST_CASE("repair: degenerate triangles are dropped only where kept triangles cover them",
          "[repair]") {
  Mesh cube = box(Vec3(1, 1, 1), 1);
  const Triangle t = cube.triangles[0];
  cube.triangles.push_back({t[0], t[0], t[1]});  // on an edge of the cube
  cube.triangles.push_back({t[2], t[2], t[2]});  // a vertex of the cube
  cube.vertices.emplace_back(3.0, 0.0, 0.0);
  cube.triangles.push_back({t[0], t[0], int(cube.vertices.size()) - 1});  // a stray segment
  const RepairResult r = make_closed(cube);
  CHECK(r.report.degenerate_removed == 2);
  CHECK(r.report.components_closed == 1);
  require_promise(cube, r);  // the stray segment is inside the wrapper
}

TEST_CASE("repair: a hollow box keeps its cavity in one part", "[repair]") {
  const Mesh hollow = hollow_box(2.0, 1.0, 2);
  const RepairResult r = make_closed(hollow);
  REQUIRE(r.parts.size() == 1);
  CHECK(r.report.cavities == 1);
  CHECK(r.parts[0].triangles.size() == hollow.triangles.size());
  CHECK(own_volume(r.parts[0]) == Approx(7.0));
  CHECK(winding_number(r.parts[0], Vec3(0, 0, 0)) == Approx(0.0).margin(1e-6));
  require_promise(hollow, r);
}

TEST_CASE("repair: nested closed parts are dropped only when proven inside", "[repair]") {
  SECTION("sphere inside a sphere") {
    const Mesh both = merged(icosphere(2, 2.0), icosphere(2, 0.5));
    const RepairResult r = make_closed(both);
    CHECK(r.report.nested_dropped == 1);
    CHECK(r.parts.size() == 1);
    require_promise(both, r);
  }
  SECTION("ball in the cavity of a hollow box") {
    const Mesh both = merged(hollow_box(2.0, 1.0, 2), icosphere(2, 0.3));
    const RepairResult r = make_closed(both);
    CHECK(r.report.nested_dropped == 0);
    CHECK(r.parts.size() == 2);
    require_promise(both, r);
  }
  SECTION("the same sphere twice is one part") {
    Mesh inner = icosphere(2, 1.0);
    const Mesh both = merged(icosphere(2, 1.0), inner);  // identical twice: duplicates
    const RepairResult r = make_closed(both);
    CHECK(r.parts.size() == 1);
    CHECK(r.report.duplicates_removed == inner.triangles.size());
    require_promise(both, r);
  }
}

TEST_CASE("repair: bad input gives a clear error", "[repair]") {
  CHECK_THROWS_AS(make_closed(Mesh{}), Error);
  Mesh bad;
  bad.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0)};
  bad.triangles = {{0, 1, 2}};
  CHECK_THROWS_AS(make_closed(bad), Error);
  bad.vertices.emplace_back(NAN, 0, 0);
  CHECK_THROWS_AS(make_closed(bad), Error);
}

TEST_CASE("repair: output is deterministic", "[repair]") {
  Mesh open = remove_if_centroid(icosphere(3), [](const Vec3& c) { return c.z() > 0.8; });
  open = merged(open, translated(box(Vec3(1, 1, 1), 2), Vec3(0.7, 0, 0)));
  const RepairResult a = make_closed(open), b = make_closed(open);
  REQUIRE(a.parts.size() == b.parts.size());
  for (std::size_t i = 0; i < a.parts.size(); ++i) {
    CHECK(a.parts[i].triangles == b.parts[i].triangles);
    CHECK(a.parts[i].vertices == b.parts[i].vertices);
  }
  require_promise(open, a);
}

TEST_CASE("repair: a 45k-triangle open multi-component mesh", "[repair][slow]") {
  // Ten overlapping open spheres (a cap cut off each): 47k triangles, ten open components.
  Mesh soup;
  for (int i = 0; i < 10; ++i) {
    Mesh s = remove_if_centroid(icosphere(4, 0.6), [](const Vec3& c) { return c.z() > 0.5; });
    soup = merged(soup, translated(s, Vec3(0.5 * (i % 5), 0.5 * (i / 5), 0.1 * i)));
  }
  const auto t0 = std::chrono::steady_clock::now();
  const RepairResult r = make_closed(soup);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::size_t out = 0;
  for (const Mesh& p : r.parts) out += p.triangles.size();
  std::printf(
      "repair 45k open soup: %zu triangles -> %zu parts, %zu triangles, extra %.3g%%, "
      "%.3f s\n",
      soup.triangles.size(), r.parts.size(), out,
      100 * r.report.extra_distance / used_diagonal(soup), seconds);
  CHECK(r.report.components_wrapped == 10);
  CHECK(r.report.extra_distance <= 0.005 * used_diagonal(soup) * 1.1);
  require_promise(soup, r);
}

TEST_CASE("repair: timing of the 45k-triangle open soup", "[repair][.report]") {
  Mesh soup;
  for (int i = 0; i < 10; ++i) {
    Mesh s = remove_if_centroid(icosphere(4, 0.6), [](const Vec3& c) { return c.z() > 0.5; });
    soup = merged(soup, translated(s, Vec3(0.5 * (i % 5), 0.5 * (i / 5), 0.1 * i)));
  }
  std::vector<double> seconds;
  RepairResult r;
  for (int k = 0; k < 5; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    r = make_closed(soup);
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(seconds.begin(), seconds.end());
  std::size_t out = 0;
  for (const Mesh& p : r.parts) out += p.triangles.size();
  std::printf(
      "repair 45k open soup: %zu triangles -> %zu wrapper triangles, voxel %.4g, extra %.4f%% "
      "of the diagonal, median of 5 %.3f s (%.3f-%.3f)\n",
      soup.triangles.size(), out, r.report.voxel_size,
      100 * r.report.extra_distance / used_diagonal(soup), seconds[2], seconds[0], seconds[4]);
  require_promise(soup, r);
}

TEST_CASE("repair: every mesh in the shared data", "[repair][shared][slow]") {
  const std::string root = shared_data();
  if (root.empty()) {
    WARN("shared data absent: skipped");
    return;
  }
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (ext == ".stl" || ext == ".dae" || ext == ".obj" || ext == ".ply" || ext == ".off" ||
        ext == ".gltf" || ext == ".glb")
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  REQUIRE(!files.empty());
  std::printf("%-58s %8s %6s %5s %5s %5s %5s %6s %8s %8s %7s\n", "mesh", "tris", "bound", "nm-e",
              "comps", "parts", "wrap", "dup", "out-tris", "extra%", "time");
  for (const std::string& path : files) {
    const std::string rel = path.substr(root.size() + 1);
    INFO(rel);
    if (rel.find("/invalid/") != std::string::npos) {  // documented as unreadable
      CHECK_THROWS_AS(load_mesh(path), Error);
      continue;
    }
    const Mesh input = load_mesh(path);
    const TopologyCheck in_topo = check_topology(input);
    const RepairResult r = make_closed(input);
    const Verdict v = verify(input, r);
    const double diag = used_diagonal(input);
    std::printf("%-58s %8zu %6zu %5zu %5zu %5zu %5zu %6zu %8zu %8.4f %7.3f\n",
                rel.substr(rel.size() > 58 ? rel.size() - 58 : 0).c_str(), input.triangles.size(),
                in_topo.boundary_edges, in_topo.nonmanifold_edges, r.report.components,
                r.parts.size(), r.report.components_wrapped, r.report.duplicates_removed,
                v.output_triangles, 100 * r.report.extra_distance / diag, r.report.seconds);
    CHECK(v.bad_parts == 0);
    CHECK(v.outside == 0);
    CHECK(v.measured_extra <= r.report.extra_distance + 1e-9 * diag);
    CHECK(r.report.extra_distance <= 0.005 * diag * 1.1);
  }
}
