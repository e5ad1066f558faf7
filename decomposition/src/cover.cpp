// Exact interior coverage: the parts of a closed solid that no hull of a set covers.
//
// Why this is enough. Let S be the solid and U the union of the hulls, with the surface dS
// inside U (every triangle lies in a hull). Cut space into grid cells and subtract the hulls
// from each cell, plane by plane: what remains of a cell is a set of convex pieces P outside U.
// No piece meets dS in its interior (dS lies in U), so each piece is wholly inside S or wholly
// outside it, and one interior point decides which (winding number). The pieces inside S are
// exactly S \ U; adding a piece's vertices to any hull covers it by convexity.
//
// Floating point: a plane split with a tolerance can leave slivers of the width of the
// tolerance along hull faces; pieces thinner than `sliver` are dropped. Every point of such a
// sliver lies within `sliver` of a hull face, so the promise then holds up to `sliver` (callers
// pass 1e-9 of the diagonal, well below the 1e-6 tests hold us to).
#include <algorithm>
#include <cmath>

#include "decompose_internal.hpp"
#include "solid.hpp"

namespace safehull::detail {

namespace {

// A convex polytope as its face polygons, stored one after another (flat, so that the many
// splits reuse buffers instead of allocating), each face with its outward plane n.x <= d.
struct Piece {
  std::vector<Vec3> points;
  std::vector<int> ends;  // ends[f]: one past face f's last point
  std::vector<Plane> planes;
  void clear() { points.clear(), ends.clear(), planes.clear(); }
  bool empty() const { return ends.empty(); }
  void add_face(const Vec3* first, const Vec3* last, const Plane& plane) {
    points.insert(points.end(), first, last);
    ends.push_back(static_cast<int>(points.size()));
    planes.push_back(plane);
  }
};

// Spare pieces and scratch space, so that the cell loop allocates almost nothing.
struct Workspace {
  std::vector<Piece> spare;
  std::vector<double> side;
  std::vector<Vec3> face_in, face_out, cap, ring;
  std::vector<std::pair<double, int>> keyed;
  Piece take() {
    if (spare.empty()) return Piece{};
    Piece p = std::move(spare.back());
    spare.pop_back();
    p.clear();
    return p;
  }
  void give(Piece&& p) { spare.push_back(std::move(p)); }
};

void box_piece(const Vec3& lo, const Vec3& hi, Piece& p) {
  p.clear();
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      // Corners of the face x_a = lo or hi, in a cycle; orientation is irrelevant here.
      Vec3 f[4];
      for (int k = 0; k < 4; ++k) {
        f[k][a] = side ? hi[a] : lo[a];
        f[k][b] = (k == 1 || k == 2) ? hi[b] : lo[b];
        f[k][c] = (k >= 2) ? hi[c] : lo[c];
      }
      Vec3 n = Vec3::Zero();
      n[a] = side ? 1.0 : -1.0;
      p.add_face(f, f + 4, {n, side ? hi[a] : -lo[a]});
    }
  }
}

// Smallest extent of the piece across one of its face planes.
double width(const Piece& p) {
  double w = std::numeric_limits<double>::infinity();
  for (const Plane& pl : p.planes) {
    double deepest = 0.0;
    for (const Vec3& v : p.points) deepest = std::max(deepest, pl.d - pl.n.dot(v));
    w = std::min(w, deepest);
  }
  return w;
}

// The cap polygon on the cutting plane into ws.ring: the crossing points ordered by angle about
// their mean, near-duplicates merged (each crossing is found from both faces of its edge).
void cap_polygon(Workspace& ws, const Vec3& n, double eps) {
  ws.ring.clear();
  const std::vector<Vec3>& pts = ws.cap;
  if (pts.size() < 3) return;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& q : pts) mean += q;
  mean /= static_cast<double>(pts.size());
  const Vec3 u = n.unitOrthogonal(), w = n.cross(u);
  ws.keyed.clear();
  for (std::size_t i = 0; i < pts.size(); ++i)
    ws.keyed.emplace_back(std::atan2((pts[i] - mean).dot(w), (pts[i] - mean).dot(u)),
                          static_cast<int>(i));
  std::sort(ws.keyed.begin(), ws.keyed.end());
  for (const auto& kq : ws.keyed)
    if (ws.ring.empty() || (pts[kq.second] - ws.ring.back()).norm() > eps)
      ws.ring.push_back(pts[kq.second]);
  while (ws.ring.size() > 1 && (ws.ring.front() - ws.ring.back()).norm() <= eps) ws.ring.pop_back();
  if (ws.ring.size() < 3) ws.ring.clear();
}

// Splits `p` by the plane into the part inside (n.x <= d) and the part outside (both cleared
// first; either may come out empty).
void split(const Piece& p, const Plane& pl, double eps, Workspace& ws, Piece& in, Piece& out) {
  in.clear();
  out.clear();
  ws.cap.clear();
  ws.side.resize(p.points.size());
  for (std::size_t i = 0; i < p.points.size(); ++i) ws.side[i] = pl.n.dot(p.points[i]) - pl.d;
  int begin = 0;
  for (std::size_t f = 0; f < p.ends.size(); ++f) {
    const int end = p.ends[f], m = end - begin;
    ws.face_in.clear();
    ws.face_out.clear();
    for (int i = 0; i < m; ++i) {
      const int ia = begin + i, ib = begin + (i + 1) % m;
      const Vec3& a = p.points[ia];
      const double sa = ws.side[ia], sb = ws.side[ib];
      const int ca = sa > eps ? 1 : (sa < -eps ? -1 : 0);
      const int cb = sb > eps ? 1 : (sb < -eps ? -1 : 0);
      if (ca <= 0) ws.face_in.push_back(a);
      if (ca >= 0) ws.face_out.push_back(a);
      if (ca == 0) ws.cap.push_back(a);
      if (ca * cb < 0) {
        const Vec3 x = a + (sa / (sa - sb)) * (p.points[ib] - a);
        ws.face_in.push_back(x);
        ws.face_out.push_back(x);
        ws.cap.push_back(x);
      }
    }
    if (ws.face_in.size() >= 3)
      in.add_face(ws.face_in.data(), ws.face_in.data() + ws.face_in.size(), p.planes[f]);
    if (ws.face_out.size() >= 3)
      out.add_face(ws.face_out.data(), ws.face_out.data() + ws.face_out.size(), p.planes[f]);
    begin = end;
  }
  cap_polygon(ws, pl.n, eps);
  if (ws.ring.empty()) return;
  const Vec3* r0 = ws.ring.data();
  const Vec3* r1 = r0 + ws.ring.size();
  if (!in.empty()) in.add_face(r0, r1, pl);
  if (!out.empty()) out.add_face(r0, r1, {-pl.n, -pl.d});
}

// A strictly interior point at generic barycentric weights, so that the vertical ray of the
// winding test is unlikely to meet a mesh edge exactly (hull vertices are mesh vertices).
Vec3 inner_point(const Piece& p) {
  Vec3 sum = Vec3::Zero();
  double total = 0.0;
  for (std::size_t k = 0; k < p.points.size(); ++k) {
    const double w = 1.0 + std::fmod(0.6180339887498949 * static_cast<double>(k + 1), 1.0);
    sum += w * p.points[k];
    total += w;
  }
  return sum / total;
}

// Whether the interiors of the piece and hull h are disjoint, by a face of either separating
// the other (edge-edge separations are missed; the caller's split then removes nothing).
bool apart(const Piece& piece, const std::vector<Plane>& planes, const std::vector<Vec3>& corners,
           double eps) {
  for (const Plane& pl : planes) {
    bool all_out = true;
    for (const Vec3& v : piece.points)
      if (pl.n.dot(v) - pl.d < -eps) {
        all_out = false;
        break;
      }
    if (all_out) return true;
  }
  for (const Plane& pl : piece.planes) {
    bool all_out = true;
    for (const Vec3& v : corners)
      if (pl.n.dot(v) - pl.d < -eps) {
        all_out = false;
        break;
      }
    if (all_out) return true;
  }
  return false;
}

bool inside_hull(const Piece& piece, const std::vector<Plane>& planes, double eps) {
  for (const Vec3& v : piece.points)
    for (const Plane& pl : planes)
      if (pl.n.dot(v) - pl.d > eps) return false;
  return true;
}

}  // namespace

std::vector<std::vector<Vec3>> uncovered_pieces(const std::vector<Polytope>& hulls,
                                                const std::vector<std::vector<Plane>>& planes,
                                                const std::vector<Box>& boxes, const Mesh& solid,
                                                const VerticalRays& rays, int resolution,
                                                double eps, double sliver,
                                                std::vector<char>* cells) {
  std::vector<std::vector<Vec3>> result;
  const Box box = bounding_box(solid);
  const Vec3 size = box.size();
  const double step = size.maxCoeff() / std::max(1, resolution);
  if (!(step > 0.0)) return result;
  int n[3];
  Vec3 lo;
  for (int a = 0; a < 3; ++a) {
    n[a] = std::max(1, static_cast<int>(std::ceil(size[a] / step)));
    // Cells overhang the box by a generic fraction so that no cell face is flush with the
    // axis-aligned faces that CAD meshes are full of.
    lo[a] = box.min[a] - 0.5 * (n[a] * step - size[a]) - 0.0123456789 * step;
    n[a] += 1;
  }
  // Hulls by the cells their boxes overlap.
  std::vector<std::vector<int>> in_cell(static_cast<std::size_t>(n[0]) * n[1] * n[2]);
  auto cell_index = [&](int i, int j, int k) {
    return (static_cast<std::size_t>(k) * n[1] + j) * n[0] + i;
  };
  for (std::size_t h = 0; h < boxes.size(); ++h) {
    int r0[3], r1[3];
    for (int a = 0; a < 3; ++a) {
      r0[a] = std::clamp(static_cast<int>(std::floor((boxes[h].min[a] - eps - lo[a]) / step)), 0,
                         n[a] - 1);
      r1[a] = std::clamp(static_cast<int>(std::floor((boxes[h].max[a] + eps - lo[a]) / step)), 0,
                         n[a] - 1);
    }
    for (int k = r0[2]; k <= r1[2]; ++k)
      for (int j = r0[1]; j <= r1[1]; ++j)
        for (int i = r0[0]; i <= r1[0]; ++i)
          in_cell[cell_index(i, j, k)].push_back(static_cast<int>(h));
  }

  // Cells the surface may cross (by triangle boxes); any other cell lies wholly inside or
  // wholly outside the solid, and one outside cannot hold a void.
  std::vector<char> surface(in_cell.size(), 0);
  for (const Triangle& t : solid.triangles) {
    Vec3 a = solid.vertices[t[0]], b = a;
    for (int q = 1; q < 3; ++q)
      a = a.cwiseMin(solid.vertices[t[q]]), b = b.cwiseMax(solid.vertices[t[q]]);
    int r0[3], r1[3];
    for (int ax = 0; ax < 3; ++ax) {
      r0[ax] =
          std::clamp(static_cast<int>(std::floor((a[ax] - eps - lo[ax]) / step)), 0, n[ax] - 1);
      r1[ax] =
          std::clamp(static_cast<int>(std::floor((b[ax] + eps - lo[ax]) / step)), 0, n[ax] - 1);
    }
    for (int k = r0[2]; k <= r1[2]; ++k)
      for (int j = r0[1]; j <= r1[1]; ++j)
        for (int i = r0[0]; i <= r1[0]; ++i) surface[cell_index(i, j, k)] = 1;
  }

  std::vector<char> only;
  if (cells) {
    if (cells->size() == in_cell.size()) only.swap(*cells);
    cells->assign(in_cell.size(), 0);
  }
  Workspace ws;
  std::vector<Piece> pieces, next, outs;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Vec3 c0 = lo + step * Vec3(i, j, k);
        const std::size_t cell = cell_index(i, j, k);
        if (!only.empty() && !only[cell]) continue;
        if (!surface[cell] && rays.winding(c0 + step * Vec3(0.5123, 0.4877, 0.5031)) < 1) continue;
        for (Piece& p : pieces) ws.give(std::move(p));
        pieces.clear();
        pieces.push_back(ws.take());
        box_piece(c0, c0 + Vec3::Constant(step), pieces.back());
        // Most cells lie in one hull whole: found first, they need no splitting by the others.
        bool whole = false;
        for (std::size_t q = 0; q < in_cell[cell].size() && !whole; ++q)
          whole = inside_hull(pieces.back(), planes[in_cell[cell][q]], eps);
        if (whole) continue;
        for (int h : in_cell[cell]) {
          next.clear();
          for (Piece& piece : pieces) {
            if (apart(piece, planes[h], hulls[h].vertices, eps)) {
              next.push_back(std::move(piece));
              continue;
            }
            if (inside_hull(piece, planes[h], eps)) {
              ws.give(std::move(piece));
              continue;
            }
            // Peel off the parts outside each plane in turn; what is left lies in hull h.
            outs.clear();
            Piece rest = ws.take(), in = ws.take(), out = ws.take();
            rest.points = piece.points, rest.ends = piece.ends, rest.planes = piece.planes;
            for (const Plane& pl : planes[h]) {
              // Most planes of a hull pass far from a cell: a piece wholly on one side of one
              // (no point within eps of it) splits into itself and nothing, without a cap.
              double lo = std::numeric_limits<double>::infinity(), hi = -lo;
              for (const Vec3& v : rest.points) {
                const double side = pl.n.dot(v) - pl.d;
                lo = std::min(lo, side), hi = std::max(hi, side);
              }
              if (hi < -eps) continue;  // wholly inside: split() would return it unchanged
              if (lo > eps) {           // wholly outside: all of it is peeled off
                if (width(rest) > sliver) {
                  outs.push_back(std::move(rest));
                  rest = ws.take();
                }
                rest.clear();
                break;
              }
              split(rest, pl, eps, ws, in, out);
              if (!out.empty() && width(out) > sliver) {
                outs.push_back(std::move(out));
                out = ws.take();
              }
              std::swap(rest, in);
              if (rest.empty()) break;
            }
            if (rest.empty() || width(rest) <= sliver) {
              next.push_back(std::move(piece));  // h takes nothing of it that matters
              for (Piece& o : outs) ws.give(std::move(o));
            } else {
              for (Piece& o : outs) next.push_back(std::move(o));
              ws.give(std::move(piece));
            }
            ws.give(std::move(rest)), ws.give(std::move(in)), ws.give(std::move(out));
          }
          pieces.swap(next);
          if (pieces.empty()) break;
        }
        for (const Piece& piece : pieces) {
          if (rays.winding(inner_point(piece)) < 1) continue;
          std::vector<Vec3> vs = piece.points;
          std::sort(vs.begin(), vs.end(), [](const Vec3& a, const Vec3& b) {
            return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
          });
          vs.erase(std::unique(vs.begin(), vs.end()), vs.end());
          result.push_back(std::move(vs));
          if (cells) (*cells)[cell] = 1;
        }
      }
  return result;
}

}  // namespace safehull::detail
