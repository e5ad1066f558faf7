// The segmentation's state, shared by segment.cpp (the dual graph, the queue and the merges)
// and segment_union.cpp (the hull of a candidate union and its concavity). Internal.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <queue>
#include <unordered_map>
#include <utility>
#include <vector>

#include "decompose_internal.hpp"
#include "face_table.hpp"
#include "solid.hpp"

namespace safehull::detail::segmentation {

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
  double exact = 0.0;  // exact_bulge of its hull, when it was merged near the cap
  // Whether every triangle lies in one plane n.x = d (CAD faces, flat lattice faces).
  bool planar = false;
  Vec3 plane_n = Vec3::Zero();
  double plane_d = 0.0;
  std::vector<std::uint64_t> faces;  // ascending keys of the hull's faces (mesh vertex ids)
  unsigned version = 0;
  bool alive = true;
};

// The most samples ray_reach takes along one vertex's normal ray.
constexpr double kRaySamples = 128.0;

// Cost offset of every merge that is not a flat union within the threshold (see coplanar).
constexpr double kPhase = 1e3;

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
    ray_gaps_.resize(mesh.vertices.size());
    ray_step_ = std::max(0.5 * options.concavity, diagonal_ / kRaySamples);
  }

  // The clusters; with `near`, also those of the run that prices the merges near the cap by
  // the exact bulge (see segment.cpp), left empty when that run would not differ.
  std::vector<std::vector<int>> run(std::vector<std::vector<int>>* near = nullptr);

 private:
  void build_graph();
  void connect(int a, int b, double shared);
  // Hull vertex ids of A u B and the concavity of A u B; returns false for an empty union.
  // `reduction`, when given, receives the estimated bulge of the union's hull reduced to the cap
  // when it exceeds kReductionTrigger, else 0.
  double concavity(int a, int b, std::vector<int>* hull_out, Cluster* store = nullptr,
                   double* reduction = nullptr);
  // The two stages of concavity(): the hull and its rays, then the samples of its new faces.
  // `known`: a value the largest ray is expected to reach (it is exact either way).
  void hull_union(int a, int b, Union& u, std::vector<int>* hull_out, double* reduction,
                  double known = 0.0);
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
  double ray_reach(int v, double length);
  void sample_face(const Vec3& p0, const Vec3& p1, const Vec3& p2, double edge2, double& bulge);
  void merge(int a, int b);
  // Near the cluster cap (see run): the largest exact distance outside the solid over a grid on
  // the faces of the union's hull, or a value at most `floor` (or kNearLow thresholds).
  double exact_bulge(const Union& u, double floor);
  // A pair scored at once, both stages (near the cap).
  Candidate full(int a, int b, double shared);
  void push(Candidate c);
  void requeue();
  bool step();
  std::vector<std::vector<int>> clusters() const;

  const Mesh& mesh_;
  SegmentOptions options_;
  OutsideBound outside_;
  std::optional<OutsideBound> exact_;  // for checking merges below the cluster cap, built then
  double diagonal_ = 1.0;
  double total_area_ = 1.0;
  double small_face2_ = 0.0;
  std::vector<Vec3> normals_;
  // Per vertex, half the length its normal ray runs through empty space before it enters the
  // solid again (free_half_lengths): the most a ray's concavity can witness.
  std::vector<double> free_half_;
  // Per vertex, the exact distances outside the solid of the points of its normal ray at
  // multiples of ray_step_ (see ray_reach), computed as far as a ray has needed them.
  std::vector<std::vector<double>> ray_gaps_;
  double ray_step_ = 1.0;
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
    double exact = 0.0;     // exact_bulge, near the cap
    Union pending;          // the hull between the stages
    std::vector<int> hull;
    Cluster faces;  // only faces and bulge are used
  };
  std::unordered_map<std::uint64_t, Scored> scored_;
  // For each pair, the largest ray distance of a union of parts of both clusters built so far
  // (see bound): clusters only grow, and so does the hull of their union.
  std::unordered_map<std::uint64_t, double> ray_floor_;
  // The samples' maximum of each new hull face met so far, by its corners in order (see
  // concavity): exact, or a bound it is known to stay under.
  struct FaceBulge {
    double value = std::numeric_limits<double>::infinity();
    bool exact = false;
  };
  FaceTable<FaceBulge> face_bulge_;
  // Exact grid maxima of hull faces, for the merges near the cap (exact_bulge).
  FaceTable<FaceBulge> exact_face_;
  double worst_ = 0.0;     // the largest concavity or bulge of a merged cluster so far
  bool near_ = false;      // merges priced by exact_bulge (see run)
  std::size_t count_ = 0;  // live clusters
  static std::uint64_t pair_key(int a, int b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
           static_cast<std::uint64_t>(std::max(a, b));
  }
};

}  // namespace safehull::detail::segmentation
