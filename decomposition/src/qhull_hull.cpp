// The final hulls through Qhull: its facet merging keeps the output convex when many points are
// nearly coplanar (the voids and thickened slabs of the decomposition produce exactly that), a
// case where the light quickhull of hull3d.cpp, tuned for the segmentation's many tiny hulls,
// can return triangles that do not support the rest of the hull.
#include <libqhull_r/qhull_ra.h>

#include <cstdio>

#include "decompose_internal.hpp"

namespace safehull::detail {

bool qhull_polytope(const std::vector<Vec3>& points, Polytope& out) {
  if (points.size() < 4) return false;
  std::vector<coordT> coords;
  coords.reserve(points.size() * 3);
  for (const Vec3& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  qhT qh_storage;
  qhT* qh = &qh_storage;
  FILE* sink = std::fopen("/dev/null", "w");
  qh_zero(qh, sink);
  char options[] = "qhull Qt";
  const int code = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False,
                                options, nullptr, sink);
  bool ok = code == 0;
  if (ok) {
    out = Polytope{};
    std::vector<int> remap(points.size(), -1);
    for (facetT* f = qh->facet_list; f && f->next; f = f->next) {
      if (f->upperdelaunay || qh_setsize(qh, f->vertices) != 3) {
        ok = ok && f->upperdelaunay;
        continue;
      }
      Triangle t;
      for (int k = 0; k < 3; ++k) {
        const vertexT* v = static_cast<const vertexT*>(f->vertices->e[k].p);
        const int id = qh_pointid(qh, v->point);
        if (remap[id] < 0) {
          remap[id] = static_cast<int>(out.vertices.size());
          out.vertices.push_back(points[id]);
        }
        t[k] = remap[id];
      }
      // Qhull's vertex order says nothing fixed about orientation: match the outward normal.
      const Vec3 n =
          (out.vertices[t[1]] - out.vertices[t[0]]).cross(out.vertices[t[2]] - out.vertices[t[0]]);
      if (n.dot(Vec3(f->normal[0], f->normal[1], f->normal[2])) < 0.0) std::swap(t[1], t[2]);
      out.faces.push_back(t);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  if (sink) std::fclose(sink);
  return ok && !out.faces.empty();
}

}  // namespace safehull::detail
