// Refinement of the segmentation's clusters at the cap (see refine_clusters in
// decompose_internal.hpp).
//
// The dual-graph merge is greedy: two clusters that merged never split again, so the boundaries
// at the cap are those the merge order left. A cluster may then hold the whole rim of a hole
// (a counterbore of the demo's gripper palm, 4.5% of the diagonal across) while the clusters
// around it would each take a part of the rim whose chord stays near the wall. This moves the
// triangles of the worst cluster near where its hull leaves the solid most, or near a corner of
// the hull face that reaches there, to the clusters beside them, when that lowers the larger
// bulge of the clusters involved.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <utility>

#include "decompose_internal.hpp"
#include "face_table.hpp"
#include "solid.hpp"

namespace safehull::detail {
namespace {

// Clusters whose hull bulges less than this many thresholds are left as they are: the smooth
// parts (tori, spheres), whose balanced clusters bulge 0.5-1.2 thresholds, never pay for it.
// Measured: from 1.5, the Robotiq 2F-85 visual base (worst cluster 1.63 thresholds, taken to
// 1.25) pays a second cover for 3.5186% -> 3.5185% certified (+35% CPU); the gripper palm's
// worst cluster, 2.1 thresholds, is refined from 1.75 as from 1.5.
constexpr double kRefineAbove = 1.75;

// A second refinement of the same clusters, with bulges told apart and refined down to this
// many thresholds and up to kDeepRounds moves, for the caller to try where the first one's
// result misses the threshold (see refine_clusters): the target, 1.5 thresholds, lies
// below kRefineAbove. Measured on the demo links at 16/16 (certified %): the upper arm 3.49 ->
// 3.15; as the only refinement it would take the gripper palm from 3.7390 to 3.7401, and going
// on from the first refinement's clusters instead (8 more moves) the upper arm only to 3.39.
constexpr double kDeepAbove = 1.4;
constexpr int kDeepRounds = 16;

// The grid spacing of the bulge, in thresholds: the near-cap pricing's (kNearStep in
// segment_union.cpp), so a face's bulge is within it of its samples'.
constexpr double kStep = 0.5;

// The most grid steps along a face side. The near-cap pricing's 16 spaces the grid of a face
// along a 100 mm wall of the gripper palm 6 mm apart, and misses the column of air over a
// counterbore (1.8 mm in radius beyond 3% of the diagonal) that a hull bridging it holds.
constexpr int kMaxSide = 64;

// At most this many moves (each lowers the largest bulge of the clusters it touches).
constexpr int kRounds = 8;

// Patches are the worst cluster's triangles within k / 2 thresholds of its worst point,
// k = 1..kRadii: wide enough for the rim of a hole a few thresholds across.
constexpr int kRadii = 8;

// A patch is split among at most this many of the clusters around it: a hole's rim needs three
// to keep every chord of a cluster's part of it away from the hole's axis (with two, and with
// every radius of patch, the gripper palm's four bridged counterbores stayed at 4.5%).
constexpr std::size_t kSplit = 3;

// A move must lower the larger bulge by this many thresholds (the grid's noise is below it).
constexpr double kGain = 0.02;

struct Refiner {
  const Mesh& mesh;
  double threshold;
  double gate = kRefineAbove;  // in thresholds: bulges below are not told apart or refined
  double diagonal;
  OutsideBound lines;  // line bounds, an upper bound that clears most grid points at once
  std::optional<OutsideBound> exact;
  std::vector<int> across;  // triangle across edge k of t: across[3 t + k], -1 if none
  std::vector<int> owner;
  std::vector<std::vector<int>> clusters;
  std::vector<double> bulge;
  std::vector<Vec3> worst_at;
  std::vector<std::array<Vec3, 3>> worst_face;  // the corners of the hull face holding it
  std::vector<unsigned> mark;
  unsigned stamp = 0;
  // The grid maximum of each hull face met so far, by its corners in order (the same face comes
  // back in most moves tried): exact when it raised the bulge, else a bound it stayed under.
  struct FaceBulge {
    double value = std::numeric_limits<double>::infinity();
    bool exact = false;
    Vec3 at = Vec3::Zero();  // the grid point of that maximum, when exact
  };
  FaceTable<FaceBulge> faces;

  Refiner(const Mesh& m, const std::vector<std::vector<int>>& given, double h)
      : mesh(m), threshold(h), diagonal(std::max(safehull::diagonal(m), 1e-300)), lines(m, false) {
    clusters = given;
    mark.assign(m.vertices.size(), 0u);
    owner.assign(m.triangles.size(), -1);
    for (std::size_t c = 0; c < clusters.size(); ++c)
      for (int t : clusters[c]) owner[t] = static_cast<int>(c);
    build_across();
  }
  // Starts again from `given`, keeping the caches (the grid maxima of hull faces, the exact
  // distances, the line bounds and the edge pairing all depend on the mesh alone). The caches
  // stay in place: the rays of an OutsideBound refer to its own meshes, so it must not move.
  void restart(const std::vector<std::vector<int>>& given) {
    clusters = given;
    owner.assign(mesh.triangles.size(), -1);
    for (std::size_t c = 0; c < clusters.size(); ++c)
      for (int t : clusters[c]) owner[t] = static_cast<int>(c);
  }

  void build_across();
  double set_bulge(const std::vector<int>& triangles, double cap, Vec3* where,
                   const Vec3* probe = nullptr, std::array<Vec3, 3>* face = nullptr);
  std::vector<int> patch_labels(int w, const Vec3& q, double radius,
                                const std::vector<int>& allowed);
  double try_move(int w, const std::vector<std::pair<int, int>>& moves, double cap);
  void apply(int w, const std::vector<std::pair<int, int>>& moves);
  bool round();
};

// Two triangles per edge on a closed manifold; a fan (non-manifold edge) gets no neighbours
// across it, so nothing moves over it.
void Refiner::build_across() {
  const auto& T = mesh.triangles;
  std::vector<std::pair<std::uint64_t, int>> edges;
  edges.reserve(3 * T.size());
  for (std::size_t t = 0; t < T.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const auto u = static_cast<std::uint64_t>(T[t][k]);
      const auto v = static_cast<std::uint64_t>(T[t][(k + 1) % 3]);
      edges.emplace_back((std::min(u, v) << 32) | std::max(u, v), static_cast<int>(3 * t + k));
    }
  std::sort(edges.begin(), edges.end());
  across.assign(3 * T.size(), -1);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].first == edges[i].first) ++j;
    if (j == i + 2) {
      across[edges[i].second] = edges[i + 1].second / 3;
      across[edges[i + 1].second] = edges[i].second / 3;
    }
    i = j;
  }
}

// The largest exact distance outside the solid over a barycentric grid (kStep thresholds) on
// the faces of the hull of the triangles' vertices, or some value >= `cap` once it reaches it;
// `where` receives the worst grid point, and `face` the corners of the hull face it lies on.
// As exact_bulge (segment_union.cpp): the distance outside is 1-Lipschitz and the corners are
// on the surface, so a face all of whose points lie within the worst so far of a corner is
// skipped. A flat set is thickened along its plane's
// normal, as the segmentation does, so its polygon is sampled too. A bulge within
// `gate` thresholds is returned as that value. `probe`, when given, is a
// point at least `cap` outside the solid: a hull that holds it bulges that far, and `cap` is
// returned without sampling (most moves tried leave the worst point in some hull).
double Refiner::set_bulge(const std::vector<int>& triangles, double cap, Vec3* where,
                          const Vec3* probe, std::array<Vec3, 3>* face) {
  std::vector<Vec3> points;
  std::vector<int> ids;
  ++stamp;
  for (int t : triangles)
    for (int v : mesh.triangles[t])
      if (mark[v] != stamp) mark[v] = stamp, points.push_back(mesh.vertices[v]), ids.push_back(v);
  Hull3 hull = convex_hull(points, hull_epsilon(points));
  const bool flat = hull.dimension == 2;
  if (flat) {
    const Triangle& t = mesh.triangles[triangles[0]];
    const Vec3 n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                       .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                       .normalized();
    const std::size_t m = points.size();
    for (std::size_t i = 0; i < m; ++i) points.push_back(points[i] + 1e-9 * diagonal * n);
    hull = convex_hull(points, hull_epsilon(points));
  }
  if (hull.dimension < 3) return 0.0;
  if (probe && plane_excess(face_planes(points, hull.faces), *probe) <= 0.0) return cap;
  const double h = std::max(kStep * threshold, 1e-9 * diagonal);
  // Below the gate nothing is refined, and bulges are not told apart (most clusters, on most
  // parts: their faces and grid points are cleared without exact distances).
  double worst = gate * threshold;
  int hint = -1;
  for (const Triangle& f : hull.faces) {
    const Vec3& p0 = points[f[0]];
    const Vec3& p1 = points[f[1]];
    const Vec3& p2 = points[f[2]];
    const double longest = std::sqrt(
        std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()}));
    if (longest <= std::sqrt(3.0) * worst) continue;
    FaceBulge* known = nullptr;
    if (!flat) {
      known = &faces[{ids[f[0]], ids[f[1]], ids[f[2]]}];
      if (known->exact) {
        if (known->value > worst) {
          worst = known->value;
          if (where) *where = known->at;
          if (face) *face = {p0, p1, p2};
        }
        if (worst >= cap) return worst;
        continue;
      }
      if (known->value <= worst) continue;
    }
    const double before = worst;
    Vec3 at = Vec3::Zero();
    const int n = std::min(kMaxSide, static_cast<int>(std::ceil(longest / h)));
    worst = grid_bulge(
        p0, p1, p2, n, lines,
        [&](const Vec3& q, double floor) {
          if (!exact) exact.emplace(mesh, true);
          return (*exact)(q, floor, hint);
        },
        worst, cap, &at);
    if (worst > before && where) *where = at;
    if (worst > before && face) *face = {p0, p1, p2};
    if (worst >= cap) return worst;  // the face's maximum is not known: not kept
    if (known) *known = worst > before ? FaceBulge{worst, true, at} : FaceBulge{before, false, at};
  }
  return worst;
}

// The triangles of cluster w within `radius` of q that a breadth-first search inside that ball
// reaches from w's boundary, each labelled with the neighbouring cluster whose boundary reached
// it first (seeds in triangle order, so the labels are deterministic); -1 elsewhere. Indexed
// like clusters[w].
std::vector<int> Refiner::patch_labels(int w, const Vec3& q, double radius,
                                       const std::vector<int>& allowed) {
  const std::vector<int>& tris = clusters[w];
  std::vector<int> label(tris.size(), -1);
  // Position of each triangle of w in tris, through owner (only w's triangles are looked up).
  std::vector<std::pair<int, int>> index;
  index.reserve(tris.size());
  for (std::size_t i = 0; i < tris.size(); ++i) index.emplace_back(tris[i], static_cast<int>(i));
  std::sort(index.begin(), index.end());
  auto position = [&](int t) {
    return std::lower_bound(index.begin(), index.end(), std::make_pair(t, -1))->second;
  };
  std::vector<char> in_ball(tris.size(), 0);
  for (std::size_t i = 0; i < tris.size(); ++i) {
    const Triangle& t = mesh.triangles[tris[i]];
    in_ball[i] = point_triangle_distance(q, mesh.vertices[t[0]], mesh.vertices[t[1]],
                                         mesh.vertices[t[2]]) <= radius;
  }
  std::vector<int> queue;
  for (const auto& [t, i] : index) {
    if (!in_ball[i]) continue;
    int best = -1;
    for (int k = 0; k < 3; ++k) {
      const int o = across[3 * t + k];
      if (o < 0 || owner[o] == w) continue;
      if (!allowed.empty() && !std::binary_search(allowed.begin(), allowed.end(), owner[o]))
        continue;
      if (best < 0 || owner[o] < best) best = owner[o];
    }
    if (best >= 0) label[i] = best, queue.push_back(i);
  }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int i = queue[head];
    for (int k = 0; k < 3; ++k) {
      const int o = across[3 * tris[i] + k];
      if (o < 0 || owner[o] != w) continue;
      const int j = position(o);
      if (!in_ball[j] || label[j] >= 0) continue;
      label[j] = label[i];
      queue.push_back(j);
    }
  }
  return label;
}

// The larger bulge of w and of the clusters receiving triangles when the (triangle, cluster)
// `moves` out of w are made, or some value >= `cap` once one of them reaches it.
double Refiner::try_move(int w, const std::vector<std::pair<int, int>>& moves, double cap) {
  const Vec3& q = worst_at[w];
  std::vector<int> moved;
  for (const auto& m : moves) moved.push_back(m.first);
  std::sort(moved.begin(), moved.end());
  std::vector<int> rest;
  for (int t : clusters[w])
    if (!std::binary_search(moved.begin(), moved.end(), t)) rest.push_back(t);
  if (rest.empty()) return std::numeric_limits<double>::infinity();
  // What stays is tried first: it holds the worst point unless enough of its rim went.
  double worst = set_bulge(rest, cap, nullptr, &q);
  if (worst >= cap) return worst;
  std::vector<int> receivers;
  for (const auto& m : moves) receivers.push_back(m.second);
  std::sort(receivers.begin(), receivers.end());
  receivers.erase(std::unique(receivers.begin(), receivers.end()), receivers.end());
  for (int r : receivers) {
    if (bulge[r] >= cap) return bulge[r];
    std::vector<int> grown = clusters[r];
    for (const auto& [t, c] : moves)
      if (c == r) grown.push_back(t);
    worst = std::max(worst, set_bulge(grown, cap, nullptr, &q));
    if (worst >= cap) return worst;
  }
  return worst;
}

void Refiner::apply(int w, const std::vector<std::pair<int, int>>& moves) {
  std::vector<int> touched = {w};
  for (const auto& [t, c] : moves) {
    owner[t] = c;
    clusters[c].push_back(t);
    touched.push_back(c);
  }
  clusters[w].erase(
      std::remove_if(clusters[w].begin(), clusters[w].end(), [&](int t) { return owner[t] != w; }),
      clusters[w].end());
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
  for (int c : touched)
    bulge[c] = set_bulge(clusters[c], std::numeric_limits<double>::infinity(), &worst_at[c],
                         nullptr, &worst_face[c]);
}

// One move out of the worst cluster: of the patches around its worst point and around each
// corner of the hull face that point lies on (every radius; to each neighbour the triangles it
// reached first, or the patch split among up to kSplit of the neighbours by the search from
// their boundaries alone), the one that leaves the lowest larger bulge of the clusters
// involved, if that is at least kGain thresholds below the worst's. False when there is none,
// or the worst cluster is within `gate` thresholds.
// The corners matter where a face runs far: the point lies on that face because of its
// corners, and one of them may be a stray triangle far from it (the demo's base: a long bottom
// triangle 54 mm from the flange overhang its cluster's hull bridged, out of reach of every
// patch around the point).
bool Refiner::round() {
  int w = 0;
  for (std::size_t c = 1; c < clusters.size(); ++c)
    if (bulge[c] > bulge[w]) w = static_cast<int>(c);
  if (bulge[w] <= gate * threshold) return false;
  double best = bulge[w] - kGain * threshold;
  std::vector<std::pair<int, int>> chosen;
  std::vector<std::pair<int, int>> last_all;
  // Balls around the worst point, then around each corner of its face, every radius.
  std::vector<std::pair<Vec3, double>> balls;
  std::vector<Vec3> centres = {worst_at[w]};
  for (const Vec3& p : worst_face[w]) centres.push_back(p);
  for (const Vec3& centre : centres)
    for (int k = 1; k <= kRadii; ++k) balls.emplace_back(centre, 0.5 * k * threshold);
  for (const auto& [centre, radius] : balls) {
    const std::vector<int> label = patch_labels(w, centre, radius, {});
    std::vector<std::pair<int, int>> all;
    std::vector<int> neighbours;
    for (std::size_t i = 0; i < label.size(); ++i)
      if (label[i] >= 0) all.emplace_back(clusters[w][i], label[i]), neighbours.push_back(label[i]);
    if (all.empty() || all == last_all) continue;  // the same patch as the last one tried
    last_all = all;
    std::sort(neighbours.begin(), neighbours.end());
    neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
    std::vector<std::vector<std::pair<int, int>>> options;
    for (int n : neighbours) {
      std::vector<std::pair<int, int>> own;
      for (const auto& [t, c] : all)
        if (c == n) own.emplace_back(t, n);
      if (neighbours.size() > 1) options.push_back(std::move(own));
    }
    const int m = static_cast<int>(neighbours.size());
    for (unsigned subset = 1; subset < (1u << std::min(m, 8)); ++subset) {
      std::vector<int> allowed;
      for (int i = 0; i < m; ++i)
        if (subset & (1u << i)) allowed.push_back(neighbours[i]);
      if (allowed.size() > kSplit) continue;
      const std::vector<int> sub = patch_labels(w, centre, radius, allowed);
      std::vector<std::pair<int, int>> moves;
      for (std::size_t i = 0; i < sub.size(); ++i)
        if (sub[i] >= 0) moves.emplace_back(clusters[w][i], sub[i]);
      options.push_back(std::move(moves));
    }
    for (const auto& moves : options) {
      if (moves.empty()) continue;
      const double b = try_move(w, moves, best);
      if (b < best) best = b, chosen = moves;
    }
  }
  if (chosen.empty()) return false;
  apply(w, chosen);
  return true;
}

}  // namespace

// The first refinement after its rounds, and the clusters it started from: what refine_deeper
// needs, kept so that it runs only where the caller tries its result.
struct RefineCache {
  RefineCache(const Mesh& mesh, const std::vector<std::vector<int>>& clusters, double threshold)
      : first(mesh, clusters, threshold), given(clusters) {}
  Refiner first;
  std::vector<std::vector<int>> given, refined;  // refined: refine_clusters' result
};

// Each cluster's bulge, worst point and the hull face holding it, as the rounds start.
static void price_all(Refiner& r) {
  r.bulge.resize(r.clusters.size());
  r.worst_at.assign(r.clusters.size(), Vec3::Zero());
  r.worst_face.assign(r.clusters.size(), {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()});
  for (std::size_t c = 0; c < r.clusters.size(); ++c)
    r.bulge[c] = r.set_bulge(r.clusters[c], std::numeric_limits<double>::infinity(), &r.worst_at[c],
                             nullptr, &r.worst_face[c]);
}

static std::vector<std::vector<int>> sorted_clusters(std::vector<std::vector<int>> out) {
  for (auto& c : out) std::sort(c.begin(), c.end());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::vector<int>> refine_clusters(const Mesh& mesh,
                                              const std::vector<std::vector<int>>& clusters,
                                              double threshold, double* largest,
                                              std::shared_ptr<RefineCache>* deeper) {
  if (largest) *largest = 0.0;
  if (deeper) deeper->reset();
  if (clusters.size() < 2 || !(threshold > 0.0)) return clusters;
  // On the heap from the start, for refine_deeper to go on with its caches where they are.
  auto cache = std::make_shared<RefineCache>(mesh, clusters, threshold);
  Refiner& r = cache->first;
  price_all(r);
  int moves = 0;
  while (moves < kRounds && r.round()) ++moves;
  if (moves == 0) return clusters;
  // Exact above the gate; at it, the bulges may be anything below.
  const double b = *std::max_element(r.bulge.begin(), r.bulge.end());
  if (largest) *largest = b > r.gate * threshold ? b : 0.0;
  std::vector<std::vector<int>> out = sorted_clusters(r.clusters);
  // Only parts refined at all are refined again (smooth parts, whose clusters stay below
  // kRefineAbove, pay nothing), and only when the caller asks (see refine_deeper).
  if (deeper) {
    cache->refined = out;
    *deeper = std::move(cache);
  }
  return out;
}

// From the given clusters, with the lower gate, which tells apart the bulges between the
// gates. The grid maxima of hull faces the first refinement found still hold.
std::vector<std::vector<int>> refine_deeper(RefineCache& cache, double* largest) {
  if (largest) *largest = 0.0;
  Refiner& d = cache.first;
  d.restart(cache.given);
  d.gate = kDeepAbove;
  price_all(d);
  int more = 0;
  while (more < kDeepRounds && d.round()) ++more;
  if (more == 0) return {};
  const double b = *std::max_element(d.bulge.begin(), d.bulge.end());
  if (largest && b > kDeepAbove * d.threshold) *largest = b;
  std::vector<std::vector<int>> out = sorted_clusters(d.clusters);
  if (out == cache.refined) return {};
  return out;
}

}  // namespace safehull::detail
