// Conservative hull reduction and repair: hulls only ever grow.
//
// Reduction is a progressive hull (Sander et al. 2000) on a convex polytope: an edge (a, b) is
// collapsed to a point v on or outside the plane of every face around a and b. The faces around v
// then enclose the faces they replace (each tetrahedron (v, f) has v outside f, so the winding
// number grows or stays everywhere, as in the bounding mesh), and the hull of the new vertex set
// contains the old polytope. v minimises the added volume sum_f area_f (n_f.v - d_f), a
// 3-variable linear programme solved exactly by enumerating the vertices of its feasible region.
// The collapse made is the one whose v lies least beyond the starting hull (its bulge).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>

#include "decompose_internal.hpp"

namespace safehull::detail {

double plane_excess(const std::vector<Plane>& planes, const Vec3& p) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const Plane& pl : planes) worst = std::max(worst, pl.n.dot(p) - pl.d);
  return worst;
}

static Polytope from_hull(const std::vector<Vec3>& points, const Hull3& hull) {
  Polytope out;
  std::vector<int> remap(points.size(), -1);
  for (int i : hull.vertices) {
    remap[i] = static_cast<int>(out.vertices.size());
    out.vertices.push_back(points[i]);
  }
  for (const Triangle& t : hull.faces) out.faces.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
  return out;
}

// Principal axes of a point set (columns), deterministic for the same input.
static Eigen::Matrix3d principal_axes(const std::vector<Vec3>& points) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(0) = -axes.col(0);
  return axes;
}

Polytope solid_hull(const std::vector<Vec3>& points, double thickness) {
  Hull3 hull = convex_hull(points, hull_epsilon(points));
  if (hull.dimension == 3) return from_hull(points, hull);
  if (hull.dimension < 0) return {};
  // Thicken along the principal directions in which the set is thinner than `thickness`: the
  // offsets go both ways, so the thickened hull contains the points.
  std::vector<Vec3> base;
  for (int i : hull.vertices) base.push_back(points[i]);
  const Eigen::Matrix3d axes = principal_axes(base);
  std::vector<Vec3> grown = base;
  for (int a = 0; a < 3; ++a) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Vec3& p : base) {
      const double s = axes.col(a).dot(p);
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
    if (hi - lo >= thickness) continue;
    const std::size_t n = grown.size();
    for (std::size_t i = 0; i < n; ++i) {
      grown.push_back(grown[i] + thickness * axes.col(a));
      grown[i] -= thickness * axes.col(a);
    }
  }
  hull = convex_hull(grown, hull_epsilon(grown));
  return from_hull(grown, hull);
}

// Bounding polytope along fixed directions: the principal box (8 vertices) or, for fewer
// vertices, a tetrahedron whose four planes support the points.
static Polytope bounding_shape(const std::vector<Vec3>& points, std::size_t max_vertices) {
  const Eigen::Matrix3d axes = principal_axes(points);
  std::vector<Vec3> normals;
  if (max_vertices >= 8) {
    for (int a = 0; a < 3; ++a) normals.push_back(axes.col(a)), normals.push_back(-axes.col(a));
  } else {
    const double s = 1.0 / std::sqrt(3.0);
    for (const Vec3& d : {Vec3(s, s, s), Vec3(s, -s, -s), Vec3(-s, s, -s), Vec3(-s, -s, s)})
      normals.push_back(axes * d);
  }
  std::vector<double> offsets;
  for (const Vec3& n : normals) {
    double d = -std::numeric_limits<double>::infinity();
    for (const Vec3& p : points) d = std::max(d, n.dot(p));
    offsets.push_back(d);
  }
  std::vector<Vec3> corners;
  const int m = static_cast<int>(normals.size());
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j)
      for (int k = j + 1; k < m; ++k) {
        Eigen::Matrix3d M;
        M.row(0) = normals[i], M.row(1) = normals[j], M.row(2) = normals[k];
        if (std::abs(M.determinant()) < 1e-6) continue;
        const Vec3 x = M.inverse() * Vec3(offsets[i], offsets[j], offsets[k]);
        bool inside = true;
        for (int f = 0; f < m && inside; ++f)
          inside = normals[f].dot(x) <= offsets[f] + 1e-9 * (std::abs(offsets[f]) + 1.0);
        if (inside) corners.push_back(x);
      }
  return from_hull(corners, convex_hull(corners, hull_epsilon(corners)));
}

namespace {

struct Collapse {
  bool feasible = false;
  Vec3 v = Vec3::Zero();
  double cost = std::numeric_limits<double>::infinity();
};

// The LP: minimise sum_f w_f n_f.v subject to n_f.v >= d_f for the star faces.
Collapse place(const std::vector<Plane>& star, const std::vector<double>& weight, double tol) {
  Collapse best;
  double best_objective = std::numeric_limits<double>::infinity();
  Vec3 c = Vec3::Zero();
  for (std::size_t f = 0; f < star.size(); ++f) c += weight[f] * star[f].n;
  const int m = static_cast<int>(star.size());
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j) {
      const Vec3 nij = star[i].n.cross(star[j].n);
      for (int k = j + 1; k < m; ++k) {
        const double det = nij.dot(star[k].n);
        if (std::abs(det) < 1e-9) continue;
        // Cramer's rule in the triple-product form.
        const Vec3 x = (star[i].d * star[j].n.cross(star[k].n) +
                        star[j].d * star[k].n.cross(star[i].n) + star[k].d * nij) /
                       det;
        const double objective = c.dot(x);
        if (objective >= best_objective) continue;
        bool ok = true;
        for (int f = 0; f < m && ok; ++f) ok = star[f].n.dot(x) >= star[f].d - tol;
        if (!ok) continue;
        best_objective = objective;
        best.feasible = true;
        best.v = x;
      }
    }
  return best;
}

std::uint64_t mix(std::uint64_t h, std::uint64_t x) {
  h ^= x + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h;
}

}  // namespace

Polytope reduce_vertices(const Polytope& start, std::size_t max_vertices) {
  max_vertices = std::max<std::size_t>(max_vertices, 4);
  if (start.vertices.size() <= max_vertices) return start;
  const std::vector<Plane> original = face_planes(start.vertices, start.faces);
  Box box;
  box.min = box.max = start.vertices[0];
  for (const Vec3& p : start.vertices) box.min = box.min.cwiseMin(p), box.max = box.max.cwiseMax(p);
  const double tol = 1e-12 * std::max(box.diagonal(), box.max.cwiseAbs().maxCoeff());

  Polytope cur = start;
  std::vector<std::int64_t> ids(cur.vertices.size());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<std::int64_t>(i);
  std::int64_t next_id = static_cast<std::int64_t>(ids.size());
  // Cached collapses by persistent edge, valid while both ends keep the same faces around them.
  std::map<std::pair<std::int64_t, std::int64_t>, std::pair<std::uint64_t, Collapse>> cache;

  while (cur.vertices.size() > max_vertices) {
    const int nv = static_cast<int>(cur.vertices.size());
    std::vector<std::vector<int>> around(nv);
    for (int f = 0; f < static_cast<int>(cur.faces.size()); ++f)
      for (int k = 0; k < 3; ++k) around[cur.faces[f][k]].push_back(f);
    const std::vector<Plane> planes = face_planes(cur.vertices, cur.faces);
    std::vector<double> area(cur.faces.size());
    for (std::size_t f = 0; f < cur.faces.size(); ++f) {
      const Triangle& t = cur.faces[f];
      area[f] = 0.5 * (cur.vertices[t[1]] - cur.vertices[t[0]])
                          .cross(cur.vertices[t[2]] - cur.vertices[t[0]])
                          .norm();
    }
    std::vector<std::uint64_t> signature(nv, 0);
    for (int v = 0; v < nv; ++v) {
      std::vector<std::array<std::int64_t, 3>> faces;
      for (int f : around[v]) {
        std::array<std::int64_t, 3> t = {ids[cur.faces[f][0]], ids[cur.faces[f][1]],
                                         ids[cur.faces[f][2]]};
        std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
        faces.push_back(t);
      }
      std::sort(faces.begin(), faces.end());
      std::uint64_t h = 1469598103934665603ull;
      for (const auto& t : faces)
        for (std::int64_t x : t) h = mix(h, static_cast<std::uint64_t>(x));
      signature[v] = h;
    }
    struct Option {
      double cost;
      int u, w;
      Vec3 v;
    };
    std::vector<Option> options;
    std::map<std::pair<std::int64_t, std::int64_t>, std::pair<std::uint64_t, Collapse>> next;
    for (const Triangle& t : cur.faces)
      for (int k = 0; k < 3; ++k) {
        int u = t[k], w = t[(k + 1) % 3];
        if (ids[u] > ids[w]) std::swap(u, w);
        const auto key = std::make_pair(ids[u], ids[w]);
        if (next.count(key)) continue;
        const std::uint64_t sig = mix(signature[u], signature[w]);
        Collapse c;
        auto hit = cache.find(key);
        if (hit != cache.end() && hit->second.first == sig) {
          c = hit->second.second;
        } else {
          std::vector<int> faces = around[u];
          faces.insert(faces.end(), around[w].begin(), around[w].end());
          std::sort(faces.begin(), faces.end());
          faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
          std::vector<Plane> star;
          std::vector<double> weight;
          for (int f : faces) star.push_back(planes[f]), weight.push_back(area[f]);
          c = place(star, weight, tol);
          if (c.feasible) c.cost = std::max(0.0, plane_excess(original, c.v));
        }
        next[key] = {sig, c};
        if (c.feasible) options.push_back({c.cost, u, w, c.v});
      }
    cache.swap(next);
    if (options.empty()) return bounding_shape(cur.vertices, max_vertices);
    std::sort(options.begin(), options.end(), [&](const Option& x, const Option& y) {
      if (x.cost != y.cost) return x.cost < y.cost;
      return std::make_pair(ids[x.u], ids[x.w]) < std::make_pair(ids[y.u], ids[y.w]);
    });
    // Collapses whose stars share no face are independent: each replaces faces the others leave
    // alone, so several are made per round (cheapest first), then the hull is rebuilt once.
    const std::size_t budget = std::max<std::size_t>(1, (nv - max_vertices) / 4);
    std::vector<char> face_used(cur.faces.size(), 0), gone(nv, 0);
    std::vector<Vec3> added;
    // Only collapses nearly as cheap as the best join a round, so batching costs little quality.
    const double limit = 1.5 * options[0].cost + 1e-9 * box.diagonal();
    for (const Option& o : options) {
      if (added.size() >= budget || (!added.empty() && o.cost > limit)) break;
      bool free = true;
      for (int x : {o.u, o.w})
        for (int f : around[x]) free = free && !face_used[f];
      if (!free) continue;
      for (int x : {o.u, o.w})
        for (int f : around[x]) face_used[f] = 1;
      gone[o.u] = gone[o.w] = 1;
      added.push_back(o.v);
    }
    std::vector<Vec3> points;
    std::vector<std::int64_t> point_ids;
    for (int v = 0; v < nv; ++v)
      if (!gone[v]) points.push_back(cur.vertices[v]), point_ids.push_back(ids[v]);
    for (const Vec3& v : added) points.push_back(v), point_ids.push_back(next_id++);
    const Hull3 hull = convex_hull(points, hull_epsilon(points));
    if (hull.dimension < 3) return bounding_shape(cur.vertices, max_vertices);
    cur = from_hull(points, hull);
    ids.clear();
    for (int i : hull.vertices) ids.push_back(point_ids[i]);
  }
  return cur;
}

double grow_to_contain(Polytope& hull, const std::vector<Vec3>& points, double tol) {
  if (hull.vertices.empty()) return 0.0;
  Vec3 c = Vec3::Zero();
  for (const Vec3& v : hull.vertices) c += v;
  c /= static_cast<double>(hull.vertices.size());
  double total = 0.0;
  for (int round = 0; round < 20; ++round) {
    const std::vector<Plane> planes = face_planes(hull.vertices, hull.faces);
    double need = 0.0;
    for (const Vec3& p : points)
      for (const Plane& pl : planes) {
        const double excess = pl.n.dot(p) - pl.d;
        const double depth = pl.d - pl.n.dot(c);
        if (excess > tol && depth > 0.0) need = std::max(need, excess / depth);
      }
    if (need == 0.0) return total;
    // A little more than needed, so that the rounding of the scaled vertices cannot undo it.
    const double s = need * 1.01 + 4.0 * std::numeric_limits<double>::epsilon();
    for (Vec3& v : hull.vertices) v = c + (1.0 + s) * (v - c);
    total = (1.0 + total) * (1.0 + s) - 1.0;
  }
  return total;
}

}  // namespace safehull::detail
