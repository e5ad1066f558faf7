#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "constrained_minimizer.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/error.hpp"

namespace safehull {

// Why vertex v (at p) has no float32 point that keeps the promise, and what to do. Such a vertex
// is usually one of the input's own, kept where the input is not simplified and off the float32
// grid (a file's node transform or unit scale): where its triangles fold around it, no direction
// leaves all their planes, so any move cuts into the solid. STL stores float32 only, so refusing
// is right; the formats that keep doubles keep the promise exactly.
static std::string unroundable(std::size_t v, const Vec3& p, bool feasible) {
  char at[96];
  std::snprintf(at, sizeof at, "(%.9g, %.9g, %.9g)", p.x(), p.y(), p.z());
  const std::string why = feasible ? "every float32 point near it lies on the wrong side of one "
                                     "of its triangles' planes or folds one of them"
                                   : "its triangles fold around it, so that no direction leaves "
                                     "all their planes";
  return "cannot write float32 STL: vertex " + std::to_string(v) + " at " + at +
         " is not on a float32 point, and " + why +
         ": rounding it would break containment; write .obj, .off or .ply instead, which keep "
         "double precision";
}

double round_to_float(Mesh& mesh, Side side) {
  const double sign = side == Side::outer ? 1.0 : -1.0;
  const std::size_t nv = mesh.vertices.size();
  std::vector<std::vector<int>> fans(nv);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int v : mesh.triangles[t]) fans[v].push_back(int(t));
  const Box box = bounding_box(mesh);
  const double magnitude = std::max(box.max.cwiseAbs().maxCoeff(), box.min.cwiseAbs().maxCoeff());
  // One float ulp at the largest coordinate: the scale of every step below.
  const double ulp = std::max(magnitude, 1e-30) * std::ldexp(1.0, -23);
  // Through a volatile: GCC 12 at -O2 folded the float round trip away inside Eigen expressions.
  auto to_float = [](const Vec3& p) {
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      volatile float f = static_cast<float>(p[i]);
      r[i] = static_cast<double>(f);
    }
    return r;
  };
  double largest = 0.0;
  for (std::size_t v = 0; v < nv; ++v) {
    const Vec3 old = mesh.vertices[v];
    if (fans[v].empty()) {
      mesh.vertices[v] = to_float(old);
      continue;
    }
    // Moving v to x adds the tetrahedra (x, T) over its triangles: all must have the required
    // orientation. Move along the direction d that is most outward for every plane (min |d| with
    // n.d >= 1 for all unit normals n) far enough that rounding cannot undo it.
    std::vector<detail::HalfSpace> cone;
    for (int t : fans[v]) {
      const Triangle& tr = mesh.triangles[t];
      Vec3 n = (mesh.vertices[tr[1]] - mesh.vertices[tr[0]])
                   .cross(mesh.vertices[tr[2]] - mesh.vertices[tr[0]]);
      if (n.norm() > 0) cone.push_back({sign * n.normalized(), 1.0});
    }
    const detail::MinimizerResult dir =
        detail::minimize_constrained(Eigen::Matrix3d::Identity(), Vec3::Zero(), cone);
    auto acceptable = [&](const Vec3& x) {
      for (int t : fans[v]) {
        const Triangle& tr = mesh.triangles[t];
        int i = tr[0] == int(v) ? 0 : tr[1] == int(v) ? 1 : 2;
        const Vec3& p = mesh.vertices[tr[(i + 1) % 3]];
        const Vec3& q = mesh.vertices[tr[(i + 2) % 3]];
        const Vec3 n = (p - old).cross(q - old);
        const double bound =
            1e-14 * (p - old).norm() * (q - old).norm() * ((x - old).norm() + magnitude);
        if (sign * n.dot(x - old) < bound) return false;
        if (!((p - x).cross(q - x).dot(n) > 0)) return false;  // no flip
      }
      return true;
    };
    Vec3 x = to_float(old);
    bool done = x == old;
    for (int step = 0; !done && dir.feasible && step < 16; ++step) {
      x = to_float(old + dir.x * (ulp * std::ldexp(1.0, step)));
      done = acceptable(x);
    }
    if (!done) throw Error("", unroundable(v, old, dir.feasible));
    largest = std::max(largest, (x - old).norm());
    mesh.vertices[v] = x;
  }
  return largest;
}

}  // namespace safehull
