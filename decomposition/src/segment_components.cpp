// Dual edges between the components of a mesh: the segmentation otherwise cannot merge across
// separate parts, nor pair the faces of a hollow part's two shells into wall slabs.
#include "segment_components.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <optional>
#include <tuple>
#include <unordered_map>

#include "solid.hpp"

namespace safehull::detail {

using Edges = std::vector<std::pair<int, int>>;

// Components joined by virtual dual edges: every pair closer than virtual_distance, plus a
// minimum spanning tree over box gaps so that any cluster count can be reached.
static void virtual_edges(const Mesh& mesh, const std::vector<int>& component, int components,
                          double reach, std::vector<Box>& boxes, Edges& out) {
  const auto& V = mesh.vertices;
  const auto& T = mesh.triangles;
  boxes.assign(components, Box{});
  std::vector<bool> seen(components, false);
  std::vector<Vec3> centroid(T.size());
  for (std::size_t t = 0; t < T.size(); ++t) {
    centroid[t] = (V[T[t][0]] + V[T[t][1]] + V[T[t][2]]) / 3.0;
    Box& b = boxes[component[t]];
    for (int k = 0; k < 3; ++k) {
      const Vec3& q = V[T[t][k]];
      if (!seen[component[t]]) b.min = b.max = q, seen[component[t]] = true;
      b.min = b.min.cwiseMin(q);
      b.max = b.max.cwiseMax(q);
    }
  }
  auto gap = [&](int a, int b) {
    const Vec3 d = (boxes[a].min - boxes[b].max).cwiseMax(boxes[b].min - boxes[a].max);
    return d.cwiseMax(0.0).norm();
  };
  std::vector<std::tuple<double, int, int>> pairs;
  for (int a = 0; a < components; ++a)
    for (int b = a + 1; b < components; ++b) pairs.emplace_back(gap(a, b), a, b);
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> parent(components);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto nearest_triangle = [&](int comp, const Box& target) {
    int best = -1;
    double best_d = 0.0;
    for (std::size_t t = 0; t < T.size(); ++t) {
      if (component[t] != comp) continue;
      const Vec3 d = (target.min - centroid[t]).cwiseMax(centroid[t] - target.max).cwiseMax(0.0);
      const double dd = d.squaredNorm();
      if (best < 0 || dd < best_d) best = static_cast<int>(t), best_d = dd;
    }
    return best;
  };
  for (const auto& [g, a, b] : pairs) {
    const bool joins = find(a) != find(b);
    if (!joins && g > reach) continue;
    parent[find(a)] = find(b);
    out.emplace_back(nearest_triangle(a, boxes[b]), nearest_triangle(b, boxes[a]));
  }
}

// Across a wall between two shells (a hollow part: the outer faces and the cavity's faces are
// separate components): each triangle is joined to the nearest triangle of every other
// component whose box it is near, when that triangle faces it across the solid. A wall slab's
// hull is that of an outer face and the inner face behind it; without these edges the two
// faces could only meet through one spanning-tree edge, and clusters of the outer shell alone
// wrap its corners, whose hulls cut through the cavity.
static void facing_edges(const Mesh& mesh, const std::vector<int>& component, int components,
                         const std::vector<Vec3>& face_normals, double reach,
                         const OutsideBound& outside, const std::vector<Box>& boxes, Edges& out) {
  const auto& V = mesh.vertices;
  const auto& T = mesh.triangles;
  std::vector<std::vector<int>> members(components);
  for (std::size_t t = 0; t < T.size(); ++t) members[component[t]].push_back(static_cast<int>(t));
  std::vector<std::optional<MeshDistance>> near(components);
  auto part = [&](int c) -> const MeshDistance& {
    if (!near[c]) {
      Mesh m;
      std::unordered_map<int, int> index;
      for (int t : members[c]) {
        Triangle tri;
        for (int k = 0; k < 3; ++k) {
          const auto [it, added] = index.emplace(T[t][k], static_cast<int>(m.vertices.size()));
          if (added) m.vertices.push_back(V[T[t][k]]);
          tri[k] = it->second;
        }
        m.triangles.push_back(tri);
      }
      near[c].emplace(m);
    }
    return *near[c];
  };
  auto close = [&](const Box& a, const Box& b) {
    const Vec3 d = (a.min - b.max).cwiseMax(b.min - a.max);
    return d.cwiseMax(0.0).norm() <= reach;
  };
  // Only the nearest other component is asked, found by box distance first (a part may have
  // dozens of overlapping components).
  std::vector<std::pair<double, int>> order;
  for (int a = 0; a < components; ++a)
    for (int t : members[a]) {
      const Vec3& n = face_normals[t];
      if (n.isZero()) continue;
      const Vec3 c = (V[T[t][0]] + V[T[t][1]] + V[T[t][2]]) / 3.0;
      order.clear();
      for (int b = 0; b < components; ++b)
        if (b != a && close(boxes[a], boxes[b]))
          order.emplace_back((boxes[b].min - c).cwiseMax(c - boxes[b].max).cwiseMax(0.0).norm(), b);
      std::sort(order.begin(), order.end());
      double best = std::numeric_limits<double>::infinity();
      int s = -1;
      Vec3 q = c;
      for (const auto& [gap, b] : order) {
        if (gap >= best) break;
        int hit = -1;
        const Vec3 p = part(b).closest_point(c, &hit);
        if (hit >= 0 && (p - c).norm() < best) best = (p - c).norm(), s = members[b][hit], q = p;
      }
      if (s < 0 || (q - c).dot(n) >= 0.0 || face_normals[s].dot(n) >= 0.0) continue;
      if (outside(0.5 * (c + q)) > 0.0) continue;  // the segment runs through the solid
      out.emplace_back(t, s);
    }
}

std::vector<std::pair<int, int>> component_edges(const Mesh& mesh,
                                                 const std::vector<int>& component, int components,
                                                 const std::vector<Vec3>& face_normals,
                                                 double reach, const OutsideBound& outside) {
  Edges out;
  std::vector<Box> boxes;
  virtual_edges(mesh, component, components, reach, boxes, out);
  facing_edges(mesh, component, components, face_normals, reach, outside, boxes, out);
  return out;
}

}  // namespace safehull::detail
