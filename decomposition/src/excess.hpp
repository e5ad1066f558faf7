// The largest excess of a point over many fixed planes, without visiting most of them.
#pragma once

#include <vector>

#include "hull3d.hpp"

namespace safehull::detail {

/// The face planes of a convex polytope grouped by the direction of their normals. A group
/// whose normals lie within a cone cannot exceed a bound found from the cone alone, so a query
/// skips the groups that cannot beat the excess found so far, and returns exactly what
/// plane_excess over all the planes returns.
class PlaneGroups {
 public:
  /// `inside`: a point inside the polytope (its vertices' centroid).
  PlaneGroups(const std::vector<Plane>& planes, const Vec3& inside);
  /// max n.p - d over the planes (-infinity for none).
  double excess(const Vec3& p) const;

 private:
  struct Group {
    Vec3 axis;
    double cos_spread = 1.0, sin_spread = 0.0;  // the cone about the axis holding the normals
    double depth = 0.0;  // least d - n.inside of the group: how far inside `inside` lies
    int begin = 0, end = 0;
  };
  Vec3 inside_;
  std::vector<Plane> planes_;  // by group
  std::vector<Group> groups_;
};

}  // namespace safehull::detail
