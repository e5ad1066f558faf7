// Mamou–Ghorbel approximate convex segmentation (ICIP 2009) on the dual graph of a closed mesh.
//
// Nodes are clusters of triangles, edges join clusters that share a mesh edge (or, virtually,
// nearby components). The cheapest dual edge is collapsed first; costs of the edges around a
// merged cluster are re-evaluated and pushed again, stale entries are skipped on pop (lazy queue).
// cost(S) = max(C(S), R(S)) / D + alpha * E(S) + beta * A(S) / A(mesh):
//  - C(S), concavity: for every vertex of S the distance, along its area-weighted normal, from
//    the vertex to the boundary of the convex hull of S (0 for hull vertices and flat clusters),
//    but no more than half the way to where the ray enters the solid again: a ray across a
//    hole of the part sees the hole's width, not the solid behind it (segment_union.cpp);
//  - R(S), the bulge predicted for the hull of S reduced to the vertex cap, where it is large
//    (reduction_estimate): the reduction, not the concavity, limits smooth clusters;
//  - E(S) = P(S)^2 / (4 pi A(S)), with A the true surface area (not twice it, a defect of the
//    public code) and P the length of the cluster's boundary edges;
//  - the size term keeps clusters balanced where concavity is flat (a sphere would otherwise
//    become one cluster that grows around its last small neighbours, and one hull capped at K
//    vertices bulges far more than K-vertex hulls of balanced caps).
// The hull of a merged cluster is that of the two cached hull vertex sets, never of all vertices.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include "segment_components.hpp"
#include "segment_estimate.hpp"
#include "segment_free.hpp"
#include "segmenter.hpp"

namespace safehull::detail {
namespace segmentation {

// Merges from this many times the cluster cap down to the cap are priced by the exact bulge of
// the union's hull (see score). Measured on the demo links at 16/16 (certified %, before ->
// after): shoulder 6.29 -> 3.26, forearm 4.74 -> 3.04, tool flange 4.33 -> 3.22, upper arm
// 4.17 -> 3.49; from 2 or 3 times less of that, from 6 the shoulder gets 3.86.
constexpr double kNearCap = 4.0;

// ... when some merged cluster is by then concave or bulges by this many thresholds. Smooth
// parts are not (the torus 10k: 0.05 thresholds at 64 clusters; run near the cap anyway it
// gets the same clusters at 10% more instructions), CAD parts are (the demo links: 0.34-0.59).
constexpr double kNearGate = 0.25;

void Segmenter::connect(int a, int b, double shared) {
  for (int side = 0; side < 2; ++side) {
    auto& list = clusters_[side == 0 ? a : b].neighbours;
    const int other = side == 0 ? b : a;
    auto it =
        std::find_if(list.begin(), list.end(), [&](const auto& e) { return e.first == other; });
    if (it == list.end())
      list.emplace_back(other, shared);
    else
      it->second += shared;
  }
}

void Segmenter::build_graph() {
  const auto& V = mesh_.vertices;
  const auto& T = mesh_.triangles;
  const int n = static_cast<int>(T.size());
  normals_.assign(V.size(), Vec3::Zero());
  clusters_.resize(T.size());
  face_normals_.resize(T.size());
  across_.assign(3 * T.size(), -1);
  owner_.resize(T.size());
  std::iota(owner_.begin(), owner_.end(), 0);
  std::vector<std::pair<std::uint64_t, int>> edges;
  edges.reserve(3 * T.size());
  for (int t = 0; t < n; ++t) {
    const Vec3 cross = (V[T[t][1]] - V[T[t][0]]).cross(V[T[t][2]] - V[T[t][0]]);
    for (int k = 0; k < 3; ++k) normals_[T[t][k]] += cross;  // area-weighted
    face_normals_[t] = cross.norm() > 0.0 ? Vec3(cross.normalized()) : Vec3::Zero();
    Cluster& c = clusters_[t];
    c.triangles = {t};
    c.vertices = {T[t][0], T[t][1], T[t][2]};
    std::sort(c.vertices.begin(), c.vertices.end());
    c.vertices.erase(std::unique(c.vertices.begin(), c.vertices.end()), c.vertices.end());
    c.hull = c.vertices;
    c.boundary = {{t, 0}, {t, 1}, {t, 2}};
    c.area = 0.5 * cross.norm();
    c.planar = cross.norm() > 0.0;
    c.plane_n = face_normals_[t];
    c.plane_d = c.plane_n.dot(V[T[t][0]]);
    for (int k = 0; k < 3; ++k) {
      const int u = T[t][k], w = T[t][(k + 1) % 3];
      c.perimeter += (V[u] - V[w]).norm();
      const auto lo = static_cast<std::uint64_t>(std::min(u, w));
      const auto hi = static_cast<std::uint64_t>(std::max(u, w));
      edges.emplace_back((lo << 32) | hi, 3 * t + k);
    }
  }
  total_area_ = 0.0;
  for (const Cluster& c : clusters_) total_area_ += c.area;
  total_area_ = std::max(total_area_, 1e-300);
  for (Vec3& nv : normals_) {
    const double len = nv.norm();
    nv = len > 0.0 ? Vec3(nv / len) : Vec3::Zero();
  }
  free_half_ = free_half_lengths(mesh_, normals_, face_normals_);
  std::sort(edges.begin(), edges.end());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].first == edges[i].first) ++j;
    const int u = static_cast<int>(edges[i].first >> 32);
    const int w = static_cast<int>(edges[i].first & 0xffffffffu);
    const double length = (V[u] - V[w]).norm();
    // Two triangles per edge on a closed manifold; a fan (non-manifold edge) is chained.
    if (j == i + 2) {
      across_[edges[i].second] = edges[i + 1].second / 3;
      across_[edges[i + 1].second] = edges[i].second / 3;
    }
    for (std::size_t k = i + 1; k < j; ++k) {
      const int a = edges[k - 1].second / 3, b = edges[k].second / 3;
      if (a == b) continue;
      connect(a, b, length);
      parent[find(a)] = find(b);
    }
    i = j;
  }
  std::vector<int> component(n);
  std::vector<int> label(n, -1);
  int components = 0;
  for (int t = 0; t < n; ++t) {
    const int r = find(t);
    if (label[r] < 0) label[r] = components++;
    component[t] = label[r];
  }
  if (components > 1)
    for (const auto& [a, b] : component_edges(mesh_, component, components, face_normals_,
                                              options_.virtual_distance, outside_))
      connect(a, b, 0.0);
}

double Segmenter::aspect(const Cluster& A, const Cluster& B, double shared) const {
  const double area = A.area + B.area;
  const double perimeter = std::max(0.0, A.perimeter + B.perimeter - 2.0 * shared);
  return area > 0.0 ? perimeter * perimeter / (4.0 * M_PI * area) : 1e6;
}

// Both clusters in one plane: their union's hull is flat, and a flat union within the
// threshold is taken before any merge across an edge (kPhase), so that each planar face of a
// CAD part becomes one cluster before corners are wrapped. Patches that wrap a shell's edge
// cost as little as patches of one face (their hulls stay inside the wall while small), and in
// size order they grow into corner pieces whose hulls cut the cavity once they are large; whole
// faces pair up into wall slabs instead (outer face, rim, inner face), whose hulls stay inside.
bool Segmenter::coplanar(const Cluster& a, const Cluster& b) const {
  return a.planar && b.planar && a.plane_n.dot(b.plane_n) >= 1.0 - 1e-12 &&
         std::abs(a.plane_d - b.plane_d) <= 1e-9 * diagonal_;
}

// The union's hull, its rays and its reduction estimate: a cost without the samples of the new
// faces, which only raise the concavity, so a lower bound; most unions evaluated are never
// merged (a neighbour goes first), and the samples, half of the evaluation, wait until the bound
// comes up again (score). Coplanar unions, and those with nothing to sample, are scored at once.
Candidate Segmenter::evaluate(int a, int b, double shared) {
  const Cluster& A = clusters_[a];
  const Cluster& B = clusters_[b];
  Scored& keep = scored_[pair_key(a, b)];
  keep.va = clusters_[std::min(a, b)].version;
  keep.vb = clusters_[std::max(a, b)].version;
  if (!spare_.empty()) {  // buffers of a union scored earlier, instead of fresh allocations
    keep.pending = std::move(spare_.back());
    spare_.pop_back();
  }
  double& floor = ray_floor_[pair_key(a, b)];
  hull_union(a, b, keep.pending, &keep.hull, &keep.reduced, floor - 1e-6 * diagonal_);
  floor = std::max(floor, keep.pending.rays);
  if (keep.pending.done || coplanar(A, B)) return score(a, b, shared);
  const double c = std::max(keep.pending.rays, std::max(A.bulge, B.bulge));
  const double cost = kPhase + std::max(c, keep.reduced) / diagonal_ +
                      options_.aspect_weight * aspect(A, B, shared) +
                      options_.size_weight * (A.area + B.area) / total_area_;
  return {cost, c, std::min(a, b), std::max(a, b), 0u, 0u, keep.hull.size(), 1};
}

// The exact cost of a union whose hull evaluate() has built.
Candidate Segmenter::score(int a, int b, double shared) {
  const Cluster& A = clusters_[a];
  const Cluster& B = clusters_[b];
  Scored& keep = scored_[pair_key(a, b)];
  const double c = union_bulge(a, b, keep.pending, &keep.faces);
  const double reduced = keep.reduced;
  keep.concavity = c;
  // A flat union goes first only when verified: its few samples may all miss a hole it spans.
  keep.verified = coplanar(A, B) && c <= options_.concavity &&
                  !bulges_past(keep.hull, face_normals_[A.triangles[0]], options_.concavity);
  const double phase = keep.verified ? 0.0 : kPhase;
  // A union whose hull, reduced to the cap, is predicted to leave the solid farther than
  // kReductionTrigger is scored by that prediction: otherwise a smooth, nearly convex region
  // (the back of the bunny) keeps absorbing its neighbours, and its 237-vertex hull reduced to
  // 16 vertices bulges five times as far as its exact hull does. Below the trigger the
  // prediction, good only to a factor of two, is left out: it would reshuffle the balanced caps
  // of spheres and tori (predicted at 1.5-2.7%), whose outcome is then decided by that noise.
  // Near the cap (see run) the union may be priced by how far its hull leaves the solid, exactly
  // (exact_bulge), instead of by its rays and a few line-bounded samples: the last merges decide
  // the result's bulge, and a ray that runs up a slot or under an overhang prices a union by a
  // depth its hull need not reach.
  if (near_)
    keep.exact = keep.pending.done ? c : exact_bulge(keep.pending, std::max(A.exact, B.exact));
  release(keep.pending);
  const double measure = near_ ? keep.exact : c;
  const double cost = phase + std::max(measure, reduced) / diagonal_ +
                      options_.aspect_weight * aspect(A, B, shared) +
                      options_.size_weight * (A.area + B.area) / total_area_;
  return {cost, c, std::min(a, b), std::max(a, b), 0u, 0u, keep.hull.size(), 2};
}

// A pair scored at once, exactly (near the cap, where bound() is no lower bound of the cost).
Candidate Segmenter::full(int a, int b, double shared) {
  Candidate c = evaluate(a, b, shared);
  return c.stage == 1 ? score(a, b, shared) : c;
}

// The hull of A u B contains both hulls, so a ray from a point of A leaves it no earlier than
// it leaves hull(A): C(A u B) >= max(C(A), C(B)). With the exact aspect term this bounds the
// cost from below, and an edge is evaluated only when its bound reaches the top of the queue.
Candidate Segmenter::bound(int a, int b, double shared) const {
  const Cluster& A = clusters_[a];
  const Cluster& B = clusters_[b];
  double c = std::max(A.concavity, B.concavity);
  // An earlier union of parts of A and B (of the pair, or of one that merged into A or B): each
  // of its vertices lies at least as deep in the hull of A u B, which contains its hull. Less a
  // margin for the hulls' tolerance (a point within it of a hull counts as inside).
  const auto it = ray_floor_.find(pair_key(a, b));
  if (it != ray_floor_.end()) c = std::max(c, it->second - 1e-6 * diagonal_);
  const double phase = coplanar(A, B) ? 0.0 : kPhase;
  const double cost = phase + c / diagonal_ + options_.aspect_weight * aspect(A, B, shared) +
                      options_.size_weight * (A.area + B.area) / total_area_;
  return {cost, c, std::min(a, b), std::max(a, b), 0u, 0u, 0, 0};
}

void Segmenter::merge(int a, int b) {
  Cluster& A = clusters_[a];
  Cluster& B = clusters_[b];
  double shared = 0.0;
  for (const auto& [o, s] : A.neighbours)
    if (o == b) shared = s;
  std::vector<int> hull;
  Cluster merged;
  auto it = scored_.find(pair_key(a, b));
  if (it != scored_.end() && it->second.va == clusters_[std::min(a, b)].version &&
      it->second.vb == clusters_[std::max(a, b)].version) {
    A.concavity = it->second.concavity;
    A.exact = near_ ? it->second.exact : 0.0;
    hull = std::move(it->second.hull);
    merged = std::move(it->second.faces);
  } else {
    A.concavity = concavity(a, b, &hull, &merged);
    A.exact = 0.0;
  }
  if (it != scored_.end()) scored_.erase(it);
  A.faces = std::move(merged.faces);
  A.bulge = merged.bulge;
  worst_ = std::max(worst_, std::max(A.concavity, A.bulge));
  for (int t : B.triangles) owner_[t] = a;
  std::vector<std::pair<int, int>> boundary;
  for (const Cluster* c : {&A, &B})
    for (const auto& [t, k] : c->boundary) {
      const int o = across_[3 * t + k];
      if (o < 0 || owner_[o] != a) boundary.emplace_back(t, k);
    }
  A.boundary = std::move(boundary);
  A.hull = std::move(hull);
  std::vector<int> vertices;
  std::set_union(A.vertices.begin(), A.vertices.end(), B.vertices.begin(), B.vertices.end(),
                 std::back_inserter(vertices));
  A.vertices = std::move(vertices);
  A.triangles.insert(A.triangles.end(), B.triangles.begin(), B.triangles.end());
  A.planar = coplanar(A, B);
  A.area += B.area;
  A.perimeter = std::max(0.0, A.perimeter + B.perimeter - 2.0 * shared);
  A.neighbours.erase(std::remove_if(A.neighbours.begin(), A.neighbours.end(),
                                    [&](const auto& e) { return e.first == b; }),
                     A.neighbours.end());
  for (const auto& [o, s] : B.neighbours) {
    if (o == a) continue;
    const auto floor = ray_floor_.find(pair_key(b, o));
    if (floor != ray_floor_.end()) {
      const double rays = floor->second;  // before the insertion below may rehash
      double& to = ray_floor_[pair_key(a, o)];
      to = std::max(to, rays);
    }
    auto& list = clusters_[o].neighbours;
    list.erase(
        std::remove_if(list.begin(), list.end(), [&](const auto& e) { return e.first == b; }),
        list.end());
    connect(a, o, s);
  }
  B = Cluster{};
  B.alive = false;
  ++A.version;
}

void Segmenter::push(Candidate c) {
  c.va = clusters_[c.a].version;
  c.vb = clusters_[c.b].version;
  queue_.push(c);
}

// Every pair queued again: scored exactly at once near the cap (bound() is no lower bound of
// the exact bulge), else by its bound.
void Segmenter::requeue() {
  queue_ = {};
  const int n = static_cast<int>(clusters_.size());
  for (int a = 0; a < n; ++a)
    if (clusters_[a].alive)
      for (const auto& [b, s] : clusters_[a].neighbours)
        if (a < b) push(near_ ? full(a, b, s) : bound(a, b, s));
}

// One entry off the queue: skipped, evaluated further, or merged. False when merging is over.
bool Segmenter::step() {
  if (queue_.empty() || count_ <= 1) return false;
  const Candidate top = queue_.top();
  queue_.pop();
  const Cluster& A = clusters_[top.a];
  const Cluster& B = clusters_[top.b];
  if (!A.alive || !B.alive || A.version != top.va || B.version != top.vb) {
    // A union that went stale before its samples: its hull's buffers serve the next one.
    if (top.stage == 1) {
      auto it = scored_.find(pair_key(top.a, top.b));
      if (it != scored_.end() && it->second.va == top.va && it->second.vb == top.vb &&
          !it->second.pending.done)
        release(it->second.pending);
    }
    return true;
  }
  if (top.stage < 2) {
    double shared = 0.0;
    for (const auto& [o, s] : A.neighbours)
      if (o == top.b) shared = s;
    push(top.stage == 0 ? evaluate(top.a, top.b, shared) : score(top.a, top.b, shared));
    return true;
  }
  // The cluster cap is hard. Below it, merging goes on only for nearly convex unions whose
  // hull needs no reduction (a box becomes one hull, a sphere keeps its caps).
  if (count_ <= options_.max_clusters && top.concavity > options_.concavity) return false;
  // A union whose hull would need reducing is skipped, not a reason to stop: other pairs may
  // still merge (patches of a box whose jagged seams make one union's hull too big).
  if (count_ <= options_.max_clusters && top.hull_vertices > options_.max_hull_vertices)
    return true;
  // Below the cap a merge is optional: one whose hull verifiably leaves the solid by more
  // than the threshold is skipped (its estimate came from a few points of its new faces).
  if (count_ <= options_.max_clusters) {
    auto it = scored_.find(pair_key(top.a, top.b));
    if (it != scored_.end() && !it->second.verified &&
        bulges_past(it->second.hull, face_normals_[A.triangles[0]], options_.concavity))
      return true;
  }
  // Survivor: the larger cluster (fewer moves), ties to the lower index.
  int keep = top.a, gone = top.b;
  if (B.triangles.size() > A.triangles.size()) std::swap(keep, gone);
  merge(keep, gone);
  --count_;
  for (const auto& [o, s] : clusters_[keep].neighbours)
    push(near_ ? full(keep, o, s) : bound(keep, o, s));
  return true;
}

std::vector<std::vector<int>> Segmenter::clusters() const {
  std::vector<std::vector<int>> out;
  for (const Cluster& c : clusters_) {
    if (!c.alive) continue;
    out.push_back(c.triangles);
    std::sort(out.back().begin(), out.back().end());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::vector<int>> Segmenter::run(std::vector<std::vector<int>>* near) {
  build_graph();
  const int n = static_cast<int>(clusters_.size());
  for (int a = 0; a < n; ++a)
    for (const auto& [b, s] : clusters_[a].neighbours)
      if (a < b) push(bound(a, b, s));
  count_ = clusters_.size();
  // At kNearCap times the cluster cap, when some cluster is already concave (kNearGate), the
  // merges down to the cap may also be priced by the exact bulge (see score): that run is made
  // from a copy of the state, into `near`, and the usual one goes on from the state itself.
  // Neither is better everywhere (the caller keeps the better result).
  const double cap = static_cast<double>(options_.max_clusters);
  while (static_cast<double>(count_) > kNearCap * cap && step()) {
  }
  if (near && count_ > options_.max_clusters && static_cast<double>(count_) <= kNearCap * cap &&
      worst_ >= kNearGate * options_.concavity) {
    const std::vector<Cluster> saved = clusters_;
    const std::vector<int> owner = owner_;
    const auto queue = queue_;
    const auto scored = scored_;
    const auto floors = ray_floor_;
    const double worst = worst_;
    const std::size_t count = count_;
    near_ = true;
    requeue();
    while (step())
      if (near_ && count_ <= options_.max_clusters) {
        near_ = false;  // at the cap the stopping rules take over with the usual costs
        requeue();
      }
    *near = clusters();
    near_ = false;
    clusters_ = saved;
    owner_ = owner;
    queue_ = queue;
    scored_ = scored;
    ray_floor_ = floors;
    worst_ = worst;
    count_ = count;
  }
  while (step()) {
  }
  return clusters();
}

}  // namespace segmentation

std::vector<std::vector<int>> segment(const Mesh& mesh, const SegmentOptions& options,
                                      std::vector<std::vector<int>>* near) {
  if (near) near->clear();
  if (mesh.triangles.empty()) return {};
  segmentation::Segmenter s(mesh, options);
  return s.run(near);
}

}  // namespace safehull::detail
