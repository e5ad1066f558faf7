// The independent checkers and generated shapes that every other test relies on.
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <string>

#include "checkers.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

const double kPi = 3.14159265358979323846;

struct Case {
  std::string name;
  Mesh mesh;
  double volume;     // analytic
  double tolerance;  // relative, for the volume
  long euler;        // V - E + F
  std::size_t components;
  std::vector<Vec3> inside, outside;
};

std::vector<Case> cases() {
  std::vector<Case> c;
  c.push_back({"icosphere",
               icosphere(4, 1.5),
               4.0 / 3 * kPi * std::pow(1.5, 3),
               0.01,
               2,
               1,
               {Vec3(0, 0, 0), Vec3(1.4, 0, 0)},
               {Vec3(1.6, 0, 0), Vec3(3, 3, 3)}});
  c.push_back({"uv_sphere",
               uv_sphere(48, 24, 1.0),
               4.0 / 3 * kPi,
               0.02,
               2,
               1,
               {Vec3(0, 0, 0.9), Vec3(0.5, 0.5, 0)},
               {Vec3(0, 0, 1.1), Vec3(0.8, 0.8, 0)}});
  c.push_back({"torus",
               torus(2.0, 0.5, 64, 32),
               2 * kPi * kPi * 2.0 * 0.25,
               0.01,
               0,
               1,
               {Vec3(2, 0, 0), Vec3(0, -2.3, 0.1)},
               {Vec3(0, 0, 0), Vec3(2, 0, 0.6)}});
  c.push_back({"box",
               box(Vec3(1, 2, 3), 5),
               6.0,
               1e-12,
               2,
               1,
               {Vec3(0.49, 0.99, 1.49), Vec3(0, 0, 0)},
               {Vec3(0.51, 0, 0), Vec3(0, 0, -1.51)}});
  c.push_back({"plate with holes",
               box_with_through_holes(4, 2, 0.5, 0.8, 2),
               (4 * 2 - 2 * 0.64) * 0.5,
               1e-12,
               -2,
               1,
               {Vec3(0, 0, 0), Vec3(-1.9, 0.9, 0.2)},
               {Vec3(-1, 0, 0), Vec3(1, 0.3, 0), Vec3(0, 0, 0.3)}});
  c.push_back({"thin plate",
               thin_plate(2, 1, 0.01, 20),
               2 * 1 * 0.01,
               1e-12,
               2,
               1,
               {Vec3(0.9, 0.4, 0.004)},
               {Vec3(0.9, 0.4, 0.006), Vec3(1.1, 0, 0)}});
  // Footprints are centred: the l footprint spans x, y in [-1.5, 1.5] with cell 1.
  c.push_back({"l_shape",
               l_shape(1.0, 0.5, 2),
               5 * 0.5,
               1e-12,
               2,
               1,
               {Vec3(-1, 1, 0), Vec3(1, -1, 0)},
               {Vec3(1, 1, 0), Vec3(0, 0, 0)}});
  c.push_back({"u_shape",
               u_shape(1.0, 1.0, 3),
               7.0,
               1e-12,
               2,
               1,
               {Vec3(-1, 1, 0), Vec3(0, -1, 0)},
               {Vec3(0, 1, 0), Vec3(0, 0, 0)}});
  c.push_back({"fork_shape",
               fork_shape(0.5, 0.25, 2),
               16 * 0.25 * 0.25,
               1e-12,
               2,
               1,
               {Vec3(0, -1, 0), Vec3(-1, 1, 0), Vec3(0, 0, 0)},
               {Vec3(-0.5, 1, 0), Vec3(0.5, 1, 0), Vec3(-1, -1, 0)}});
  c.push_back({"hollow_box",
               hollow_box(2.0, 1.0, 4),
               8.0 - 1.0,
               1e-12,
               4,
               2,
               {Vec3(0.75, 0, 0), Vec3(-0.9, -0.9, -0.9)},
               {Vec3(0, 0, 0), Vec3(0.4, 0.4, 0.4), Vec3(1.1, 0, 0)}});
  return c;
}

double exact_winding(const Mesh& m, const Vec3& p) {
  return winding_number(m, p);
}

}  // namespace

TEST_CASE("generated shapes are closed, oriented manifolds of the right volume", "[checkers]") {
  for (const Case& c : cases()) {
    INFO(c.name);
    const TopologyCheck topo = check_topology(c.mesh);
    CHECK(topo.closed);
    CHECK(topo.manifold);
    CHECK(topo.oriented);
    CHECK(topo.boundary_edges == 0);
    CHECK(topo.nonmanifold_vertices == 0);
    CHECK(topo.euler_characteristic == c.euler);
    CHECK(topo.components == c.components);
    CHECK(enclosed_volume(c.mesh) == Approx(c.volume).epsilon(c.tolerance));
    CHECK(count_self_intersections(c.mesh) == 0);
  }
}

TEST_CASE("inscribed spheres lose volume as the theory says", "[checkers]") {
  // An inscribed polyhedron lies between the sphere and the sphere through its face planes.
  const Mesh m = icosphere(3, 2.0);
  double inradius = INFINITY;
  for (const Triangle& t : m.triangles) {
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    inradius = std::min(inradius, std::abs((b - a).cross(c - a).normalized().dot(a)));
  }
  const double v = enclosed_volume(m);
  CHECK(v < 4.0 / 3 * kPi * 8.0);
  CHECK(v > 4.0 / 3 * kPi * std::pow(inradius, 3));
}

TEST_CASE("winding number: 1 inside, 0 outside, 0 in cavities and holes", "[checkers]") {
  for (const Case& c : cases()) {
    INFO(c.name);
    const WindingNumber fast(c.mesh);
    for (const Vec3& p : c.inside) {
      INFO("inside " << p.transpose());
      CHECK(exact_winding(c.mesh, p) == Approx(1.0).margin(1e-9));
      CHECK(fast(p) == Approx(1.0).margin(1e-9));
      CHECK(inside_or_on(c.mesh, p, 0.0));
    }
    for (const Vec3& p : c.outside) {
      INFO("outside " << p.transpose());
      CHECK(exact_winding(c.mesh, p) == Approx(0.0).margin(1e-9));
      CHECK(fast(p) == Approx(0.0).margin(1e-9));
      CHECK_FALSE(inside_or_on(c.mesh, p, 1e-4));
    }
  }
  // Two nested shells, both outward: winding 2 in the inner one.
  const Mesh nested = merged(icosphere(3, 1.0), icosphere(3, 2.0));
  CHECK(winding_number(nested, Vec3(0, 0, 0)) == Approx(2.0).margin(1e-9));
  CHECK(winding_number(nested, Vec3(1.5, 0, 0)) == Approx(1.0).margin(1e-9));
  // Inverted: -1 inside.
  CHECK(winding_number(inverted(icosphere(2)), Vec3(0.1, 0, 0)) == Approx(-1.0).margin(1e-9));
}

TEST_CASE("hierarchical winding number equals the exact sum, also for open meshes", "[checkers]") {
  Mesh open = icosphere(4, 1.0);
  // Keep the upper half only: a bowl, whose winding numbers are fractional everywhere.
  std::vector<Triangle> kept;
  for (const Triangle& t : open.triangles)
    if (open.vertices[t[0]].z() + open.vertices[t[1]].z() + open.vertices[t[2]].z() > 0)
      kept.push_back(t);
  open.triangles = kept;
  // A triangle soup: every triangle with its own three vertices, as STL files come.
  Mesh soup;
  {
    const Mesh src = torus(1.0, 0.4, 30, 12);
    for (const Triangle& t : src.triangles) {
      const int n = static_cast<int>(soup.vertices.size());
      for (int i : t) soup.vertices.push_back(src.vertices[i]);
      soup.triangles.push_back({n, n + 1, n + 2});
    }
  }
  std::vector<Mesh> meshes = {
      open, torus(1.0, 0.3, 80, 40), hollow_box(2.0, 1.2, 12), fork_shape(0.5, 0.3, 4),
      soup, uv_sphere(600, 5, 1.0)};  // slivers: rays near their edges
  for (const Mesh& m : meshes) {
    Random random(7);
    Box b;
    b.min = b.max = m.vertices[0];
    for (const Vec3& v : m.vertices) b.min = b.min.cwiseMin(v), b.max = b.max.cwiseMax(v);
    std::vector<Vec3> pts;
    for (int i = 0; i < 300; ++i) pts.push_back(random.in_box(b.min * 1.3, b.max * 1.3));
    // Points on and very near the surface, where the hierarchy's boxes are tight.
    for (const Vec3& p : sample_surface(m, 100, 3)) pts.push_back(p * (1 + 1e-4));
    const std::vector<double> w = winding_numbers(m, pts, 2);
    const std::vector<double> w1 = winding_numbers(m, pts, 1);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      INFO(pts[i].transpose());
      CHECK(w[i] == Approx(exact_winding(m, pts[i])).margin(1e-8));
      CHECK(w[i] == w1[i]);  // thread count does not matter
    }
  }
}

TEST_CASE("point-triangle distance: closed-form cases and brute force", "[checkers]") {
  const Vec3 a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
  CHECK(point_triangle_distance(Vec3(0.5, 0.5, 3), a, b, c) == Approx(3.0));
  CHECK(point_triangle_distance(Vec3(-1, -1, 0), a, b, c) == Approx(std::sqrt(2.0)));
  CHECK(point_triangle_distance(Vec3(1, -2, 1), a, b, c) == Approx(std::sqrt(5.0)));
  CHECK(point_triangle_distance(Vec3(2, 2, 0), a, b, c) == Approx(std::sqrt(2.0)));
  // Degenerate triangle: a segment.
  CHECK(point_triangle_distance(Vec3(1, 1, 0), a, b, b) == Approx(1.0));
  Random random(11);
  for (int k = 0; k < 200; ++k) {
    const Vec3 p = random.in_box(Vec3::Constant(-2), Vec3::Constant(2));
    const Vec3 u = random.in_box(Vec3::Constant(-1), Vec3::Constant(1));
    const Vec3 v = random.in_box(Vec3::Constant(-1), Vec3::Constant(1));
    const Vec3 w = random.in_box(Vec3::Constant(-1), Vec3::Constant(1));
    double sampled = INFINITY;
    const int n = 60;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j)
        sampled = std::min(sampled, (p - (u + (v - u) * i / n + (w - u) * j / n)).norm());
    const double d = point_triangle_distance(p, u, v, w);
    CHECK(d <= sampled + 1e-12);
    CHECK(d >= sampled - 2.0 * ((v - u).norm() + (w - u).norm()) / n);
  }
}

TEST_CASE("grid distance equals brute force", "[checkers]") {
  for (const Mesh& m : {torus(1.0, 0.25, 40, 20), thin_plate(2, 1, 0.01, 30), box(Vec3(1, 1, 1))}) {
    const SurfaceDistance grid(m);
    Random random(5);
    for (int i = 0; i < 200; ++i) {
      const Vec3 p = random.in_box(Vec3::Constant(-3), Vec3::Constant(3));
      CHECK(grid(p) == Approx(point_mesh_distance(m, p)).margin(1e-14));
    }
    CHECK(grid(Vec3(100, -50, 20)) == Approx(point_mesh_distance(m, Vec3(100, -50, 20))));
  }
}

TEST_CASE("surface samples lie on the surface, area-weighted, repeatable", "[checkers]") {
  const Mesh m = box(Vec3(4, 1, 1), 1);  // the four long faces hold 16 of 18 area units
  const std::vector<Vec3> s = sample_surface(m, 4000, 42);
  REQUIRE(s.size() == 4000);
  CHECK(s == sample_surface(m, 4000, 42));
  CHECK(s != sample_surface(m, 4000, 43));
  std::size_t ends = 0;
  for (const Vec3& p : s) {
    CHECK(point_mesh_distance(m, p) < 1e-12);
    if (std::abs(std::abs(p.x()) - 2.0) < 1e-12) ++ends;
  }
  // Expected 4000 * 2/18 = 444; binomial standard deviation ~20.
  CHECK(ends > 444 - 100);
  CHECK(ends < 444 + 100);
}

TEST_CASE("interior samples are inside, never in the cavity", "[checkers]") {
  const Mesh m = hollow_box(2.0, 1.0, 2);
  const std::vector<Vec3> s = sample_interior(m, 500, 9);
  REQUIRE(s.size() == 500);
  for (const Vec3& p : s) {
    CHECK(winding_number(m, p) == Approx(1.0).margin(1e-9));
    CHECK(p.cwiseAbs().maxCoeff() >= 0.5);
  }
}

TEST_CASE("topology check finds holes, flips, pinches and fins", "[checkers]") {
  Mesh holed = icosphere(2);
  holed.triangles.pop_back();
  TopologyCheck t = check_topology(holed);
  CHECK_FALSE(t.closed);
  CHECK(t.boundary_edges == 3);
  CHECK(t.oriented);

  Mesh flipped = icosphere(2);
  std::swap(flipped.triangles[5][1], flipped.triangles[5][2]);
  t = check_topology(flipped);
  CHECK(t.closed);
  CHECK_FALSE(t.oriented);
  CHECK(t.misoriented_edges == 3);

  // Two tetrahedra sharing one vertex: closed, but pinched.
  Mesh tet;
  tet.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  tet.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  Mesh pinch = merged(tet, inverted(scaled(tet, -1.0)));  // point reflection flips orientation
  for (Triangle& tri : pinch.triangles)
    for (int& i : tri)
      if (i == 4) i = 0;  // weld the second tetrahedron's apex onto the first's
  t = check_topology(pinch);
  CHECK(t.closed);
  CHECK_FALSE(t.manifold);
  CHECK(t.nonmanifold_vertices == 1);
  CHECK(t.components == 2);

  // A fin: a third triangle on an edge of the tetrahedron.
  Mesh fin = tet;
  fin.vertices.push_back(Vec3(1, 1, -1));
  fin.triangles.push_back({0, 1, 4});
  t = check_topology(fin);
  CHECK(t.nonmanifold_edges == 1);
  CHECK(t.boundary_edges == 2);

  Mesh degenerate = tet;
  degenerate.triangles.push_back({1, 1, 2});
  CHECK(check_topology(degenerate).degenerate_triangles == 1);
  CHECK_FALSE(check_topology(degenerate).manifold);
}

TEST_CASE("self-intersections: overlapping shells, folds, duplicates", "[checkers]") {
  const Mesh s = icosphere(3);
  CHECK(count_self_intersections(merged(s, translated(s, Vec3(3, 0, 0)))) == 0);
  CHECK(count_self_intersections(merged(s, translated(s, Vec3(1, 0, 0)))) > 0);
  // Touching spheres (vertex on vertex, no shared index) count.
  CHECK(count_self_intersections(merged(s, translated(s, Vec3(2, 0, 0)))) > 0);
  // Pull a vertex of a box through the opposite face: its fan now crosses that face.
  Mesh b = box(Vec3(1, 1, 1), 4);
  int top = -1;
  for (std::size_t i = 0; i < b.vertices.size(); ++i)
    if (b.vertices[i].isApprox(Vec3(0, 0, 0.5))) top = static_cast<int>(i);
  REQUIRE(top >= 0);
  b.vertices[top].z() = -0.7;
  CHECK(count_self_intersections(b) > 0);
  // Folding a vertex slightly inward keeps the surface valid.
  b.vertices[top].z() = 0.4;
  CHECK(count_self_intersections(b) == 0);
  Mesh dup = s;
  dup.triangles.push_back(s.triangles[17]);
  CHECK(count_self_intersections(dup) == 1);
  // Coplanar fold across a shared edge: two triangles on the same side of it.
  Mesh fold;
  fold.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.3, 1, 0), Vec3(0.6, 0.5, 0)};
  fold.triangles = {{0, 1, 2}, {1, 0, 3}};
  CHECK(count_self_intersections(fold) == 1);
  fold.vertices[3] = Vec3(0.6, -0.5, 0);
  CHECK(count_self_intersections(fold) == 0);
}

TEST_CASE("containment measures: max_distance_outside and inside_or_on", "[checkers]") {
  const Mesh container = icosphere(4, 1.0);
  CHECK(max_distance_outside(container, sample_surface(icosphere(3, 0.9), 500, 1)) == 0.0);
  const double d = max_distance_outside(container, sample_surface(icosphere(3, 1.2), 500, 1));
  CHECK(d > 0.19);
  CHECK(d < 0.21);
  CHECK(inside_or_on(container, Vec3(1.0005, 0, 0), 1e-3));
  CHECK_FALSE(inside_or_on(container, Vec3(1.01, 0, 0), 1e-3));
  CHECK(max_distance_to(container, {Vec3(0, 0, 3), Vec3(0, 0, 0)}) == Approx(2.0).margin(1e-9));
}

TEST_CASE("winding_numbers speed on the 327k-triangle bumpy sphere", "[checkers][slow]") {
  const std::string path = shared_path("meshes/bumpy/bumpy_s7.off");
  if (path.empty()) return;
  const Mesh m = read_off(path);
  REQUIRE(m.triangles.size() == 327680);
  std::vector<Vec3> pts = sample_surface(m, 1000, 1);
  for (Vec3& p : pts) p *= 1.001;  // just outside or inside the bumps: the hard case
  Random random(2);
  for (int i = 0; i < 1000; ++i)
    pts.push_back(random.in_box(Vec3::Constant(-1.2), Vec3::Constant(1.2)));
  using clock = std::chrono::steady_clock;
  auto t0 = clock::now();
  const WindingNumber tree(m);
  const double build = std::chrono::duration<double>(clock::now() - t0).count();
  t0 = clock::now();
  std::vector<double> single(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) single[i] = tree(pts[i]);
  const double query = std::chrono::duration<double>(clock::now() - t0).count();
  t0 = clock::now();
  const std::vector<double> w = winding_numbers(m, pts);
  const double all = std::chrono::duration<double>(clock::now() - t0).count();
  WARN("winding numbers, 327k triangles: build "
       << build << " s, " << pts.size() / query << " points/s on one thread; winding_numbers "
       << pts.size() << " points in " << all << " s (build included, all threads)");
  CHECK(w == single);
  for (std::size_t i = 0; i < pts.size(); i += 97)
    CHECK(w[i] == Approx(exact_winding(m, pts[i])).margin(1e-8));
  for (double x : w) CHECK((std::abs(x) < 1e-6 || std::abs(x - 1) < 1e-6));
}
