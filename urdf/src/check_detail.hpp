// Internals of safehull check shared by check.cpp (probes, driver, report) and check_geometry.cpp
// (FCL geometry of a link, inside tests, surface sampling).
#pragma once

#include <fcl/geometry/collision_geometry.h>

#include <array>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "safehull/check.hpp"
#include "safehull/mesh.hpp"
#include "safehull/robot.hpp"

namespace safehull::check_detail {

/// Closed mesh kept for the solid (inside) test: the generalised winding number of a closed,
/// consistently oriented surface is its nesting depth, so |w| >= 0.5 means inside. A hierarchy
/// over the triangles makes the winding number cheap (see check_winding.cpp); it is exact.
class SolidMesh {
 public:
  explicit SolidMesh(Mesh mesh);  ///< element frame; reorders the triangles
  double winding_number(const Vec3& p) const;
  const Box& box() const { return box_; }

 private:
  struct Node {
    Box box;
    Vec3 centre;
    int left = -1, right = -1;           ///< children, or -1 for a leaf
    int begin = 0, end = 0;              ///< triangles (leaf)
    int edges_begin = 0, edges_end = 0;  ///< unmatched directed edges of the node's triangles
  };
  int build(int begin, int end);
  double node_winding(int node, const Vec3& p) const;
  Mesh mesh_;
  Box box_;
  std::vector<Node> nodes_;
  std::vector<std::array<int, 2>> edges_;
};

/// One FCL object of a link, placed in the link frame.
struct Element {
  enum class Type { bvh, convex, primitive };
  Type type = Type::primitive;
  std::shared_ptr<fcl::CollisionGeometry<double>> geometry;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< element frame -> link frame
  std::shared_ptr<const SolidMesh> solid;  ///< BVH meshes that are closed: the inside test
  Box box;  ///< link frame, holds the element: a broad phase, as planners have one
  /// Link frame, a sphere that holds the element: unlike the box it stays tight under rotation,
  /// so it bounds link-link distances well where moved boxes are loose.
  Vec3 centre = Vec3::Zero();
  double radius = 0;
  /// Convex elements: their vertices in the link frame, for a support-plane lower bound of a
  /// distance (the gap between the two shapes' extents along the line of their centres).
  std::vector<Vec3> points;
};

/// Largest u.x over the points x of `e` (link frame): over its vertices for a convex element,
/// over its bounding sphere otherwise.
double element_support(const Element& e, const Vec3& u);

/// Lower bound of the distance between `a` and `b` moved by `pose` (both in the link frame): the
/// gap between their extents along the unit vector `axis`, 0 when they overlap along it. Cheap
/// (one pass over each hull's vertices) and, along the line of their centres, far tighter than
/// boxes or spheres, so most elements of a hull set are skipped before FCL runs GJK on them.
double axis_gap(const Element& a, const Element& b, const Eigen::Isometry3d& pose,
                const Vec3& axis);

/// Surface point with outward normal, for probes placed near the surface.
struct SurfaceSample {
  Vec3 point, normal;
};

struct LinkGeometry {
  std::vector<Element> elements;
  CheckGeometry summary;
  Box box;                  ///< link frame, of all elements (empty when there are none)
  bool empty = true;        ///< no elements
  Mesh surface;             ///< link frame: every element's surface (primitives tessellated)
  std::vector<double> cdf;  ///< cumulative triangle areas of `surface`, for sampling
  std::vector<std::string> notes;
};

/// FCL geometry of a list of URDF elements. `convex_meshes`: closed convex meshes become
/// fcl::Convex (the converted side); otherwise every mesh is a BVHModel<OBBRSS> (the original,
/// as MoveIt loads it). Throws Error for a mesh that does not load.
LinkGeometry build_link_geometry(const std::vector<GeometryElement>& elements, bool convex_meshes);

/// Generalised winding number of `mesh` at `p` (0 outside a closed mesh, +-1 inside), brute
/// force over every triangle.
double winding_number(const Mesh& mesh, const Vec3& p);

/// A point on `geometry.surface`, area-weighted; `u` are three uniform numbers in [0, 1).
SurfaceSample sample_surface(const LinkGeometry& geometry, double u0, double u1, double u2);

/// Uniform number in [0, 1) from the 53 high bits: the same on every platform, unlike
/// std::uniform_real_distribution.
inline double uniform(std::mt19937_64& rng) {
  return double(rng() >> 11) * 0x1.0p-53;
}

/// Per-link bounds from a conversion report: every JSON object with a string "link" (or "name")
/// and a number under a key containing "bound"; the largest per link. Throws Error naming the file.
std::vector<std::pair<std::string, double>> read_bound_report(const std::string& path);

}  // namespace safehull::check_detail
