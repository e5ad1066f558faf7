#include "lp3.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace safehull::detail {

// A small LP in three unknowns, minimise c.v subject to n_i.v >= d_i, by Seidel's incremental
// algorithm (1991): add the constraints one at a time; while the optimum so far satisfies the
// next one it stays optimal, otherwise the new optimum lies on that constraint's plane, a 2D
// problem over the constraints before it, solved the same way down to 1D. Expected time is
// linear in the count for a random order (a fixed pseudo-random one here, so results are
// deterministic), where trying every triple of planes is quartic: hull vertices of high valence
// (a cone's apex has dozens of faces) made that the decomposition's bottleneck.
static int sign_of(double x) {
  return (x > 0.0) - (x < 0.0);
}

// The bound a s >= b on the line parameter; false when the line misses the half-space.
static inline bool clip(double a, double b, double tol, double& lo, double& hi) {
  if (std::abs(a) < 1e-12) return !(b > tol);
  if (a > 0.0)
    lo = std::max(lo, b / a);
  else
    hi = std::min(hi, b / a);
  return true;
}

// On the line q + s r (r unit), |s| <= bound, under h[0..count).
static bool lp_line(const Vec3& q, const Vec3& r, const Vec3& c, const LpHalfSpace* h, int count,
                    double tol, double bound, Vec3& v) {
  double lo = -bound, hi = bound;
  // h[0..6) are the box's faces +-v_k >= -box: their dot products are single coordinates,
  // taken directly (the same numbers), in a loop of their own.
  const int box = std::min(count, 6);
  for (int j = 0; j < box; ++j) {
    const double a = (j & 1) ? -r[j >> 1] : r[j >> 1];
    const double b = h[j].d - ((j & 1) ? -q[j >> 1] : q[j >> 1]);
    if (!clip(a, b, tol, lo, hi)) return false;
  }
  for (int j = 6; j < count; ++j)
    if (!clip(h[j].n.dot(r), h[j].d - h[j].n.dot(q), tol, lo, hi)) return false;
  if (lo > hi + tol) return false;
  if (lo > hi) lo = hi = 0.5 * (lo + hi);
  const int g = sign_of(c.dot(r));
  const double s = g > 0 ? lo : (g < 0 ? hi : std::clamp(0.0, lo, hi));
  v = q + s * r;
  return true;
}

// On the plane of `p`, under h[0..count).
static bool lp_plane(const LpHalfSpace& p, const Vec3& c, const LpHalfSpace* h, int count,
                     double tol, double bound, Vec3& v) {
  const Vec3 u = p.n.unitOrthogonal(), w = p.n.cross(u);
  v = p.d * p.n - bound * (sign_of(c.dot(u)) * u + sign_of(c.dot(w)) * w);
  for (int j = 0; j < count; ++j) {
    const double at = j < 6 ? ((j & 1) ? -v[j >> 1] : v[j >> 1]) : h[j].n.dot(v);
    if (at >= h[j].d - tol) continue;
    Vec3 dir = p.n.cross(h[j].n);
    const double len2 = dir.squaredNorm();
    if (len2 < 1e-24) return false;  // parallel, and violated all over the plane
    const Vec3 q = (p.d * h[j].n.cross(dir) + h[j].d * dir.cross(p.n)) / len2;
    dir /= std::sqrt(len2);
    if (!lp_line(q, dir, c, h, j, tol, bound, v)) return false;
  }
  return true;
}

// Where Seidel's loop ends when the optimum is the common point of three planes, found without
// the loop (most LPs of the reduction are an edge's earlier one, a little changed): the three
// least satisfied at `guess` (shifted like h) are the first candidates. Their point x is the
// optimum, and the only one, when c is a positive combination of their normals and every other
// constraint holds at x with a margin above the rounding. The loop then recomputes last at the
// latest of the three (P), where lp_plane meets the middle one (J) last, and lp_line on that
// line is bounded by the first (K). That lp_line is run here on the same numbers, so the point
// comes out bit for bit as the loop's. The loop can also fail on the way, where two planes are
// nearly parallel (lp_plane's test, which coplanar faces meet): there it runs instead, as it
// does whenever a margin is missing. Checked against the loop on every LP of the tests' meshes.
// Candidates that miss are improved by simplex pivots (see pivot); only the certificate of the
// last one counts, so how it was found does not change the point.
constexpr int kPivots = 6;

// The corner of three constraints (positions ascending): its point, the multipliers of c on
// the normals, and the cross products they come from. False when the normals nearly lie in a
// plane.
struct Corner {
  int pos[3];
  Vec3 cross[3];  // n_J x n_P, n_P x n_K, n_K x n_J: n_r . cross[r] = det, 0 on the others
  double det;
  double y[3];
  Vec3 x;
};

static bool corner(const std::vector<LpHalfSpace>& h, const Vec3& c, int pos[3], Corner& k) {
  std::sort(pos, pos + 3);
  std::copy(pos, pos + 3, k.pos);
  const LpHalfSpace &K = h[pos[0]], &J = h[pos[1]], &P = h[pos[2]];
  k.cross[0] = J.n.cross(P.n), k.cross[1] = P.n.cross(K.n), k.cross[2] = K.n.cross(J.n);
  k.det = K.n.dot(k.cross[0]);
  if (!(std::abs(k.det) > 1e-6)) return false;
  for (int r = 0; r < 3; ++r) k.y[r] = c.dot(k.cross[r]) / k.det;
  k.x = (K.d * k.cross[0] + J.d * k.cross[1] + P.d * k.cross[2]) / k.det;
  return true;
}

// One simplex step from a corner that is not yet certified, to a neighbouring corner that is
// closer to the optimum: where c is not a positive combination (a multiplier is <= `least`),
// the primal step along the edge that leaves that plane, to the first plane it meets; where c
// is but a constraint fails at the point (below `margin`), the dual step that takes in the
// most violated one and keeps the multipliers positive. False when neither applies.
static bool pivot(const std::vector<LpHalfSpace>& h, const Corner& k, double least, double margin,
                  int pos[3]) {
  const int n = static_cast<int>(h.size());
  auto in_corner = [&](int i) { return i == k.pos[0] || i == k.pos[1] || i == k.pos[2]; };
  int drop = 0;
  for (int r = 1; r < 3; ++r)
    if (k.y[r] < k.y[drop]) drop = r;
  std::copy(k.pos, k.pos + 3, pos);
  if (!(k.y[drop] > least)) {
    // Along d the other two stay tight, and n_drop . d = |det| > 0: into the dropped half-space,
    // while c . d = y_drop |det| <= 0.
    const Vec3 d = k.det > 0.0 ? k.cross[drop] : Vec3(-k.cross[drop]);
    int enter = -1;
    double step = std::numeric_limits<double>::infinity();
    for (int i = 6; i < n; ++i) {
      if (in_corner(i)) continue;
      const double a = h[i].n.dot(d);
      if (!(a < 0.0)) continue;
      const double t = (h[i].n.dot(k.x) - h[i].d) / -a;
      if (t < step) step = t, enter = i;
    }
    if (enter < 0) return false;
    pos[drop] = enter;
    return true;
  }
  int enter = -1;
  double worst = margin;
  for (int i = 6; i < n; ++i) {
    if (in_corner(i)) continue;
    const double slack = h[i].n.dot(k.x) - h[i].d;
    if (slack < worst) worst = slack, enter = i;
  }
  if (enter < 0) return false;
  // n_enter = sum_r a_r n_r; leaving r keeps every multiplier >= 0 when it has the least
  // y_r / a_r among a_r > 0.
  int leave = -1;
  double ratio = std::numeric_limits<double>::infinity();
  for (int r = 0; r < 3; ++r) {
    const double a = h[enter].n.dot(k.cross[r]) / k.det;
    if (a > 1e-12 && k.y[r] / a < ratio) ratio = k.y[r] / a, leave = r;
  }
  if (leave < 0) return false;
  pos[leave] = enter;
  return true;
}

static bool certified_corner(const std::vector<LpHalfSpace>& h, const Vec3& c, const Vec3& guess,
                             double scale, double tol, double bound, double box, Vec3& v) {
  const int n = static_cast<int>(h.size());
  int pos[3] = {-1, -1, -1};
  double slack[3] = {0.0, 0.0, 0.0};
  for (int i = 6; i < n; ++i) {
    double s = h[i].n.dot(guess) - h[i].d;
    int at = i;  // carried along an insertion into the three lowest
    for (int r = 0; r < 3 && at >= 0; ++r)
      if (pos[r] < 0 || s < slack[r]) {
        std::swap(s, slack[r]);
        std::swap(at, pos[r]);
      }
  }
  if (pos[2] < 0) return false;
  const double least = 1e-9 * c.norm();
  const double margin = 2.0 * tol + 1e-8 * scale;
  // A nearly parallel pair fails the certificate whatever the corner: looked for once, before
  // the first pivot (the first corner mostly fails sooner, and cheaper).
  int parallel = -1;
  auto has_parallel = [&]() {
    if (parallel < 0) {
      parallel = 0;
      for (int i = 6; i < n && !parallel; ++i)
        for (int j = i + 1; j < n && !parallel; ++j)
          parallel = std::abs(h[i].n.dot(h[j].n)) > 1.0 - 1e-9;
    }
    return parallel == 1;
  };
  Corner k;
  for (int step = 0;; ++step) {
    if (!corner(h, c, pos, k)) return false;
    bool certified = k.y[0] > least && k.y[1] > least && k.y[2] > least;
    for (int i = 6; i < n && certified; ++i)
      if (i != k.pos[0] && i != k.pos[1] && i != k.pos[2] && !(h[i].n.dot(k.x) - h[i].d > margin))
        certified = false;
    if (certified) break;
    if (step == kPivots || has_parallel() || !pivot(h, k, least, margin, pos)) return false;
  }
  const Vec3& x = k.x;
  if (!(x.cwiseAbs().maxCoeff() <= 0.25 * box)) return false;
  const LpHalfSpace &J = h[k.pos[1]], &P = h[k.pos[2]];
  // lp_plane(P) meeting J: the line and its point, as computed there; then that lp_line.
  Vec3 dir = P.n.cross(J.n);
  const double len2 = dir.squaredNorm();
  if (len2 < 1e-24) return false;
  const Vec3 q = (P.d * J.n.cross(dir) + J.d * dir.cross(P.n)) / len2;
  dir /= std::sqrt(len2);
  if (!lp_line(q, dir, c, h.data(), k.pos[1], tol, bound, v)) return false;
  if (!((v - x).cwiseAbs().maxCoeff() <= 1e-9 * scale)) return false;
  return !has_parallel();
}

// minimise c.v subject to n.v >= d for `cons`, near `centre` (the constraints are shifted to it
// so that the box far larger than them keeps every sub-problem bounded). False when infeasible
// or unbounded (an optimum on the artificial box).
bool lp_minimise(const std::vector<LpHalfSpace>& cons, const Vec3& c, const Vec3& centre,
                 double scale, double tol, Vec3& v, const Vec3* guess) {
  const int m = static_cast<int>(cons.size());
  const double box = 1e3 * scale, bound = 1e6 * scale;
  thread_local std::vector<LpHalfSpace> h;  // scratch: the reduction solves about 10^5 of these
  thread_local std::vector<int> order;
  h.clear();
  for (int a = 0; a < 3; ++a)
    for (double s : {1.0, -1.0}) h.push_back({s * Vec3::Unit(a), -box});
  order.resize(static_cast<std::size_t>(m));
  for (int i = 0; i < m; ++i) order[i] = i;
  std::uint64_t state = 0x2545f4914f6cdd1dull ^ static_cast<std::uint64_t>(m);
  for (int i = m - 1; i > 0; --i) {  // Fisher-Yates with a fixed xorshift
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    std::swap(order[i], order[static_cast<int>(state % static_cast<std::uint64_t>(i + 1))]);
  }
  for (int i : order) h.push_back({cons[i].n, cons[i].d - cons[i].n.dot(centre)});
  if (guess && certified_corner(h, c, *guess - centre, scale, tol, bound, box, v)) {
    v += centre;
    return true;
  }
  v = Vec3(-box * sign_of(c.x()), -box * sign_of(c.y()), -box * sign_of(c.z()));
  for (int i = 6; i < static_cast<int>(h.size()); ++i) {
    if (h[i].n.dot(v) >= h[i].d - tol) continue;
    if (!lp_plane(h[i], c, h.data(), i, tol, bound, v)) return false;
  }
  if (v.cwiseAbs().maxCoeff() > 0.5 * box) return false;
  v += centre;
  return true;
}

}  // namespace safehull::detail
