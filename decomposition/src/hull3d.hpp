// A small quickhull for the point sets of the segmentation and the hull reduction.
//
// Qhull's set-up cost (tens of microseconds a call) dominates for the thousands of tiny clusters
// the merge loop evaluates; this one is a few microseconds for ten points and copes with flat,
// collinear and repeated points by reporting the dimension instead of failing.
#pragma once

#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

struct Hull3 {
  int dimension = -1;           ///< 3 for a solid; 0..2 for a point, segment or flat set; -1 empty
  std::vector<int> vertices;    ///< indices of the hull vertices into the input, ascending
  std::vector<Triangle> faces;  ///< indices into the input, counter-clockwise from outside (dim 3)
};

/// Convex hull of `points`. A point within `eps` (absolute) of the current hull is treated as
/// inside, so a returned hull may miss input points by up to about `eps`: callers that need
/// exact containment check it afterwards (see grow_to_contain in decompose_internal.hpp).
Hull3 convex_hull(const std::vector<Vec3>& points, double eps);

/// Relative tolerance used with convex_hull: eps = hull_epsilon(points).
double hull_epsilon(const std::vector<Vec3>& points);

/// Face planes n.x <= d of a dimension-3 hull (unit outward normals), one per face.
struct Plane {
  Vec3 n;
  double d;
};
std::vector<Plane> face_planes(const std::vector<Vec3>& points, const std::vector<Triangle>& faces);

/// The faces around each vertex of a polytope, in face order, as one flat array (the hull
/// reduction rebuilds it every round, where a vector per vertex cost an allocation or more).
class FaceStars {
 public:
  struct Span {
    const int* first;
    const int* last;
    const int* begin() const { return first; }
    const int* end() const { return last; }
    std::size_t size() const { return static_cast<std::size_t>(last - first); }
  };
  void build(int vertices, const std::vector<Triangle>& faces) {
    start_.assign(static_cast<std::size_t>(vertices) + 1, 0);
    for (const Triangle& t : faces)
      for (int k : t) ++start_[k + 1];
    for (int v = 0; v < vertices; ++v) start_[v + 1] += start_[v];
    list_.resize(static_cast<std::size_t>(start_[vertices]));
    fill_.assign(start_.begin(), start_.end() - 1);
    for (int f = 0; f < static_cast<int>(faces.size()); ++f)
      for (int k : faces[f]) list_[fill_[k]++] = f;
  }
  Span operator[](int v) const { return {list_.data() + start_[v], list_.data() + start_[v + 1]}; }

 private:
  std::vector<int> start_, list_, fill_;
};

}  // namespace safehull::detail
