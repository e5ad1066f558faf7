// Mamou–Ghorbel approximate convex segmentation (ICIP 2009) on the dual graph of a closed mesh.
//
// Nodes are clusters of triangles, edges join clusters that share a mesh edge (or, virtually,
// nearby components). The cheapest dual edge is collapsed first; costs of the edges around a
// merged cluster are re-evaluated and pushed again, stale entries are skipped on pop (lazy queue).
// cost(S) = max(C(S), R(S)) / D + alpha * E(S) + beta * A(S) / A(mesh):
//  - C(S), concavity: for every vertex of S the distance, along its area-weighted normal, from
//    the vertex to the boundary of the convex hull of S (0 for hull vertices and flat clusters);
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
#include <optional>
#include <queue>
#include <unordered_map>

#include "decompose_internal.hpp"
#include "face_table.hpp"
#include "segment_components.hpp"
#include "segment_estimate.hpp"
#include "solid.hpp"

namespace safehull::detail {

namespace {

struct Cluster {
  std::vector<int> triangles;
  std::vector<int> vertices;                       // ascending mesh vertex ids
  std::vector<int> hull;                           // ascending mesh vertex ids of the hull vertices
  std::vector<std::pair<int, int>> boundary;       // (triangle, edge) on the cluster's boundary
  std::vector<std::pair<int, double>> neighbours;  // (cluster, shared boundary length)
  double area = 0.0;
  double perimeter = 0.0;
  double concavity = 0.0;
  double bulge = 0.0;
  // Whether every triangle lies in one plane n.x = d (CAD faces, flat lattice faces).
  bool planar = false;
  Vec3 plane_n = Vec3::Zero();
  double plane_d = 0.0;
  std::vector<std::uint64_t> faces;  // ascending keys of the hull's faces (mesh vertex ids)
  unsigned version = 0;
  bool alive = true;
};

// Cost offset of every merge that is not a flat union within the threshold (see coplanar).
constexpr double kPhase = 1e3;

// New hull faces longer than kGridFaces thresholds also get a grid of samples, kGridSide a side
// (see concavity). Measured: 2 thresholds and up to 12 a side cost +11% segmentation
// instructions and reshuffle the bunny and the torus 10k; 8 and 8 change only hulls that span
// a hole.
constexpr double kGridFaces = 8.0;
constexpr int kGridSide = 8;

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

struct Candidate {
  double cost;  // exact at stage 2, else a lower bound
  double concavity;
  int a, b;
  unsigned va, vb;
  std::size_t hull_vertices;
  // 0: from the clusters' own concavities (bound); 1: with the union's hull, its rays and its
  // reduction estimate, the samples of its new faces still to come (sample); 2: exact.
  int stage;
  bool operator<(const Candidate& o) const {  // std::priority_queue pops the largest
    if (cost != o.cost) return cost > o.cost;
    if (a != o.a) return a > o.a;
    return b > o.b;
  }
};

// The hull of a union during its evaluation, kept between the two stages of concavity().
struct Union {
  std::vector<int> ids;      // mesh vertex ids of the points (of their first copies when flat)
  std::vector<Vec3> points;  // thickened (doubled) when flat
  std::vector<Triangle> faces;
  bool flat = false;
  bool done = true;   // nothing to sample: the concavity is `rays`, nothing is stored
  double rays = 0.0;  // the largest ray distance to the hull boundary
};

class Segmenter {
 public:
  Segmenter(const Mesh& mesh, const SegmentOptions& options)
      : mesh_(mesh), options_(options), outside_(mesh, false) {
    diagonal_ = std::max(diagonal(mesh), 1e-300);
    mark_.assign(mesh.vertices.size(), 0u);
    small_face2_ = 0.25 * options.concavity * options.concavity;
  }

  std::vector<std::vector<int>> run();

 private:
  void build_graph();
  void connect(int a, int b, double shared);
  // Hull vertex ids of A u B and the concavity of A u B; returns false for an empty union.
  // `reduction`, when given, receives the estimated bulge of the union's hull reduced to the cap
  // when it exceeds kReductionTrigger, else 0.
  double concavity(int a, int b, std::vector<int>* hull_out, Cluster* store = nullptr,
                   double* reduction = nullptr);
  // The two stages of concavity(): the hull and its rays, then the samples of its new faces.
  void hull_union(int a, int b, Union& u, std::vector<int>* hull_out, double* reduction);
  double union_bulge(int a, int b, const Union& u, Cluster* store);
  Candidate score(int a, int b, double shared);
  void release(Union& u) {
    if (spare_.size() < 64) spare_.push_back(std::move(u));
    u = Union{};
  }
  double aspect(const Cluster& a, const Cluster& b, double shared) const;
  Candidate evaluate(int a, int b, double shared);
  Candidate bound(int a, int b, double shared) const;
  bool coplanar(const Cluster& a, const Cluster& b) const;
  bool bulges_past(const std::vector<int>& hull_ids, const Vec3& normal, double limit);
  double outside(const Vec3& p, double floor);
  void sample_face(const Vec3& p0, const Vec3& p1, const Vec3& p2, double edge2, double& bulge);
  void merge(int a, int b);

  const Mesh& mesh_;
  SegmentOptions options_;
  OutsideBound outside_;
  std::optional<OutsideBound> exact_;  // for checking merges below the cluster cap, built then
  double diagonal_ = 1.0;
  double total_area_ = 1.0;
  double small_face2_ = 0.0;
  std::vector<Vec3> normals_;
  std::vector<Vec3> face_normals_;
  std::vector<int> across_;  // triangle across edge k of t: across_[3 t + k], -1 if none
  std::vector<int> owner_;   // cluster of each triangle
  std::vector<Cluster> clusters_;
  std::priority_queue<Candidate> queue_;
  std::vector<unsigned> mark_;
  unsigned stamp_ = 0;
  std::vector<Vec3> scratch_points_;
  Union scratch_union_;
  std::vector<Union> spare_;
  std::vector<double> scratch_defect_, scratch_area_;
  // The last exact evaluation of each pair, for its merge to reuse while both clusters are
  // unchanged (a merge needs the same hull, faces and bulge its candidate was scored with).
  struct Scored {
    unsigned va = 0, vb = 0;
    double concavity = 0.0;
    bool verified = false;  // a flat union whose hull bulges_past() cleared
    double reduced = 0.0;   // reduction estimate (stage 1)
    Union pending;          // the hull between the stages
    std::vector<int> hull;
    Cluster faces;  // only faces and bulge are used
  };
  std::unordered_map<std::uint64_t, Scored> scored_;
  // The samples' maximum of each new hull face met so far, by its corners in order (see
  // concavity): exact, or a bound it is known to stay under.
  struct FaceBulge {
    double value = std::numeric_limits<double>::infinity();
    bool exact = false;
  };
  FaceTable<FaceBulge> face_bulge_;
  static std::uint64_t pair_key(int a, int b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
           static_cast<std::uint64_t>(std::max(a, b));
  }
};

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

void Segmenter::hull_union(int ia, int ib, Union& u, std::vector<int>* hull_out,
                           double* reduction) {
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
  ++stamp_;
  for (int i : hull.vertices) mark_[u.ids[i]] = stamp_;
  double worst = 0.0;
  for (const Cluster* c : {&a, &b})
    for (int v : c->vertices) {
      if (mark_[v] == stamp_) continue;
      mark_[v] = stamp_;
      worst = std::max(worst, ray(V[v], normals_[v], worst));
    }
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
  hull_union(a, b, keep.pending, &keep.hull, &keep.reduced);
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
  release(keep.pending);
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
  const double cost = phase + std::max(c, reduced) / diagonal_ +
                      options_.aspect_weight * aspect(A, B, shared) +
                      options_.size_weight * (A.area + B.area) / total_area_;
  return {cost, c, std::min(a, b), std::max(a, b), 0u, 0u, keep.hull.size(), 2};
}

// The hull of A u B contains both hulls, so a ray from a point of A leaves it no earlier than
// it leaves hull(A): C(A u B) >= max(C(A), C(B)). With the exact aspect term this bounds the
// cost from below, and an edge is evaluated only when its bound reaches the top of the queue.
Candidate Segmenter::bound(int a, int b, double shared) const {
  const Cluster& A = clusters_[a];
  const Cluster& B = clusters_[b];
  const double c = std::max(A.concavity, B.concavity);
  const double phase = coplanar(A, B) ? 0.0 : kPhase;
  const double cost = phase + c / diagonal_ + options_.aspect_weight * aspect(A, B, shared) +
                      options_.size_weight * (A.area + B.area) / total_area_;
  return {cost, c, std::min(a, b), std::max(a, b), 0u, 0u, 0, 0};
}

// The line bound of how far p lies outside, or the exact distance where no line through p
// meets the surface cleanly (p on an edge of the mesh or beside a face it only grazes: the
// thin sides of a flat union's hull along a shell's edge), which the line bound reports as a
// diagonal away and would refuse every flat merge along the edges of a face.
double Segmenter::outside(const Vec3& p, double floor) {
  const double d = outside_(p, floor);
  if (d < diagonal_) return d;
  if (!exact_) exact_.emplace(mesh_, true);
  return (*exact_)(p, floor);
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
    hull = std::move(it->second.hull);
    merged = std::move(it->second.faces);
  } else {
    A.concavity = concavity(a, b, &hull, &merged);
  }
  if (it != scored_.end()) scored_.erase(it);
  A.faces = std::move(merged.faces);
  A.bulge = merged.bulge;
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

std::vector<std::vector<int>> Segmenter::run() {
  build_graph();
  const int n = static_cast<int>(clusters_.size());
  auto push = [&](Candidate c) {
    c.va = clusters_[c.a].version;
    c.vb = clusters_[c.b].version;
    queue_.push(c);
  };
  for (int a = 0; a < n; ++a)
    for (const auto& [b, s] : clusters_[a].neighbours)
      if (a < b) push(bound(a, b, s));
  std::size_t count = clusters_.size();
  while (!queue_.empty() && count > 1) {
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
      continue;
    }
    if (top.stage < 2) {
      double shared = 0.0;
      for (const auto& [o, s] : A.neighbours)
        if (o == top.b) shared = s;
      push(top.stage == 0 ? evaluate(top.a, top.b, shared) : score(top.a, top.b, shared));
      continue;
    }
    // The cluster cap is hard. Below it, merging goes on only for nearly convex unions whose
    // hull needs no reduction (a box becomes one hull, a sphere keeps its caps).
    if (count <= options_.max_clusters && top.concavity > options_.concavity) break;
    // A union whose hull would need reducing is skipped, not a reason to stop: other pairs may
    // still merge (patches of a box whose jagged seams make one union's hull too big).
    if (count <= options_.max_clusters && top.hull_vertices > options_.max_hull_vertices) continue;
    // Below the cap a merge is optional: one whose hull verifiably leaves the solid by more
    // than the threshold is skipped (its estimate came from a few points of its new faces).
    if (count <= options_.max_clusters) {
      auto it = scored_.find(pair_key(top.a, top.b));
      if (it != scored_.end() && !it->second.verified &&
          bulges_past(it->second.hull, face_normals_[A.triangles[0]], options_.concavity))
        continue;
    }
    // Survivor: the larger cluster (fewer moves), ties to the lower index.
    int keep = top.a, gone = top.b;
    if (B.triangles.size() > A.triangles.size()) std::swap(keep, gone);
    merge(keep, gone);
    --count;
    for (const auto& [o, s] : clusters_[keep].neighbours) push(bound(keep, o, s));
  }
  std::vector<std::vector<int>> out;
  for (Cluster& c : clusters_) {
    if (!c.alive) continue;
    std::sort(c.triangles.begin(), c.triangles.end());
    out.push_back(std::move(c.triangles));
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

std::vector<std::vector<int>> segment(const Mesh& mesh, const SegmentOptions& options) {
  if (mesh.triangles.empty()) return {};
  Segmenter s(mesh, options);
  return s.run();
}

}  // namespace safehull::detail
