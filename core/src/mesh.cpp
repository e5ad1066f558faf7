#include "safehull/mesh.hpp"

namespace safehull {

Box bounding_box(const Mesh& mesh) {
  Box box;
  bool any = false;
  auto add = [&](const Vec3& p) {
    if (!any) {
      box.min = box.max = p;
      any = true;
    } else {
      box.min = box.min.cwiseMin(p);
      box.max = box.max.cwiseMax(p);
    }
  };
  if (mesh.triangles.empty()) {
    for (const Vec3& p : mesh.vertices) add(p);
  } else {
    for (const Triangle& t : mesh.triangles)
      for (int i : t) add(mesh.vertices[i]);
  }
  return box;
}

double diagonal(const Mesh& mesh) { return bounding_box(mesh).diagonal(); }

double signed_volume(const Mesh& mesh) {
  // Sum of tetrahedra against the first vertex keeps the terms small for meshes far from the origin.
  if (mesh.triangles.empty()) return 0.0;
  const Vec3 o = mesh.vertices[mesh.triangles[0][0]];
  double six_v = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]] - o, b = mesh.vertices[t[1]] - o, c = mesh.vertices[t[2]] - o;
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

}  // namespace safehull
