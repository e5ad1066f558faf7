// The evaluation of a candidate union of two clusters (see segment.cpp): the convex hull of
// their cached hull vertices, the rays from their vertices to its boundary, and the samples of
// its new faces that measure how far it bulges beyond the solid.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "segment_estimate.hpp"
#include "segmenter.hpp"

namespace safehull::detail::segmentation {
namespace {

// New hull faces longer than kGridFaces thresholds also get a grid of samples, kGridSide a side
// (see concavity). Measured: 2 thresholds and up to 12 a side cost +11% segmentation
// instructions and reshuffle the bunny and the torus 10k; 8 and 8 change only hulls that span
// a hole.
constexpr double kGridFaces = 8.0;
constexpr int kGridSide = 8;

// Line bounds above this many thresholds that would raise a union's bulge are replaced by the
// exact distance. A sample on a hull face in the plane of a flat face of the part (the bottom of
// the demo's base, over its bore or a bolt hole) has its x and y lines in that plane, where
// they only graze the surface and find a crossing far away: 27% of the diagonal for a point
// 1 mm from a hole's wall. Such a sample priced honest unions above the union bridging the
// bore, which then went first. Exact distances at a few samples are lower bounds of a face's
// bulge where line bounds were upper ones, so near the threshold they would only reshuffle the
// merge order: measured, from 1 threshold the bunny at 16/16 goes from 2.87% to 3.56%, from 2
// or 3 it is unchanged. From 3 rather than 2: the demo's links sum to about the same bulge as
// before besides the base (72.0% over 14 runs against 72.5%; from 2, 74.9%), the gripper's
// palm 5.1% -> 3.9%, the tool flange 3.3% -> 4.0%. The torus 10k makes no exact query more.
constexpr double kExactAbove = 3.0;

// The grid spacing of exact_bulge, in thresholds: a face's bulge is within it of its samples'.
// Measured on the demo links: 0.25 takes the base from 4.37% to 3.92% but the Robotiq base
// from 3.39% to 3.53%, at twice the samples.
constexpr double kNearStep = 0.5;

// Bulges below this many thresholds are not told apart by exact_bulge (faces that cannot
// reach it are skipped): the unions near the cap that matter bulge more, and the aspect and
// size terms rank the rest.
constexpr double kNearLow = 0.25;

// Barycentric weights of the bulge samples of a new hull face (see Segmenter::concavity).
constexpr double kSampleWeights[4][3] = {{0.3361, 0.3307, 0.3332},
                                         {0.6673, 0.1709, 0.1618},
                                         {0.1583, 0.6691, 0.1726},
                                         {0.1697, 0.1629, 0.6674}};

// The hull of a flat point set made solid: each point split in two, `e` either side of the plane
// with normal `n`, so that rays along the plane have walls to hit. Points [m, 2m) of the grown
// set are the copies of [0, m).
Hull3 thickened_hull(std::vector<Vec3>& points, const Vec3& n, double e) {
  const std::size_t m = points.size();
  for (std::size_t i = 0; i < m; ++i) {
    points.push_back(points[i] + e * n);
    points[i] -= e * n;
  }
  return convex_hull(points, hull_epsilon(points));
}

}  // namespace

// The bulge samples of one new hull face, raising `bulge` to the largest outside bound above
// it. The centroid and three points towards the corners, at barycentric weights no lattice
// edge passes through: on an edge of the mesh the line tests may count a crossing twice or not
// at all and report a point a diagonal away (the samples of a flat union of two grid triangles
// fell on the other diagonal of their square).
void Segmenter::sample_face(const Vec3& p0, const Vec3& p1, const Vec3& p2, double edge2,
                            double& bulge) {
  for (const auto& w : kSampleWeights)
    bulge = std::max(bulge, outside(w[0] * p0 + w[1] * p1 + w[2] * p2, bulge));
  // A face much longer than the threshold may span a hole between its four samples: the hull
  // of a ring around a bore (the flange of the demo's base, whose union of two half rings
  // scored 0.7% and bridged the bore, of radius 22 mm: 9.6% of the diagonal). A grid over it
  // at the same generic offsets.
  if (std::sqrt(edge2) <= kGridFaces * options_.concavity) return;
  const Vec3 du = (p1 - p0) / kGridSide, dv = (p2 - p0) / kGridSide;
  for (int i = 0; i < kGridSide; ++i)
    for (int j = 0; i + j < kGridSide; ++j)
      bulge = std::max(
          bulge,
          outside(p0 + (i + kSampleWeights[0][1]) * du + (j + kSampleWeights[0][2]) * dv, bulge));
}

void Segmenter::hull_union(int ia, int ib, Union& u, std::vector<int>* hull_out, double* reduction,
                           double known) {
  const Cluster& a = clusters_[ia];
  const Cluster& b = clusters_[ib];
  const auto& V = mesh_.vertices;
  u.ids.clear();
  std::set_union(a.hull.begin(), a.hull.end(), b.hull.begin(), b.hull.end(),
                 std::back_inserter(u.ids));
  u.points.clear();
  for (int v : u.ids) u.points.push_back(V[v]);
  u.done = true;
  u.rays = 0.0;
  Hull3 hull = convex_hull(u.points, hull_epsilon(u.points));
  if (hull_out) {
    hull_out->clear();
    for (int i : hull.vertices) hull_out->push_back(u.ids[i]);
  }
  if (reduction) *reduction = 0.0;
  if (hull.dimension < 2) return;
  const std::size_t hull_vertices = hull.vertices.size();
  u.flat = hull.dimension == 2;
  if (u.flat) {
    const std::size_t m = u.points.size();
    hull = thickened_hull(u.points, face_normals_[a.triangles[0]], 1e-9 * diagonal_);
    if (hull.dimension < 3) return;
    for (int& i : hull.vertices) i = i % static_cast<int>(m);
  }
  if (reduction)
    *reduction = reduction_estimate(u.points, hull.faces, hull_vertices, options_.max_hull_vertices,
                                    kReductionTrigger * diagonal_, scratch_defect_, scratch_area_);
  const std::vector<Plane> planes = face_planes(u.points, hull.faces);
  // The hit distance is a minimum over the planes, and only its maximum over the vertices
  // counts: a ray stops as soon as some plane is hit within the worst so far (the same
  // maximum, found sooner). Neighbouring vertices (close in id) mostly exit through the same
  // face, so each ray tries the previous one's exit plane first.
  const int np = static_cast<int>(planes.size());
  int exit = 0;
  auto ray = [&](const Vec3& p, const Vec3& dir, double floor) {
    double t = std::numeric_limits<double>::infinity();
    for (int k = 0, i = exit; k < np; ++k, i = i + 1 == np ? 0 : i + 1) {
      const Plane& pl = planes[i];
      const double along = pl.n.dot(dir);
      if (!(along > 1e-12)) continue;
      const double hit = (pl.d - pl.n.dot(p)) / along;
      if (hit < t) t = hit, exit = i;
      if (t <= floor) return floor;
    }
    return std::isfinite(t) ? std::max(t, 0.0) : 0.0;
  };
  // The largest ray, started at `known` (rays below it stop at once): exact when it comes out
  // above, else done again from 0.
  auto largest = [&](double start) {
    ++stamp_;
    for (int i : hull.vertices) mark_[u.ids[i]] = stamp_;
    double worst = start;
    for (const Cluster* c : {&a, &b})
      for (int v : c->vertices) {
        if (mark_[v] == stamp_) continue;
        mark_[v] = stamp_;
        // Past the point where it enters the solid again the ray measures the solid, not a gap
        // the hull bridges: a ray from the wall of a bolt hole crosses the hole and the flange
        // behind it (43 mm on the demo's base, for a hole of radius 2.5 mm), and every union
        // holding a hole then looked as concave as one bridging the cable bore. Every point of
        // the ray up to that point lies within half its length of the surface.
        if (free_half_[v] <= worst) continue;
        const double t = ray(V[v], normals_[v], worst);
        double c = std::min(free_half_[v], t);
        // A ray may run along free space the surface stays close to: from the bottom of a
        // blind hole up its axis (12 mm on the demo's base, for a hole of radius 2.5 mm: its lid
        // in the hull lies 2.5 mm from the wall, not 12). What the ray witnesses is how far its
        // points lie outside the solid: they are all in the hull. Only for a ray that would
        // raise the largest (the torus 10k: +0.4% instructions, the same hulls).
        if (c > worst) c = std::min(c, ray_reach(v, std::min(t, 2.0 * free_half_[v])));
        worst = std::max(worst, c);
      }
    return worst;
  };
  double worst = known > 0.0 ? largest(known) : 0.0;
  if (!(known > 0.0 && worst > known)) worst = largest(0.0);
  u.rays = worst;
  u.faces = std::move(hull.faces);
  u.done = false;
}

double Segmenter::union_bulge(int ia, int ib, const Union& u, Cluster* store) {
  if (u.done) return u.rays;
  const Cluster& a = clusters_[ia];
  const Cluster& b = clusters_[ib];
  // Bulge, as an upper bound of the distance (OutsideBound). hull(A u B) contains both hulls, so
  // its bulge is at least theirs; only its new faces need samples.
  double bulge = std::max(a.bulge, b.bulge);
  std::vector<std::uint64_t> keys;
  const int m = static_cast<int>(u.ids.size());
  for (const Triangle& f : u.faces) {
    std::array<std::uint64_t, 3> id;
    for (int k = 0; k < 3; ++k) id[k] = static_cast<std::uint64_t>(u.ids[f[k] % m]);
    std::sort(id.begin(), id.end());
    const std::uint64_t key = (id[0] * 0x9e3779b97f4a7c15ull) ^ (id[1] * 0xc2b2ae3d27d4eb4full) ^
                              (id[2] * 0x165667b19e3779f9ull);
    if (store) keys.push_back(key);
    if (std::binary_search(a.faces.begin(), a.faces.end(), key) ||
        std::binary_search(b.faces.begin(), b.faces.end(), key))
      continue;
    const Vec3& p0 = u.points[f[0]];
    const Vec3& p1 = u.points[f[1]];
    const Vec3& p2 = u.points[f[2]];
    // Every point of a face lies within its longest edge of a vertex, which is on the surface:
    // small faces cannot bulge past half the threshold and are not sampled.
    const double edge2 =
        std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()});
    if (edge2 <= small_face2_) continue;
    // The same face (same corners in the same order, so the same samples) comes back in the
    // evaluations of many pairs around it: its samples' maximum is kept, exact when it raised
    // the bulge, else as a bound (the floor it stayed under), which is enough wherever the
    // bulge is already as high. Flat hulls are thickened around a normal of the cluster and
    // are not kept.
    FaceBulge* known = nullptr;
    if (!u.flat) {
      known = &face_bulge_[{u.ids[f[0]], u.ids[f[1]], u.ids[f[2]]}];
      if (known->exact) {
        bulge = std::max(bulge, known->value);
        continue;
      }
      if (known->value <= bulge) continue;
    }
    const double before = bulge;
    sample_face(p0, p1, p2, edge2, bulge);
    if (known) *known = bulge > before ? FaceBulge{bulge, true} : FaceBulge{before, false};
  }
  if (store) {
    std::sort(keys.begin(), keys.end());
    store->faces = std::move(keys);
    store->bulge = bulge;
  }
  return std::max(u.rays, bulge);
}

// Rays from the cluster's vertices along their normals to the hull boundary, and the bulge of
// the hull beyond the input at points of its faces: normal rays see nothing where a hull bridges
// a gap beside a flat cluster (a fork's top face) or fills a hole (a band around a torus).
double Segmenter::concavity(int ia, int ib, std::vector<int>* hull_out, Cluster* store,
                            double* reduction) {
  hull_union(ia, ib, scratch_union_, hull_out, reduction);
  return union_bulge(ia, ib, scratch_union_, store);
}

// The line bound of how far p lies outside, or the exact distance where no line through p
// meets the surface cleanly (p on an edge of the mesh or beside a face it only grazes: the
// thin sides of a flat union's hull along a shell's edge), which the line bound reports as a
// diagonal away and would refuse every flat merge along the edges of a face. A line bound far
// above the threshold that would raise the bulge is checked with the exact distance too (see
// kExactAbove).
double Segmenter::outside(const Vec3& p, double floor) {
  const double d = outside_(p, floor);
  if (d < diagonal_ && (d <= floor || d <= kExactAbove * options_.concavity)) return d;
  if (!exact_) exact_.emplace(mesh_, true);
  return (*exact_)(p, floor);
}

// An upper bound of the largest distance outside the solid over the first `length` of v's
// normal ray. The ray's points up to where it leaves a hull holding v all lie in that hull, so
// their largest distance outside is at most the hull's bulge, and a ray capped by this bound
// stays an honest concavity (at most h above that distance). From exact distances d_k at s_k =
// k h (d_0 = 0, v is on the surface): the distance outside is 1-Lipschitz, so between two samples
// it stays under (d_k + d_k+1 + h) / 2, and over [s_K, length] under d_K + (length - s_K) as well,
// which keeps the bound continuous and growing with `length` (the ray floors of bound() need that).
// Samples are taken once per vertex, as far as some ray needed.
double Segmenter::ray_reach(int v, double length) {
  const double h = ray_step_;
  std::vector<double>& d = ray_gaps_[v];
  const int last = static_cast<int>(kRaySamples);
  const int whole = static_cast<int>(std::min(std::floor(length / h), kRaySamples));
  const int need = std::min(whole + 1, last);
  if (d.empty()) d.push_back(0.0);
  if (static_cast<int>(d.size()) <= need) {
    if (!exact_) exact_.emplace(mesh_, true);
    int hint = -1;
    while (static_cast<int>(d.size()) <= need) {
      const double s = static_cast<double>(d.size()) * h;
      d.push_back((*exact_)(mesh_.vertices[v] + s * normals_[v], 0.0, hint));
    }
  }
  double reach = 0.0;
  for (int k = 0; k < whole; ++k) reach = std::max(reach, 0.5 * (d[k] + d[k + 1] + h));
  const double beyond = d[whole] + (length - whole * h);
  reach = std::max(reach, whole < need ? std::min(beyond, 0.5 * (d[whole] + d[need] + h)) : beyond);
  return reach;
}

// The largest exact distance outside the solid over a barycentric grid on each face of the
// union's hull (spaced kNearStep thresholds), or the floor (at least kNearLow thresholds) when
// none is above it. The distance outside is 1-Lipschitz: a face whose points all lie within the
// floor of its corners, which are on the surface, cannot raise it and is skipped; each face's
// maximum is kept by its corners in order, exact when it raised the result, else as the bound
// it stayed under (the same face comes back in the unions of many pairs).
double Segmenter::exact_bulge(const Union& u, double floor) {
  if (!exact_) exact_.emplace(mesh_, true);
  const double h = std::max(kNearStep * options_.concavity, 1e-9 * diagonal_);
  const int m = static_cast<int>(u.ids.size());
  double worst = std::max(floor, kNearLow * options_.concavity);
  int hint = -1;
  for (const Triangle& f : u.faces) {
    const Vec3& p0 = u.points[f[0]];
    const Vec3& p1 = u.points[f[1]];
    const Vec3& p2 = u.points[f[2]];
    const double longest = std::sqrt(
        std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()}));
    if (longest <= std::sqrt(3.0) * worst) continue;  // each point within longest / sqrt 3 of one
    FaceBulge* known = nullptr;
    if (!u.flat) {
      known = &exact_face_[{u.ids[f[0] % m], u.ids[f[1] % m], u.ids[f[2] % m]}];
      if (known->exact) {
        worst = std::max(worst, known->value);
        continue;
      }
      if (known->value <= worst) continue;
    }
    const double before = worst;
    const int n = std::min(16, static_cast<int>(std::ceil(longest / h)));
    worst = grid_bulge(
        p0, p1, p2, n, outside_,
        [&](const Vec3& q, double floor) { return (*exact_)(q, floor, hint); }, worst,
        std::numeric_limits<double>::infinity());
    if (known) *known = worst > before ? FaceBulge{worst, true} : FaceBulge{before, false};
  }
  return worst;
}

// Whether the hull of the vertices `hull_ids` reaches farther than `limit` outside the solid,
// by exact distances on a barycentric grid over every face, spaced at most half the limit (the
// distance outside is 1-Lipschitz, so a face's bulge is within that spacing of its samples).
// The merge estimate samples only a few points of its new faces along lines, and a face that
// dives through a wall into a cavity (the hull of a shell's corner patch) slips through it.
// A flat hull (a coplanar union, `normal` its plane's) is thickened as in concavity(): its
// polygon may span a hole of the face it lies in.
bool Segmenter::bulges_past(const std::vector<int>& hull_ids, const Vec3& normal, double limit) {
  scratch_points_.clear();
  Box box;
  box.min = box.max = mesh_.vertices[hull_ids.empty() ? 0 : hull_ids[0]];
  for (int v : hull_ids) {
    scratch_points_.push_back(mesh_.vertices[v]);
    box.min = box.min.cwiseMin(mesh_.vertices[v]);
    box.max = box.max.cwiseMax(mesh_.vertices[v]);
  }
  // No face longer than the limit (the quads of a torus paired up first): nothing to check.
  if (hull_ids.empty() || box.diagonal() <= limit) return false;
  Hull3 hull = convex_hull(scratch_points_, hull_epsilon(scratch_points_));
  if (hull.dimension == 2) hull = thickened_hull(scratch_points_, normal, 1e-9 * diagonal_);
  if (hull.dimension < 3) return false;
  if (!exact_) exact_.emplace(mesh_, true);
  int hint = -1;  // the grid's points follow each other closely
  for (const Triangle& f : hull.faces) {
    const Vec3& p0 = scratch_points_[f[0]];
    const Vec3& p1 = scratch_points_[f[1]];
    const Vec3& p2 = scratch_points_[f[2]];
    const double longest = std::sqrt(
        std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()}));
    if (longest <= limit) continue;  // every point within `limit` of a surface vertex
    const int n = std::min(16, static_cast<int>(std::ceil(2.0 * longest / limit)));
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const Vec3 q = p0 + (p1 - p0) * (static_cast<double>(i) / n) +
                       (p2 - p0) * (static_cast<double>(j) / n);
        if ((*exact_)(q, limit, hint) > limit) return true;
      }
  }
  return false;
}

}  // namespace safehull::detail::segmentation
