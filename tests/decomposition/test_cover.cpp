// The exact interior coverage search (decomposition/src/cover.cpp): it must find every part of
// the solid outside the hulls, and nothing else.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "checkers.hpp"
#include "decompose_internal.hpp"
#include "hull3d.hpp"
#include "shapes.hpp"
#include "solid.hpp"

using namespace safehull;
using namespace safehull::test;
using detail::Plane;

namespace {

struct Hulls {
  std::vector<detail::Polytope> hulls;
  std::vector<std::vector<Plane>> planes;
  std::vector<Box> boxes;
  void add(const std::vector<Vec3>& points) {
    const detail::Hull3 h = detail::convex_hull(points, detail::hull_epsilon(points));
    REQUIRE(h.dimension == 3);
    planes.push_back(detail::face_planes(points, h.faces));
    hulls.push_back({points, h.faces});
    Box b;
    b.min = b.max = points[0];
    for (const Vec3& p : points) b.min = b.min.cwiseMin(p), b.max = b.max.cwiseMax(p);
    boxes.push_back(b);
  }
  bool contains(const Vec3& p, double tol) const {
    for (const auto& pl : planes)
      if (detail::plane_excess(pl, p) <= tol) return true;
    return false;
  }
};

std::vector<Vec3> box_corners(const Vec3& lo, const Vec3& hi) {
  std::vector<Vec3> c;
  for (int q = 0; q < 8; ++q)
    c.emplace_back(q & 1 ? hi.x() : lo.x(), q & 2 ? hi.y() : lo.y(), q & 4 ? hi.z() : lo.z());
  return c;
}

}  // namespace

TEST_CASE("VerticalRays: winding numbers and vertical gaps against independent checkers",
          "[decomposition]") {
  // Both orientations: a flipped mesh has footprints of the other sign, the branch of the
  // crossing test that negates its edge functions.
  for (bool flip : {false, true})
    for (const Mesh& shape : {torus(1.0, 0.3, 40, 16), icosphere(3)}) {
      Mesh m = shape;
      if (flip)
        for (Triangle& t : m.triangles) std::swap(t[1], t[2]);
      const detail::VerticalRays rays(m);
      Random random(11);
      for (int i = 0; i < 400; ++i) {
        const Vec3 p = random.in_box(Vec3::Constant(-1.4), Vec3::Constant(1.4));
        const int expected = static_cast<int>(std::lround(winding_number(m, p)));
        INFO("flip " << flip << ", point " << i);
        CHECK(rays.winding(p) == expected);
        double gap = 0.0;
        CHECK(rays.winding(p, gap, 0.0) == expected);
        CHECK(gap == rays.vertical_gap(p));
        // A crossing is a point of the surface, so no nearer than the surface.
        if (std::isfinite(gap)) CHECK(gap >= max_distance_to(m, {p}) - 1e-12);
      }
    }
}

TEST_CASE("uncovered_pieces: six face slabs leave exactly the inner cube", "[decomposition]") {
  const Mesh cube = box(Vec3(2, 2, 2), 3);  // the solid [-1, 1]^3
  Hulls hulls;
  for (int a = 0; a < 3; ++a)
    for (double side : {-1.0, 1.0}) {
      Vec3 lo = Vec3::Constant(-1.0), hi = Vec3::Constant(1.0);
      (side < 0 ? hi : lo)[a] = side * 0.8;
      hulls.add(box_corners(lo, hi));
    }
  const detail::VerticalRays rays(cube);
  for (int resolution : {1, 5, 16}) {
    const auto pieces = detail::uncovered_pieces(hulls.hulls, hulls.planes, hulls.boxes, cube, rays,
                                                 resolution, 1e-12, 1e-9);
    // Slabs and cells are axis-aligned, so every piece is a box: its volume is its box's.
    double volume = 0.0;
    for (const auto& piece : pieces) {
      Vec3 lo = piece[0], hi = piece[0];
      for (const Vec3& v : piece) {
        CHECK(v.cwiseAbs().maxCoeff() <= 0.8 + 1e-9);
        lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
      }
      volume += (hi - lo).prod();
    }
    CHECK(volume == Approx(std::pow(1.6, 3)).epsilon(1e-9));
  }
  // Covered by one more hull, nothing is left.
  hulls.add(box_corners(Vec3::Constant(-0.85), Vec3::Constant(0.85)));
  CHECK(detail::uncovered_pieces(hulls.hulls, hulls.planes, hulls.boxes, cube, rays, 7, 1e-12, 1e-9)
            .empty());
}

// The hull of each octant's surface patch of `sphere`: their union misses a region about the
// centre.
static Hulls octant_caps(const Mesh& sphere) {
  Hulls hulls;
  for (int o = 0; o < 8; ++o) {
    std::vector<Vec3> pts;
    for (const Triangle& t : sphere.triangles) {
      const Vec3 c = (sphere.vertices[t[0]] + sphere.vertices[t[1]] + sphere.vertices[t[2]]) / 3;
      if ((c.x() > 0) == bool(o & 1) && (c.y() > 0) == bool(o & 2) && (c.z() > 0) == bool(o & 4))
        for (int k : t) pts.push_back(sphere.vertices[k]);
    }
    hulls.add(pts);
  }
  return hulls;
}

TEST_CASE("uncovered_pieces: a sphere cut into octant caps", "[decomposition]") {
  const Mesh sphere = icosphere(3);
  // The hull of each octant's surface patch: their union misses a region about the centre.
  Hulls hulls = octant_caps(sphere);
  const detail::VerticalRays rays(sphere);
  const auto pieces = detail::uncovered_pieces(hulls.hulls, hulls.planes, hulls.boxes, sphere, rays,
                                               6, 1e-12, 1e-9);
  REQUIRE(!pieces.empty());
  Hulls voids;
  for (const auto& piece : pieces) {
    voids.add(piece);
    // Each piece lies inside the sphere and its middle in no hull.
    Vec3 mid = Vec3::Zero();
    for (const Vec3& v : piece) {
      CHECK(v.norm() <= 1.0 + 1e-9);
      mid += v;
    }
    mid /= static_cast<double>(piece.size());
    CHECK(!hulls.contains(mid, 0.0));
  }
  CHECK(!hulls.contains(Vec3(1e-3, 2e-3, 3e-3), 0.0));
  // Every interior point is in a hull or in a piece (independent winding-number sampling).
  std::size_t missed = 0;
  for (const Vec3& p : sample_interior(sphere, 4000, 3))
    missed += hulls.contains(p, 1e-9) || voids.contains(p, 1e-9) ? 0 : 1;
  CHECK(missed == 0);
}

TEST_CASE("uncovered_pieces: a search limited to the marked cells finds what the full one does",
          "[decomposition]") {
  const Mesh sphere = icosphere(3);
  // Octant caps leave the centre uncovered; a hull that grows over part of it (but not all)
  // must leave the limited search exactly the pieces a full search finds.
  Hulls hulls = octant_caps(sphere);
  const detail::VerticalRays rays(sphere);
  std::vector<char> cells;
  const auto first = detail::uncovered_pieces(hulls.hulls, hulls.planes, hulls.boxes, sphere, rays,
                                              6, 1e-12, 1e-9, &cells);
  REQUIRE(!first.empty());
  REQUIRE(std::count(cells.begin(), cells.end(), 1) > 0);
  // Grow the first octant's hull over the first piece only (hulls only grow, as in decompose).
  std::vector<Vec3> grown = hulls.hulls[0].vertices;
  grown.insert(grown.end(), first[0].begin(), first[0].end());
  Hulls after;
  after.add(grown);
  for (std::size_t h = 1; h < hulls.hulls.size(); ++h) after.add(hulls.hulls[h].vertices);
  std::vector<char> none;
  const auto full = detail::uncovered_pieces(after.hulls, after.planes, after.boxes, sphere, rays,
                                             6, 1e-12, 1e-9, &none);
  const auto limited = detail::uncovered_pieces(after.hulls, after.planes, after.boxes, sphere,
                                                rays, 6, 1e-12, 1e-9, &cells);
  CHECK(full != first);  // the search sees the growth
  CHECK(limited == full);
  CHECK(cells == none);
  // Covering every piece found leaves nothing for either search.
  Hulls all = after;
  for (const auto& piece : full) all.add(piece);
  CHECK(detail::uncovered_pieces(all.hulls, all.planes, all.boxes, sphere, rays, 6, 1e-12, 1e-9,
                                 &cells)
            .empty());
  CHECK(std::count(cells.begin(), cells.end(), 1) == 0);
}
