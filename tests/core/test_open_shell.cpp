// Open surfaces: make_closed thickens them into thin closed shells, and the bounding mesh of a
// shell still contains the input, within the certified bound. Checked with the independent
// winding number and grid distances of tests/support.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

Mesh drop_if(const Mesh& m, bool (*drop)(const Vec3& centroid)) {
  Mesh out = m;
  out.triangles.clear();
  for (const Triangle& t : m.triangles)
    if (!drop((m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0))
      out.triangles.push_back(t);
  return out;
}

// A flat square sheet of n x n cells, slightly bent (z = 0.1 x^2) so no plane holds it.
Mesh bent_sheet(int n) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = double(i) / n - 0.5, y = double(j) / n - 0.5;
      m.vertices.emplace_back(x, y, 0.1 * x * x);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      m.triangles.push_back({a, a + 1, a + n + 2});
      m.triangles.push_back({a, a + n + 2, a + n + 1});
    }
  return m;
}

// A sphere with two triangles removed that share only a vertex: the two holes meet there, as
// in the assimp test model sphereWithHole.stl.
Mesh sphere_with_touching_holes() {
  Mesh m = icosphere(3);
  const Triangle first = m.triangles[0];
  std::size_t other = 0;
  for (std::size_t t = 1; t < m.triangles.size() && !other; ++t) {
    int shared = 0;
    for (int a : m.triangles[t])
      for (int b : first) shared += a == b;
    if (shared == 1) {
      // Not adjacent to any neighbour of the first either: the holes touch in one vertex only.
      bool ok = true;
      for (std::size_t u = 1; u < m.triangles.size() && ok; ++u) {
        int with_first = 0, with_t = 0;
        for (int a : m.triangles[u]) {
          for (int b : first) with_first += a == b;
          for (int b : m.triangles[t]) with_t += a == b;
        }
        if (with_first == 2 && with_t == 2) ok = false;
      }
      if (ok) other = t;
    }
  }
  REQUIRE(other > 0);
  m.triangles.erase(m.triangles.begin() + long(other));
  m.triangles.erase(m.triangles.begin());
  return m;
}

// Every input vertex, a random point on every triangle and area-weighted samples.
std::vector<Vec3> input_points(const Mesh& m) {
  std::vector<Vec3> pts;
  for (const Triangle& t : m.triangles)
    for (int v : t) pts.push_back(m.vertices[v]);
  Random rng(4242);
  for (const Triangle& t : m.triangles) {
    double u = rng.uniform(), v = rng.uniform();
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    pts.push_back(m.vertices[t[0]] + u * (m.vertices[t[1]] - m.vertices[t[0]]) +
                  v * (m.vertices[t[2]] - m.vertices[t[0]]));
  }
  const std::vector<Vec3> s = sample_surface(m, 3000, 31);
  pts.insert(pts.end(), s.begin(), s.end());
  return pts;
}

// Points of `pts` neither inside (winding number >= 0.5) nor within `tol` of any of `parts`.
std::size_t outside_all(const std::vector<Mesh>& parts, const std::vector<Vec3>& pts, double tol) {
  std::vector<Vec3> left = pts;  // not inside or near any part yet
  for (const Mesh& p : parts) {
    if (left.empty()) break;
    const std::vector<double> w = winding_numbers(p, left);
    std::vector<Vec3> out;
    for (std::size_t i = 0; i < left.size(); ++i)
      if (!(w[i] >= 0.5)) out.push_back(left[i]);
    const std::vector<double> d = surface_distances(p, out);
    left.clear();
    for (std::size_t i = 0; i < out.size(); ++i)
      if (!(d[i] <= tol)) left.push_back(out[i]);
  }
  return left.size();
}

// Largest distance from the surface of `m` (samples and vertices) to the input.
double measured_distance(const Mesh& m, const Mesh& input) {
  std::vector<Vec3> probes = sample_surface(m, 4000, 5);
  probes.insert(probes.end(), m.vertices.begin(), m.vertices.end());
  const std::vector<double> d = surface_distances(input, probes);
  return d.empty() ? 0.0 : *std::max_element(d.begin(), d.end());
}

// A bent sheet whose boundary edge (0 1) is split at its midpoint m, with the zero-area
// triangle (0 1 m) on it: no neighbour across (0 1) to flip it with.
Mesh sheet_with_boundary_cap() {
  Mesh m = bent_sheet(4);
  const int mid = int(m.vertices.size());
  m.vertices.push_back(0.5 * (m.vertices[0] + m.vertices[1]));
  for (Triangle& t : m.triangles)
    if (t == Triangle{0, 1, 6}) t = {0, mid, 6};
  m.triangles.push_back({mid, 1, 6});
  m.triangles.push_back({1, 0, mid});
  return m;
}

struct Case {
  std::string name;
  Mesh mesh;
  bool touching;  ///< holes meet in a vertex: the shell touches itself there
};

std::vector<Case> open_cases() {
  return {
      {"sphere with a cap cut off",
       drop_if(icosphere(4), [](const Vec3& c) { return c.z() > 0.6; }), false},
      {"open cup", drop_if(box(Vec3(1, 1, 1), 4), [](const Vec3& c) { return c.z() > 0.49; }),
       false},
      {"bent sheet", bent_sheet(12), false},
      {"sphere with touching holes", sphere_with_touching_holes(), true},
  };
}

}  // namespace

TEST_CASE("open shell: open surfaces become thin shells that contain them", "[repair][shell]") {
  for (const Case& c : open_cases()) {
    INFO(c.name);
    const double diag = used_diagonal(c.mesh);
    const RepairResult r = make_closed(c.mesh);
    CHECK(r.report.components_thickened == 1);
    CHECK(r.report.components_wrapped == 1);
    REQUIRE(r.parts.size() == 1);
    REQUIRE(r.part_extra.size() == 1);
    const Mesh& shell = r.parts[0];
    const TopologyCheck topo = check_topology(shell);
    CHECK(topo.ok());
    CHECK(enclosed_volume(shell) > 0.0);
    if (!c.touching) CHECK(count_self_intersections(shell) == 0);
    // About twice the input's vertices, not a voxel staircase.
    CHECK(shell.vertices.size() <= 3 * c.mesh.vertices.size());
    CHECK(outside_all(r.parts, input_points(c.mesh), 1e-9 * diag) == 0);
    const double measured = measured_distance(shell, c.mesh);
    CHECK(measured <= r.part_extra[0] * (1 + 1e-9));
    CHECK(r.part_extra[0] <= r.report.extra_distance);
    CHECK(r.report.extra_distance <= 0.005 * diag);
    CHECK(measured > 0.1 * r.part_extra[0]);  // the bound is not vacuous
  }
}

TEST_CASE("open shell: the bounding mesh of a shell keeps the promise against the input",
          "[bounding_mesh][shell]") {
  for (const Case& c : open_cases()) {
    INFO(c.name);
    const double diag = used_diagonal(c.mesh);
    RepairOptions ro;
    ro.wrapper_distance = 0.005 * diag;  // what `safehull mesh --epsilon 1%` passes
    const RepairResult r = make_closed(c.mesh, ro);
    REQUIRE(r.parts.size() == 1);
    const double extra = r.part_extra[0];
    for (int mode = 0; mode < 2; ++mode) {
      BoundingMeshOptions o;
      o.plane_weights = r.part_plane_weights[0];  // as safehull mesh passes them
      if (mode == 0)
        o.epsilon = 0.01 * diag - extra;  // the stop gets what the shell left
      else
        o.target_vertices = 200;
      INFO("mode " << mode);
      const BoundingMeshResult b = bounding_mesh(r.parts[0], o);
      CHECK(check_topology(b.mesh).ok());
      CHECK(outside_all({b.mesh}, input_points(c.mesh), 1e-9 * diag) == 0);
      const double bound = b.distance_bound + extra;
      const double measured = measured_distance(b.mesh, c.mesh);
      INFO("vertices " << b.mesh.vertices.size() << ", bound " << 100 * bound / diag
                       << "%, measured " << 100 * measured / diag << "%");
      CHECK(measured <= bound * (1 + 1e-6));
      if (mode == 0) {
        CHECK(bound <= 0.01 * diag);
        CHECK(b.mesh.vertices.size() <= 4000);
      } else {
        CHECK(b.mesh.vertices.size() <= 200);
        CHECK(bound <= 0.05 * diag);
      }
    }
  }
}

TEST_CASE("open shell: weighted side strips keep the open edge at a vertex target",
          "[bounding_mesh][shell]") {
  const Mesh cut = drop_if(icosphere(4), [](const Vec3& c) { return c.z() > 0.6; });
  const double diag = used_diagonal(cut);
  const RepairResult r = make_closed(cut);
  REQUIRE(r.parts.size() == 1);
  REQUIRE(r.part_plane_weights[0].size() == r.parts[0].triangles.size());
  BoundingMeshOptions o;
  o.target_vertices = 1000;
  o.plane_weights = r.part_plane_weights[0];
  const BoundingMeshResult b = bounding_mesh(r.parts[0], o);
  const double bound = b.distance_bound + r.part_extra[0];
  INFO("bound " << 100 * bound / diag << "%");
  // Unit weights let the open edge flare out: 1.21% of the diagonal; weighted 0.53%.
  CHECK(bound <= 0.008 * diag);
  CHECK(measured_distance(b.mesh, cut) <= bound * (1 + 1e-6));
  CHECK(outside_all({b.mesh}, input_points(cut), 1e-9 * diag) == 0);
  o.plane_weights.pop_back();
  CHECK_THROWS_AS(bounding_mesh(r.parts[0], o), Error);
}

TEST_CASE("open shell: broken surfaces (a fin, a cap) are still contained", "[repair][shell]") {
  // A fin: three triangles on one edge (non-manifold), and a zero-area triangle in a sheet.
  Mesh fin;
  fin.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 1, 0), Vec3(0.5, -1, 0.2),
                  Vec3(0.5, 0.1, 1)};
  fin.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  Mesh flat = bent_sheet(4);
  flat.vertices.push_back(0.5 * (flat.vertices[0] + flat.vertices[1]));
  flat.triangles.push_back({0, 1, int(flat.vertices.size()) - 1});
  for (const Mesh* m : {&fin, &flat}) {
    const RepairResult r = make_closed(*m);
    CHECK(r.report.components_wrapped >= 1);
    CHECK(outside_all(r.parts, input_points(*m), 1e-9 * used_diagonal(*m)) == 0);
    for (const Mesh& p : r.parts) CHECK(check_topology(p).ok());
  }
}

TEST_CASE("voxel wrapper: grid coordinates are float32 values, for STL output", "[repair]") {
  // The zero-area triangle goes to the voxel wrapper, the sheet to a shell.
  Mesh m = sheet_with_boundary_cap();
  for (Vec3& v : m.vertices) v += Vec3(0.1, 0.2, 0.3);
  const RepairResult r = make_closed(m);
  REQUIRE(r.report.wrapped_triangles > 0);
  REQUIRE(r.parts.size() > r.report.shells);
  std::size_t not_float = 0;
  for (std::size_t i = r.report.shells; i < r.parts.size(); ++i)  // the voxel parts come last
    for (const Vec3& v : r.parts[i].vertices)
      for (int k = 0; k < 3; ++k) not_float += double(float(v[k])) != v[k];
  CHECK(not_float == 0);
  CHECK(outside_all(r.parts, input_points(m), 1e-9 * used_diagonal(m)) == 0);
}

TEST_CASE("open shell: a zero-area cap inside the surface is flipped away", "[repair][shell]") {
  // An interior edge ab of a sheet split at its midpoint c on one side only, closed by the cap
  // (a b c), which has no plane: the prisms need one.
  Mesh m = bent_sheet(4);
  const int a = 6, b = 12;  // the diagonal of an interior cell: (6 7 12) and (6 12 11)
  std::size_t t1 = 0, t2 = 0;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    if (m.triangles[t] == Triangle{a, a + 1, b}) t2 = t;
    if (m.triangles[t] == Triangle{a, b, b - 1}) t1 = t;
  }
  REQUIRE(m.triangles[t1] == (Triangle{a, b, b - 1}));
  REQUIRE(m.triangles[t2] == (Triangle{a, a + 1, b}));
  const int c = int(m.vertices.size());
  m.vertices.push_back(0.5 * (m.vertices[a] + m.vertices[b]));
  m.triangles[t1] = {a, c, b - 1};
  m.triangles.push_back({c, b, b - 1});
  m.triangles.push_back({a, b, c});
  const double diag = used_diagonal(m);
  const RepairResult r = make_closed(m);
  CHECK(r.report.components_thickened == 1);
  REQUIRE(r.parts.size() == 1);
  CHECK(check_topology(r.parts[0]).ok());
  CHECK(outside_all(r.parts, input_points(m), 1e-9 * diag) == 0);
  CHECK(measured_distance(r.parts[0], m) <= r.part_extra[0] * (1 + 1e-9));
}

TEST_CASE("open shell: deterministic", "[repair][shell]") {
  const Mesh m = sphere_with_touching_holes();
  const RepairResult a = make_closed(m), b = make_closed(m);
  REQUIRE(a.parts.size() == b.parts.size());
  for (std::size_t i = 0; i < a.parts.size(); ++i) {
    CHECK(a.parts[i].vertices == b.parts[i].vertices);
    CHECK(a.parts[i].triangles == b.parts[i].triangles);
  }
}

namespace {

// A surface swept by a polyline in the xz plane (a list of points, each segment cut into
// `cuts` pieces) along y in [0, 1]: consistently oriented, open at its two ends.
Mesh swept(const std::vector<Vec3>& path, int cuts, int rows) {
  std::vector<Vec3> line;
  for (std::size_t i = 0; i + 1 < path.size(); ++i)
    for (int k = 0; k < cuts; ++k) line.push_back(path[i] + (path[i + 1] - path[i]) * k / cuts);
  line.push_back(path.back());
  Mesh m;
  const int w = int(line.size());
  for (int j = 0; j <= rows; ++j)
    for (const Vec3& p : line) m.vertices.emplace_back(p.x(), double(j) / rows, p.z());
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i + 1 < w; ++i) {
      const int a = j * w + i;
      m.triangles.push_back({a, a + 1, a + w + 1});
      m.triangles.push_back({a, a + w + 1, a + w});
    }
  return m;
}

// A sheet folded back onto itself at a sharp crease (opening angle `theta`): the fans of the
// crease's vertices face no common side.
Mesh folded_sheet(double theta) {
  return swept({Vec3(1, 0, 0), Vec3(0, 0, 0), Vec3(std::cos(theta), 0, std::sin(theta))}, 8, 8);
}

// A Moebius strip: no orientation, so no single shell.
Mesh moebius(int n) {
  Mesh m;
  for (int i = 0; i < n; ++i) {
    const double phi = 2 * M_PI * i / n;
    const Vec3 c(std::cos(phi), std::sin(phi), 0), r(std::cos(phi), std::sin(phi), 0);
    const Vec3 across = 0.3 * (std::cos(phi / 2) * r + std::sin(phi / 2) * Vec3(0, 0, 1));
    m.vertices.push_back(c - across);
    m.vertices.push_back(c + across);
  }
  for (int i = 0; i < n; ++i) {
    const int a = 2 * i, b = 2 * i + 1;
    const bool last = i + 1 == n;  // the strip comes back upside down
    const int c = last ? 1 : 2 * i + 2, d = last ? 0 : 2 * i + 3;
    m.triangles.push_back({a, c, d});
    m.triangles.push_back({a, d, b});
  }
  return m;
}

struct PieceCase {
  std::string name;
  Mesh mesh;
  bool cut;  ///< must be cut into several shells
};

std::vector<PieceCase> piece_cases() {
  return {
      {"sheet folded back at a sharp crease", folded_sheet(2 * M_PI / 180), true},
      {"sheet folded flat onto itself", folded_sheet(0.05 * M_PI / 180), true},
      {"Moebius strip", moebius(24), true},
      // Its first and third sides cross each other (odd cuts: no vertex on the crossing line).
      {"strip crossing itself",
       swept({Vec3(0, 0, 0), Vec3(1, 0, 1), Vec3(1, 0, 0), Vec3(0, 0, 1)}, 9, 6), true},
      // Two sheets closer than the offset, joined by a narrow strip: offsets shrink there.
      {"hairpin: two sheets closer than the offset",
       swept({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 3e-4), Vec3(0, 0, 3e-4)}, 8, 8), false},
  };
}

// Every part closed, manifold, outward, embedded, within its extra distance of the input; the
// union contains the input; no voxels.
void check_shells(const Mesh& input, const RepairResult& r) {
  const double diag = used_diagonal(input);
  CHECK(r.report.wrapped_triangles == 0);
  CHECK(r.report.voxel_size == 0.0);
  CHECK(r.report.components_thickened == r.report.components_wrapped);
  CHECK(r.report.shells == r.parts.size());
  REQUIRE(r.part_extra.size() == r.parts.size());
  for (std::size_t i = 0; i < r.parts.size(); ++i) {
    INFO("part " << i);
    CHECK(check_topology(r.parts[i]).ok());
    CHECK(enclosed_volume(r.parts[i]) > 0.0);
    CHECK(count_self_intersections(r.parts[i]) == 0);
    CHECK(measured_distance(r.parts[i], input) <= r.part_extra[i] * (1 + 1e-9));
    CHECK(r.part_extra[i] <= r.report.extra_distance);
  }
  CHECK(r.report.extra_distance <= 0.005 * diag);
  CHECK(outside_all(r.parts, input_points(input), 1e-9 * diag) == 0);
}

}  // namespace

TEST_CASE("open shell: surfaces refused as one shell are cut into shells that contain them",
          "[repair][shell]") {
  for (const PieceCase& c : piece_cases()) {
    INFO(c.name);
    const RepairResult r = make_closed(c.mesh);
    INFO("shells " << r.report.shells);
    CHECK(r.report.components == 1);
    check_shells(c.mesh, r);
    if (c.cut)
      CHECK(r.parts.size() >= 2);
    else
      CHECK(r.parts.size() == 1);
  }
}

TEST_CASE("open shell: sheets closer than the offset get a thinner shell", "[repair][shell]") {
  const PieceCase c = piece_cases().back();
  const double diag = used_diagonal(c.mesh);
  const RepairResult r = make_closed(c.mesh);
  REQUIRE(r.parts.size() == 1);
  // The sheets are 3e-4 apart, less than the offset (a quarter of 0.5% of the diagonal): the
  // shell is thinner than half the gap, and no thinner than needed.
  const double offset = 0.25 * 0.005 * diag;
  CHECK(3e-4 < offset);
  CHECK(r.part_extra[0] < 1.5e-4);
  CHECK(measured_distance(r.parts[0], c.mesh) >= 1e-5);
  // And the bounding mesh of the shell still contains the input.
  BoundingMeshOptions o;
  o.plane_weights = r.part_plane_weights[0];
  o.epsilon = 0.01 * diag - r.part_extra[0];
  const BoundingMeshResult b = bounding_mesh(r.parts[0], o);
  CHECK(check_topology(b.mesh).ok());
  CHECK(outside_all({b.mesh}, input_points(c.mesh), 1e-9 * diag) == 0);
}

TEST_CASE("open shell: a zero-area triangle on the boundary goes to voxels alone",
          "[repair][shell]") {
  const Mesh m = sheet_with_boundary_cap();
  const RepairResult r = make_closed(m);
  CHECK(r.report.wrapped_triangles == 1);
  CHECK(r.report.shells == 1);
  CHECK(r.report.components_thickened == 0);  // not by shells alone
  CHECK(outside_all(r.parts, input_points(m), 1e-9 * used_diagonal(m)) == 0);
  for (const Mesh& p : r.parts) CHECK(check_topology(p).ok());
}

TEST_CASE("open shell: the KUKA KR210 base takes shells, not voxels", "[repair][shell]") {
  const std::string path = shared_path(
      "meshes/edge_cases/kuka_kr210_inch_units/kuka_kr210_support/meshes/kr210l150/visual/"
      "base_link.dae");
  if (path.empty()) return;
  const Mesh input = load_mesh(path);
  const double diag = diagonal(input);
  RepairOptions ro;
  ro.wrapper_distance = 0.005 * diag;  // as `safehull mesh --epsilon 1%`
  const RepairResult r = make_closed(input, ro);
  CHECK(r.report.components_wrapped == 1);
  CHECK(r.report.wrapped_triangles == 0);
  CHECK(r.report.components_thickened == 1);
  for (const Mesh& p : r.parts) CHECK(check_topology(p).ok());
  // Bounded as `safehull mesh --epsilon 1%` does: each part's stop gets what its shell left.
  std::vector<Mesh> bounded;
  std::size_t vertices = 0;
  double bound = 0.0;
  for (std::size_t i = 0; i < r.parts.size(); ++i) {
    BoundingMeshOptions o;
    o.plane_weights = r.part_plane_weights[i];
    o.epsilon = 0.01 * diag - r.part_extra[i];
    o.certify_tolerance = 1e-6 * diag;
    const BoundingMeshResult b = bounding_mesh(r.parts[i], o);
    CHECK(check_topology(b.mesh).ok());
    vertices += b.mesh.vertices.size();
    bound = std::max(bound, b.distance_bound + r.part_extra[i]);
    CHECK(measured_distance(b.mesh, input) <= (b.distance_bound + r.part_extra[i]) * (1 + 1e-6));
    bounded.push_back(b.mesh);
  }
  INFO("parts " << r.parts.size() << ", vertices " << vertices << ", bound " << 100 * bound / diag
                << "%");
  CHECK(vertices <= 3000);  // 15,384 with the voxel wrapper
  CHECK(bound <= 0.01 * diag);
  CHECK(outside_all(bounded, input_points(input), 1e-9 * diag) == 0);
}

TEST_CASE("open shell: real meshes whose broken parts went to voxels take shells",
          "[repair][shell]") {
  // Wuson: a part with fans that face no common side, two non-orientable ones; 3DSMaxExport:
  // six components with misoriented or non-manifold edges.
  for (const char* name : {"Wuson.stl", "3DSMaxExport.STL"}) {
    INFO(name);
    const std::string path =
        shared_path(std::string("meshes/assimp_testmodels/models/STL/") + name);
    if (path.empty()) return;
    const Mesh input = load_mesh(path);
    const double diag = diagonal(input);
    RepairOptions ro;
    ro.wrapper_distance = 0.005 * diag;
    const RepairResult r = make_closed(input, ro);
    CHECK(r.report.wrapped_triangles == 0);
    CHECK(r.report.components_thickened == r.report.components_wrapped);
    for (std::size_t i = 0; i < r.parts.size(); ++i) {
      INFO("part " << i);
      CHECK(check_topology(r.parts[i]).ok());
      CHECK(r.part_extra[i] <= 0.25 * 0.005 * diag * (1 + 1e-9) + 1e-6 * diag);
    }
    std::vector<Vec3> points = sample_surface(input, 3000, 17);
    points.insert(points.end(), input.vertices.begin(), input.vertices.end());
    CHECK(outside_all(r.parts, points, 1e-9 * diag) == 0);
  }
}

TEST_CASE("open shell: cutting into pieces is deterministic", "[repair][shell]") {
  for (const PieceCase& c : piece_cases()) {
    INFO(c.name);
    const RepairResult a = make_closed(c.mesh), b = make_closed(c.mesh);
    REQUIRE(a.parts.size() == b.parts.size());
    for (std::size_t i = 0; i < a.parts.size(); ++i) {
      CHECK(a.parts[i].vertices == b.parts[i].vertices);
      CHECK(a.parts[i].triangles == b.parts[i].triangles);
      CHECK(a.part_extra[i] == b.part_extra[i]);
    }
  }
}
