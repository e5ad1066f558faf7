// Conservative hull reduction and repair: a reduced hull always contains the hull it started from.
//
// Reduction is a progressive hull (Sander et al. 2000) on a convex polytope: an edge (a, b) is
// collapsed to a point v on or outside the plane of every face around a and b. The faces around v
// then enclose the faces they replace (each tetrahedron (v, f) has v outside f, so the winding
// number grows or stays everywhere, as in the bounding mesh), and the hull of the new vertex set
// contains the old polytope. v minimises the added volume sum_f area_f (n_f.v - d_f), a
// 3-variable linear programme (Seidel's algorithm, below).
// The collapse made is the one whose v lies least beyond the starting hull (its bulge). Near the
// cap, each vertex in turn is then moved back inward as far as containing the input allows
// (tighten): the collapses alone only ever grow the polytope, from wherever they left it.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unordered_set>

#include "decompose_internal.hpp"
#include "excess.hpp"
#include "lp3.hpp"
#include "solid.hpp"

namespace safehull::detail {

double plane_excess(const std::vector<Plane>& planes, const Vec3& p) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const Plane& pl : planes) worst = std::max(worst, pl.n.dot(p) - pl.d);
  return worst;
}

static Polytope from_hull(const std::vector<Vec3>& points, const Hull3& hull) {
  Polytope out;
  std::vector<int> remap(points.size(), -1);
  for (int i : hull.vertices) {
    remap[i] = static_cast<int>(out.vertices.size());
    out.vertices.push_back(points[i]);
  }
  for (const Triangle& t : hull.faces) out.faces.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
  return out;
}

// Principal axes of a point set (columns), deterministic for the same input.
static Eigen::Matrix3d principal_axes(const std::vector<Vec3>& points) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(0) = -axes.col(0);
  return axes;
}

Polytope solid_hull(const std::vector<Vec3>& points, double thickness) {
  Hull3 hull = convex_hull(points, hull_epsilon(points));
  if (hull.dimension == 3) return from_hull(points, hull);
  if (hull.dimension < 0) return {};
  // Thicken along the principal directions in which the set is thinner than `thickness`: the
  // offsets go both ways, so the thickened hull contains the points.
  std::vector<Vec3> base;
  for (int i : hull.vertices) base.push_back(points[i]);
  const Eigen::Matrix3d axes = principal_axes(base);
  std::vector<Vec3> grown = base;
  for (int a = 0; a < 3; ++a) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Vec3& p : base) {
      const double s = axes.col(a).dot(p);
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
    if (hi - lo >= thickness) continue;
    const std::size_t n = grown.size();
    for (std::size_t i = 0; i < n; ++i) {
      grown.push_back(grown[i] + thickness * axes.col(a));
      grown[i] -= thickness * axes.col(a);
    }
  }
  hull = convex_hull(grown, hull_epsilon(grown));
  return from_hull(grown, hull);
}

// Bounding polytope along fixed directions: the principal box (8 vertices) or, for fewer
// vertices, a tetrahedron whose four planes support the points.
static Polytope bounding_shape(const std::vector<Vec3>& points, std::size_t max_vertices) {
  const Eigen::Matrix3d axes = principal_axes(points);
  std::vector<Vec3> normals;
  if (max_vertices >= 8) {
    for (int a = 0; a < 3; ++a) normals.push_back(axes.col(a)), normals.push_back(-axes.col(a));
  } else {
    const double s = 1.0 / std::sqrt(3.0);
    for (const Vec3& d : {Vec3(s, s, s), Vec3(s, -s, -s), Vec3(-s, s, -s), Vec3(-s, -s, s)})
      normals.push_back(axes * d);
  }
  std::vector<double> offsets;
  for (const Vec3& n : normals) {
    double d = -std::numeric_limits<double>::infinity();
    for (const Vec3& p : points) d = std::max(d, n.dot(p));
    offsets.push_back(d);
  }
  std::vector<Vec3> corners;
  const int m = static_cast<int>(normals.size());
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j)
      for (int k = j + 1; k < m; ++k) {
        Eigen::Matrix3d M;
        M.row(0) = normals[i], M.row(1) = normals[j], M.row(2) = normals[k];
        if (std::abs(M.determinant()) < 1e-6) continue;
        const Vec3 x = M.inverse() * Vec3(offsets[i], offsets[j], offsets[k]);
        bool inside = true;
        for (int f = 0; f < m && inside; ++f)
          inside = normals[f].dot(x) <= offsets[f] + 1e-9 * (std::abs(offsets[f]) + 1.0);
        if (inside) corners.push_back(x);
      }
  return from_hull(corners, convex_hull(corners, hull_epsilon(corners)));
}

namespace {

constexpr int kFinal = 4;
// Vertex counts up to this many over the cap may be reduced one collapse per round (see
// reduce_vertices): three times the cap at 16, where it was measured; at larger caps each
// round costs more, and a span that grew with the cap took the 10k torus at the defaults (32)
// from 0.80 s to 1.13 s of CPU.
constexpr std::size_t kSingleSpan = 48;
// The one-at-a-time reduction replaces the batched one only when its probed bulge is this much
// smaller: a small probed gain is within what the probes miss, and taken on every hull it costs
// more than it gains downstream (Robotiq 2F-85 inner knuckle, outer finger: 1.0 loses there).
constexpr double kSingleGain = 0.95;
// Given the worst probed bulge of a decomposition's hulls so far, the one-at-a-time reduction is
// only tried for hulls whose batched result reaches this fraction of it (see reduce_vertices).
// 0.8 took the 10k torus at the defaults, whose hulls are all alike, from 0.80 s to 1.2 s of
// CPU; 1.0 costs 0.88 s and keeps the icosphere 10k's gain at 16/16 (2.76% -> 2.36%).
constexpr double kNear = 1.0;

struct Collapse {
  bool feasible = false;
  // 4 (kFinal): cost final; else a lower bound, 0: from an earlier collapse of the edge, 1: the
  // bulge at v alone, 2: with the growth term too, 3: and the probes of the new faces.
  int stage = 0;
  Vec3 v = Vec3::Zero();
  double cost = std::numeric_limits<double>::infinity();
  double bulge = 0.0;   // outside the solid, at the probes made so far (stage 0: at most that)
  double weight = 1.0;  // of the growth in the cost
  double growth = 0.0;  // beyond the starting hull (stage >= 2)
  double reach = 0.0;   // the bulge with the probes of the new faces (stage 3)
  int near = -1;        // a distance hint for probes about v (see OutsideBound)
};

// The LP: minimise sum_f w_f n_f.v subject to n_f.v >= d_f for the star faces. `guess` is near
// the optimum (see lp_minimise).
Collapse place(const std::vector<Plane>& star, const std::vector<double>& weight, double tol,
               const Vec3& guess) {
  Collapse best;
  const int m = static_cast<int>(star.size());
  if (m == 0) return best;
  Vec3 centre = Vec3::Zero();
  for (const Plane& pl : star) centre += pl.d * pl.n;
  centre /= m;
  double scale = tol;
  for (const Plane& pl : star) scale = std::max(scale, std::abs(pl.d - pl.n.dot(centre)));
  thread_local std::vector<LpHalfSpace> cons;
  cons.clear();
  Vec3 c = Vec3::Zero();
  for (int i = 0; i < m; ++i) {
    cons.push_back({star[i].n, star[i].d});
    c += weight[i] * star[i].n;
  }
  Vec3 v;
  if (!lp_minimise(cons, c, centre, scale, tol, v, &guess)) return best;
  for (const Plane& pl : star)
    if (pl.n.dot(v) < pl.d - tol) return best;
  best.feasible = true;
  best.v = v;
  return best;
}

std::uint64_t mix(std::uint64_t h, std::uint64_t x) {
  h ^= x + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h;
}

}  // namespace

// The probes of a collapse and its growth beyond the starting hull (a pass over all of that
// hull's planes) are most of the reduction's time, and most collapses evaluated are never made
// (a neighbour goes first and changes their star). So a collapse first gets a lower bound of
// its cost, the bulge at its new vertex alone (the bulge is a maximum over probes that include
// it, and the growth term is >= 0); when that bound comes up among the candidates of a round,
// the growth term is added (grow), and when that comes up, the other probes are made (finish).
// Rounds then pick the same collapses, in the same order, as if every candidate were finished.
static void grow(Collapse& c, const std::vector<Plane>& planes, const std::vector<int>& faces,
                 const PlaneGroups& original, double tol) {
  // The probes see the new faces only while v stays behind every other face; past one, the
  // hull changes beyond the star, and the growth counts in full.
  bool beyond = false;
  for (std::size_t f = 0; f < planes.size() && !beyond; ++f)
    beyond = planes[f].n.dot(c.v) > planes[f].d + tol &&
             !std::binary_search(faces.begin(), faces.end(), static_cast<int>(f));
  c.weight = beyond ? 1.0 : 0.3;
  c.growth = std::max(0.0, original.excess(c.v));
  c.cost = c.bulge + c.weight * c.growth;
  c.stage = 2;
}

// The probes of the new faces around v: the centroids of the faces it forms with the star's
// rim edges (stage 3), then the midpoints of the edges it forms with the rim's vertices (final).
// Most collapses that get this far are still not made, and for most of those the faces' probes
// already lift the bound past the collapses that are, so the edges' probes wait for the bound.
static void finish(Collapse& c, const Polytope& cur, const std::vector<int>& faces, int u, int w,
                   const OutsideBound& outside) {
  int hint = c.near;  // the probes lie about v
  if (c.stage == 2) {
    double bulge = c.bulge;
    for (int f : faces) {
      const Triangle& t = cur.faces[f];
      for (int k = 0; k < 3; ++k) {
        const int a = t[k], b = t[(k + 1) % 3];
        if (a == u || a == w || b == u || b == w) continue;
        bulge =
            std::max(bulge, outside((c.v + cur.vertices[a] + cur.vertices[b]) / 3.0, bulge, hint));
      }
    }
    c.reach = bulge;
    c.cost = bulge + c.weight * c.growth;
    c.stage = 3;
    return;
  }
  double bulge = c.reach;
  std::vector<int> rim;
  for (int f : faces) {
    const Triangle& t = cur.faces[f];
    for (int k = 0; k < 3; ++k)
      if (t[k] != u && t[k] != w) rim.push_back(t[k]);
  }
  std::sort(rim.begin(), rim.end());
  rim.erase(std::unique(rim.begin(), rim.end()), rim.end());
  for (int a : rim) bulge = std::max(bulge, outside(0.5 * (c.v + cur.vertices[a]), bulge, hint));
  c.cost = bulge + c.weight * c.growth;
  c.stage = kFinal;
}

// The collapses only grow the polytope, each from where the last one left it, so it comes to
// circumscribe the input loosely. It only needs to contain the input's vertices: each vertex in
// turn moves inward to where the polytope's volume is least, its faces kept. That makes the
// containment of an input point, and the convexity at each edge, linear constraints on the
// vertex (the point lies on the inner side of the plane through it and a face's rim edge).
// Moving inward (below every face plane), a vertex only cuts off points in the pyramid over
// its star, so only points in that pyramid's box are constraints. A few sweeps, re-hulling
// between them.
// A monotone stand-in for the angle of (x, y) in [0, 4), cut along the positive x axis.
static double pseudo_angle(double x, double y) {
  if (y >= 0.0) return x >= 0.0 ? y / (x + y) : 1.0 - x / (y - x);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
}

static bool lex_less(const Vec3& a, const Vec3& b) {
  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
}

// `keep` sorted by lex_less.
static std::uint64_t point_hash(const Vec3& p) {
  std::uint64_t h = 0x84222325cbf29ce4ull;
  for (int a = 0; a < 3; ++a) {
    std::uint64_t bits;
    std::memcpy(&bits, &p[a], sizeof bits);
    h = mix(h, bits);
  }
  return h;
}

// The constraint of point p at the rim edge (a, b): p on the inner side of the plane through
// the edge and the vertex. False when p lies on the edge's line. Most of a vertex's constraints
// are implied by the two extreme ones of their edge and only checked once the vertex moves, so
// they are made only then (the same numbers each time).
static bool rim_constraint(const Vec3& a, const Vec3& b, const Vec3& p, LpHalfSpace& out) {
  const Vec3 e = b - a, u = p - a;
  Vec3 n = e.cross(u);
  const double len = n.norm();
  if (!(len > 1e-9 * e.norm() * u.norm())) return false;
  n /= len;
  out = {n, n.dot(a)};
  return true;
}

// `stuck` holds the local inputs (its position, its star and the vertices near it) of the
// vertices whose LP found no inward move: the far faces' planes join the LP only to keep the
// vertex inside the polytope, which a vertex that stays put is anyway, so the same local input
// gives the same answer, whatever changed elsewhere, and the LP is not run again.
static bool tighten(Polytope& cur, const std::vector<Vec3>& keep, double tol, int sweeps,
                    std::unordered_set<std::uint64_t>& stuck) {
  bool any = false;
  FaceStars around;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    const int nv = static_cast<int>(cur.vertices.size());
    around.build(nv, cur.faces);
    std::vector<Plane> planes = face_planes(cur.vertices, cur.faces);
    std::vector<LpHalfSpace> cons;
    std::vector<std::pair<const Vec3*, const Vec3*>> rims;  // the rim edges with constraints
    std::vector<const Vec3*> near;
    std::vector<std::uint64_t> parts;
    bool moved = false;
    for (int v = 0; v < nv; ++v) {
      std::vector<Vec3>& V = cur.vertices;
      if (around[v].size() < 3) continue;
      // A vertex that is itself a point to keep cannot move: the constraint of that point at
      // each rim edge is the opposite of its face plane's, so it pins the vertex to every
      // plane of its star.
      if (std::binary_search(keep.begin(), keep.end(), V[v], lex_less)) continue;
      Box box;
      box.min = box.max = V[v];
      for (int f : around[v])
        for (int k = 0; k < 3; ++k)
          box.min = box.min.cwiseMin(V[cur.faces[f][k]]),
          box.max = box.max.cwiseMax(V[cur.faces[f][k]]);
      const Vec3 lo = box.min.array() - tol, hi = box.max.array() + tol;
      near.clear();
      parts.clear();
      for (const Vec3& p : keep)
        if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) near.push_back(&p);
      for (int u = 0; u < nv; ++u)
        if (u != v && (V[u].array() >= lo.array()).all() && (V[u].array() <= hi.array()).all())
          near.push_back(&V[u]), parts.push_back(point_hash(V[u]));
      for (int f : around[v]) {
        const Triangle& t = cur.faces[f];
        parts.push_back(mix(mix(point_hash(V[t[0]]), point_hash(V[t[1]])), point_hash(V[t[2]])));
      }
      std::sort(parts.begin(), parts.end());
      std::uint64_t local = point_hash(V[v]);
      for (std::uint64_t x : parts) local = mix(local, x);
      if (stuck.count(local)) continue;
      stuck.insert(local);  // taken out again below if it moves
      cons.clear();
      rims.clear();
      for (const Plane& pl : planes) cons.push_back({-pl.n, -pl.d});
      Vec3 c = Vec3::Zero();
      for (int f : around[v]) {
        const Triangle& t = cur.faces[f];
        const int k = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
        const Vec3 &A = V[t[(k + 1) % 3]], &B = V[t[(k + 2) % 3]];
        c += (A - V[v]).cross(B - V[v]);
        const Vec3 e = B - A;
        // Every constraint of this rim edge is a plane through its line: across the line they
        // are half-planes through one point, each the half-turn counter-clockwise of its point,
        // and they meet in the wedge between the two extreme ones (when their points span less
        // than a half-turn). Only those two go to the LP; the others are implied.
        const Vec3 axis = e.normalized(), r = V[v] - A;
        const Vec3 across = r - axis * axis.dot(r);
        const double reach = across.norm();
        const Vec3 s = across / reach, w = axis.cross(s);
        const Vec3* lo = nullptr;
        const Vec3* hi = nullptr;
        double lo_key = std::numeric_limits<double>::infinity(), hi_key = -lo_key;
        LpHalfSpace hlo, hhi, h;
        for (const Vec3* p : near) {
          // Only a point that would be a new extreme needs its plane (a point on the edge's
          // line has none, and its key, 0 / 0, is never one).
          const Vec3 u = *p - A;
          const double key = pseudo_angle(w.dot(u), -s.dot(u));
          if (!(key < lo_key) && !(key > hi_key)) continue;
          if (!rim_constraint(A, B, *p, h)) continue;
          if (key < lo_key) lo_key = key, lo = p, hlo = h;
          if (key > hi_key) hi_key = key, hi = p, hhi = h;
        }
        if (!lo) continue;
        rims.emplace_back(&A, &B);
        // Normals are the points' directions turned a quarter-turn about the axis: the span
        // from the lowest to the highest is under a half-turn when they turn the same way.
        if (reach > 1e-9 * r.norm() && axis.dot(hlo.n.cross(hhi.n)) > 1e-9) {
          cons.push_back(hlo);
          if (hi != lo) cons.push_back(hhi);
        } else {
          for (const Vec3* p : near)
            if (rim_constraint(A, B, *p, h)) cons.push_back(h);
        }
      }
      Vec3 x;
      const double scale = std::max(tol, (box.max - box.min).maxCoeff());
      if (!lp_minimise(cons, c, V[v], scale, tol, x)) continue;
      if (!(c.dot(x - V[v]) < -tol * c.norm())) continue;
      bool ok = true;
      for (const LpHalfSpace& h : cons) ok = ok && h.n.dot(x) >= h.d - 2 * tol;
      LpHalfSpace h;
      for (const auto& [a, b] : rims)
        for (const Vec3* p : near)
          if (ok && rim_constraint(*a, *b, *p, h)) ok = h.n.dot(x) >= h.d - 2 * tol;
      if (!ok) continue;
      stuck.erase(local);
      V[v] = x;
      moved = true;
      for (int f : around[v]) planes[f] = face_planes(V, {cur.faces[f]})[0];
    }
    if (!moved) break;
    any = true;
    const Hull3 hull = convex_hull(cur.vertices, hull_epsilon(cur.vertices));
    if (hull.dimension < 3) break;
    cur = from_hull(cur.vertices, hull);
  }
  return any;
}

// Thin hulls. A cluster on a flat face of the solid has a flat hull, which solid_hull thickens
// into a slab; the collapses can only widen such a slab sideways (every new vertex lies outside
// the planes of its narrow side faces), so a disc of 30 rim points ends as an 8-sided prism
// whose corners stand off its rim (ATHLETE Ankle1 and Foot1 at 16 x 16: 4.2% to 4.6% of the
// diagonal, from hulls that bulge nothing). Most of the vertices belong on the rim instead:
// a polygon of k - 1 corners around the face and one apex behind it (a pyramid, reaching into
// the solid), or k - 2 corners and an apex each side, or k / 2 corners top and bottom (a
// prism). The polygon's sides are chosen from supporting lines of the face's outline, the
// cycle whose worst corner leaves the solid least, and the shape that leaves it least in the
// end (probed) replaces the collapses' result.
namespace {

using Vec2 = Eigen::Vector2d;

// The plane of a thin point set: n the thin direction, (u, w) coordinates in the plane.
struct ThinFrame {
  Vec3 n, u, w;
  double zlo = 0.0, zhi = 0.0;  // extent along n
  Vec3 lift(const Vec2& x, double z) const { return x.x() * u + x.y() * w + z * n; }
};

// A supporting line n.x <= c of the outline; `angle` the direction of n. It touches the
// outline from vertex `first` to vertex `last` (counter-clockwise; one vertex or an edge).
struct SideLine {
  Vec2 n;
  double c = 0.0, angle = 0.0;
  int first = 0, last = 0;
};

// Max and sum of a cycle's corner costs, compared max first.
struct CycleCost {
  double worst = std::numeric_limits<double>::infinity(), total = 0.0;
  bool operator<(const CycleCost& o) const {
    return worst != o.worst ? worst < o.worst : total < o.total;
  }
};

}  // namespace

// Ratio of thickness to width under which a hull counts as thin.
constexpr double kThin = 0.05;
constexpr double kPi = 3.14159265358979323846;

static double cross2(const Vec2& o, const Vec2& a, const Vec2& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Counter-clockwise hull of `pts` (Andrew's monotone chain), without vertices within `eps` of
// the previous one (the two faces of a thickened slab project onto each other).
static std::vector<Vec2> outline(std::vector<Vec2> pts, double eps) {
  std::sort(pts.begin(), pts.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() < b.y();
  });
  std::vector<Vec2> h(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], pts[i]) <= eps * eps) --k;
    h[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross2(h[k - 2], h[k - 1], pts[i]) <= eps * eps) --k;
    h[k++] = pts[i];
  }
  h.resize(k > 0 ? k - 1 : 0);
  std::vector<Vec2> out;
  for (const Vec2& p : h)
    if (out.empty() || (p - out.back()).norm() > eps) out.push_back(p);
  while (out.size() > 1 && (out.front() - out.back()).norm() <= eps) out.pop_back();
  return out;
}

// The frame of `start` when it is thin (its thinnest principal extent under kThin of the
// next), else false.
static bool thin_frame(const Polytope& start, ThinFrame& f) {
  const Eigen::Matrix3d axes = principal_axes(start.vertices);  // ascending spread
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::numeric_limits<double>::infinity(), hi[a] = -lo[a];
    for (const Vec3& p : start.vertices) {
      const double s = axes.col(a).dot(p);
      lo[a] = std::min(lo[a], s), hi[a] = std::max(hi[a], s);
    }
  }
  if (!(hi[0] - lo[0] <= kThin * (hi[1] - lo[1]))) return false;
  f.n = axes.col(0), f.u = axes.col(1), f.w = axes.col(2);
  f.zlo = lo[0], f.zhi = hi[0];
  return true;
}

// Candidate sides: each edge's line, and at each vertex the line halfway between its edges'
// (a polygon of fewer sides than the outline turns at more than edge directions).
static std::vector<SideLine> side_lines(const std::vector<Vec2>& ring,
                                        const std::vector<Vec2>& pts) {
  const std::size_t m = ring.size();
  std::vector<Vec2> normals;
  for (std::size_t i = 0; i < m; ++i) {
    const Vec2 e = ring[(i + 1) % m] - ring[i];
    normals.push_back(Vec2(e.y(), -e.x()).normalized());
  }
  std::vector<SideLine> lines;
  for (std::size_t i = 0; i < m; ++i)
    for (int at_vertex = 0; at_vertex < 2; ++at_vertex) {
      SideLine l;
      l.n = at_vertex ? Vec2((normals[i] + normals[(i + 1) % m]).normalized()) : normals[i];
      l.c = -std::numeric_limits<double>::infinity();
      for (const Vec2& p : pts) l.c = std::max(l.c, l.n.dot(p));
      l.angle = std::atan2(l.n.y(), l.n.x());
      l.first = static_cast<int>(at_vertex ? (i + 1) % m : i);
      l.last = static_cast<int>((i + 1) % m);
      lines.push_back(l);
    }
  std::sort(lines.begin(), lines.end(),
            [](const SideLine& a, const SideLine& b) { return a.angle < b.angle; });
  // Lines of one direction are one line (the same support), and their corner is undefined.
  std::vector<SideLine> out;
  for (const SideLine& l : lines)
    if (out.empty() || l.angle - out.back().angle > 1e-9) out.push_back(l);
  while (out.size() > 1 && out.front().angle + 2.0 * kPi - out.back().angle <= 1e-9) out.pop_back();
  return out;
}

static Vec2 corner(const SideLine& a, const SideLine& b) {
  const double det = a.n.x() * b.n.y() - a.n.y() * b.n.x();
  return Vec2(a.c * b.n.y() - b.c * a.n.y(), a.n.x() * b.c - b.n.x() * a.c) / det;
}

static double ring_distance(const std::vector<Vec2>& ring, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Vec2 a = ring[i], e = ring[(i + 1) % ring.size()] - a;
    const double t = std::clamp(e.dot(p - a) / e.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * e - p).norm());
  }
  return best;
}

// The largest probed distance outside the solid along the polygon's side from corner x back to
// where its line touches the outline, at `touch` (in the plane at height z): a corner over the
// solid can still have sides that pass outside it.
static double side_bulge(const Vec2& x, const Vec2& touch, const ThinFrame& f, double z,
                         double width, const OutsideBound& outside, int& hint) {
  const int steps =
      std::clamp(static_cast<int>(std::ceil((x - touch).norm() / (0.01 * width))), 1, 8);
  double worst = 0.0;
  for (int q = 0; q < steps; ++q)
    worst = std::max(worst, outside(f.lift(x + (touch - x) * (double(q) / steps), z), worst, hint));
  return worst;
}

// For each side count m in [3, most], the cycle of at most m lines (ascending indices, once
// round) whose worst corner leaves the solid least (probed in the mid plane), or empty.
static std::vector<std::vector<int>> best_cycles(const std::vector<SideLine>& lines,
                                                 const std::vector<Vec2>& ring, const ThinFrame& f,
                                                 int most, const OutsideBound& outside) {
  const int L = static_cast<int>(lines.size());
  Vec2 lo = ring[0], hi = ring[0];
  for (const Vec2& p : ring) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double width = (hi - lo).maxCoeff();
  const double turn = 2.0 * kPi;
  const auto gap = [&](int i, int j) {  // angle from line i to line j (j after i)
    const double d = lines[j].angle - lines[i].angle;
    return d > 0.0 ? d : d + turn;
  };
  // reach[i]: how many lines after i still meet it on the polygon's side (under a half-turn).
  std::vector<int> reach(L, 0);
  for (int i = 0; i < L; ++i)
    while (reach[i] + 1 < L && gap(i, (i + reach[i] + 1) % L) < kPi - 1e-6) ++reach[i];
  // Corner costs, made once: cost[i * L + t] for line i and the t-th line after it.
  const double zc = 0.5 * (f.zlo + f.zhi);
  std::vector<CycleCost> cost(static_cast<std::size_t>(L) * L);
  int hint = -1;
  for (int i = 0; i < L; ++i)
    for (int t = 1; t <= reach[i]; ++t) {
      const SideLine &a = lines[i], &b = lines[(i + t) % L];
      const Vec2 x = corner(a, b);
      CycleCost& c = cost[static_cast<std::size_t>(i) * L + t];
      c.worst = side_bulge(x, ring[a.last], f, zc, width, outside, hint);
      c.worst = std::max(c.worst, side_bulge(x, ring[b.first], f, zc, width, outside, hint));
      c.total = ring_distance(ring, x);
    }
  const auto combine = [](const CycleCost& a, const CycleCost& b) {
    return CycleCost{std::max(a.worst, b.worst), a.total + b.total};
  };
  std::vector<CycleCost> best(most + 1);
  std::vector<std::vector<int>> cycles(most + 1);
  // Every cycle has a line in any half-turn of directions, so starting in the first suffices.
  std::vector<CycleCost> at(static_cast<std::size_t>(most) * L);
  std::vector<int> from(static_cast<std::size_t>(most) * L, -1);
  for (int s = 0; s < L && lines[s].angle - lines[0].angle < kPi; ++s) {
    // at[c * L + t]: the best chain of c corners from line s to line s + t.
    std::fill(at.begin(), at.end(), CycleCost{});
    at[0] = CycleCost{0.0, 0.0};
    for (int c = 0; c + 1 < most; ++c)
      for (int t = 0; t < L; ++t) {
        const CycleCost& here = at[static_cast<std::size_t>(c) * L + t];
        if (!std::isfinite(here.worst)) continue;
        const int i = (s + t) % L;
        for (int d = 1; d <= reach[i] && t + d < L; ++d) {
          const CycleCost next = combine(here, cost[static_cast<std::size_t>(i) * L + d]);
          const std::size_t to = static_cast<std::size_t>(c + 1) * L + t + d;
          if (next < at[to]) at[to] = next, from[to] = t;
        }
      }
    for (int c = 2; c < most; ++c)
      for (int t = 1; t < L; ++t) {
        const CycleCost& here = at[static_cast<std::size_t>(c) * L + t];
        const int i = (s + t) % L, back = L - t;
        if (!std::isfinite(here.worst) || back > reach[i]) continue;
        const CycleCost total = combine(here, cost[static_cast<std::size_t>(i) * L + back]);
        if (!(total < best[c + 1])) continue;
        best[c + 1] = total;
        std::vector<int>& cycle = cycles[c + 1];
        cycle.clear();
        for (int k = c, u = t; k >= 0; u = from[static_cast<std::size_t>(k) * L + u], --k)
          cycle.push_back((s + u) % L);
        std::reverse(cycle.begin(), cycle.end());
      }
  }
  // At most m sides: the best of every count up to m.
  for (int m = 4; m <= most; ++m)
    if (best[m - 1] < best[m]) best[m] = best[m - 1], cycles[m] = cycles[m - 1];
  return cycles;
}

// Largest probed distance outside the solid over a grid on each face (with the vertices, edge
// sixths and face centres), or some value above `stop` once one exceeds it.
static double probed_bulge(const Polytope& p, const OutsideBound& outside, double stop) {
  constexpr int kGrid = 6;
  double worst = 0.0;
  int hint = -1;
  for (const Triangle& t : p.faces) {
    const Vec3 &a = p.vertices[t[0]], &b = p.vertices[t[1]], &c = p.vertices[t[2]];
    for (int i = 0; i <= kGrid; ++i)
      for (int j = 0; i + j <= kGrid; ++j) {
        const Vec3 q = a + (b - a) * (double(i) / kGrid) + (c - a) * (double(j) / kGrid);
        worst = std::max(worst, outside(q, worst, hint));
        if (worst > stop) return worst;
      }
  }
  return worst;
}

// The polytope of `corners` (2D, in the frame) scaled by `s` about `a` at height z, with
// `apexes` (3D); it contains `start` by construction, made sure of against rounding.
static Polytope thin_shape(const ThinFrame& f, const std::vector<Vec2>& corners, const Vec2& a,
                           double s, const std::vector<double>& levels,
                           const std::vector<double>& apexes, const Polytope& start, double tol) {
  std::vector<Vec3> pts;
  for (double z : levels)
    for (const Vec2& x : corners) pts.push_back(f.lift(a + s * (x - a), z));
  for (double z : apexes) pts.push_back(f.lift(a, z));
  const Hull3 hull = convex_hull(pts, hull_epsilon(pts));
  if (hull.dimension < 3) return {};
  Polytope out = from_hull(pts, hull);
  grow_to_contain(out, start.vertices, tol);
  return out;
}

// The best thin shape of at most `cap` vertices whose probed bulge is under `stop` (empty if
// none is), and that bulge in `stop`.
static Polytope thin_reduction(const Polytope& start, const ThinFrame& f, std::size_t cap,
                               const OutsideBound& outside, double tol, double& stop) {
  std::vector<Vec2> pts;
  for (const Vec3& p : start.vertices) pts.emplace_back(f.u.dot(p), f.w.dot(p));
  Vec2 lo = pts[0], hi = pts[0];
  for (const Vec2& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double width = (hi - lo).maxCoeff();
  const std::vector<Vec2> ring = outline(pts, 1e-9 * width);
  if (ring.size() < 3) return {};
  const std::vector<SideLine> lines = side_lines(ring, pts);
  const int most = static_cast<int>(cap) - 1;
  const std::vector<std::vector<int>> cycles = best_cycles(lines, ring, f, most, outside);
  Vec2 a = Vec2::Zero();
  for (const Vec2& p : ring) a += p;
  a /= static_cast<double>(ring.size());
  const auto polygon = [&](int m) {
    std::vector<Vec2> corners;
    const std::vector<int>& cycle = cycles[m];
    for (std::size_t i = 0; i < cycle.size(); ++i)
      corners.push_back(corner(lines[cycle[i]], lines[cycle[(i + 1) % cycle.size()]]));
    return corners;
  };
  const double T = f.zhi - f.zlo, zmid = 0.5 * (f.zlo + f.zhi);
  Polytope best;
  const auto consider = [&](Polytope p, double floor) {
    if (p.vertices.empty() || p.vertices.size() > cap) return floor;
    const double b = probed_bulge(p, outside, std::min(stop, floor));
    if (b < stop) stop = b, best = std::move(p);
    return b;
  };
  // A cone over the polygon holds the slab when the polygon is the outline scaled by
  // (T + h) / h, h the apex's height beyond the slab (or (T / 2 + h) / h, the polygon in the
  // middle): the corners move out by T / h of their reach. A low apex keeps the faces by the
  // face, a high one the corners, and one that reaches into the solid covers the interior
  // behind the face, which other hulls must grow to cover otherwise (Ankle1: a hull grew from
  // 0.35% to 3.1% to fill what shallow cones over its two end faces left). So from where the
  // scale costs 0.2% of the width, the apex rises while the bulge stays within 2% of the
  // least found, and the highest such apex is kept.
  const auto cones = [&](int sides, int kind) {
    if (sides < 3 || cycles[sides].empty()) return;
    const std::vector<Vec2> c = polygon(sides);
    double reach = 0.0;
    for (const Vec2& x : c) reach = std::max(reach, (x - a).norm());
    const double slab = kind == 2 ? 0.5 * T : T;
    double least = std::numeric_limits<double>::infinity();
    Polytope chosen;
    for (double h = std::max(4.0 * slab, slab * reach / (2e-3 * width)); h <= width; h *= 2.0) {
      const double s = (slab + h) / h;
      Polytope p = kind == 0   ? thin_shape(f, c, a, s, {f.zhi}, {f.zlo - h}, start, tol)
                   : kind == 1 ? thin_shape(f, c, a, s, {f.zlo}, {f.zhi + h}, start, tol)
                               : thin_shape(f, c, a, s, {zmid}, {f.zlo - h, f.zhi + h}, start, tol);
      if (p.vertices.empty() || p.vertices.size() > cap) continue;
      const double limit = 1.02 * least + 1e-9 * width;
      const double b = probed_bulge(p, outside, limit);
      if (b > limit) {
        if (b > 1.5 * least) break;
        continue;
      }
      least = std::min(least, b);
      chosen = std::move(p);
    }
    if (!chosen.vertices.empty())
      consider(std::move(chosen), std::numeric_limits<double>::infinity());
  };
  cones(most, 0);
  cones(most, 1);
  cones(most - 1, 2);
  const int half = static_cast<int>(cap / 2);
  if (half >= 3 && !cycles[half].empty())
    consider(thin_shape(f, polygon(half), a, 1.0, {f.zlo, f.zhi}, {}, start, tol),
             std::numeric_limits<double>::infinity());
  return best;
}

namespace {

// A collapse cached by persistent edge (ascending), valid while both ends keep the same faces
// around them (the signature).
struct Cached {
  std::pair<std::int64_t, std::int64_t> key;
  std::uint64_t signature;
  Collapse c;
};

// What the collapses carry from one round to the next: all a run needs to go on from there.
struct CollapseState {
  Polytope cur;
  std::vector<std::int64_t> ids;  // persistent vertex ids
  std::int64_t next_id = 0;
  std::vector<Cached> cache;                // by key
  std::unordered_set<std::uint64_t> stuck;  // see tighten
  // After a tighten that moved vertices every collapse is evaluated afresh: a cached one whose
  // star is unchanged still had its weight (whether it reaches past another face) judged
  // against faces that have moved, and keeping those made the hulls measurably looser
  // (icosphere 10k at 16 x 32: certified 1.33% against 1.03% of the diagonal).
  bool retightened = false;
  int last_near = -1;  // the nearest triangle of the last probe, a hint for the next
};

}  // namespace

// The collapses (see the top), from `start` with more than `max_vertices` (>= 4) vertices;
// `single`: one collapse per round within kSingleSpan of the cap. Batched and single rounds
// differ only there, so `fork`, when given, receives the batched run's state at the first round
// within kSingleSpan of the cap, and a single run starts from it (made the same way, so the same
// result as from `start`, without redoing the rounds above).
static Polytope collapse_vertices(const Polytope& start, std::size_t max_vertices,
                                  const OutsideBound* outside, bool single, CollapseState* fork) {
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : start.vertices) centroid += p;
  const PlaneGroups original(face_planes(start.vertices, start.faces),
                             centroid / static_cast<double>(start.vertices.size()));
  Box box;
  box.min = box.max = start.vertices[0];
  for (const Vec3& p : start.vertices) box.min = box.min.cwiseMin(p), box.max = box.max.cwiseMax(p);
  const double tol = 1e-12 * std::max(box.diagonal(), box.max.cwiseAbs().maxCoeff());

  std::vector<Vec3> keep = start.vertices;
  std::sort(keep.begin(), keep.end(), lex_less);
  const bool resume = single && fork;
  CollapseState state;
  if (resume) {
    state = std::move(*fork);
  } else {
    state.cur = start;
    state.ids.resize(start.vertices.size());
    for (std::size_t i = 0; i < state.ids.size(); ++i) state.ids[i] = static_cast<std::int64_t>(i);
    state.next_id = static_cast<std::int64_t>(state.ids.size());
  }
  Polytope& cur = state.cur;
  std::vector<std::int64_t>& ids = state.ids;
  std::int64_t& next_id = state.next_id;
  std::vector<Cached>& cache = state.cache;
  std::unordered_set<std::uint64_t>& stuck = state.stuck;
  bool& retightened = state.retightened;
  int& last_near = state.last_near;
  bool forked = resume;
  std::vector<Cached> next;
  std::vector<std::pair<std::pair<std::int64_t, std::int64_t>, std::pair<int, int>>> edges;
  std::vector<Plane> star;
  std::vector<double> weight;

  FaceStars around;
  std::vector<int> star_faces;
  while (cur.vertices.size() > max_vertices) {
    const int nv = static_cast<int>(cur.vertices.size());
    if (!forked && fork && static_cast<std::size_t>(nv) <= max_vertices + kSingleSpan) {
      *fork = state;
      forked = true;
    }
    around.build(nv, cur.faces);
    const std::vector<Plane> planes = face_planes(cur.vertices, cur.faces);
    std::vector<double> area(cur.faces.size());
    for (std::size_t f = 0; f < cur.faces.size(); ++f) {
      const Triangle& t = cur.faces[f];
      area[f] = 0.5 * (cur.vertices[t[1]] - cur.vertices[t[0]])
                          .cross(cur.vertices[t[2]] - cur.vertices[t[0]])
                          .norm();
    }
    std::vector<std::uint64_t> signature(nv, 0);
    std::vector<std::array<std::int64_t, 3>> faces;
    for (int v = 0; v < nv; ++v) {
      faces.clear();
      for (int f : around[v]) {
        std::array<std::int64_t, 3> t = {ids[cur.faces[f][0]], ids[cur.faces[f][1]],
                                         ids[cur.faces[f][2]]};
        std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
        faces.push_back(t);
      }
      std::sort(faces.begin(), faces.end());
      std::uint64_t h = 1469598103934665603ull;
      for (const auto& t : faces)
        for (std::int64_t x : t) h = mix(h, static_cast<std::uint64_t>(x));
      signature[v] = h;
    }
    auto star_of = [&](int u, int w) -> const std::vector<int>& {
      star_faces.assign(around[u].begin(), around[u].end());
      star_faces.insert(star_faces.end(), around[w].begin(), around[w].end());
      std::sort(star_faces.begin(), star_faces.end());
      star_faces.erase(std::unique(star_faces.begin(), star_faces.end()), star_faces.end());
      return star_faces;
    };
    struct Option {
      double cost;
      int u, w;
      Collapse* c;
    };
    // Cheapest first, ties by persistent edge: the order the round takes candidates in.
    const auto later = [&](const Option& x, const Option& y) {
      if (x.cost != y.cost) return x.cost > y.cost;
      return std::make_pair(ids[x.u], ids[x.w]) > std::make_pair(ids[y.u], ids[y.w]);
    };
    std::vector<Option> options;
    edges.clear();
    for (const Triangle& t : cur.faces)
      for (int k = 0; k < 3; ++k) {
        int u = t[k], w = t[(k + 1) % 3];
        if (ids[u] > ids[w]) std::swap(u, w);
        edges.push_back({{ids[u], ids[w]}, {u, w}});
      }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    next.clear();
    next.reserve(edges.size());  // no reallocation below: the options point into it
    for (const auto& [key, uw] : edges) {
      {
        const int u = uw.first, w = uw.second;
        const std::uint64_t sig = mix(signature[u], signature[w]);
        Collapse c;
        const auto at =
            std::lower_bound(cache.begin(), cache.end(), key,
                             [](const Cached& x, const std::pair<std::int64_t, std::int64_t>& k) {
                               return x.key < k;
                             });
        const Cached* hit = at != cache.end() && at->key == key ? &*at : nullptr;
        if (hit && hit->signature == sig && !retightened) {
          c = hit->c;
        } else {
          const std::vector<int>& faces = star_of(u, w);
          star.clear();
          weight.clear();
          for (int f : faces) star.push_back(planes[f]), weight.push_back(area[f]);
          // The optimum lies on the planes the edge's earlier optimum nearly met, as a rule,
          // and otherwise often on those the edge's midpoint lies deepest behind.
          const bool earlier = hit && hit->c.feasible;
          c = place(star, weight, tol,
                    earlier ? hit->c.v : Vec3(0.5 * (cur.vertices[u] + cur.vertices[w])));
          if (c.feasible && !outside) {
            c.cost = std::max(0.0, original.excess(c.v));
            c.stage = kFinal;
          } else if (c.feasible) {
            // What the user sees is how far the hull leaves the solid, not how far it grows:
            // growth inside the solid is nearly free. Probed at the new vertex here, and at
            // the edge midpoints and face centroids it will form with the star's rim when
            // the bound comes up (finish). The distance outside is 1-Lipschitz, so until then
            // an earlier collapse of the same edge bounds it from below, probed or bounded.
            c.bulge = 0.0;
            if (hit && hit->c.feasible) {
              const Collapse& old = hit->c;
              c.bulge = std::max(0.0, old.bulge - (c.v - old.v).norm());
              c.near = old.near;
            }
            c.cost = c.bulge;
            c.stage = 0;
          }
        }
        next.push_back({key, sig, c});
        if (c.feasible) options.push_back({c.cost, u, w, &next.back().c});
      }
    }
    cache.swap(next);  // the vectors' storage moves with them: the options still point at it
    retightened = false;
    if (options.empty()) return bounding_shape(cur.vertices, max_vertices);
    std::make_heap(options.begin(), options.end(), later);
    // Collapses whose stars share no face are independent: each replaces faces the others leave
    // alone, so several are made per round (cheapest first), then the hull is rebuilt once.
    // `single` near the cap: one per round, each priced on the hull (tightened) that the last
    // one left rather than on the one before it (see reduce_vertices).
    const std::size_t budget = single && static_cast<std::size_t>(nv) <= max_vertices + kSingleSpan
                                   ? 1
                                   : std::max<std::size_t>(1, (nv - max_vertices) / 4);
    std::vector<char> face_used(cur.faces.size(), 0), gone(nv, 0);
    std::vector<Vec3> added;
    // Only collapses nearly as cheap as the best join a round, so batching costs little quality.
    double limit = std::numeric_limits<double>::infinity();
    while (!options.empty() && added.size() < budget) {
      std::pop_heap(options.begin(), options.end(), later);
      Option o = options.back();
      options.pop_back();
      if (!added.empty() && o.cost > limit) break;  // exact costs are no lower than bounds
      if (o.c->stage < kFinal) {
        if (o.c->stage == 0) {
          if (o.c->near < 0) o.c->near = last_near;
          o.c->bulge = (*outside)(o.c->v, 0.0, o.c->near);
          last_near = o.c->near;
          o.c->cost = o.c->bulge;
          o.c->stage = 1;
        } else if (o.c->stage == 1) {
          grow(*o.c, planes, star_of(o.u, o.w), original, tol);
        } else {
          finish(*o.c, cur, star_of(o.u, o.w), o.u, o.w, *outside);
        }
        o.cost = o.c->cost;
        options.push_back(o);
        std::push_heap(options.begin(), options.end(), later);
        continue;
      }
      if (added.empty()) limit = 1.5 * o.cost + 1e-9 * box.diagonal();
      bool free = true;
      for (int x : {o.u, o.w})
        for (int f : around[x]) free = free && !face_used[f];
      if (!free) continue;
      for (int x : {o.u, o.w})
        for (int f : around[x]) face_used[f] = 1;
      gone[o.u] = gone[o.w] = 1;
      added.push_back(o.c->v);
    }
    std::vector<Vec3> points;
    std::vector<std::int64_t> point_ids;
    for (int v = 0; v < nv; ++v)
      if (!gone[v]) points.push_back(cur.vertices[v]), point_ids.push_back(ids[v]);
    for (const Vec3& v : added) points.push_back(v), point_ids.push_back(next_id++);
    const Hull3 hull = convex_hull(points, hull_epsilon(points));
    if (hull.dimension < 3) return bounding_shape(cur.vertices, max_vertices);
    cur = from_hull(points, hull);
    ids.clear();
    for (int i : hull.vertices) ids.push_back(point_ids[i]);
    // Near the cap, where the collapses left are few and each moves far, the polytope is
    // tightened after every round, so that the next collapses start from where it must be.
    if (cur.vertices.size() <= 2 * max_vertices) {
      std::vector<std::pair<Vec3, std::int64_t>> before;
      for (std::size_t i = 0; i < cur.vertices.size(); ++i)
        before.emplace_back(cur.vertices[i], ids[i]);
      const auto first_less = [](const std::pair<Vec3, std::int64_t>& a,
                                 const std::pair<Vec3, std::int64_t>& b) {
        return lex_less(a.first, b.first);
      };
      std::sort(before.begin(), before.end(), first_less);
      if (tighten(cur, keep, tol, 1, stuck)) {
        retightened = true;
        // Moved vertices are new vertices (their cached collapses are stale, and so are those
        // of their neighbours, whose faces change ids); the others keep theirs.
        ids.clear();
        for (const Vec3& v : cur.vertices) {
          const auto it = std::lower_bound(before.begin(), before.end(),
                                           std::make_pair(v, std::int64_t{0}), first_less);
          ids.push_back(it != before.end() && it->first == v ? it->second : next_id++);
        }
      }
    }
  }
  tighten(cur, keep, tol, 4, stuck);
  return cur;
}

// The thin shape (see thin_reduction) whose probed bulge is under `stop` (then updated), or empty.
static Polytope thin_candidate(const Polytope& start, std::size_t max_vertices,
                               const OutsideBound& outside, double& stop) {
  ThinFrame frame;
  if (!thin_frame(start, frame)) return {};
  Box box;
  box.min = box.max = start.vertices[0];
  for (const Vec3& p : start.vertices) box.min = box.min.cwiseMin(p), box.max = box.max.cwiseMax(p);
  const double tol = 1e-12 * std::max(box.diagonal(), box.max.cwiseAbs().maxCoeff());
  return thin_reduction(start, frame, max_vertices, outside, tol, stop);
}

Polytope reduce_vertices(const Polytope& start, std::size_t max_vertices,
                         const OutsideBound* outside, double* worst) {
  max_vertices = std::max<std::size_t>(max_vertices, 4);
  if (start.vertices.size() <= max_vertices) return start;
  const bool both = outside && start.vertices.size() >= max_vertices + 8;
  CollapseState fork;
  Polytope reduced = collapse_vertices(start, max_vertices, outside, false, both ? &fork : nullptr);
  if (!outside) return reduced;
  double stop = probed_bulge(reduced, *outside, std::numeric_limits<double>::infinity());
  // Batched rounds near the cap price each collapse on a hull that the others of its round then
  // change; collapsing one at a time there is better on some hulls and worse on others, so both
  // are made and the one-at-a-time result kept when it leaves the solid clearly less (probed,
  // kSingleGain). Below 8 vertices over the cap the rounds hold one collapse anyway.
  // A decomposition bulges as much as its worst hull, so given `worst` the second run is only
  // made for a hull whose batched result reaches it (kNear): made for every hull it doubled
  // the reduction's time, and changing hulls far below the worst only moved the result by
  // chance (the demo's wrist_roll 3.75% -> 3.78%, the Robotiq 2F-85 visual base 3.52% -> 3.39%
  // through the voids the other hulls left, both at 16/16). Nor for the first hull, with no
  // worst to reach yet: each decomposition tried (see decompose) starts one, and trying them
  // cost the ATHLETE Thigh 16/16 1.39 times the instructions, where 1.06 remain.
  // The batched run forks before it returns early (no collapse left, a flat hull) unless it
  // did so above kSingleSpan over the cap, where a single run would have done the same.
  const bool near = !worst || (*worst > 0.0 && stop >= kNear * *worst);
  if (both && near && !fork.cur.vertices.empty()) {
    Polytope single = collapse_vertices(start, max_vertices, outside, true, &fork);
    const double b = probed_bulge(single, *outside, stop);
    if (b < kSingleGain * stop) reduced = std::move(single), stop = b;
  }
  Polytope thin = thin_candidate(start, max_vertices, *outside, stop);
  if (worst) *worst = std::max(*worst, stop);
  return thin.vertices.empty() ? reduced : thin;
}

double grow_to_contain(Polytope& hull, const std::vector<Vec3>& points, double tol) {
  if (hull.vertices.empty()) return 0.0;
  Vec3 c = Vec3::Zero();
  for (const Vec3& v : hull.vertices) c += v;
  c /= static_cast<double>(hull.vertices.size());
  double total = 0.0;
  for (int round = 0; round < 20; ++round) {
    const std::vector<Plane> planes = face_planes(hull.vertices, hull.faces);
    double need = 0.0;
    for (const Vec3& p : points)
      for (const Plane& pl : planes) {
        const double excess = pl.n.dot(p) - pl.d;
        const double depth = pl.d - pl.n.dot(c);
        if (excess > tol && depth > 0.0) need = std::max(need, excess / depth);
      }
    if (need == 0.0) return total;
    // A little more than needed, so that the rounding of the scaled vertices cannot undo it.
    const double s = need * 1.01 + 4.0 * std::numeric_limits<double>::epsilon();
    for (Vec3& v : hull.vertices) v = c + (1.0 + s) * (v - c);
    total = (1.0 + total) * (1.0 + s) - 1.0;
  }
  return total;
}

}  // namespace safehull::detail
