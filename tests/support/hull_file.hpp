// Reading and testing the hulls `safehull decompose` writes, independently of the library's
// own loader: the CLI tests check the file the user gets.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::test {

/// Hulls of an OBJ written by the command: one `o` object per hull, global vertex numbering.
inline std::vector<Mesh> read_hulls(const std::string& path) {
  std::vector<Mesh> hulls;
  std::ifstream in(path);
  std::string line;
  std::size_t base = 1, count = 0;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "o") {
      base += count;
      count = 0;
      hulls.emplace_back();
    } else if (tag == "v") {
      double x, y, z;
      s >> x >> y >> z;
      hulls.back().vertices.emplace_back(x, y, z);
      ++count;
    } else if (tag == "f") {
      long a, b, c;
      s >> a >> b >> c;
      hulls.back().triangles.push_back(
          {int(a - long(base)), int(b - long(base)), int(c - long(base))});
    }
  }
  return hulls;
}

/// Whether p lies within tol of the inner side of every face plane of a closed convex hull
/// with outward-facing triangles (zero-area faces skipped).
inline bool in_hull(const Mesh& hull, const Vec3& p, double tol) {
  for (const Triangle& t : hull.triangles) {
    const Vec3& a = hull.vertices[t[0]];
    const Vec3 n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a);
    if (n.norm() == 0.0) continue;
    if (n.normalized().dot(p - a) > tol) return false;
  }
  return true;
}

/// How many of `points` lie in no hull (within tol).
inline std::size_t count_outside_hulls(const std::vector<Mesh>& hulls,
                                       const std::vector<Vec3>& points, double tol) {
  std::size_t outside = 0;
  for (const Vec3& p : points) {
    bool in = false;
    for (const Mesh& h : hulls) in = in || in_hull(h, p, tol);
    outside += in ? 0 : 1;
  }
  return outside;
}

}  // namespace safehull::test
