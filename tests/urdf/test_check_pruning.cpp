// The check skips an FCL query when a cheap lower bound of its distance is already no smaller
// than the best distance found (its broad phase). A bound above the true distance would skip the
// nearest element and overstate the converted geometry's distance, so every bound is tested
// against FCL's own distance between the two shapes, on random boxes at random poses.
#include <fcl/fcl.h>

#include <catch2/catch.hpp>
#include <random>

#include "check_detail.hpp"

using namespace safehull;
using check_detail::Element;

namespace {

Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized().toRotationMatrix();
}

// A box as the check builds a convex element (its corners as the hull's vertices), or as a
// primitive (only its bounding sphere known to the bounds).
Element random_box(std::mt19937_64& rng, bool convex) {
  std::uniform_real_distribution<double> size(0.05, 1.0), offset(-1.0, 1.0);
  Vec3 s(size(rng), size(rng), size(rng));
  Element e;
  e.type = convex ? Element::Type::convex : Element::Type::primitive;
  e.geometry = std::make_shared<fcl::Box<double>>(s.x(), s.y(), s.z());
  e.geometry->computeLocalAABB();
  e.pose.linear() = random_rotation(rng);
  e.pose.translation() = Vec3(offset(rng), offset(rng), offset(rng));
  e.centre = e.pose.translation();
  e.radius = 0.5 * s.norm();
  if (convex)
    for (int k = 0; k < 8; ++k)
      e.points.push_back(e.pose * Vec3((k & 1) ? s.x() / 2 : -s.x() / 2,
                                       (k & 2) ? s.y() / 2 : -s.y() / 2,
                                       (k & 4) ? s.z() / 2 : -s.z() / 2));
  return e;
}

double fcl_distance(const Element& a, const Element& b, const Eigen::Isometry3d& pose) {
  fcl::CollisionRequest<double> collide(1, false, 1, false, true, fcl::GST_LIBCCD);
  fcl::CollisionResult<double> contact;
  if (fcl::collide(a.geometry.get(), a.pose, b.geometry.get(), pose * b.pose, collide, contact))
    return 0;
  fcl::DistanceRequest<double> request(false, false, 0.0, 0.0, 1e-12, fcl::GST_LIBCCD);
  fcl::DistanceResult<double> result;
  return std::max(
      fcl::distance(a.geometry.get(), a.pose, b.geometry.get(), pose * b.pose, request, result),
      0.0);
}

}  // namespace

TEST_CASE("check: the broad phase's axis bounds never exceed the distance", "[check]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> offset(-3.0, 3.0);
  int tight = 0, trials = 0;
  for (int i = 0; i < 400; ++i) {
    Element a = random_box(rng, i % 3 != 0);
    Element b = random_box(rng, i % 5 != 0);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = random_rotation(rng);
    pose.translation() = Vec3(offset(rng), offset(rng), offset(rng));
    double d = fcl_distance(a, b, pose);
    // Along the line of the centres (what the check uses) and along random directions.
    std::vector<Vec3> axes{(pose * b.centre - a.centre).normalized()};
    for (int k = 0; k < 4; ++k) axes.push_back(random_rotation(rng).col(0));
    for (const Vec3& axis : axes) {
      double bound = check_detail::axis_gap(a, b, pose, axis);
      INFO("trial " << i << ", distance " << d << ", bound " << bound);
      CHECK(bound >= 0);
      CHECK(bound <= d + 1e-9);
    }
    double centre_bound = check_detail::axis_gap(a, b, pose, axes[0]);
    if (d > 0) {
      ++trials;
      if (centre_bound > 0.5 * d) ++tight;
    }
  }
  // Not only safe but useful: on separated convex pairs the centre-line bound is usually close.
  INFO(tight << " of " << trials << " separated pairs bounded within half their distance");
  CHECK(trials > 100);
  CHECK(tight > trials / 3);
}

TEST_CASE("check: element support is the hull's extent, or its sphere's", "[check]") {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 50; ++i) {
    Element e = random_box(rng, true);
    Vec3 u = random_rotation(rng).col(0);
    double best = -1e300;
    for (const Vec3& p : e.points) best = std::max(best, u.dot(p));
    CHECK(check_detail::element_support(e, u) == best);
    e.points.clear();
    // The sphere holds the box: its support is at least the box's.
    CHECK(check_detail::element_support(e, u) >= best - 1e-12);
  }
}
