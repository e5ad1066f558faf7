// The bulge a hull's reduction to a vertex cap is predicted to cost, for the segmentation's
// merge scores (segment.cpp).
#pragma once

#include <cstddef>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

// Bulge of a convex polytope with n vertices that best encloses a smooth convex body: about
// c * integral of sqrt(Gauss curvature) dA / n (Gruber's asymptotics); on a polytope the integral
// is the sum over vertices of sqrt(angle defect * a third of the area around them). c measured
// on the reductions of bunny, torus and sphere clusters: 0.13-0.43, mean 0.27 on the bunny's.
constexpr double kReductionFactor = 0.27;
// The estimate enters the cost only above this fraction of the diagonal (see Segmenter::evaluate).
constexpr double kReductionTrigger = 0.0225;

/// The estimated bulge of reducing the hull of `points` (its `faces`, `vertices` of them) to
/// `cap` vertices, when it exceeds `trigger`; else 0. `defect` and `area` are scratch space.
double reduction_estimate(const std::vector<Vec3>& points, const std::vector<Triangle>& faces,
                          std::size_t vertices, std::size_t cap, double trigger,
                          std::vector<double>& defect, std::vector<double>& area);

}  // namespace safehull::detail
