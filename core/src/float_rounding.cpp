#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "safehull/bounding_mesh.hpp"
#include "safehull/error.hpp"

namespace safehull {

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
  auto to_float = [](const Vec3& p) {
    return Vec3(double(float(p.x())), double(float(p.y())), double(float(p.z())));
  };
  double largest = 0.0;
  for (std::size_t v = 0; v < nv; ++v) {
    const Vec3 old = mesh.vertices[v];
    if (fans[v].empty()) {
      mesh.vertices[v] = to_float(old);
      continue;
    }
    // Moving v to x adds the tetrahedra (x, T) over its triangles: all must have the required
    // orientation, tested with a margin above the test's own rounding error.
    Vec3 normal = Vec3::Zero();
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
    for (int t : fans[v]) {
      const Triangle& tr = mesh.triangles[t];
      normal += (mesh.vertices[tr[1]] - mesh.vertices[tr[0]])
                    .cross(mesh.vertices[tr[2]] - mesh.vertices[tr[0]]);
    }
    normal = sign * normal.normalized();
    Vec3 x = to_float(old);
    bool done = x == old;
    for (int step = 0; !done && step < 60; ++step) {
      x = to_float(old + normal * (ulp * std::ldexp(1.0, step / 2)));
      done = acceptable(x);
    }
    if (!done)
      throw Error("",
                  "cannot round vertex " + std::to_string(v) +
                      " to float32 without breaking containment; write OBJ, OFF or PLY instead");
    largest = std::max(largest, (x - old).norm());
    mesh.vertices[v] = x;
  }
  return largest;
}

}  // namespace safehull
