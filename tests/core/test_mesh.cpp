// Mesh basics: welding and topology analysis on small meshes whose answers are known by
// construction (counted by hand, or checked by brute force over all vertex pairs).
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "safehull/mesh.hpp"

using namespace safehull;

namespace {

// Unit cube [lo, lo + size]^3, 8 vertices, 12 outward counter-clockwise triangles.
Mesh cube(const Vec3& lo = Vec3::Zero(), double size = 1.0) {
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back(lo + size * Vec3(i & 1, (i >> 1) & 1, (i >> 2) & 1));
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

// Every triangle with its own three vertex copies, as STL import gives.
Mesh soup(const Mesh& m) {
  Mesh s;
  for (const Triangle& t : m.triangles) {
    const int base = static_cast<int>(s.vertices.size());
    for (int v : t) s.vertices.push_back(m.vertices[v]);
    s.triangles.push_back({base, base + 1, base + 2});
  }
  return s;
}

Mesh concatenate(const Mesh& a, const Mesh& b) {
  Mesh m = a;
  const int offset = static_cast<int>(a.vertices.size());
  m.vertices.insert(m.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Triangle t : b.triangles) {
    for (int& v : t) v += offset;
    m.triangles.push_back(t);
  }
  return m;
}

}  // namespace

TEST_CASE("bounding box, diagonal and signed volume of a box", "[mesh]") {
  Mesh m = cube(Vec3(1, 2, 3), 2.0);
  for (Vec3& p : m.vertices) p.x() *= 1.5;  // box 3 x 2 x 2 from (1.5, 2, 3)
  const Box b = bounding_box(m);
  CHECK(b.min.isApprox(Vec3(1.5, 2, 3)));
  CHECK(b.max.isApprox(Vec3(4.5, 4, 5)));
  CHECK(diagonal(m) == Approx(std::sqrt(9.0 + 4.0 + 4.0)));
  CHECK(signed_volume(m) == Approx(12.0));
  Mesh flipped = m;
  for (Triangle& t : flipped.triangles) std::swap(t[1], t[2]);
  CHECK(signed_volume(flipped) == Approx(-12.0));
}

TEST_CASE("append_mesh keeps both meshes' triangles on their own vertices", "[mesh]") {
  const Mesh a = cube(Vec3(0, 0, 0), 1.0), b = cube(Vec3(5, 0, 0), 2.0);
  Mesh both = a;
  append_mesh(both, b);
  REQUIRE(both.vertices.size() == a.vertices.size() + b.vertices.size());
  REQUIRE(both.triangles.size() == a.triangles.size() + b.triangles.size());
  for (std::size_t t = 0; t < b.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k)
      CHECK(both.vertices[both.triangles[a.triangles.size() + t][k]] ==
            b.vertices[b.triangles[t][k]]);
  CHECK(signed_volume(both) == Approx(1.0 + 8.0));
  CHECK(analyse_topology(both).boundary_edges == 0);
}

TEST_CASE("welding a triangle soup closes the cube", "[mesh][weld]") {
  Mesh m = soup(cube());
  REQUIRE(m.vertices.size() == 36);
  CHECK(analyse_topology(m).boundary_edges == 36);
  // Jitter every copy but the first of each corner by less than the tolerance.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.5e-4, 0.5e-4);
  std::vector<Vec3> first_copy;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    bool seen = false;
    for (const Vec3& f : first_copy) seen |= f == m.vertices[i];
    if (!seen)
      first_copy.push_back(m.vertices[i]);
    else
      m.vertices[i] += Vec3(jitter(rng), jitter(rng), jitter(rng));
  }
  REQUIRE(first_copy.size() == 8);
  const std::size_t merged = weld_vertices(m, 1e-3);
  CHECK(merged == 28);
  REQUIRE(m.vertices.size() == 8);
  CHECK(m.triangles.size() == 12);
  // Survivors are the first (unjittered) copies, in the order they first appear.
  for (std::size_t i = 0; i < 8; ++i) CHECK(m.vertices[i] == first_copy[i]);
  const Topology topo = analyse_topology(m);
  CHECK(topo.closed_manifold());
  CHECK(topo.components == 1);
  CHECK(signed_volume(m) == Approx(1.0).epsilon(1e-9));
  CHECK(weld_vertices(m, 1e-3) == 0);  // idempotent
}

TEST_CASE("welding moves no vertex further than the tolerance, even along dense chains",
          "[mesh][weld]") {
  // A row of points 0.3 apart with tolerance 1: union-find would collapse the whole row into
  // one point; the greedy weld keeps survivors more than 1 apart and moves each point by <= 1.
  const double tol = 1.0;
  Mesh m;
  m.vertices = {Vec3(0, 100, 0), Vec3(0, 0, 100)};  // far apexes, so every point is used
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-0.05, 0.05);
  const int n = 60;
  for (int i = 0; i < n; ++i) m.vertices.push_back(Vec3(0.3 * i + noise(rng), noise(rng), 0.0));
  const Mesh original = m;
  for (int i = 0; i < n; ++i) m.triangles.push_back({0, 1, 2 + i});
  const std::size_t merged = weld_vertices(m, tol);
  CHECK(merged > 0);
  CHECK(m.triangles.size() == static_cast<std::size_t>(n));  // (0, 1, x) never degenerates
  CHECK(m.vertices.size() == original.vertices.size() - merged);
  for (int i = 0; i < n; ++i) {
    const Vec3& moved = m.vertices[m.triangles[i][2]];
    CHECK((moved - original.vertices[2 + i]).norm() <= tol);
  }
  // Brute force: no two survivors within the tolerance (otherwise a merge was missed).
  for (std::size_t a = 0; a < m.vertices.size(); ++a)
    for (std::size_t b = a + 1; b < m.vertices.size(); ++b)
      CHECK((m.vertices[a] - m.vertices[b]).norm() > tol);
}

TEST_CASE("exact welding, degenerate triangles and unreferenced vertices", "[mesh][weld]") {
  Mesh m;
  m.vertices = {Vec3(0, 0, 0),      Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-0.0, 0, 0),
                Vec3(1e-300, 0, 0), Vec3(5, 5, 5), Vec3(0, 0, 1)};
  // 3 equals 0 (signed zero), 4 is distinct, 5 is unused.
  m.triangles = {{0, 1, 2}, {3, 2, 6}, {4, 1, 6}, {0, 3, 1}, {1, 1, 2}};
  const std::size_t merged = weld_vertices(m, 0.0);
  CHECK(merged == 1);
  // Triangles {0,3,1} (now 0,0,1) and {1,1,2} are degenerate and dropped; vertex 5 unused.
  REQUIRE(m.triangles.size() == 3);
  REQUIRE(m.vertices.size() == 5);
  CHECK(m.vertices[3] == Vec3(1e-300, 0, 0));
  CHECK(m.vertices[4] == Vec3(0, 0, 1));
  CHECK(m.triangles[1] == Triangle{0, 2, 4});

  Mesh n = soup(cube());
  CHECK(weld_vertices(n, -1.0) == 0);  // negative: nothing merged
  CHECK(n.vertices.size() == 36);
}

TEST_CASE("welding is deterministic and independent of the spatial hash layout", "[mesh][weld]") {
  // Points straddling cell boundaries: the result must equal a brute-force greedy weld.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mesh m;
  for (int i = 0; i < 400; ++i) m.vertices.push_back(Vec3(u(rng), u(rng), u(rng)));
  for (int i = 0; i + 2 < 400; i += 3) m.triangles.push_back({i, i + 1, i + 2});
  const double tol = 0.15;
  // Brute-force reference: each vertex joins the smallest-index earlier survivor within tol.
  std::vector<int> rep(m.vertices.size());
  std::vector<int> survivors;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    rep[i] = static_cast<int>(i);
    for (int s : survivors)
      if ((m.vertices[s] - m.vertices[i]).norm() <= tol) {
        rep[i] = s;
        break;
      }
    if (rep[i] == static_cast<int>(i)) survivors.push_back(static_cast<int>(i));
  }
  std::vector<std::array<Vec3, 3>> expected;
  for (const Triangle& t : m.triangles) {
    const Triangle r{rep[t[0]], rep[t[1]], rep[t[2]]};
    if (r[0] != r[1] && r[1] != r[2] && r[0] != r[2])
      expected.push_back({m.vertices[r[0]], m.vertices[r[1]], m.vertices[r[2]]});
  }
  Mesh a = m, b = m;
  weld_vertices(a, tol);
  weld_vertices(b, tol);
  CHECK(a.vertices == b.vertices);
  CHECK(a.triangles == b.triangles);
  REQUIRE(a.triangles.size() == expected.size());
  for (std::size_t t = 0; t < expected.size(); ++t)
    for (int k = 0; k < 3; ++k) CHECK(a.vertices[a.triangles[t][k]] == expected[t][k]);
}

TEST_CASE("topology of a closed cube and of broken meshes", "[mesh][topology]") {
  SECTION("closed cube") {
    const Topology t = analyse_topology(cube());
    CHECK(t.closed_manifold());
    CHECK(t.components == 1);
    CHECK(t.boundary_edges == 0);
  }
  SECTION("open box: the two top triangles removed leave a square hole of 4 edges") {
    Mesh m = cube();
    m.triangles.erase(m.triangles.begin() + 2, m.triangles.begin() + 4);  // z = 1 face
    const Topology t = analyse_topology(m);
    CHECK(t.boundary_edges == 4);
    CHECK(t.nonmanifold_edges == 0);
    CHECK(t.nonmanifold_vertices == 0);
    CHECK(t.misoriented_edges == 0);
    CHECK(t.components == 1);
    CHECK_FALSE(t.closed_manifold());
  }
  SECTION("fin: three triangles on one edge") {
    Mesh m;
    m.vertices = {Vec3(0, 0, 0), Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, -1, 0)};
    m.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
    const Topology t = analyse_topology(m);
    CHECK(t.nonmanifold_edges == 1);
    CHECK(t.boundary_edges == 6);
    CHECK(t.components == 1);
    CHECK_FALSE(t.closed_manifold());
  }
  SECTION("two cubes touching at a vertex") {
    Mesh m = concatenate(cube(), cube(Vec3(1, 1, 1)));
    CHECK(weld_vertices(m, 0.0) == 1);  // the shared corner (1,1,1)
    REQUIRE(m.vertices.size() == 15);
    const Topology t = analyse_topology(m);
    CHECK(t.nonmanifold_vertices == 1);
    CHECK(t.nonmanifold_edges == 0);
    CHECK(t.boundary_edges == 0);
    CHECK(t.misoriented_edges == 0);
    CHECK(t.components == 2);
    CHECK_FALSE(t.closed_manifold());
    CHECK(signed_volume(m) == Approx(2.0));
  }
  SECTION("two cubes sharing an edge: four triangles on it") {
    Mesh m = concatenate(cube(), cube(Vec3(1, 1, 0)));
    CHECK(weld_vertices(m, 0.0) == 2);
    const Topology t = analyse_topology(m);
    CHECK(t.nonmanifold_edges == 1);
    CHECK(t.boundary_edges == 0);
    CHECK(t.components == 1);  // edge-connected through the shared edge
  }
  SECTION("one flipped triangle: its three edges are misoriented") {
    Mesh m = cube();
    std::swap(m.triangles[5][1], m.triangles[5][2]);
    const Topology t = analyse_topology(m);
    CHECK(t.misoriented_edges == 3);
    CHECK(t.boundary_edges == 0);
    CHECK(t.nonmanifold_edges == 0);
    CHECK_FALSE(t.closed_manifold());
  }
  SECTION("degenerate triangle and separate components") {
    Mesh m = concatenate(cube(), cube(Vec3(3, 0, 0)));
    m.triangles.push_back({0, 0, 1});
    const Topology t = analyse_topology(m);
    CHECK(t.degenerate_triangles == 1);
    CHECK(t.components == 2);
    CHECK(t.boundary_edges == 0);
    CHECK_FALSE(t.closed_manifold());
  }
}
