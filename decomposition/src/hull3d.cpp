// Quickhull (Barber, Dobkin, Huhdanpaa 1996) with outside sets, in double precision.
#include "hull3d.hpp"

#include <algorithm>
#include <cmath>

namespace safehull::detail {

namespace {

// Outside sets are singly linked lists through one array indexed by point (a point is in at
// most one set), so that the thousands of small hulls of a decomposition allocate per call,
// not per face.
struct Face {
  int v[3] = {0, 0, 0};
  int nb[3] = {0, 0, 0};  // neighbour across edge v[i] -> v[(i + 1) % 3]
  Vec3 n;
  double d = 0.0;
  int head = -1, tail = -1;  // outside set, in the order the points joined it
  int stamp = -1;
  bool alive = true;
};

// Scratch reused across calls (per thread): the hull of a few dozen points would otherwise
// spend as long in the allocator as in the geometry.
struct Scratch {
  std::vector<Face> faces;
  std::vector<int> next;     // next point in the same outside set, -1 at the end
  std::vector<double> lift;  // a point's height above the face whose set holds it
  std::vector<int> stack, visible, pending;
  std::vector<std::pair<int, int>> horizon;  // (face, edge)
  std::vector<char> used;
  // Per point, for the horizon of the current eye: the stamp of that eye, and the new faces
  // whose first (second) corner the point is.
  std::vector<int> mark, first, second;
};

void push_outside(Face& f, std::vector<int>& next, int q) {
  next[q] = -1;
  if (f.tail < 0)
    f.head = q;
  else
    next[f.tail] = q;
  f.tail = q;
}

void erase_outside(Face& f, std::vector<int>& next, int q) {
  int prev = -1;
  for (int x = f.head; x >= 0; prev = x, x = next[x]) {
    if (x != q) continue;
    (prev < 0 ? f.head : next[prev]) = next[x];
    if (f.tail == x) f.tail = prev;
    return;
  }
}

bool set_plane(Face& f, const std::vector<Vec3>& p) {
  const Vec3 n = (p[f.v[1]] - p[f.v[0]]).cross(p[f.v[2]] - p[f.v[0]]);
  const double len = n.norm();
  if (!(len > 0.0)) return false;
  f.n = n / len;
  // The offset from the centroid is more accurate than from one corner.
  f.d = f.n.dot((p[f.v[0]] + p[f.v[1]] + p[f.v[2]]) / 3.0);
  return true;
}

double height(const Face& f, const Vec3& q) {
  return f.n.dot(q) - f.d;
}

}  // namespace

double hull_epsilon(const std::vector<Vec3>& points) {
  if (points.empty()) return 0.0;
  Vec3 lo = points[0], hi = points[0];
  for (const Vec3& q : points) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const double extent =
      std::max((hi - lo).maxCoeff(), std::max(hi.cwiseAbs().maxCoeff(), lo.cwiseAbs().maxCoeff()));
  return 1e-11 * extent;
}

std::vector<Plane> face_planes(const std::vector<Vec3>& points,
                               const std::vector<Triangle>& faces) {
  std::vector<Plane> planes;
  planes.reserve(faces.size());
  for (const Triangle& t : faces) {
    Vec3 n = (points[t[1]] - points[t[0]]).cross(points[t[2]] - points[t[0]]);
    const double len = n.norm();
    n = len > 0.0 ? Vec3(n / len) : Vec3(0, 0, 0);
    planes.push_back({n, n.dot((points[t[0]] + points[t[1]] + points[t[2]]) / 3.0)});
  }
  return planes;
}

Hull3 convex_hull(const std::vector<Vec3>& p, double eps) {
  Hull3 out;
  const int count = static_cast<int>(p.size());
  if (count == 0) return out;

  // Initial simplex from the extreme points: farthest pair, then farthest from its line, then
  // farthest from that plane. Each step failing the eps test reveals the dimension.
  int ext[6] = {0, 0, 0, 0, 0, 0};
  for (int i = 1; i < count; ++i)
    for (int a = 0; a < 3; ++a) {
      if (p[i][a] < p[ext[2 * a]][a]) ext[2 * a] = i;
      if (p[i][a] > p[ext[2 * a + 1]][a]) ext[2 * a + 1] = i;
    }
  int i0 = ext[0], i1 = ext[1];
  double best = -1.0;
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b) {
      const double dd = (p[ext[a]] - p[ext[b]]).squaredNorm();
      if (dd > best) best = dd, i0 = ext[a], i1 = ext[b];
    }
  if (std::sqrt(best) <= eps) {
    out.dimension = 0;
    out.vertices = {0};
    return out;
  }
  const Vec3 axis = (p[i1] - p[i0]).normalized();
  int i2 = -1;
  best = eps;
  for (int i = 0; i < count; ++i) {
    const Vec3 r = p[i] - p[i0];
    const double dist = (r - axis * axis.dot(r)).norm();
    if (dist > best) best = dist, i2 = i;
  }
  if (i2 < 0) {
    out.dimension = 1;
    out.vertices = {std::min(i0, i1), std::max(i0, i1)};
    return out;
  }
  const Vec3 normal = (p[i1] - p[i0]).cross(p[i2] - p[i0]).normalized();
  int i3 = -1;
  best = eps;
  for (int i = 0; i < count; ++i) {
    const double dist = std::abs(normal.dot(p[i] - p[i0]));
    if (dist > best) best = dist, i3 = i;
  }
  if (i3 < 0) {
    // Flat: the vertices are the 2D hull's, found by a monotone chain in the plane.
    out.dimension = 2;
    const Vec3 u = axis, w = normal.cross(axis);
    std::vector<int> order(count);
    for (int i = 0; i < count; ++i) order[i] = i;
    auto uv = [&](int i) { return std::pair<double, double>(u.dot(p[i]), w.dot(p[i])); };
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      auto pa = uv(a), pb = uv(b);
      return pa != pb ? pa < pb : a < b;
    });
    auto cross = [&](int o, int a, int b) {
      auto po = uv(o), pa = uv(a), pb = uv(b);
      return (pa.first - po.first) * (pb.second - po.second) -
             (pa.second - po.second) * (pb.first - po.first);
    };
    std::vector<int> chain;
    for (int pass = 0; pass < 2; ++pass) {
      const std::size_t base = chain.size();
      for (int k = 0; k < count; ++k) {
        const int i = pass == 0 ? order[k] : order[count - 1 - k];
        while (chain.size() >= base + 2 &&
               cross(chain[chain.size() - 2], chain.back(), i) <= eps * eps)
          chain.pop_back();
        chain.push_back(i);
      }
      chain.pop_back();
    }
    std::sort(chain.begin(), chain.end());
    chain.erase(std::unique(chain.begin(), chain.end()), chain.end());
    out.vertices = chain;
    return out;
  }

  thread_local Scratch scratch;
  Scratch& S = scratch;
  std::vector<Face>& faces = S.faces;
  std::vector<int>& next = S.next;
  std::vector<double>& lift = S.lift;
  faces.clear();
  next.assign(static_cast<std::size_t>(count), -1);
  S.mark.assign(static_cast<std::size_t>(count), -1);
  S.first.resize(static_cast<std::size_t>(count));
  S.second.resize(static_cast<std::size_t>(count));
  lift.resize(static_cast<std::size_t>(count));
  int a = i0, b = i1, c = i2, d = i3;
  if (normal.dot(p[d] - p[a]) > 0.0) std::swap(b, c);  // d below plane (a, b, c)
  const int tet[4][3] = {{a, b, c}, {a, d, b}, {b, d, c}, {c, d, a}};
  for (const auto& t : tet) {
    Face f;
    f.v[0] = t[0], f.v[1] = t[1], f.v[2] = t[2];
    set_plane(f, p);
    faces.push_back(f);
  }
  for (int f = 0; f < 4; ++f)
    for (int e = 0; e < 3; ++e) {
      const int u = faces[f].v[e], w = faces[f].v[(e + 1) % 3];
      for (int g = 0; g < 4; ++g)
        for (int k = 0; k < 3; ++k)
          if (faces[g].v[k] == w && faces[g].v[(k + 1) % 3] == u) faces[f].nb[e] = g;
    }
  for (int i = 0; i < count; ++i) {
    if (i == a || i == b || i == c || i == d) continue;
    int owner = -1;
    double h = eps;
    for (int f = 0; f < 4; ++f) {
      const double hf = height(faces[f], p[i]);
      if (hf > h) h = hf, owner = f;
    }
    if (owner >= 0) push_outside(faces[owner], next, i), lift[i] = h;
  }

  std::vector<int>& stack = S.stack;
  std::vector<int>& visible = S.visible;
  std::vector<int>& pending = S.pending;
  std::vector<std::pair<int, int>>& horizon = S.horizon;
  int stamp = 0;
  for (std::size_t fi = 0; fi < faces.size(); ++fi) {
    while (faces[fi].alive && faces[fi].head >= 0) {
      // The farthest outside point keeps the intermediate hulls well shaped.
      int eye = -1;
      double h = -1.0;
      for (int q = faces[fi].head; q >= 0; q = next[q])
        if (lift[q] > h) h = lift[q], eye = q;
      ++stamp;
      visible.clear();
      horizon.clear();
      stack.assign(1, static_cast<int>(fi));
      faces[fi].stamp = stamp;
      while (!stack.empty()) {
        const int g = stack.back();
        stack.pop_back();
        visible.push_back(g);
        for (int e = 0; e < 3; ++e) {
          const int nb = faces[g].nb[e];
          if (faces[nb].stamp == stamp) continue;
          if (height(faces[nb], p[eye]) > eps) {
            faces[nb].stamp = stamp;
            stack.push_back(nb);
          } else {
            horizon.emplace_back(g, e);
          }
        }
      }
      // The horizon must be one simple loop; near-degenerate configurations can break that in
      // floating point. Such an eye is within rounding of the hull: drop it (callers verify).
      bool simple = true;
      for (const auto& [g, e] : horizon) {
        int& m = S.mark[faces[g].v[e]];
        if (m == stamp) simple = false;
        m = stamp;
      }
      if (!simple || horizon.size() < 3) {
        erase_outside(faces[fi], next, eye);
        for (int g : visible) faces[g].stamp = -1;
        continue;
      }
      const int first_new = static_cast<int>(faces.size());
      bool ok = true;
      for (const auto& [g, e] : horizon) {
        Face f;
        f.v[0] = faces[g].v[e];
        f.v[1] = faces[g].v[(e + 1) % 3];
        f.v[2] = eye;
        f.nb[0] = faces[g].nb[e];
        ok = set_plane(f, p) && ok;
        faces.push_back(f);
      }
      if (!ok) {
        faces.resize(static_cast<std::size_t>(first_new));
        erase_outside(faces[fi], next, eye);
        for (int g : visible) faces[g].stamp = -1;
        continue;
      }
      // The new faces around the eye meet at the horizon's corners: the face starting at a
      // face's end corner follows it, the one ending at its start corner precedes it (the
      // corners are distinct, the horizon being simple).
      const int made = static_cast<int>(horizon.size());
      for (int k = 0; k < made; ++k) {
        S.first[faces[first_new + k].v[0]] = first_new + k;
        S.second[faces[first_new + k].v[1]] = first_new + k;
      }
      for (int k = 0; k < made; ++k) {
        Face& f = faces[first_new + k];
        Face& outer = faces[f.nb[0]];
        for (int e = 0; e < 3; ++e)
          if (outer.v[e] == f.v[1] && outer.v[(e + 1) % 3] == f.v[0]) outer.nb[e] = first_new + k;
        f.nb[1] = S.first[f.v[1]];
        f.nb[2] = S.second[f.v[0]];
      }
      pending.clear();
      for (int g : visible) {
        faces[g].alive = false;
        for (int q = faces[g].head; q >= 0; q = next[q])
          if (q != eye) pending.push_back(q);
        faces[g].head = faces[g].tail = -1;
      }
      for (int q : pending) {
        int owner = -1;
        double hq = eps;
        for (int k = 0; k < made; ++k) {
          const double hk = height(faces[first_new + k], p[q]);
          if (hk > hq) hq = hk, owner = first_new + k;
        }
        if (owner >= 0) push_outside(faces[owner], next, q), lift[q] = hq;
      }
    }
  }

  out.dimension = 3;
  std::vector<char>& used = S.used;
  used.assign(static_cast<std::size_t>(count), 0);
  for (const Face& f : faces) {
    if (!f.alive) continue;
    out.faces.push_back({f.v[0], f.v[1], f.v[2]});
    for (int k = 0; k < 3; ++k) used[f.v[k]] = 1;
  }
  for (int i = 0; i < count; ++i)
    if (used[i]) out.vertices.push_back(i);
  return out;
}

}  // namespace safehull::detail
