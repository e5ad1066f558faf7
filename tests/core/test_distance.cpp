// MeshDistance and one_sided_distance, checked against the independent checkers.
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <thread>

#include "checkers.hpp"
#include "safehull/distance.hpp"
#include "safehull/error.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

Mesh random_soup(int triangles, std::uint32_t seed) {
  Random random(seed);
  Mesh m;
  for (int t = 0; t < triangles; ++t) {
    const Vec3 centre = random.in_box(Vec3::Constant(-1), Vec3::Constant(1));
    for (int k = 0; k < 3; ++k) {
      m.vertices.push_back(centre + random.in_box(Vec3::Constant(-0.3), Vec3::Constant(0.3)));
    }
    m.triangles.push_back({3 * t, 3 * t + 1, 3 * t + 2});
  }
  // A degenerate triangle (a segment) and a point triangle: handled, never a division by zero.
  m.vertices.push_back(Vec3(0.2, 0.2, 0.2));
  m.vertices.push_back(Vec3(0.4, 0.1, 0.0));
  const int n = static_cast<int>(m.vertices.size());
  m.triangles.push_back({n - 2, n - 1, n - 1});
  m.triangles.push_back({n - 2, n - 2, n - 2});
  return m;
}

// Largest distance to `to` over dense surface samples and the vertices of `from`: a lower bound
// of the true one-sided distance, computed without the code under test.
double sampled_distance(const Mesh& from, const Mesh& to, std::size_t n) {
  std::vector<Vec3> pts = sample_surface(from, n, 17);
  pts.insert(pts.end(), from.vertices.begin(), from.vertices.end());
  return max_distance_to(to, pts);
}

}  // namespace

TEST_CASE("MeshDistance agrees with brute force", "[distance]") {
  const std::vector<Mesh> meshes = {random_soup(200, 1), torus(1.0, 0.3, 30, 12),
                                    box(Vec3(1, 2, 0.5), 3), icosphere(2)};
  for (const Mesh& m : meshes) {
    const MeshDistance tree(m);
    Random random(3);
    for (int i = 0; i < 500; ++i) {
      const Vec3 p = random.in_box(Vec3::Constant(-2.5), Vec3::Constant(2.5));
      const double expected = point_mesh_distance(m, p);
      int t = -1;
      const Vec3 q = tree.closest_point(p, &t);
      REQUIRE(t >= 0);
      REQUIRE(t < static_cast<int>(m.triangles.size()));
      CHECK(tree.distance(p) == Approx(expected).margin(1e-12));
      CHECK((q - p).norm() == Approx(expected).margin(1e-12));
      // The point lies on the triangle reported.
      const Triangle& tri = m.triangles[t];
      CHECK(point_triangle_distance(q, m.vertices[tri[0]], m.vertices[tri[1]], m.vertices[tri[2]]) <
            1e-12);
    }
    // Points on the surface are at distance zero.
    for (const Vec3& p : sample_surface(m, 100, 4)) CHECK(tree.distance(p) < 1e-12);
  }
}

TEST_CASE("MeshDistance: a hint changes no distance above the floor", "[distance]") {
  const Mesh m = torus(1.0, 0.3, 30, 12);
  const MeshDistance tree(m);
  Random random(5);
  int carried = -1;
  for (int i = 0; i < 400; ++i) {
    const Vec3 p = random.in_box(Vec3::Constant(-1.8), Vec3::Constant(1.8));
    const double expected = point_mesh_distance(m, p);
    for (double floor : {0.0, 0.05, 0.3})
      for (int hint : {-1, carried, 0, static_cast<int>(m.triangles.size()) - 1, 1 << 30, -7}) {
        INFO("point " << i << ", floor " << floor << ", hint " << hint);
        const double d = tree.distance_above(p, floor, hint);
        if (expected > floor + 1e-12)
          CHECK(d == tree.distance(p));  // exactly the search's own minimum
        else
          CHECK(d <= floor + 1e-12);
        CHECK(d >= expected - 1e-12);
        REQUIRE(hint >= 0);
        REQUIRE(hint < static_cast<int>(m.triangles.size()));
        carried = hint;
      }
  }
}

TEST_CASE("MeshDistance queries from several threads", "[distance]") {
  const Mesh m = torus(1.0, 0.4, 60, 30);
  const MeshDistance tree(m);
  Random random(8);
  std::vector<Vec3> pts;
  for (int i = 0; i < 2000; ++i)
    pts.push_back(random.in_box(Vec3::Constant(-2), Vec3::Constant(2)));
  std::vector<double> serial(pts.size()), a(pts.size()), b(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) serial[i] = tree.distance(pts[i]);
  std::thread t1([&] {
    for (std::size_t i = 0; i < pts.size(); ++i) a[i] = tree.distance(pts[i]);
  });
  std::thread t2([&] {
    for (std::size_t i = pts.size(); i-- > 0;) b[i] = tree.distance(pts[i]);
  });
  t1.join();
  t2.join();
  CHECK(a == serial);
  CHECK(b == serial);
}

TEST_CASE("MeshDistance rejects bad input and handles empty meshes", "[distance]") {
  Mesh bad = icosphere(1);
  bad.triangles[3][1] = 1000;
  CHECK_THROWS_AS(MeshDistance(bad), Error);
  Mesh nan = icosphere(1);
  nan.vertices[2].x() = std::nan("");
  CHECK_THROWS_AS(MeshDistance(nan), Error);
  CHECK_THROWS_AS(one_sided_distance(nan, icosphere(1)), Error);
  CHECK_THROWS_AS(one_sided_distance(icosphere(1), nan), Error);
  const MeshDistance empty{Mesh{}};
  CHECK(std::isinf(empty.distance(Vec3(1, 2, 3))));
  int t = 7;
  empty.closest_point(Vec3::Zero(), &t);
  CHECK(t == -1);
  CHECK(one_sided_distance(Mesh{}, icosphere(1)).upper == 0.0);
  CHECK(std::isinf(one_sided_distance(icosphere(1), Mesh{}).upper));
}

TEST_CASE("one-sided distance: sphere against a scaled sphere", "[distance]") {
  // Every point of the unit icosphere is within 1 of the origin, and the big one is the same mesh
  // scaled by 1.2: the distance big -> small is exactly 0.2 (at the vertices, since |1.2 v| = 1.2,
  // and at most 0.2 elsewhere, since 1.2 y is 0.2 |y| from y).
  const Mesh small = icosphere(3, 1.0), big = icosphere(3, 1.2);
  const double tol = 0.01;
  const DistanceBounds d = one_sided_distance(big, small, tol);
  CHECK(d.lower <= 0.2 + 1e-12);
  CHECK(d.upper >= 0.2 - 1e-12);
  CHECK(d.lower >= 0.2 - 1e-9);
  CHECK(d.upper - d.lower <= tol * d.upper + 1e-9);
  // The other way the truth is unknown in closed form: compare with dense sampling.
  const DistanceBounds r = one_sided_distance(small, big, tol);
  const double sampled = sampled_distance(small, big, 20000);
  CHECK(r.upper >= sampled);
  CHECK(r.lower <= r.upper);
  CHECK(r.upper - r.lower <= tol * r.upper + 1e-9);
  CHECK(r.upper <= sampled * (1 + 3 * tol) + 1e-9);
}

TEST_CASE("one-sided distance: cube with a corner pulled out", "[distance]") {
  const Mesh cube = box(Vec3(1, 1, 1), 4);
  Mesh pulled = cube;
  const double delta = 0.05;
  int corner = -1;
  for (std::size_t i = 0; i < pulled.vertices.size(); ++i)
    if (pulled.vertices[i].isApprox(Vec3(0.5, 0.5, 0.5))) corner = static_cast<int>(i);
  REQUIRE(corner >= 0);
  pulled.vertices[corner] += Vec3::Constant(delta);
  // The farthest point is the pulled corner, whose nearest point on the cube is the old corner.
  const double truth = delta * std::sqrt(3.0);
  for (double tol : {0.05, 0.001}) {
    const DistanceBounds d = one_sided_distance(pulled, cube, tol);
    CHECK(d.upper >= truth - 1e-12);
    CHECK(d.lower <= truth + 1e-12);
    CHECK(d.upper - d.lower <= tol * d.upper + 1e-9);
  }
  // Cube -> pulled cube: every cube point is within the pulled cube's reach; check by sampling.
  const DistanceBounds back = one_sided_distance(cube, pulled, 0.01);
  CHECK(back.upper >= sampled_distance(cube, pulled, 20000));
  CHECK(back.upper - back.lower <= 0.01 * back.upper + 1e-9);
  CHECK(back.upper < truth);  // the old corner is nearer to the pulled faces than delta sqrt 3
  // The same mesh: zero, up to the absolute floor.
  CHECK(one_sided_distance(cube, cube).upper <= 1e-9 * std::sqrt(3.0));
}

TEST_CASE("one-sided distance: the farthest point inside a triangle", "[distance]") {
  // A long coarse bar between two balls: the farthest points are the midpoints of its long edges,
  // far from every vertex and centroid of the bar, so the bound must come from subdivision.
  const Mesh balls = merged(translated(icosphere(3, 0.5), Vec3(-2, 0, 0)),
                            translated(icosphere(3, 0.5), Vec3(2, 0, 0)));
  const Mesh bar = box(Vec3(4, 0.2, 0.2), 1);
  const double tol = 0.001;
  const DistanceBounds d = one_sided_distance(bar, balls, tol);
  const double at_midpoint = point_mesh_distance(balls, Vec3(0, 0.1, 0.1));
  const double sampled = std::max(sampled_distance(bar, balls, 20000), at_midpoint);
  CHECK(d.upper >= sampled);
  CHECK(d.lower >= at_midpoint * (1 - 1e-6));
  CHECK(d.upper <= sampled * (1 + 2 * tol) + 1e-9);
  CHECK(d.upper - d.lower <= tol * d.upper + 1e-9);
}

TEST_CASE("one-sided distance: flat offsets are bounded without endless subdivision",
          "[distance]") {
  // A plate hovering at constant height over a large flat one: every point is at the same
  // distance, which Lipschitz bounds alone would certify only after fine subdivision.
  const Mesh floor_plate = thin_plate(10, 10, 0.1, 10);
  const Mesh hover = translated(thin_plate(4, 4, 0.001, 2), Vec3(0, 0, 0.05 + 0.3));
  // Lipschitz bounds alone would need pieces of 3e-4: 1e8 of them, far past the work cap.
  const DistanceBounds d = one_sided_distance(hover, floor_plate, 1e-3);
  CHECK(d.lower == Approx(0.3 + 0.0005).epsilon(1e-9));
  CHECK(d.upper >= 0.3 + 0.0005 - 1e-12);
  CHECK(d.upper - d.lower <= 1e-3 * d.upper + 1e-9);
}

TEST_CASE("one-sided distance: pieces across the edge between two target triangles", "[distance]") {
  // Two target triangles sharing the edge x = 0 and a flat triangle over them: neither target
  // triangle alone is nearest to all of a piece across the edge, and in the valleys and the dart
  // the farthest points lie inside the piece, not at its corners. Checked against dense samples
  // taken without the code under test.
  auto pair = [](const Vec3& r1, const Vec3& r2) {
    Mesh m;
    m.vertices = {Vec3(0, -1, 0), Vec3(0, 1, 0), r1, r2};
    m.triangles = {{0, 1, 2}, {1, 0, 3}};
    return m;
  };
  auto piece = [](double z, double y0) {
    Mesh m;
    m.vertices = {Vec3(-0.6, y0, z), Vec3(0.7, y0 + 0.1, z), Vec3(0.1, y0 + 1.0, z)};
    m.triangles = {{0, 1, 2}};
    return m;
  };
  const struct {
    const char* name;
    Mesh target;
    Mesh from;
  } cases[] = {
      {"flat", pair(Vec3(-1, 0, 0), Vec3(1, 0, 0)), piece(0.01, -0.5)},
      {"flat, on it", pair(Vec3(-1, 0, 0), Vec3(1, 0, 0)), piece(0.0, -0.5)},
      {"valley", pair(Vec3(-1, 0, 0.2), Vec3(1, 0, 0.2)), piece(0.5, -0.5)},
      {"shallow valley", pair(Vec3(-1, 0.1, 1e-3), Vec3(1, -0.2, 1e-3)), piece(0.5, -0.5)},
      {"ridge", pair(Vec3(-1, 0, -0.2), Vec3(1, 0, -0.2)), piece(0.01, -0.5)},
      {"nearly flat", pair(Vec3(-1, 0.1, 1e-7), Vec3(1, -0.2, -3e-7)), piece(0.01, -0.5)},
      // Coplanar, apexes on either side, but p is a reflex corner: the notch below it is far
      // from both triangles.
      {"dart", pair(Vec3(-1, -1.5, 0), Vec3(1, -1.5, 0)), piece(0.01, -1.45)},
  };
  // A bowl of three faces under a piece whose corners lie over different faces: the farthest
  // point is above the bowl's bottom, inside the piece (off its centre and edges), where three
  // faces are equally near.
  Mesh bowl, over_bowl;
  bowl.vertices.push_back(Vec3::Zero());
  for (int i = 0; i < 3; ++i) {
    const double a = (90.0 + 120.0 * i) * M_PI / 180.0, b = a + M_PI / 3;
    bowl.vertices.push_back(Vec3(std::cos(a), std::sin(a), 0.3));
    over_bowl.vertices.push_back(Vec3(0.6 * std::cos(b) + 0.07, 0.6 * std::sin(b) + 0.03, 0.5));
  }
  bowl.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}};
  over_bowl.triangles = {{0, 1, 2}};
  std::vector<std::pair<const char*, std::pair<Mesh, Mesh>>> all;
  for (const auto& c : cases) all.push_back({c.name, {c.target, c.from}});
  all.push_back({"bowl", {bowl, over_bowl}});
  for (const auto& [name, meshes] : all) {
    INFO(name);
    const auto& [target, from] = meshes;
    const DistanceBounds d = one_sided_distance(from, target, 1e-3);
    CHECK(d.upper >= sampled_distance(from, target, 40000));
    CHECK(d.upper - d.lower <= 1e-3 * d.upper + 1e-8);
  }
}

TEST_CASE("one-sided distance: nearly coincident meshes certified to an absolute tolerance",
          "[distance]") {
  // A coarse plate on a fine one, 1e-7 larger: its faces lie on the fine plate's and cross its
  // edges and vertices, where to certify 5% of 1e-7 pieces must shrink to 1e-9 (work cap); to
  // 1e-5 absolute they need not. The bound must still hold and be within the tolerance.
  const Mesh to = thin_plate(2, 2, 0.1, 12);
  Mesh from = thin_plate(2, 2, 0.1, 3);
  for (Vec3& v : from.vertices) v *= 1 + 1e-7;
  const DistanceBounds d = one_sided_distance(from, to, 0.05, {}, 1e-5);
  CHECK(d.upper >= sampled_distance(from, to, 20000));
  CHECK(d.upper - d.lower <= 1e-5 + 1e-12);
  CHECK(d.upper <= 1e-5 + 2e-7);
}

TEST_CASE("one-sided distance: a coarse cage around the 327k-triangle bumpy sphere",
          "[distance][slow]") {
  const std::string path = shared_path("meshes/bumpy/bumpy_s7.off");
  if (path.empty()) return;
  const Mesh input = read_off(path);
  // About 2,000 triangles following the bumps from outside (the bumpy radius formula, pushed out).
  Mesh cage = uv_sphere(45, 24, 1.0);
  for (Vec3& v : cage.vertices) {
    const Vec3 u = v.normalized();
    v = u * (1.03 + 0.15 * std::sin(5 * u.x()) * std::sin(6 * u.y() + 1) * std::sin(7 * u.z() + 2));
  }
  REQUIRE(cage.triangles.size() > 1900);
  const auto t0 = std::chrono::steady_clock::now();
  const DistanceBounds d = one_sided_distance(cage, input, 0.05);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WARN("one_sided_distance: " << cage.triangles.size() << " triangles against "
                              << input.triangles.size() << ": [" << d.lower << ", " << d.upper
                              << "] in " << s << " s (tree build included)");
  CHECK(d.upper >= sampled_distance(cage, input, 5000));
  CHECK(d.upper - d.lower <= 0.05 * d.upper + 1e-9);
}
