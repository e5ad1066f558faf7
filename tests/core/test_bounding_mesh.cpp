// The bounding mesh keeps its promise: outer results contain the input, inner results are
// contained by it, checked with the independent winding number and distances of tests/support.
#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "bounding_mesh_simplifier.hpp"
#include "checkers.hpp"
#include "constrained_minimizer.hpp"
#include "quadric.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"
#include "triangle_grid.hpp"
#include "triangle_tests.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

// Distance from x to the half-plane through the line (p, along unit e) spanned towards unit t.
double half_plane_distance(const Vec3& x, const Vec3& p, const Vec3& e, const Vec3& t) {
  Vec3 d = x - p;
  d -= e * e.dot(d);  // the edge line is infinite: only the cross-section matters
  const double along = d.dot(t);
  return along > 0 ? (d - along * t).norm() : d.norm();
}

struct Check {
  std::size_t vertices = 0;
  double outside = 0;   // worst containment violation (mesh units)
  double measured = 0;  // largest sampled distance result -> input
  std::size_t intersections = 0;
  bool closed_manifold = false;
};

// Everything the promise says, measured independently of the code under test.
Check check_result(const Mesh& input, const BoundingMeshResult& r, Side side) {
  Check c;
  c.vertices = r.mesh.vertices.size();
  const TopologyCheck topo = check_topology(r.mesh);
  c.closed_manifold = topo.ok();
  c.intersections = count_self_intersections(r.mesh);
  if (side == Side::outer) {
    std::vector<Vec3> pts = input.vertices;
    const auto samples = sample_surface(input, 3000, 7);
    pts.insert(pts.end(), samples.begin(), samples.end());
    c.outside = max_distance_outside(r.mesh, pts);
  } else {
    std::vector<Vec3> pts = r.mesh.vertices;
    const auto samples = sample_surface(r.mesh, 3000, 7);
    pts.insert(pts.end(), samples.begin(), samples.end());
    c.outside = max_distance_outside(input, pts);
  }
  std::vector<Vec3> out_samples = sample_surface(r.mesh, 3000, 11);
  out_samples.insert(out_samples.end(), r.mesh.vertices.begin(), r.mesh.vertices.end());
  c.measured = max_distance_to(input, out_samples);
  return c;
}

BoundingMeshResult require_promise(const Mesh& input, std::size_t target, Side side,
                                   const char* name, double order_slack = 0.0) {
  BoundingMeshOptions o;
  o.side = side;
  o.target_vertices = target;
  o.order_slack = order_slack;
  const BoundingMeshResult r = bounding_mesh(input, o);
  const Check c = check_result(input, r, side);
  const double diag = diagonal(input);
  INFO(name << (side == Side::outer ? " outer" : " inner") << " (order slack " << order_slack
            << "): " << input.vertices.size() << " -> " << c.vertices << " vertices, stop "
            << r.stop_reason << ", outside " << c.outside / diag << " of diag, measured "
            << c.measured / diag << " bound " << r.distance_bound / diag);
  CHECK(c.closed_manifold);
  CHECK(c.intersections == 0);
  CHECK(c.outside <= 1e-6 * diag);
  CHECK(r.distance_bound >= 0);
  CHECK(c.measured <= r.distance_bound * (1 + 1e-9) + 1e-12 * diag);
  CHECK(r.mesh.vertices.size() < input.vertices.size());
  const double vin = enclosed_volume(input), vout = enclosed_volume(r.mesh);
  if (side == Side::outer)
    CHECK(vout >= vin * (1 - 1e-9));
  else
    CHECK(vout <= vin * (1 + 1e-9));
  return r;
}

// The generated shapes the bounding mesh is tested on, each with a target vertex count.
struct Shape {
  std::string name;
  Mesh mesh;
  std::size_t target;
};

std::vector<Shape> generated_shapes() {
  return {
      {"icosphere", icosphere(4, 1.0), 120},
      {"torus", torus(2.0, 0.5, 64, 32), 200},
      {"fine cube", box(Vec3(1, 2, 3), 16), 8},
      {"plate with holes", box_with_through_holes(), 60},
      {"thin plate", thin_plate(2.0, 1.0, 0.01, 20), 30},
      {"L", l_shape(1.0, 1.0, 6), 40},
      {"U", u_shape(1.0, 1.0, 6), 40},
      {"fork", fork_shape(1.0, 1.0, 6), 60},
      {"hollow box", hollow_box(2.0, 1.0, 8), 40},
  };
}

}  // namespace

TEST_CASE("bevel bound: x^T Q(e) x bounds the squared distance to the edge's half-planes",
          "[bounding_mesh][quadric]") {
  Random rng(3);
  const Vec3 e(0, 0, 1), p(0.3, -0.2, 0.1);
  for (int trial = 0; trial < 400; ++trial) {
    // Two half-planes from the edge line at angles th0, th1 in the cross-section, any dihedral.
    const double th0 = rng.uniform(0, 2 * M_PI), th1 = th0 + rng.uniform(0.02, 2 * M_PI - 0.02);
    const Vec3 t0(std::cos(th0), std::sin(th0), 0), t1(std::cos(th1), std::sin(th1), 0);
    // Outward normals of a consistently oriented pair: rotate the tangents by -90 and +90 degrees.
    const Vec3 n0 = e.cross(t0).normalized() * -1.0, n1 = e.cross(t1).normalized();
    const detail::Quadric q = detail::Quadric::plane(n0, n0.dot(p)) +
                              detail::Quadric::plane(n1, n1.dot(p)) +
                              detail::bevel_quadric(n0, n1, p, p + e);
    for (int s = 0; s < 50; ++s) {
      const Vec3 x = p + Vec3(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
      const double d = std::min(half_plane_distance(x, p, e, t0), half_plane_distance(x, p, e, t1));
      INFO("angle " << (th1 - th0) << " <n0,n1> " << n0.dot(n1));
      REQUIRE(q(x - Vec3::Zero()) >= d * d * (1 - 1e-9) - 1e-12);
    }
  }
}

TEST_CASE("bevel bound: the paper's alpha = <n1,n2> fails on sharp edges",
          "[bounding_mesh][quadric]") {
  // A thin blade: half-planes 10 degrees apart. A point beyond the ridge is close to both planes.
  const double phi = 5 * M_PI / 180;
  const Vec3 t0(std::cos(phi), std::sin(phi), 0), t1(std::cos(phi), -std::sin(phi), 0);
  const Vec3 n0(-std::sin(phi), std::cos(phi), 0), n1(-std::sin(phi), -std::cos(phi), 0);
  const double alpha = n0.dot(n1);
  const Vec3 s = n0 + n1;
  const Vec3 x(-1, 0, 0);
  const double paper =
      std::pow(n0.dot(x), 2) + std::pow(n1.dot(x), 2) + alpha * std::pow(s.dot(x), 2);
  CHECK(paper < 1.0);  // the true squared distance to the blade is 1
  const detail::Quadric q = detail::Quadric::plane(n0, 0) + detail::Quadric::plane(n1, 0) +
                            detail::bevel_quadric(n0, n1, Vec3::Zero(), Vec3(0, 0, 1));
  CHECK(q(x) >= 1.0 - 1e-12);
  (void)t0;
  (void)t1;
}

TEST_CASE("corner steps equal the remainder arithmetic", "[bounding_mesh]") {
  // next/prev_corner test divisibility by 3 with a multiply: check them against % at small
  // corners and up to the largest a 32-bit corner table can hold.
  using bounding_detail::next_corner;
  using bounding_detail::prev_corner;
  auto check = [](int c) {
    const int r = c % 3;
    return next_corner(c) == (r == 2 ? c - 2 : c + 1) && prev_corner(c) == (r == 0 ? c + 2 : c - 1);
  };
  bool ok = true;
  for (int c = 0; c < 3000000; ++c) ok &= check(c);
  for (int c = 2147483647 - 3000000; c < 2147483645; ++c) ok &= check(c);
  CHECK(ok);
}

TEST_CASE("a packed quadric unpacks bit for bit as the scalar expansion", "[bounding_mesh]") {
  // unpack runs two lanes at a time; the simplifier's output depends on every bit of its costs,
  // so it must round exactly as the plain expression (x-p)^T A (x-p) - 2 b'^T (x-p) + c' expanded.
  std::srand(7);
  auto uniform = [] { return 2.0 * std::rand() / RAND_MAX - 1.0; };
  bool same = true;
  for (int trial = 0; trial < 20000; ++trial) {
    detail::Quadric sum;
    for (int k = 0; k < 3; ++k)
      sum += detail::Quadric::plane(Vec3(uniform(), uniform(), uniform()).normalized(),
                                    10 * uniform(), 1 + uniform());
    const Vec3 p(100 * uniform(), 100 * uniform(), 100 * uniform());
    const double scale = 1 + 50 * (1 + uniform());
    const detail::PackedQuadric f = detail::PackedQuadric::pack(sum, p, scale);
    const detail::Quadric q = f.unpack(p, scale);
    const double a00 = f.a00, a01 = f.a01, a02 = f.a02, a11 = f.a11, a12 = f.a12, a22 = f.a22;
    const double ap0 = a00 * p.x() + a01 * p.y() + a02 * p.z();
    const double ap1 = a01 * p.x() + a11 * p.y() + a12 * p.z();
    const double ap2 = a02 * p.x() + a12 * p.y() + a22 * p.z();
    const double br0 = f.b0 * scale, br1 = f.b1 * scale, br2 = f.b2 * scale;
    const double c = double(f.c) * (scale * scale) +
                     2.0 * (br0 * p.x() + br1 * p.y() + br2 * p.z()) +
                     (ap0 * p.x() + ap1 * p.y() + ap2 * p.z());
    same &= q.a00 == a00 && q.a01 == a01 && q.a02 == a02 && q.a11 == a11 && q.a12 == a12 &&
            q.a22 == a22 && q.b0 == ap0 + br0 && q.b1 == ap1 + br1 && q.b2 == ap2 + br2 && q.c == c;
  }
  CHECK(same);
}
TEST_CASE("constrained minimiser equals the paper's exhaustive m = 0..3 search",
          "[bounding_mesh][qp]") {
  Random rng(5), guesses(6);
  int feasible = 0, infeasible = 0, constrained = 0, enumeration_worse = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    // Random PSD quadric of rank 1..3 (flat regions, cylinders), regularised as the simplifier
    // does.
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    const int rank = 1 + trial % 3;
    for (int i = 0; i < rank; ++i) {
      Vec3 n(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      A += n.normalized() * n.normalized().transpose();
    }
    // As in the simplifier: b = sum d n lies in the range of A, plus the pull towards a midpoint.
    const double mu = detail::kMidpointPull * A.trace();
    const Vec3 y0(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const Vec3 mid(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const Vec3 g = A * y0 + mu * mid;
    A.diagonal().array() += mu;
    std::vector<detail::HalfSpace> cons;
    const int k = 3 + trial % 10;
    for (int i = 0; i < k; ++i) {
      Vec3 c(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      c.normalize();
      cons.push_back({c, rng.uniform(-0.5, 0.3)});
    }
    const auto fast = detail::minimize_constrained(A, g, cons);
    const auto brute = detail::minimize_by_enumeration(A, g, cons, 1e-9);
    // A first guess of the active set (the simplifier passes a neighbouring problem's) changes
    // the path, never the optimum: here the cold run's own active set, or random constraints.
    int start[3] = {-1, -1, -1};
    for (int j = 0; j < 3; ++j)
      start[j] = trial % 2 ? fast.active[j] : int(guesses.uniform(-1, double(k)));
    const auto warm = detail::minimize_constrained(A, g, cons, start);
    REQUIRE(warm.feasible == fast.feasible);
    if (fast.feasible) {
      const double f_cold = 0.5 * fast.x.dot(A * fast.x) - g.dot(fast.x);
      const double f_warm = 0.5 * warm.x.dot(A * warm.x) - g.dot(warm.x);
      REQUIRE(std::abs(f_warm - f_cold) <= 1e-7 * std::abs(f_cold) + 1e-9);
      for (const auto& h : cons)
        REQUIRE(h.c.dot(warm.x) - h.e >= -1e-9 * (std::abs(h.e) + warm.x.norm()));
    }
    INFO("trial " << trial << " rank " << rank << " constraints " << k);
    // A feasible enumeration candidate means the minimiser must find the problem feasible; the
    // minimiser's own answer carries its certificate (it satisfies every constraint), so the
    // enumeration missing an ill-conditioned candidate is not held against it.
    if (brute.feasible) REQUIRE(fast.feasible);
    if (!fast.feasible) {
      ++infeasible;
      continue;
    }
    ++feasible;
    const Vec3 unconstrained = A.inverse() * g;
    if ((unconstrained - fast.x).norm() > 1e-9) ++constrained;
    const double f_fast = 0.5 * fast.x.dot(A * fast.x) - g.dot(fast.x);
    if (brute.feasible) {
      const double f_brute = 0.5 * brute.x.dot(A * brute.x) - g.dot(brute.x);
      // Never worse than the cheapest enumerated candidate (and equal but where the enumeration's
      // ill-conditioned subspace solves lose the optimum: counted, and must stay rare).
      REQUIRE(f_fast <= f_brute + 1e-6 * std::abs(f_brute) + 1e-9);
      if (f_fast < f_brute - 1e-7 * std::abs(f_brute) - 1e-9) ++enumeration_worse;
    }
    // The minimiser's contract: feasible to 1e-9 relative (the simplifier's clearance is 1e-8).
    for (const auto& h : cons)
      REQUIRE(h.c.dot(fast.x) - h.e >= -1e-9 * (std::abs(h.e) + fast.x.norm()));
  }
  CHECK(feasible > 500);
  CHECK(infeasible > 50);
  CHECK(constrained > 300);
  CHECK(enumeration_worse * 50 < feasible);
}

TEST_CASE("the minimiser finds a violated constraint behind a lower slack within its tolerance",
          "[bounding_mesh][qp]") {
  // Far from the origin a constraint's tolerance grows with |x|: at x0 = (1e6, 0, 0) the plane
  // x >= 1e6 + 5e-7 has the lowest slack (-5e-7) but is within its tolerance (2e-6), while the
  // short normal of 1e-3 y >= 1e-8 gives that one a tolerance of 1e-9 and a slack of -1e-8: it
  // is violated, and the minimiser must find it past the lower slack.
  const Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  const Vec3 g(1e6, 0, 0);
  const std::vector<detail::HalfSpace> cons = {{Vec3(1, 0, 0), 1e6 + 5e-7},
                                               {Vec3(0, 1e-3, 0), 1e-8}};
  const auto m = detail::minimize_constrained(G, g, cons);
  REQUIRE(m.feasible);
  // The optimum puts y on the second plane (y = 1e-5) and leaves x where it was.
  CHECK(std::abs(m.x.y() - 1e-5) <= 1e-12);
  CHECK(std::abs(m.x.x() - 1e6) <= 1e-6);
  CHECK(m.active[0] == 1);
  CHECK(m.active[1] == -1);
  CHECK(detail::satisfies_all(cons, m.x));
}

TEST_CASE("outer and inner bounding meshes of generated shapes keep the promise",
          "[bounding_mesh]") {
  for (const Shape& s : generated_shapes()) {
    require_promise(s.mesh, s.target, Side::outer, s.name.c_str());
    require_promise(s.mesh, s.target, Side::inner, s.name.c_str());
  }
}

// The relaxed order changes which edge goes next, never the checks a contraction passes: the
// promise holds just the same. (How close the result is depends on the whole sequence of
// contractions, for either order: see the bench for the numbers.)
TEST_CASE("a relaxed greedy order keeps the promise", "[bounding_mesh]") {
  struct Shape {
    const char* name;
    Mesh mesh;
    std::size_t target;
  };
  const Shape shapes[] = {
      {"icosphere", icosphere(4, 1.0), 120},    {"torus", torus(2.0, 0.5, 64, 32), 200},
      {"fine cube", box(Vec3(1, 2, 3), 16), 8}, {"thin plate", thin_plate(2.0, 1.0, 0.01, 20), 30},
      {"fork", fork_shape(1.0, 1.0, 6), 60},
  };
  for (const Shape& s : shapes)
    for (Side side : {Side::outer, Side::inner}) {
      const BoundingMeshResult relaxed = require_promise(s.mesh, s.target, side, s.name, 1.0);
      CHECK(relaxed.stop_reason == "target");
      require_promise(s.mesh, s.target, side, s.name, 4.0);
    }
}

// A sliver on the fork's flat top had a nearly horizontal computed normal, so the flip test let a
// contraction swell it into a flap facing down: 4.4% of the diagonal from the input at slack 4
// (strict: 0.0006%). Measured by sampling the result, independently of the reported bound.
TEST_CASE("a relaxed order does not fold a sliver into a flap", "[bounding_mesh]") {
  const Mesh fork = fork_shape(1.0, 1.0, 6);
  BoundingMeshOptions o;
  o.target_vertices = 60;
  o.order_slack = 4.0;
  const BoundingMeshResult r = bounding_mesh(fork, o);
  const Check c = check_result(fork, r, Side::outer);
  CHECK(c.outside <= 1e-6 * diagonal(fork));
  CHECK(c.measured <= 1e-4 * diagonal(fork));
}

TEST_CASE("a relaxed order still stops before a cost above epsilon^2", "[bounding_mesh]") {
  const Mesh m = icosphere(4, 1.0);
  BoundingMeshOptions o;
  o.epsilon = 0.01;
  o.order_slack = 4.0;
  const auto r = bounding_mesh(m, o);
  CHECK(r.stop_reason == "epsilon");
  CHECK(r.max_cost_distance <= 0.01);
  CHECK(r.mesh.vertices.size() < m.vertices.size());
  o.order_slack = -1.0;
  CHECK_THROWS_WITH(bounding_mesh(m, o), Catch::Contains("order_slack"));
  o.order_slack = std::nan("");
  CHECK_THROWS_WITH(bounding_mesh(m, o), Catch::Contains("order_slack"));
}

TEST_CASE("far from the origin the promise still holds", "[bounding_mesh]") {
  const Mesh m = translated(torus(0.2, 0.05, 48, 24), Vec3(1000.0, -2000.0, 500.0));
  require_promise(m, 100, Side::outer, "far torus");
  require_promise(m, 100, Side::inner, "far torus");
}

TEST_CASE("a fine flat-faced cube reduces to nearly its corners, exactly in place",
          "[bounding_mesh]") {
  const Mesh cube = box(Vec3(1, 1, 1), 12);
  BoundingMeshOptions o;
  o.target_vertices = 8;
  const auto r = bounding_mesh(cube, o);
  // 8 is the ideal; a few vertices on edges remain where every contraction would flip a triangle.
  CHECK(r.mesh.vertices.size() <= 16);
  // Ideally 0; the remaining edge vertices sit within 0.05% of the diagonal of the faces.
  CHECK(r.distance_bound <= 5e-4 * std::sqrt(3.0));
  CHECK(enclosed_volume(r.mesh) == Approx(1.0).epsilon(1e-6));
}

TEST_CASE("epsilon stops before the quadric cost exceeds epsilon^2", "[bounding_mesh]") {
  const Mesh m = icosphere(4, 1.0);
  BoundingMeshOptions o;
  o.epsilon = 0.01;
  const auto r = bounding_mesh(m, o);
  CHECK(r.stop_reason == "epsilon");
  CHECK(r.max_cost_distance <= 0.01);
  CHECK(r.mesh.vertices.size() < m.vertices.size());
  CHECK(r.mesh.vertices.size() > 12);
  BoundingMeshOptions loose = o;
  loose.epsilon = 0.05;
  CHECK(bounding_mesh(m, loose).mesh.vertices.size() < r.mesh.vertices.size());
}

TEST_CASE("classic metric also keeps the promise", "[bounding_mesh]") {
  const Mesh m = torus(2.0, 0.5, 48, 24);
  BoundingMeshOptions o;
  o.metric = Metric::classic;
  o.target_vertices = 150;
  const auto r = bounding_mesh(m, o);
  const Check c = check_result(m, r, Side::outer);
  CHECK(c.closed_manifold);
  CHECK(c.intersections == 0);
  CHECK(c.outside <= 1e-6 * diagonal(m));
}

TEST_CASE("the same input gives the same output", "[bounding_mesh]") {
  const Mesh m = torus(2.0, 0.7, 40, 20);
  BoundingMeshOptions o;
  o.target_ratio = 0.2;
  const auto a = bounding_mesh(m, o), b = bounding_mesh(m, o);
  REQUIRE(a.mesh.vertices.size() == b.mesh.vertices.size());
  REQUIRE(a.mesh.triangles == b.mesh.triangles);
  for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
    REQUIRE(a.mesh.vertices[i] == b.mesh.vertices[i]);
}

TEST_CASE("rounding to float32 keeps containment", "[bounding_mesh]") {
  const Mesh m = translated(icosphere(3, 0.37), Vec3(123.456, 7.89, -42.0));
  BoundingMeshOptions o;
  o.target_vertices = 60;
  o.float_vertices = true;
  auto r = bounding_mesh(m, o);
  const double moved = round_to_float(r.mesh, Side::outer);
  for (const Vec3& v : r.mesh.vertices) REQUIRE(double(float(v.x())) == v.x());
  CHECK(moved < 1e-4);
  std::vector<Vec3> pts = m.vertices;
  CHECK(max_distance_outside(r.mesh, pts) == 0.0);
}

TEST_CASE("the triangle grid keeps triangles over millions of cells in one list",
          "[bounding_mesh]") {
  // Such a box has about 8e18 cells of 1e-3: one insert of the old grid ran for ever.
  detail::TriangleGrid grid;
  grid.reset(1e-3, 16);
  const Vec3 huge_lo(-1e3, -1e3, -1e3), huge_hi(1e3, 1e3, 1e3);
  grid.insert(0, huge_lo, huge_hi);
  grid.insert(1, Vec3(0.5, 0.5, 0.5), Vec3(0.5005, 0.5005, 0.5005));
  auto found = [&](const Vec3& lo, const Vec3& hi) {
    std::vector<int> ts;
    grid.query(lo, hi, [&](int t) { ts.push_back(t); });
    std::sort(ts.begin(), ts.end());
    ts.erase(std::unique(ts.begin(), ts.end()), ts.end());
    return ts;
  };
  CHECK(found(Vec3(0.5, 0.5, 0.5), Vec3(0.5001, 0.5001, 0.5001)) == std::vector<int>{0, 1});
  CHECK(found(Vec3(7, 7, 7), Vec3(7.0001, 7.0001, 7.0001)) == std::vector<int>{0});
  CHECK(found(huge_lo, huge_hi) == std::vector<int>{0, 1});  // a huge query box, too
  grid.remove(0, huge_lo, huge_hi);
  CHECK(found(huge_lo, huge_hi) == std::vector<int>{1});
  CHECK(found(Vec3(7, 7, 7), Vec3(7.0001, 7.0001, 7.0001)).empty());
}

TEST_CASE("the triangle grid finds every listed triangle whose box meets a query",
          "[bounding_mesh]") {
  // Random boxes inserted, removed and moved in a grid reset small, so that its table grows
  // (and rehashes) many times; every query is checked against a brute-force scan of the boxes:
  // each live triangle whose box meets the query box must be reported, no removed one may be.
  detail::TriangleGrid grid;
  grid.reset(0.05, 16);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> at(-1.0, 1.0), size(0.0, 0.08);
  auto random_box = [&](Vec3& lo, Vec3& hi) {
    lo = Vec3(at(rng), at(rng), at(rng));
    hi = lo + Vec3(size(rng), size(rng), size(rng));
  };
  const int n = 4000;
  std::vector<Vec3> lo(n), hi(n);
  std::vector<char> live(n, 1);
  for (int t = 0; t < n; ++t) {
    random_box(lo[t], hi[t]);
    grid.insert(t, lo[t], hi[t]);
  }
  std::uniform_int_distribution<int> pick(0, n - 1);
  for (int i = 0; i < 1500; ++i) {
    const int t = pick(rng);
    if (!live[t]) continue;
    grid.remove(t, lo[t], hi[t]);
    if (i % 3 == 0) {
      live[t] = 0;
    } else {  // moved: removed with its old box, inserted with a new one
      random_box(lo[t], hi[t]);
      grid.insert(t, lo[t], hi[t]);
    }
  }
  std::size_t found = 0;
  for (int q = 0; q < 300; ++q) {
    Vec3 qlo, qhi;
    random_box(qlo, qhi);
    if (q % 50 == 0) qlo -= Vec3::Constant(10.0), qhi += Vec3::Constant(10.0);  // over every cell
    std::vector<char> reported(n, 0);
    grid.query(qlo, qhi, [&](int t) { reported[t] = 1; });
    for (int t = 0; t < n; ++t) {
      const bool meets =
          (lo[t].array() <= qhi.array()).all() && (hi[t].array() >= qlo.array()).all();
      if (!live[t]) REQUIRE(!reported[t]);
      if (live[t] && meets) REQUIRE(reported[t]);
      found += live[t] && meets;
    }
  }
  CHECK(found > 1000);  // the queries met many boxes

  // same_cells (packed with SSE2) against the cells' coordinates computed one by one: boxes near
  // cell borders, far beyond the clamped range and with a NaN.
  auto cell_of = [](double v) {
    const double c = std::max(-1048575.0, std::min(1048575.0, v));
    return std::floor(c);
  };
  const double inv = 1.0 / 0.05;
  const double specials[] = {0.0, -0.0, 0.05, -0.05, 1e5, -1e5, 1e9, -1e9, std::nan("")};
  std::uniform_int_distribution<int> special(0, 8), coin(0, 3);
  std::size_t same = 0;
  for (int i = 0; i < 20000; ++i) {
    // The second box a jitter of the first (mostly within a cell), now and then a special value.
    Vec3 b[4];
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 3; ++j) {
        b[k][j] = coin(rng) == 0 ? specials[special(rng)] : 0.05 * std::round(at(rng) * 4.0);
        b[k + 2][j] = coin(rng) == 0 ? specials[special(rng)] : b[k][j] + 1e-3 * at(rng);
      }
    bool expected = true;
    for (int j = 0; j < 3; ++j)
      expected &= cell_of(b[0][j] * inv) == cell_of(b[2][j] * inv) &&
                  cell_of(b[1][j] * inv) == cell_of(b[3][j] * inv);
    REQUIRE(grid.same_cells(b[0], b[1], b[2], b[3]) == expected);
    same += expected;
  }
  CHECK(same > 100);
}

TEST_CASE("the packed box test agrees with the six scalar comparisons", "[bounding_mesh]") {
  // Closed boxes: touching counts as meeting; signed zeros are equal; a NaN compares false, so it
  // never separates (as in the scalar test the self-intersection check used before).
  auto scalar = [](const Vec3& alo, const Vec3& ahi, const Vec3& blo, const Vec3& bhi) {
    bool apart = false;
    for (int i = 0; i < 3; ++i) apart |= (blo[i] > ahi[i]) | (bhi[i] < alo[i]);
    return !apart;
  };
  const double values[] = {-1.0, -0.0, 0.0, 0.5, 1.0, std::numeric_limits<double>::quiet_NaN()};
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(0, 5);
  std::size_t met = 0, missed = 0;
  for (int n = 0; n < 200000; ++n) {
    Vec3 v[4];
    for (Vec3& p : v)
      for (int i = 0; i < 3; ++i) p[i] = values[pick(rng)];
    const detail::BoxQuery query(v[0], v[1]);
    double stored[6];
    detail::BoxQuery::store(v[2], v[3], stored);
    const bool expected = scalar(v[0], v[1], v[2], v[3]);
    REQUIRE(query.meets(stored) == expected);
    (expected ? met : missed) += 1;
  }
  CHECK(met > 1000);  // both answers were exercised
  CHECK(missed > 1000);
}

TEST_CASE("a small fine box squeezed to a tetrahedron on float32 points keeps the promise",
          "[bounding_mesh]") {
  // Its last contraction points lie ~1e5 box sizes out (the triangle grid case above).
  const Mesh m = translated(box(Vec3(0.3, 0.2, 0.1), 4), Vec3(0.0, 1.5, 0.0));
  BoundingMeshOptions o;
  o.target_vertices = 4;
  o.float_vertices = true;
  o.certify_distance = false;
  const auto r = bounding_mesh(m, o);
  CHECK(r.mesh.vertices.size() == 4);
  std::vector<Vec3> pts = m.vertices;
  CHECK(max_distance_outside(r.mesh, pts) == 0.0);
}

TEST_CASE("broken input is refused with a clear error", "[bounding_mesh]") {
  BoundingMeshOptions o;
  o.target_vertices = 10;
  Mesh open = icosphere(2, 1.0);
  open.triangles.pop_back();
  CHECK_THROWS_WITH(bounding_mesh(open, o), Catch::Contains("boundary edges"));
  Mesh empty;
  CHECK_THROWS_AS(bounding_mesh(empty, o), Error);
  Mesh nan = icosphere(2, 1.0);
  nan.vertices[3].x() = std::nan("");
  CHECK_THROWS_WITH(bounding_mesh(nan, o), Catch::Contains("non-finite"));
  Mesh doubled = merged(icosphere(1, 1.0), icosphere(1, 1.0));
  doubled.triangles.push_back(doubled.triangles[0]);
  CHECK_THROWS_AS(bounding_mesh(doubled, o), Error);
}

// The corner table pairs each edge's two corners by sorting them (bounding_mesh_build.cpp); a
// pairing that lost or merged corners would count other edges than these.
TEST_CASE("broken edges and fans are counted exactly", "[bounding_mesh]") {
  BoundingMeshOptions o;
  o.target_vertices = 10;
  Mesh flipped = icosphere(2, 1.0);
  std::swap(flipped.triangles[7][0], flipped.triangles[7][1]);
  CHECK_THROWS_WITH(bounding_mesh(flipped, o),
                    Catch::Contains("0 boundary edges, 0 non-manifold edges, 3 misoriented edges"));
  Mesh fin = icosphere(2, 1.0);
  fin.triangles.push_back(fin.triangles[5]);
  CHECK_THROWS_WITH(bounding_mesh(fin, o),
                    Catch::Contains("0 boundary edges, 3 non-manifold edges, 0 misoriented edges"));
  // Two closed spheres sharing one vertex: every edge pairs up, the vertex's fan is two discs.
  const Mesh a = icosphere(1, 1.0);
  Mesh pinched = merged(a, translated(icosphere(1, 1.0), Vec3(3.0, 0.0, 0.0)));
  const int shared = int(a.vertices.size());
  for (Triangle& t : pinched.triangles)
    for (int& v : t)
      if (v == shared) v = 0;
  CHECK_THROWS_WITH(bounding_mesh(pinched, o), Catch::Contains("joins several surface sheets"));
}

TEST_CASE("bunny: outer and inner bounding meshes keep the promise", "[bounding_mesh][data]") {
  const std::string path = shared_path("meshes/bunny/bunny.obj");
  if (path.empty()) return;
  const Mesh bunny = load_mesh(path);
  require_promise(bunny, 400, Side::outer, "bunny");
  require_promise(bunny, 400, Side::inner, "bunny");
  require_promise(bunny, 400, Side::outer, "bunny", 4.0);
  require_promise(bunny, 400, Side::inner, "bunny", 4.0);
}

// Scaling the subset bounds too let the relaxed order contract edges up to five times dearer
// than the cheapest: the bunny's inner side came out at 1.66% of the diagonal at 400 vertices
// (strict 1.29%) and 0.65% at 1,000 (0.44%). Measured by sampling, independently of the bound.
TEST_CASE("a relaxed order keeps the bunny's inner side near the strict order's distance",
          "[bounding_mesh][data]") {
  const std::string path = shared_path("meshes/bunny/bunny.obj");
  if (path.empty()) return;
  const Mesh bunny = load_mesh(path);
  for (std::size_t target : {400u, 1000u}) {
    double measured[2];
    for (int relaxed = 0; relaxed < 2; ++relaxed) {
      BoundingMeshOptions o;
      o.side = Side::inner;
      o.target_vertices = target;
      o.order_slack = relaxed ? 4.0 : 0.0;
      o.certify_distance = false;
      measured[relaxed] = check_result(bunny, bounding_mesh(bunny, o), Side::inner).measured;
    }
    INFO(target << " vertices: sampled distance strict " << measured[0] / diagonal(bunny)
                << ", relaxed " << measured[1] / diagonal(bunny) << " of the diagonal");
    CHECK(measured[1] <= 1.1 * measured[0]);
  }
}

TEST_CASE("bumpy sphere 41k -> 1000 keeps the promise", "[bounding_mesh][data]") {
  const std::string path = shared_path("meshes/bumpy/bumpy_s6.off");
  if (path.empty()) return;
  const Mesh bumpy = load_mesh(path);
  require_promise(bumpy, 1000, Side::outer, "bumpy_s6");
  require_promise(bumpy, 1000, Side::outer, "bumpy_s6", 4.0);
}

TEST_CASE("safehull mesh: clear errors, no output file", "[bounding_mesh][cli]") {
  const char* bin = std::getenv("SAFEHULL_BINARY");
  const std::string binary = bin && *bin ? bin : SAFEHULL_BINARY;
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "safehull_test_cli_mesh";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto run = [&](const std::string& args) {
    const std::string cmd =
        binary + " mesh " + args + " 2>" + (dir / "err.txt").string() + " >/dev/null";
    const int status = std::system(cmd.c_str());
    std::ifstream in(dir / "err.txt");
    std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return std::make_pair(status, err);
  };
  {
    auto [status, err] =
        run((dir / "missing.obj").string() + " " + (dir / "out.obj").string() + " --vertices 10");
    CHECK(status != 0);
    CHECK(err.find("missing.obj") != std::string::npos);
    CHECK(!fs::exists(dir / "out.obj"));
  }
  {
    std::ofstream(dir / "lines.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n";
    auto [status, err] =
        run((dir / "lines.obj").string() + " " + (dir / "out.obj").string() + " --vertices 3");
    CHECK(status != 0);
    CHECK(err.find("lines.obj") != std::string::npos);
    CHECK(!fs::exists(dir / "out.obj"));
  }
  {
    const Mesh sphere = icosphere(2, 1.0);
    save_mesh((dir / "sphere.obj").string(), sphere);
    auto [status, err] =
        run((dir / "sphere.obj").string() + " " + (dir / "out.stl").string() + " --vertices 30");
    CHECK(status == 0);
    REQUIRE(fs::exists(dir / "out.stl"));
    const Mesh back = load_mesh((dir / "out.stl").string());
    CHECK(max_distance_outside(back, sphere.vertices) == 0.0);
  }
  fs::remove_all(dir);
}

// The certified distance (percent of the diagonal) and the exact solves per contraction of the
// generated shapes, the bunny (at 400 and 1,000 vertices) and the bumpy spheres, strict and
// relaxed: the numbers behind the choice of a default order.
TEST_CASE("bounding mesh: table of distances by order", "[.report]") {
  std::vector<Shape> shapes = generated_shapes();
  const std::pair<const char*, std::size_t> meshes[] = {{"bunny/bunny.obj", 400},
                                                        {"bunny/bunny.obj", 1000},
                                                        {"bumpy/bumpy_s6.off", 1000},
                                                        {"bumpy/bumpy_s7.off", 1000}};
  for (const auto& [name, target] : meshes) {
    const std::string path = shared_path(std::string("meshes/") + name);
    if (!path.empty()) shapes.push_back({name, load_mesh(path), target});
  }
  std::printf("%-20s %-5s %5s %8s %12s %8s\n", "shape", "side", "slack", "vertices", "distance %",
              "solves");
  for (const Shape& s : shapes)
    for (Side side : {Side::outer, Side::inner})
      for (double slack : {0.0, 1.0, 4.0}) {
        BoundingMeshOptions o;
        o.side = side;
        o.target_vertices = s.target;
        o.order_slack = slack;
        const BoundingMeshResult r = bounding_mesh(s.mesh, o);
        std::printf("%-20s %-5s %5.1f %8zu %12.6g %8.3f\n", s.name.c_str(),
                    side == Side::outer ? "outer" : "inner", slack, r.mesh.vertices.size(),
                    100.0 * r.distance_bound / diagonal(s.mesh),
                    double(r.evaluations) / double(std::max<std::size_t>(r.contractions, 1)));
      }
}
