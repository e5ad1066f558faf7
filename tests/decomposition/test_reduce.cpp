// Conservative hull reduction (decomposition/src/reduce.cpp): the reduced polytope contains the
// hull it started from, respects the vertex cap, and stays close to the solid.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "checkers.hpp"
#include "decompose_internal.hpp"
#include "hull3d.hpp"
#include "hull_file.hpp"
#include "lp3.hpp"
#include "safehull/decompose.hpp"
#include "shapes.hpp"
#include "solid.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

ConvexHull as_hull(const detail::Polytope& p) {
  ConvexHull h;
  h.mesh.vertices = p.vertices;
  h.mesh.triangles = p.faces;
  return h;
}

// The hull of `points` as a polytope (points on it are vertices).
detail::Polytope hull_of(const std::vector<Vec3>& points) {
  const detail::Hull3 h = detail::convex_hull(points, detail::hull_epsilon(points));
  REQUIRE(h.dimension == 3);
  detail::Polytope p;
  std::vector<int> remap(points.size(), -1);
  for (int i : h.vertices) {
    remap[i] = static_cast<int>(p.vertices.size());
    p.vertices.push_back(points[i]);
  }
  for (const Triangle& t : h.faces) p.faces.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
  return p;
}

}  // namespace

TEST_CASE("lp_minimise: the optimum of every vertex of the constraints, as brute force finds it",
          "[decomposition]") {
  // Stars of outward planes as the hull reduction poses them: n_i.v >= d_i for planes tangent
  // to a sphere around a cap, objective a positive combination of the normals (so bounded).
  // Brute force: every feasible intersection of three planes, the least objective wins.
  std::uint64_t state = 0x9e3779b97f4a7c15ull;
  auto uniform = [&]() {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 200; ++trial) {
    const int m = 4 + trial % 17;
    std::vector<detail::LpHalfSpace> cons;
    Vec3 c = Vec3::Zero();
    for (int i = 0; i < m; ++i) {
      const double theta = 0.9 * uniform(), phi = 2.0 * M_PI * uniform();
      const Vec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                   std::cos(theta));
      cons.push_back({n, 1.0 + 0.2 * uniform()});
      c += (0.1 + uniform()) * n;
    }
    Vec3 v;
    REQUIRE(detail::lp_minimise(cons, c, Vec3(0.0, 0.0, 1.0), 2.0, 1e-12, v));
    // A guess of the optimum only makes the solve faster: the same point to the last bit,
    // whether the guess is right, near or far; also with a copy of a plane up to rounding
    // (coplanar faces), where the solve may fail, and then fails with a guess too.
    std::vector<detail::LpHalfSpace> copied = cons;
    copied.push_back({(cons[trial % m].n + Vec3(1e-16, 0.0, 0.0)).normalized(), cons[trial % m].d});
    for (const auto* set : {&cons, &copied}) {
      Vec3 plain;
      const bool solved = detail::lp_minimise(*set, c, Vec3(0.0, 0.0, 1.0), 2.0, 1e-12, plain);
      for (const Vec3& guess : {v, Vec3(v + Vec3(1e-3, -2e-3, 5e-4)), Vec3(3.0, -1.0, 2.0)}) {
        Vec3 w;
        CHECK(detail::lp_minimise(*set, c, Vec3(0.0, 0.0, 1.0), 2.0, 1e-12, w, &guess) == solved);
        if (solved) CHECK((w.array() == plain.array()).all());
      }
    }
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i)
      for (int j = i + 1; j < m; ++j)
        for (int k = j + 1; k < m; ++k) {
          Eigen::Matrix3d M;
          M.row(0) = cons[i].n, M.row(1) = cons[j].n, M.row(2) = cons[k].n;
          if (std::abs(M.determinant()) < 1e-9) continue;
          const Vec3 x = M.inverse() * Vec3(cons[i].d, cons[j].d, cons[k].d);
          bool feasible = true;
          for (const detail::LpHalfSpace& h : cons) feasible = feasible && h.n.dot(x) >= h.d - 1e-9;
          if (feasible) best = std::min(best, c.dot(x));
        }
    INFO("trial " << trial << ", " << m << " constraints");
    for (const detail::LpHalfSpace& h : cons) CHECK(h.n.dot(v) >= h.d - 1e-9);
    CHECK(c.dot(v) == Approx(best).epsilon(1e-9).margin(1e-9));
  }
}

TEST_CASE("reduce: the reduced hull contains the hull it started from", "[decomposition]") {
  // Random clouds, a sphere cap with its centre, and a flat slab: under the cap, every vertex
  // of the starting hull is inside the result (up to the rounding grow_to_contain repairs).
  std::vector<std::vector<Vec3>> clouds;
  std::uint64_t state = 88172645463325252ull;
  auto uniform = [&]() {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int c = 0; c < 6; ++c) {
    std::vector<Vec3> cloud;
    for (int i = 0; i < 200; ++i)
      cloud.emplace_back(uniform() - 0.5, 2.0 * uniform() - 1.0, 0.3 * (uniform() - 0.5));
    clouds.push_back(cloud);
  }
  const Mesh sphere = icosphere(4);
  std::vector<Vec3> cap = {Vec3::Zero()};
  for (const Vec3& v : sphere.vertices)
    if (v.z() > 0.85) cap.push_back(v);
  clouds.push_back(cap);
  const detail::OutsideBound outside(sphere);
  for (std::size_t k = 0; k < clouds.size(); ++k)
    for (std::size_t cap_size : {4, 8, 16, 32}) {
      INFO("cloud " << k << ", cap " << cap_size);
      const detail::Polytope start = hull_of(clouds[k]);
      for (const detail::OutsideBound* bound : {static_cast<const detail::OutsideBound*>(nullptr),
                                                k + 1 == clouds.size() ? &outside : nullptr}) {
        const detail::Polytope r = detail::reduce_vertices(start, cap_size, bound);
        CHECK(r.vertices.size() <= cap_size);
        // Independent containment test: planes built from the faces' own vertices.
        const Mesh reduced = as_hull(r).mesh;
        std::size_t out = 0;
        for (const Vec3& p : start.vertices) out += in_hull(reduced, p, 1e-9) ? 0 : 1;
        CHECK(out == 0);
        for (const Vec3& p : r.vertices) CHECK(in_hull(reduced, p, 1e-9));  // convex
      }
    }
}

TEST_CASE("reduce: a sphere cap over the centre is fitted closely", "[decomposition]") {
  // A cap of the unit sphere (z > 0.85, about 1/13 of it) and the centre: a 16-vertex polytope
  // containing them must leave the sphere. The collapses alone leave it by 0.050 (measured),
  // tightened by 0.036. The bound is certified against the sphere mesh, independently of the
  // reduction's own probes.
  const Mesh sphere = icosphere(4);
  std::vector<Vec3> cap = {Vec3::Zero()};
  for (const Vec3& v : sphere.vertices)
    if (v.z() > 0.85) cap.push_back(v);
  const detail::Polytope start = hull_of(cap);
  const detail::OutsideBound outside(sphere);
  const detail::Polytope r = detail::reduce_vertices(start, 16, &outside);
  REQUIRE(r.vertices.size() <= 16);
  const double bulge = certified_bulge({as_hull(r)}, sphere);
  std::printf("sphere cap: %zu -> %zu vertices, certified bulge %.4f (radius 1)\n",
              start.vertices.size(), r.vertices.size(), bulge);
  CHECK(bulge < 0.042);
}

TEST_CASE("reduce: a hull that sets the worst bulge is also reduced one collapse at a time",
          "[decomposition]") {
  // A cap of the icosphere (z > 0.6, 133 vertices) reduced to 16: batched rounds alone leave the
  // solid by 0.104 of the radius (measured as below), collapsing one at a time near the cap by
  // 0.092. Given a decomposition's worst bulge so far, the second run is only made for a hull
  // that reaches it: at infinity it is never made, at 0.001 it is. The bulge is measured
  // independently: the solid is convex, so the distance outside it is a convex function, whose
  // largest value on a polytope is at a vertex (winding number, then the distance to the nearest
  // triangle).
  const Mesh sphere = icosphere(3);
  std::vector<Vec3> cap;
  for (const Vec3& v : sphere.vertices)
    if (v.z() > 0.6) cap.push_back(v);
  const detail::Polytope start = hull_of(cap);
  const detail::OutsideBound outside(sphere);
  double never = std::numeric_limits<double>::infinity(), worst = 1e-3;
  const detail::Polytope batched = detail::reduce_vertices(start, 16, &outside, &never);
  const detail::Polytope both = detail::reduce_vertices(start, 16, &outside, &worst);
  const auto bulge = [&](const detail::Polytope& p) {
    double most = 0.0;
    for (const Vec3& v : p.vertices) {
      if (winding_number(sphere, v) > 0.5) continue;
      double d = std::numeric_limits<double>::infinity();
      for (const Triangle& t : sphere.triangles)
        d = std::min(d, point_triangle_distance(v, sphere.vertices[t[0]], sphere.vertices[t[1]],
                                                sphere.vertices[t[2]]));
      most = std::max(most, d);
    }
    return most;
  };
  for (const detail::Polytope* r : {&batched, &both}) {
    REQUIRE(r->vertices.size() <= 16);
    const Mesh reduced = as_hull(*r).mesh;
    std::size_t out = 0;
    for (const Vec3& p : start.vertices) out += in_hull(reduced, p, 1e-9) ? 0 : 1;
    CHECK(out == 0);
  }
  const double b = bulge(batched), s = bulge(both);
  std::printf("icosphere cap: %zu -> 16 vertices, bulge batched %.4f, with one at a time %.4f\n",
              start.vertices.size(), b, s);
  CHECK(s < 0.1);
  CHECK(s < 0.95 * b);
  // `worst` is raised to the hull's probed bulge, which includes its vertices.
  CHECK(worst == Approx(s).epsilon(1e-6));
  CHECK(never == std::numeric_limits<double>::infinity());
}

TEST_CASE("reduce: per-cluster bulge before and after reduction", "[.diag]") {
  for (const auto& [name, mesh] :
       {std::pair<const char*, Mesh>{"torus 10k", torus(1.0, 0.3, 160, 32)},
        {"icosphere 10k", icosphere(5)},
        {"icosphere", icosphere(3)},
        {"torus", torus(1.0, 0.3, 48, 16)}}) {
    if (std::getenv("RED_DIAG") && std::string(std::getenv("RED_DIAG")) != name) continue;
    const double D = diagonal(mesh);
    detail::SegmentOptions so;
    so.max_clusters = 16;
    so.max_hull_vertices = 16;
    so.concavity = 0.02 * D;
    so.aspect_weight = 1e-4;
    so.virtual_distance = so.concavity;
    const auto clusters = detail::segment(mesh, so);
    const detail::OutsideBound outside(mesh);
    double worst_full = 0, worst_red = 0;
    for (const auto& cl : clusters) {
      std::vector<Vec3> pts;
      for (int t : cl)
        for (int v : mesh.triangles[t]) pts.push_back(mesh.vertices[v]);
      Vec3 apex;
      const bool has = detail::inner_apex(mesh, cl, outside, apex);
      if (has) pts.push_back(apex);
      const detail::Polytope full = detail::solid_hull(pts, 1e-6 * D);
      const detail::Polytope red = detail::reduce_vertices(full, 16, &outside);
      const double bf = certified_bulge({as_hull(full)}, mesh) / D;
      const double br = certified_bulge({as_hull(red)}, mesh) / D;
      worst_full = std::max(worst_full, bf), worst_red = std::max(worst_red, br);
      std::printf("%s: %zu tris, apex %d, %zu -> %zu vertices, bulge %.3f%% -> %.3f%%\n", name,
                  cl.size(), has, full.vertices.size(), red.vertices.size(), 100 * bf, 100 * br);
    }
    std::printf("%s: worst %.3f%% -> %.3f%%\n", name, 100 * worst_full, 100 * worst_red);
  }
}

TEST_CASE("reduce: one decomposition of the 10k torus, for profiling", "[.profile]") {
  const Mesh m = torus(1.0, 0.3, 160, 32);
  DecomposeOptions o;
  o.max_hulls = 16;
  o.max_hull_vertices = 16;
  const DecomposeResult r = decompose(m, o);
  std::printf("%zu hulls, %.3f s\n", r.hulls.size(), r.seconds);
}
