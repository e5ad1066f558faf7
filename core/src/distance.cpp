// Closest points on triangle meshes (an AABB tree) and the certified one-sided distance.
#include "safehull/distance.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <string>

#include "safehull/error.hpp"

namespace safehull {

namespace {

const double kInf = std::numeric_limits<double>::infinity();

// Closest point of triangle (a, b, c) to p by its Voronoi regions (vertex, edge, face), as in
// Ericson, Real-Time Collision Detection 5.1.5: no division until the region is known, so
// degenerate triangles fall into a vertex or edge region instead of dividing by zero.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double den = d1 - d3;
    return den > 0 ? Vec3(a + ab * (d1 / den)) : a;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double den = d2 - d6;
    return den > 0 ? Vec3(a + ac * (d2 / den)) : a;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double den = (d4 - d3) + (d5 - d6);
    return den > 0 ? Vec3(b + (c - b) * ((d4 - d3) / den)) : b;
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) {  // degenerate and not caught above: take the best of the three edges
    Vec3 best = a;
    auto edge = [&](const Vec3& u, const Vec3& v) {
      const Vec3 uv = v - u;
      const double len2 = uv.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - u).dot(uv) / len2, 0.0, 1.0) : 0.0;
      const Vec3 q = u + t * uv;
      if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
    };
    edge(a, b);
    edge(b, c);
    edge(c, a);
    return best;
  }
  const double v = vb / sum, w = vc / sum;
  return a + ab * v + ac * w;
}

double box_distance2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).squaredNorm();
}

// The tree: nodes in depth-first order, each leaf owning a contiguous range of triangles.
class Bvh {
 public:
  explicit Bvh(const Mesh& mesh) {
    const int nv = static_cast<int>(mesh.vertices.size());
    for (const Triangle& t : mesh.triangles)
      for (int i : t)
        if (i < 0 || i >= nv) throw Error("", "distance: triangle index out of range");
    const std::size_t m = mesh.triangles.size();
    a_.resize(m);
    b_.resize(m);
    c_.resize(m);
    std::vector<Vec3> centroid(m);
    for (std::size_t t = 0; t < m; ++t) {
      const Triangle& tri = mesh.triangles[t];
      a_[t] = mesh.vertices[tri[0]];
      b_[t] = mesh.vertices[tri[1]];
      c_[t] = mesh.vertices[tri[2]];
      if (!a_[t].allFinite() || !b_[t].allFinite() || !c_[t].allFinite())
        throw Error("", "distance: non-finite vertex coordinates");
      centroid[t] = (a_[t] + b_[t] + c_[t]) / 3.0;
    }
    if (m == 0) return;
    nodes_.reserve(2 * m / kLeaf + 2);
    std::vector<int> order(m);
    for (std::size_t t = 0; t < m; ++t) order[t] = static_cast<int>(t);
    build(order, 0, static_cast<int>(m), centroid);
    // Store the triangles in leaf order, so a leaf's triangles are contiguous in memory.
    std::vector<Vec3> a(m), b(m), c(m);
    for (std::size_t i = 0; i < m; ++i) {
      a[i] = a_[order[i]];
      b[i] = b_[order[i]];
      c[i] = c_[order[i]];
    }
    a_.swap(a);
    b_.swap(b);
    c_.swap(c);
    id_ = order;
    // Each triangle's box, made once: nearest() tests it for every triangle of a leaf it
    // visits, far more often than there are triangles.
    box_.resize(m);
    for (std::size_t t = 0; t < m; ++t)
      box_[t] = {a_[t].cwiseMin(b_[t]).cwiseMin(c_[t]), a_[t].cwiseMax(b_[t]).cwiseMax(c_[t])};
  }

  bool empty() const { return nodes_.empty(); }
  int size() const { return static_cast<int>(id_.size()); }
  const Vec3& a(int t) const { return a_[t]; }
  const Vec3& b(int t) const { return b_[t]; }
  const Vec3& c(int t) const { return c_[t]; }
  int original(int t) const { return id_[t]; }

  /// Nearest triangle (tree index) and squared distance. `hint` (tree index or -1) seeds the
  /// search with a known bound so that more of the tree is pruned. The search stops early once
  /// a triangle within squared distance `stop2` is found (then only that is certain).
  int nearest(const Vec3& p, Vec3* point, double* dist2, int hint = -1, double stop2 = -1.0) const {
    double best = kInf;
    int best_t = -1;
    Vec3 best_q = p;
    if (hint >= 0) {
      best_q = closest_on_triangle(p, a_[hint], b_[hint], c_[hint]);
      best = (best_q - p).squaredNorm();
      best_t = hint;
    }
    if (!nodes_.empty()) {
      struct Entry {
        int node;
        double d2;
      };
      Entry stack[96];
      int top = 0;
      stack[top++] = {0, box_distance2(p, nodes_[0].lo, nodes_[0].hi)};
      while (top && best > stop2) {
        const Entry e = stack[--top];
        if (e.d2 >= best) continue;
        const Node& n = nodes_[e.node];
        if (n.count > 0) {
          for (int t = n.first; t < n.first + n.count; ++t) {
            // A triangle whose own box lies farther than the best cannot beat it, nor tie with
            // it, and the box is cheaper than the closest point (the bunny's decomposition at
            // 16/16: 3.7% fewer instructions).
            if (box_distance2(p, box_[t].lo, box_[t].hi) > best) continue;
            const Vec3 q = closest_on_triangle(p, a_[t], b_[t], c_[t]);
            const double d2 = (q - p).squaredNorm();
            // Among equally near triangles found, prefer the smaller original index.
            if (d2 < best || (d2 == best && best_t >= 0 && id_[t] < id_[best_t])) {
              best = d2;
              best_t = t;
              best_q = q;
            }
          }
          continue;
        }
        const int l = e.node + 1, r = n.first;
        const double dl = box_distance2(p, nodes_[l].lo, nodes_[l].hi);
        const double dr = box_distance2(p, nodes_[r].lo, nodes_[r].hi);
        // Push the farther child first so that the nearer one is searched first. A child
        // already no nearer than the best is left out: the best only falls, so it would be
        // skipped when popped anyway.
        if (dl <= dr) {
          if (dr < best) stack[top++] = {r, dr};
          if (dl < best) stack[top++] = {l, dl};
        } else {
          if (dl < best) stack[top++] = {l, dl};
          if (dr < best) stack[top++] = {r, dr};
        }
      }
    }
    if (point) *point = best_q;
    if (dist2) *dist2 = best;
    return best_t;
  }

 private:
  static constexpr int kLeaf = 4;
  struct Node {
    Vec3 lo, hi;
    int first = 0;  // leaf: first triangle; inner: index of the right child (left is next)
    int count = 0;  // leaf: number of triangles; inner: 0
  };

  // Median split on the longest axis of the centroids, ordered by (coordinate, index): the same
  // tree for the same mesh on every platform. Depth stays near log2(m / kLeaf). Works on a
  // permutation of the input triangles; the triangles are reordered once at the end.
  int build(std::vector<int>& order, int first, int last, const std::vector<Vec3>& centroid) {
    const int node = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    if (last - first <= kLeaf) {
      Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
      for (int i = first; i < last; ++i) {
        const int t = order[i];
        lo = lo.cwiseMin(a_[t]).cwiseMin(b_[t]).cwiseMin(c_[t]);
        hi = hi.cwiseMax(a_[t]).cwiseMax(b_[t]).cwiseMax(c_[t]);
      }
      nodes_[node].lo = lo;
      nodes_[node].hi = hi;
      nodes_[node].first = first;
      nodes_[node].count = last - first;
      return node;
    }
    // Inner boxes are the union of their children's, computed after the recursion.
    Vec3 clo = Vec3::Constant(kInf), chi = Vec3::Constant(-kInf);
    for (int i = first; i < last; ++i) {
      clo = clo.cwiseMin(centroid[order[i]]);
      chi = chi.cwiseMax(centroid[order[i]]);
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const int mid = first + (last - first) / 2;
    std::nth_element(order.begin() + first, order.begin() + mid, order.begin() + last,
                     [&](int x, int y) {
                       const double cx = centroid[x][axis], cy = centroid[y][axis];
                       return cx != cy ? cx < cy : x < y;
                     });
    const int left = build(order, first, mid, centroid);
    const int right = build(order, mid, last, centroid);
    nodes_[node].lo = nodes_[left].lo.cwiseMin(nodes_[right].lo);
    nodes_[node].hi = nodes_[left].hi.cwiseMax(nodes_[right].hi);
    nodes_[node].first = right;
    nodes_[node].count = 0;
    return node;
  }

  struct TriangleBox {
    Vec3 lo, hi;
  };
  std::vector<Vec3> a_, b_, c_;
  std::vector<TriangleBox> box_;
  std::vector<int> id_;
  std::vector<Node> nodes_;
};

}  // namespace

struct MeshDistance::Tree : Bvh {
  using Bvh::Bvh;
};

MeshDistance::MeshDistance(const Mesh& mesh) : tree_(std::make_unique<Tree>(mesh)) {}
MeshDistance::~MeshDistance() = default;
MeshDistance::MeshDistance(MeshDistance&&) noexcept = default;
MeshDistance& MeshDistance::operator=(MeshDistance&&) noexcept = default;

double MeshDistance::distance(const Vec3& p) const {
  double d2 = kInf;
  tree_->nearest(p, nullptr, &d2);
  return std::sqrt(d2);
}

double MeshDistance::distance_above(const Vec3& p, double floor) const {
  double d2 = kInf;
  tree_->nearest(p, nullptr, &d2, -1, floor > 0.0 ? floor * floor : -1.0);
  return std::sqrt(d2);
}

double MeshDistance::distance_above(const Vec3& p, double floor, int& hint) const {
  double d2 = kInf;
  const int seed = hint >= 0 && hint < tree_->size() ? hint : -1;
  hint = tree_->nearest(p, nullptr, &d2, seed, floor > 0.0 ? floor * floor : -1.0);
  return std::sqrt(d2);
}

Vec3 MeshDistance::closest_point(const Vec3& p, int* triangle) const {
  Vec3 q = p;
  const int t = tree_->nearest(p, &q, nullptr);
  if (triangle) *triangle = t < 0 ? -1 : tree_->original(t);
  return q;
}

// ---- One-sided distance -------------------------------------------------------------------

namespace {

struct Sample {
  Vec3 x;
  double d = 0.0;  // distance to the target
  int t = -1;      // nearest target triangle (tree index)
  bool inside = false;
};

// A piece of a source triangle: three corners and the centroid, all evaluated.
struct Piece {
  Sample corner[3];
  Sample centre;
  double upper = 0.0;
};

struct LowerUpperFirst {
  bool operator()(const Piece& a, const Piece& b) const { return a.upper < b.upper; }
};

class Refiner {
 public:
  Refiner(const Bvh& bvh, const std::function<bool(const Vec3&)>& inside, double rounding)
      : bvh_(bvh), inside_(inside), rounding_(rounding) {}

  // A sample's d is the distance to its triangle t: exact, or, outside the solid, possibly any
  // triangle within half the largest distance attained so far. The bounds below need only an
  // upper bound of the distance; the attained maximum needs the exact value only where it could
  // grow, and half of it stops the search at the hint for most samples, which lie far below the
  // maximum. Inside, the ball test needs the exact distance.
  Sample sample(const Vec3& x, int hint) {
    Sample s;
    s.x = x;
    s.inside = inside_ && inside_(x);
    const double stop = s.inside ? -1.0 : 0.25 * lower_ * lower_;
    double d2 = kInf;
    s.t = bvh_.nearest(x, nullptr, &d2, hint, stop);
    s.d = std::sqrt(d2);
    if (!s.inside) lower_ = std::max(lower_, s.d);
    ++queries_;
    return s;
  }

  // Certified bounds of max over the piece of d(., target), the smallest one kept:
  //  - Lipschitz: d(y) <= d(c) + |y - c|, and |y - c| is largest at a corner;
  //  - convexity: d(y) <= min_i d(y, T_i) for the target triangles T_i nearest to the samples,
  //    and each d(., T_i) is convex (the distance to a convex set), so below the affine
  //    interpolation l_i of its corner values. max over the piece of min_i l_i is exact on flat
  //    offsets and across creases of the target (a hull face over a concave edge), where
  //    Lipschitz bounds would need endless subdivision;
  //  - a convex union: two coplanar target triangles under a flat piece (below).
  double bound(const Piece& p) const {
    double lipschitz = 0.0;
    for (const Sample& s : p.corner) lipschitz = std::max(lipschitz, (s.x - p.centre.x).norm());
    // Inside the solid, and within the ball about the centre that meets no surface: the whole
    // piece is inside, and counts nothing.
    if (p.centre.inside && lipschitz + rounding_ < p.centre.d) return 0.0;
    double best = p.centre.d + lipschitz;
    int candidates[4];
    int m = 0;
    for (int t : {p.centre.t, p.corner[0].t, p.corner[1].t, p.corner[2].t})
      if (t >= 0 && std::find(candidates, candidates + m, t) == candidates + m) candidates[m++] = t;
    double value[4][3];  // d(corner k, T_i)
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < 3; ++k) {
        const Sample& s = p.corner[k];
        const int t = candidates[i];
        value[i][k] =
            s.t == t ? s.d
                     : (closest_on_triangle(s.x, bvh_.a(t), bvh_.b(t), bvh_.c(t)) - s.x).norm();
      }
    best = std::min(best, max_of_min_affine(value, m));
    if (best <= 0.0) return best;
    // A flat piece on a flat target across the edge between two triangles: their union is
    // convex, so the distance to it is, and it is 0 at every corner (the interpolation above is
    // not: each l_i is positive where the piece leaves T_i).
    for (int i = 0; i < m; ++i)
      for (int j = i + 1; j < m; ++j) {
        double slack = 0.0;
        if (!convex_pair(candidates[i], candidates[j], slack) || slack >= best) continue;
        double worst = slack;
        for (int k = 0; k < 3; ++k)
          worst = std::max(worst, std::min(value[i][k], value[j][k]) + slack);
        best = std::min(best, worst);
      }
    return best;
  }

  // max over the triangle of min_i l_i, l_i(lambda) = sum_k lambda_k value[i][k] on barycentric
  // coordinates lambda: a concave piecewise-linear function, largest at a vertex of its pieces,
  // which is a corner, a point of an edge where two l_i are equal, or an inner point where three
  // are. Each candidate is evaluated; the largest minimum wins.
  static double max_of_min_affine(const double (*value)[3], int m) {
    if (m == 0) return kInf;
    auto min_at = [&](const double lambda[3]) {
      double v = kInf;
      for (int i = 0; i < m; ++i)
        v = std::min(v,
                     lambda[0] * value[i][0] + lambda[1] * value[i][1] + lambda[2] * value[i][2]);
      return v;
    };
    double best = 0.0;
    for (int k = 0; k < 3; ++k) {
      double lambda[3] = {0, 0, 0};
      lambda[k] = 1;
      best = std::max(best, min_at(lambda));
    }
    for (int i = 0; i < m; ++i)
      for (int j = i + 1; j < m; ++j) {
        for (int k = 0; k < 3; ++k) {
          const int l = (k + 1) % 3;
          const double fk = value[i][k] - value[j][k], fl = value[i][l] - value[j][l];
          if (!(fk * fl < 0)) continue;  // no sign change along the edge k -> l
          const double s = fk / (fk - fl);
          double lambda[3] = {0, 0, 0};
          lambda[k] = 1 - s;
          lambda[l] = s;
          best = std::max(best, min_at(lambda));
        }
        for (int h = j + 1; h < m; ++h) {
          // l_i = l_j = l_h with lambda_2 = 1 - lambda_0 - lambda_1: two linear equations.
          double a[2][2], b[2];
          const int other[2] = {j, h};
          for (int r = 0; r < 2; ++r) {
            const int o = other[r];
            const double d0 = value[i][0] - value[o][0], d1 = value[i][1] - value[o][1],
                         d2 = value[i][2] - value[o][2];
            a[r][0] = d0 - d2;
            a[r][1] = d1 - d2;
            b[r] = -d2;
          }
          const double det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
          if (!(std::abs(det) > 0)) continue;  // parallel creases meet on the boundary, if at all
          const double l0 = (b[0] * a[1][1] - a[0][1] * b[1]) / det;
          const double l1 = (a[0][0] * b[1] - b[0] * a[1][0]) / det;
          const double lambda[3] = {l0, l1, 1 - l0 - l1};
          if (lambda[0] < 0 || lambda[1] < 0 || lambda[2] < 0) continue;
          best = std::max(best, min_at(lambda));
        }
      }
    return best;
  }

  // Triangles t1, t2 sharing an edge pq, with apexes r1, r2 on either side and a convex quad
  // p r1 q r2 when r2 is projected by delta onto t1's plane: every point of the tetrahedron
  // hull(t1, t2) is within 2 delta of t1 or t2 (delta to the projected quad, delta back from the
  // projected t2 to t2). So d(., t1 u t2) <= d(., hull) + 2 delta, convex: largest at a corner of
  // a piece, and d(corner, hull) <= d(corner, t1 u t2). `slack` receives 2 delta.
  bool convex_pair(int t1, int t2, double& slack) const {
    const Vec3 u[3] = {bvh_.a(t1), bvh_.b(t1), bvh_.c(t1)};
    const Vec3 w[3] = {bvh_.a(t2), bvh_.b(t2), bvh_.c(t2)};
    int shared_u[2], shared_w[2], k = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (u[i] == w[j]) {
          if (k == 2) return false;  // three equal corners: degenerate
          shared_u[k] = i, shared_w[k] = j, ++k;
        }
    if (k != 2) return false;
    const Vec3& pp = u[shared_u[0]];
    const Vec3& q = u[shared_u[1]];
    const Vec3& r1 = u[3 - shared_u[0] - shared_u[1]];
    const Vec3& r2 = w[3 - shared_w[0] - shared_w[1]];
    const Vec3 normal = (u[1] - u[0]).cross(u[2] - u[0]);
    const double len = normal.norm();
    if (!(len > 0.0)) return false;
    const Vec3 n = normal / len;
    const double delta = n.dot(r2 - pp);
    const Vec3 r2p = r2 - delta * n;
    // r1 and r2 strictly on either side of line pq; p and q on either side of line r1 r2 (or on
    // it).
    const double s1 = n.dot((q - pp).cross(r1 - pp)), s2 = n.dot((q - pp).cross(r2p - pp));
    if (!(s1 * s2 < 0.0)) return false;
    const double o1 = n.dot((r2p - r1).cross(pp - r1)), o2 = n.dot((r2p - r1).cross(q - r1));
    if (!(o1 * o2 <= 0.0)) return false;
    slack = 2.0 * std::abs(delta) + rounding_;
    return true;
  }

  Piece make(const Sample& a, const Sample& b, const Sample& c) {
    Piece p;
    p.corner[0] = a;
    p.corner[1] = b;
    p.corner[2] = c;
    p.centre = sample((a.x + b.x + c.x) / 3.0, a.t);
    p.upper = bound(p);
    return p;
  }

  double lower() const { return lower_; }
  std::size_t queries() const { return queries_; }

 private:
  const Bvh& bvh_;
  const std::function<bool(const Vec3&)>& inside_;
  double rounding_ = 0.0;
  double lower_ = 0.0;
  std::size_t queries_ = 0;
};

}  // namespace

DistanceBounds one_sided_distance(const Mesh& from, const Mesh& to, double relative_tolerance,
                                  const std::function<bool(const Vec3&)>& inside,
                                  double absolute_tolerance) {
  DistanceBounds result;
  if (from.triangles.empty()) return result;
  const int nv = static_cast<int>(from.vertices.size());
  for (const Triangle& t : from.triangles)
    for (int i : t)
      if (i < 0 || i >= nv) throw Error("", "distance: triangle index out of range");
  const Bvh bvh(to);
  if (bvh.empty()) {
    result.lower = result.upper = kInf;
    return result;
  }
  const double tol = std::max(0.0, relative_tolerance);
  Box box = bounding_box(from);
  const Box tbox = bounding_box(to);
  box.min = box.min.cwiseMin(tbox.min);
  box.max = box.max.cwiseMax(tbox.max);
  const double floor_gap = std::max(1e-9 * box.diagonal(), absolute_tolerance);
  // Rounding in the distance computations is far below this; adding it keeps `upper` an upper
  // bound of the exact value, not just of the computed one.
  // Coordinates far from the origin carry absolute rounding errors of their own magnitude.
  const double magnitude = box.min.cwiseAbs().cwiseMax(box.max.cwiseAbs()).maxCoeff();
  const double rounding = 1e-12 * (box.diagonal() + magnitude);

  Refiner refiner(bvh, inside, rounding);
  std::vector<Sample> vertex(from.vertices.size());
  std::vector<char> done(from.vertices.size(), 0);
  int hint = -1;
  for (const Triangle& t : from.triangles)
    for (int i : t)
      if (!done[i]) {
        if (!from.vertices[i].allFinite())
          throw Error("", "distance: non-finite vertex coordinates");
        vertex[i] = refiner.sample(from.vertices[i], hint);
        hint = vertex[i].t;
        done[i] = 1;
      }
  std::priority_queue<Piece, std::vector<Piece>, LowerUpperFirst> heap;
  for (const Triangle& t : from.triangles)
    heap.push(refiner.make(vertex[t[0]], vertex[t[1]], vertex[t[2]]));

  // Every piece's bound holds, so the largest one bounds the whole mesh at any moment: stopping
  // at the work cap still returns a certified (if looser) value.
  const std::size_t max_queries = 2000000 + 20 * from.triangles.size();
  while (!heap.empty()) {
    const Piece top = heap.top();
    const double lower = refiner.lower();
    if (top.upper - lower <= tol * top.upper || top.upper - lower <= floor_gap) break;
    if (refiner.queries() >= max_queries) break;
    heap.pop();
    const Sample& a = top.corner[0];
    const Sample& b = top.corner[1];
    const Sample& c = top.corner[2];
    const Sample ab = refiner.sample((a.x + b.x) / 2.0, a.t);
    const Sample bc = refiner.sample((b.x + c.x) / 2.0, b.t);
    const Sample ca = refiner.sample((c.x + a.x) / 2.0, c.t);
    heap.push(refiner.make(a, ab, ca));
    heap.push(refiner.make(ab, b, bc));
    heap.push(refiner.make(ca, bc, c));
    heap.push(refiner.make(ab, bc, ca));
  }
  result.lower = refiner.lower();
  result.upper = std::max(heap.empty() ? result.lower : heap.top().upper, result.lower) + rounding;
  return result;
}

}  // namespace safehull
