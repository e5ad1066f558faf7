// Conservative voxel wrapper: the boundary of a union of grid cubes that contains every input
// triangle.
//
// Why it contains the input: a cube is marked when the separating-axis test says it overlaps a
// triangle, run against the cube grown by a small margin so that rounding can only add cubes.
// Every point of a triangle lies in some closed cube of the grid, and that cube's test cannot
// separate them, so the point lies in a marked cube. Cubes are only ever added afterwards, so the
// solid's union of cubes contains every triangle, and the output surface is exactly its boundary
// (the corners are the same floating-point grid coordinates that the test used; wrap_surface.cpp
// merges coplanar faces into rectangles, which covers the same points).
//
// Why it is a closed manifold: the boundary of a union of cubes is a 2-manifold exactly when the
// set is well-composed (Latecki, "3D well-composed pictures", 1997): no 2x2 square of cells holds
// two diagonal filled cells with the other two empty (edges shared by four faces), and no 2x2x2
// block holds only two opposite filled cells, or only two opposite empty ones (vertices touched
// diagonally). We remove those configurations by filling one more cell of the block, repeatedly.
// Filling only adds volume, stays inside the bounding box of the marked cells (so it ends), and
// each added cell shares a face with a filled one. Every 2x2x2 configuration left has its
// boundary faces around the centre forming one cycle (checked exhaustively for all 256), so each
// grid vertex is one surface vertex and each grid edge carries two faces.
//
// Then a flood fill from outside (6-connected through empty cells, by runs along x) fills
// everything it does not reach, so closed regions become solid. Filling whole 6-connected empty
// components cannot create a critical configuration: in any critical block every cell other than
// the two diagonal empties is 6-adjacent to one of them, so it would have been filled with them.
//
// Extra distance: every boundary face belongs to a marked cube or an added one (a cell filled by
// the flood has all six neighbours filled). A point of a marked cube lies within its diagonal
// h*sqrt(3) of the triangle it touches; an added cell at face-distance L from a marked one lies
// within h*sqrt(6) + (L - 1) h (the 1x1x2 box it forms with its marked neighbour, then one cell
// per further step). A surface face of an added cell usually gets less: the distance to any one
// triangle is convex, so over a square of the face it is at most its largest corner distance to
// that triangle; squares are split until a nearby triangle bounds them (added_face_bound). The
// grid is refined and rebuilt when that still exceeds the budget.
#include "wrap_voxels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

namespace safehull::detail {
namespace {

using Grid = VoxelGrid;
constexpr std::uint8_t kEmpty = Grid::kEmpty, kMarked = Grid::kMarked, kOutside = Grid::kOutside,
                       kAdded = Grid::kAdded;

// Separating-axis test of a triangle (possibly a segment or a point) against an axis-aligned box
// of half-sizes e around the origin: the 3 box normals, the triangle normal and the 9 edge cross
// products. Degenerate axes (zero vectors) never separate, which keeps segments and points right.
bool triangle_box_overlap(const Vec3 (&v)[3], const Vec3& e) {
  for (int a = 0; a < 3; ++a) {
    const double lo = std::min({v[0][a], v[1][a], v[2][a]});
    const double hi = std::max({v[0][a], v[1][a], v[2][a]});
    if (lo > e[a] || hi < -e[a]) return false;
  }
  const Vec3 edge[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  auto separated = [&](const Vec3& axis) {
    const double p0 = axis.dot(v[0]), p1 = axis.dot(v[1]), p2 = axis.dot(v[2]);
    const double r = e.cwiseProduct(axis.cwiseAbs()).sum();
    return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
  };
  if (separated(edge[0].cross(edge[1]))) return false;
  for (int a = 0; a < 3; ++a)
    for (const Vec3& d : edge)
      if (separated(Vec3::Unit(a).cross(d))) return false;
  return true;
}

// For each 2x2x2 configuration (bit i|j<<1|k<<2 = cell at offset (i,j,k)), the cells any one of
// which removes a critical configuration when filled (a bit mask), or 0 when there is none.
std::array<std::uint8_t, 256> build_fix_table() {
  std::array<std::uint8_t, 256> table{};
  for (int c = 0; c < 256; ++c) {
    auto f = [c](int o) { return (c >> o) & 1; };
    int fill = 0;
    for (int ax = 0; ax < 3 && !fill; ++ax) {
      const int b0 = 1 << ((ax + 1) % 3), b1 = 1 << ((ax + 2) % 3);
      for (int s = 0; s < 2 && !fill; ++s) {
        const int a = s << ax;  // the square's corner with both other bits clear
        const int d = a ^ b0 ^ b1;
        if (f(a) && f(d) && !f(a ^ b0) && !f(a ^ b1)) fill = 1 << (a ^ b0) | 1 << (a ^ b1);
        if (!f(a) && !f(d) && f(a ^ b0) && f(a ^ b1)) fill = 1 << a | 1 << d;
      }
    }
    for (int a = 0; a < 4 && !fill; ++a) {
      const int b = a ^ 7;
      if (f(a) != f(b)) continue;
      bool others_differ = true;
      for (int o = 0; o < 8; ++o)
        if (o != a && o != b && f(o) == f(a)) others_differ = false;
      if (!others_differ) continue;
      // Grow either filled corner toward the other, or fill either empty corner.
      if (f(a)) {
        for (int k = 1; k < 8; k <<= 1) fill |= 1 << (a ^ k) | 1 << (b ^ k);
      } else {
        fill = 1 << a | 1 << b;
      }
    }
    table[c] = static_cast<std::uint8_t>(fill);
  }
  return table;
}

// The marked cells, and the triangles by buckets of kBucket^3 cells (each in every bucket its
// cell range meets), to find the triangles near a cell for its distance bounds.
constexpr long kBucket = 4;
struct Marks {
  std::vector<std::size_t> cells;  ///< sorted
  long nb[3] = {0, 0, 0};
  std::vector<int> first;  ///< triangles of bucket k: tris[first[k]] .. tris[first[k+1]-1]
  std::vector<int> tris;

  /// The triangles (sorted, once each) whose cell range meets cells lo..hi (inclusive).
  void near(const long lo[3], const long hi[3], std::vector<int>& out) const {
    out.clear();
    long b0[3], b1[3];
    for (int a = 0; a < 3; ++a) {
      b0[a] = std::clamp(lo[a] / kBucket, 0L, nb[a] - 1);
      b1[a] = std::clamp(hi[a] / kBucket, 0L, nb[a] - 1);
    }
    for (long z = b0[2]; z <= b1[2]; ++z)
      for (long y = b0[1]; y <= b1[1]; ++y)
        for (long x = b0[0]; x <= b1[0]; ++x) {
          const std::size_t k = std::size_t(x + nb[0] * (y + nb[1] * z));
          out.insert(out.end(), tris.begin() + first[k], tris.begin() + first[k + 1]);
        }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }
};

// Marks every cell whose (slightly grown) cube overlaps a triangle.
Marks mark(Grid& g, const std::vector<std::array<Vec3, 3>>& triangles, double margin) {
  Marks m;
  for (int a = 0; a < 3; ++a) m.nb[a] = (g.n[a] + kBucket - 1) / kBucket;
  std::vector<std::pair<std::size_t, int>> in_bucket;
  for (std::size_t ti = 0; ti < triangles.size(); ++ti) {
    const auto& t = triangles[ti];
    long lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      const double mn = std::min({t[0][a], t[1][a], t[2][a]});
      const double mx = std::max({t[0][a], t[1][a], t[2][a]});
      // Cell i, grown, spans [o + i h - margin, o + (i + 1) h + margin]; rounding in the
      // division is far below the margin.
      lo[a] = std::max(1L, long(std::floor((mn - 2.0 * margin - g.origin[a]) / g.h)));
      hi[a] = std::min(g.n[a] - 2, long(std::floor((mx + 2.0 * margin - g.origin[a]) / g.h)));
    }
    auto test = [&](long x, long y, long z) {
      const std::size_t id = g.index(x, y, z);
      if (g.cell[id] == kMarked) return;
      const long i[3] = {x, y, z};
      Vec3 c, e;
      for (int a = 0; a < 3; ++a) {
        const double c0 = g.coord(a, i[a]), c1 = g.coord(a, i[a] + 1);
        c[a] = 0.5 * (c0 + c1);
        e[a] = 0.5 * (c1 - c0) + margin;
      }
      const Vec3 v[3] = {t[0] - c, t[1] - c, t[2] - c};
      if (!triangle_box_overlap(v, e)) return;
      g.cell[id] = kMarked;
    };
    for (long z = lo[2] / kBucket; z <= hi[2] / kBucket; ++z)
      for (long y = lo[1] / kBucket; y <= hi[1] / kBucket; ++y)
        for (long x = lo[0] / kBucket; x <= hi[0] / kBucket; ++x)
          in_bucket.emplace_back(std::size_t(x + m.nb[0] * (y + m.nb[1] * z)), int(ti));
    const Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
    int a = 0;
    n.cwiseAbs().maxCoeff(&a);
    const double len = n.norm();
    // Nearly a segment (sine of the widest angle below 1e-6: its plane is not accurate to the
    // margin) or a point: every cell of the box.
    const double span = (t[1] - t[0]).norm() * (t[2] - t[0]).norm();
    if (!(len > 1e-6 * span) || !(std::abs(n[a]) > 1e-3 * len)) {
      for (long z = lo[2]; z <= hi[2]; ++z)
        for (long y = lo[1]; y <= hi[1]; ++y)
          for (long x = lo[0]; x <= hi[0]; ++x) test(x, y, z);
      continue;
    }
    // Columns along the dominant normal axis: the plane crosses at most a few cells of each
    // (|slope| <= 1). Over the column grown by the margin the plane moves at most 2 margin
    // (|n_b|, |n_c| <= |n_a|) beyond its heights at the column's corners; the cube is grown by
    // one more margin, and one more covers the rounding of the plane (well below it, as the
    // triangle is not a sliver).
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const double d = n.dot(t[0]);
    for (long ib = lo[b]; ib <= hi[b]; ++ib)
      for (long ic = lo[c]; ic <= hi[c]; ++ic) {
        double amin = INFINITY, amax = -INFINITY;
        for (int k = 0; k < 4; ++k) {
          const double xb = g.coord(b, ib + (k & 1)), xc = g.coord(c, ic + (k >> 1));
          const double xa = (d - n[b] * xb - n[c] * xc) / n[a];
          amin = std::min(amin, xa);
          amax = std::max(amax, xa);
        }
        const long a0 =
            std::max(lo[a], long(std::floor((amin - 4.0 * margin - g.origin[a]) / g.h)));
        const long a1 =
            std::min(hi[a], long(std::floor((amax + 4.0 * margin - g.origin[a]) / g.h)));
        long i[3];
        i[b] = ib;
        i[c] = ic;
        for (i[a] = a0; i[a] <= a1; ++i[a]) test(i[0], i[1], i[2]);
      }
  }
  // Triangles by bucket, in triangle order within each (counting sort).
  m.first.assign(std::size_t(m.nb[0] * m.nb[1] * m.nb[2]) + 1, 0);
  for (const auto& e : in_bucket) ++m.first[e.first + 1];
  for (std::size_t k = 1; k < m.first.size(); ++k) m.first[k] += m.first[k - 1];
  m.tris.resize(in_bucket.size());
  std::vector<int> fill(m.first.begin(), m.first.end() - 1);
  for (const auto& e : in_bucket) m.tris[std::size_t(fill[e.first]++)] = e.second;
  for (std::size_t id = 0; id < g.cell.size(); ++id)
    if (g.cell[id] == kMarked) m.cells.push_back(id);
  return m;
}

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// A bound for a whole cell: the distance to one triangle is convex, so over the cube it peaks at
// a corner; any triangle gives a valid bound, those near the cell tight ones.
double cell_bound(const Grid& g, const Marks& marks,
                  const std::vector<std::array<Vec3, 3>>& triangles, std::size_t id,
                  double fallback, double margin, std::vector<int>& near) {
  long i[3];
  g.unindex(id, i[0], i[1], i[2]);
  const long lo[3] = {i[0] - 1, i[1] - 1, i[2] - 1}, hi[3] = {i[0] + 1, i[1] + 1, i[2] + 1};
  marks.near(lo, hi, near);
  double best = fallback;
  Vec3 corners[8];
  for (int k = 0; k < 8; ++k)
    corners[k] = Vec3(g.coord(0, i[0] + (k & 1)), g.coord(1, i[1] + ((k >> 1) & 1)),
                      g.coord(2, i[2] + (k >> 2)));
  for (int ti : near) {
    const auto& t = triangles[std::size_t(ti)];
    // The distance to the triangle's box is below the distance to the triangle: a cheap skip.
    const Vec3 lo = t[0].cwiseMin(t[1]).cwiseMin(t[2]), hi = t[0].cwiseMax(t[1]).cwiseMax(t[2]);
    double below = 0.0;
    for (const Vec3& p : corners) below = std::max(below, (p - p.cwiseMax(lo).cwiseMin(hi)).norm());
    if (below >= best) continue;
    double worst = 0.0;
    for (int k = 0; k < 8 && worst < best; ++k)
      worst = std::max(worst, point_triangle_distance(corners[k], t[0], t[1], t[2]));
    best = std::min(best, worst * (1.0 + 1e-12) + 2.0 * margin);
  }
  return best;
}

// Fills cells until no 2x2x2 block is critical; returns the added cells with their face-distance
// level to the nearest marked cell (an upper bound).
std::vector<std::pair<std::size_t, int>> make_well_composed(
    Grid& g, const Marks& marks, const std::vector<std::array<Vec3, 3>>& triangles, double margin) {
  static const std::array<std::uint8_t, 256> fix = build_fix_table();
  std::unordered_map<std::size_t, int> level;
  std::vector<std::pair<std::size_t, int>> added;
  std::vector<std::size_t> work = marks.cells, next;
  std::vector<int> near;
  const long step[3] = {1, g.n[0], g.n[0] * g.n[1]};
  while (!work.empty()) {
    next.clear();
    for (std::size_t id : work) {
      long x, y, z;
      g.unindex(id, x, y, z);
      for (int b = 0; b < 8; ++b) {
        const long bx = x - (b & 1), by = y - ((b >> 1) & 1), bz = z - ((b >> 2) & 1);
        if (bx < 0 || by < 0 || bz < 0 || bx + 1 >= g.n[0] || by + 1 >= g.n[1] || bz + 1 >= g.n[2])
          continue;
        const std::size_t base = g.index(bx, by, bz);
        for (;;) {
          int config = 0;
          for (int o = 0; o < 8; ++o) {
            const std::size_t cid =
                base + static_cast<std::size_t>((o & 1) * step[0] + ((o >> 1) & 1) * step[1] +
                                                ((o >> 2) & 1) * step[2]);
            config |= g.filled(cid) << o;
          }
          const int options = fix[config];
          if (!options) break;
          // Of the cells that would do, fill the one nearest the input: it costs the least
          // distance if it ends up on the surface.
          std::size_t cid = 0;
          double cheapest = INFINITY;
          for (int o = 0; o < 8; ++o) {
            if (!((options >> o) & 1)) continue;
            const std::size_t cand =
                base + static_cast<std::size_t>((o & 1) * step[0] + ((o >> 1) & 1) * step[1] +
                                                ((o >> 2) & 1) * step[2]);
            const double cost = cell_bound(g, marks, triangles, cand, INFINITY, margin, near);
            if (cost < cheapest || cheapest == INFINITY) cheapest = cost, cid = cand;
          }
          int best = 1 << 20;
          for (int a = 0; a < 3; ++a)
            for (int s = -1; s <= 1; s += 2) {
              const std::size_t nid =
                  static_cast<std::size_t>(static_cast<long>(cid) + s * step[a]);
              if (g.cell[nid] == kMarked) best = 0;
              if (g.cell[nid] == kAdded) best = std::min(best, level[nid]);
            }
          g.cell[cid] = kAdded;
          level[cid] = best + 1;
          added.emplace_back(cid, best + 1);
          next.push_back(cid);
        }
      }
    }
    std::swap(work, next);
  }
  for (auto& a : added) a.second = level[a.first];
  std::sort(added.begin(), added.end());
  return added;
}

// Marks every empty cell reachable from the grid's border (kept empty by construction) as
// outside; empty cells left are enclosed and count as solid. Span fill: runs along x, each run
// seeds the empty runs next to it in the four neighbouring rows.
void flood_outside(Grid& g) {
  const long n0 = g.n[0], n1 = g.n[1], n2 = g.n[2];
  std::vector<std::array<long, 3>> stack{{0, 0, 0}};
  while (!stack.empty()) {
    const auto [x, y, z] = stack.back();
    stack.pop_back();
    std::uint8_t* row = &g.cell[g.index(0, y, z)];
    if (row[x] != kEmpty) continue;
    long x0 = x, x1 = x;
    while (x0 > 0 && row[x0 - 1] == kEmpty) --x0;
    while (x1 + 1 < n0 && row[x1 + 1] == kEmpty) ++x1;
    std::fill(row + x0, row + x1 + 1, kOutside);
    const long ny[4] = {y - 1, y + 1, y, y}, nz[4] = {z, z, z - 1, z + 1};
    for (int k = 0; k < 4; ++k) {
      if (ny[k] < 0 || ny[k] >= n1 || nz[k] < 0 || nz[k] >= n2) continue;
      const std::uint8_t* other = &g.cell[g.index(0, ny[k], nz[k])];
      for (long i = x0; i <= x1; ++i)
        if (other[i] == kEmpty && (i == x0 || other[i - 1] != kEmpty))
          stack.push_back({i, ny[k], nz[k]});
    }
  }
}

// Distance from p to triangle abc (closest point by Voronoi regions; segments and points too).
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  auto segment = [&](const Vec3& s0, const Vec3& s1) {
    const Vec3 d = s1 - s0;
    const double l2 = d.squaredNorm();
    const double t = l2 > 0.0 ? std::clamp((p - s0).dot(d) / l2, 0.0, 1.0) : 0.0;
    return (p - (s0 + t * d)).norm();
  };
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  if (n2 > 0.0) {
    const Vec3 q = p - n * (n.dot(p - a) / n2);
    const double u = (b - a).cross(q - a).dot(n), v = (c - b).cross(q - b).dot(n),
                 w = (a - c).cross(q - c).dot(n);
    if (u >= 0.0 && v >= 0.0 && w >= 0.0) return std::abs(n.dot(p - a)) / std::sqrt(n2);
  }
  return std::min({segment(a, b), segment(b, c), segment(c, a)});
}

// A tighter bound for a face of an added cell: the distance to one triangle is convex, so over a
// square it peaks at a corner; any triangle gives a valid bound, those near the cell tight ones.
// Squares whose best triangle still exceeds `target` are split in four, three times at most.
double added_face_bound(const Grid& g, const Marks& marks,
                        const std::vector<std::array<Vec3, 3>>& triangles, std::size_t id, int axis,
                        int up, double fallback, double target, double margin) {
  long i[3];
  g.unindex(id, i[0], i[1], i[2]);
  std::vector<int> near;
  const long lo[3] = {i[0] - 2, i[1] - 2, i[2] - 2}, hi[3] = {i[0] + 2, i[1] + 2, i[2] + 2};
  marks.near(lo, hi, near);
  if (near.empty()) return fallback;
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  const double b0 = g.coord(b, i[b]), b1 = g.coord(b, i[b] + 1);
  const double c0 = g.coord(c, i[c]), c1 = g.coord(c, i[c] + 1);
  auto point = [&](double su, double sv) {  // su, sv in [0, 1] across the face
    Vec3 p;
    p[axis] = g.coord(axis, i[axis] + up);
    p[b] = su == 1.0 ? b1 : b0 + su * (b1 - b0);
    p[c] = sv == 1.0 ? c1 : c0 + sv * (c1 - c0);
    return p;
  };
  auto square = [&](auto&& self, double su, double sv, double size, int depth) -> double {
    double best = fallback;
    for (int t : near) {
      const auto& tr = triangles[std::size_t(t)];
      double worst = 0.0;
      for (int k = 0; k < 4 && worst < best; ++k)
        worst = std::max(
            worst, point_triangle_distance(point(su + (k & 1) * size, sv + (k >> 1) * size), tr[0],
                                           tr[1], tr[2]));
      best = std::min(best, worst * (1.0 + 1e-12) + 2.0 * margin);
    }
    if (best <= target || depth == 3) return best;
    const double half = 0.5 * size;
    double split = 0.0;
    for (int k = 0; k < 4; ++k)
      split =
          std::max(split, self(self, su + (k & 1) * half, sv + (k >> 1) * half, half, depth + 1));
    return std::min(best, split);
  };
  return square(square, 0.0, 0.0, 1.0, 0);
}

// Grid step and origin such that every grid coordinate origin + i h is a float32 value, so that
// a wrapper written as STL needs no rounding moves (a staircase's saddle vertices have no
// outward float point nearby: round_to_float refused them). h = m 2^k with an integer m of b
// bits and the origin a multiple of 2^k, b chosen so that each coordinate, and each midpoint of
// two (wrap_surface.cpp's fan centres), is 2^k times an integer below 2^24. h shrinks by less
// than 2^(1-b); where the coordinates are too large against h for b >= 4, nothing is snapped.
void snap_to_floats(Grid& g, double h, const Vec3& lo, const Vec3& hi) {
  g.h = h;
  g.origin = lo - Vec3::Constant(2.0 * h);
  const double reach = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) + 4.0 * h;
  const int b = int(std::floor(22.0 - std::log2(reach / h)));
  if (!(h > 0.0) || b < 4) return;
  const double unit = std::ldexp(1.0, int(std::floor(std::log2(h))) - (b - 1));
  g.h = std::floor(h / unit) * unit;
  for (int a = 0; a < 3; ++a) g.origin[a] = std::floor((lo[a] - 2.0 * g.h) / unit) * unit;
}

}  // namespace

VoxelWrap wrap_with_voxels(const std::vector<std::array<Vec3, 3>>& triangles,
                           double distance_budget, std::size_t max_cells) {
  VoxelWrap out;
  if (triangles.empty()) return out;
  Vec3 lo = triangles[0][0], hi = triangles[0][0];
  for (const auto& t : triangles)
    for (const Vec3& p : t) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  const double extent = (hi - lo).norm();
  double budget = distance_budget > 0.0 ? distance_budget : 0.005 * extent;
  if (!(budget > 0.0)) budget = 1e-9;  // a single point: any tiny cube will do
  // Grown cubes: covers rounding in the projections, which scale with coordinates and extent.
  const double margin =
      1e-9 * (budget + extent + lo.cwiseAbs().maxCoeff() + hi.cwiseAbs().maxCoeff());

  // Marked faces cost h sqrt(3); added cells that reach the surface cost up to about 1.8 h on
  // curved input even with the subdivided bound. Starting 4% finer than the marked faces allow
  // leaves them room, which usually saves a second grid (a third of the time).
  double h = 0.96 * (budget - 4.0 * margin) / std::sqrt(3.0);
  if (!(h > 0.0)) h = budget / std::sqrt(3.0);
  for (int attempt = 0;; ++attempt) {
    // Two empty layers below and at least one above the marked cells keep the border outside.
    Grid g;
    bool coarsened = false;
    for (;;) {
      snap_to_floats(g, h, lo, hi);
      double cells = 1.0;
      for (int a = 0; a < 3; ++a) {
        g.n[a] = static_cast<long>(std::floor((hi[a] - g.origin[a]) / g.h)) + 3;
        cells *= static_cast<double>(g.n[a]);
      }
      if (cells <= static_cast<double>(max_cells)) break;
      h *= std::cbrt(cells / static_cast<double>(max_cells)) * 1.01;
      coarsened = true;
    }
    g.cell.assign(static_cast<std::size_t>(g.n[0] * g.n[1] * g.n[2]), kEmpty);
    const Marks marks = mark(g, triangles, margin);
    const auto added = make_well_composed(g, marks, triangles, margin);
    // Every boundary face belongs to a marked or an added cell (module comment).
    const double hs = g.h * (1.0 + 1e-12) + 2.0 * margin;
    std::unordered_map<std::size_t, double> known;  // added faces' bounds, by 6 cell + side
    const FaceBound bound_face = [&](std::size_t id, int axis, int up) {
      if (g.cell[id] == kMarked) return std::sqrt(3.0) * hs;
      const auto hit = known.find(6 * id + std::size_t(2 * axis + up));
      if (hit != known.end()) return hit->second;
      const auto it = std::lower_bound(added.begin(), added.end(), std::make_pair(id, 0));
      const double fallback = (std::sqrt(6.0) + (it->second - 1)) * hs;
      const double b = added_face_bound(g, marks, triangles, id, axis, up, fallback,
                                        std::sqrt(3.0) * hs, margin);
      known.emplace(6 * id + std::size_t(2 * axis + up), b);
      return b;
    };
    // An added cell on the surface can cost more than a marked one: if that breaks the budget,
    // a finer grid usually has no such cell there; try twice more, then report the truth. The
    // faces of added cells next to empty cells include all that will be on the surface, so a
    // grid that fails is usually known before the flood fill.
    const bool retry = !coarsened && attempt < 2;
    const double limit = budget * (1.0 + 1e-9);
    double bound = 0.0;
    if (retry) {
      const long step[3] = {1, g.n[0], g.n[0] * g.n[1]};
      for (const auto& a : added)
        for (int axis = 0; axis < 3; ++axis)
          for (int up = 0; up < 2; ++up) {
            const std::size_t nid =
                up ? a.first + std::size_t(step[axis]) : a.first - std::size_t(step[axis]);
            if (g.cell[nid] == kEmpty) bound = std::max(bound, bound_face(a.first, axis, up));
          }
    }
    if (bound <= limit) {
      flood_outside(g);
      out.parts = voxel_surface(g, bound_face, retry ? limit : INFINITY, bound);
    }
    if (bound > limit && retry) {
      h *= 0.97 * budget / bound;  // the bound scales with h; a little slack to land below
      continue;
    }
    out.extra_distance = bound;
    out.voxel_size = g.h;
    out.marked_voxels = marks.cells.size();
    out.fixed_voxels = added.size();
    return out;
  }
}

}  // namespace safehull::detail
