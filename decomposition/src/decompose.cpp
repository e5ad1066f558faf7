// The decomposition pipeline: segment, cover, hull, reduce, verify.
//
// Containment argument.
//  1. Surface: each input triangle belongs to one cluster, whose point set holds its three
//     vertices; the cluster's hull contains them, hence the triangle (convexity). Reduction only
//     grows a hull, and grow_to_contain then scales it about an interior point until every point
//     of its set is inside to within 1e-12 of the diagonal, measured on the final coordinates.
//  2. Original triangles (when `original` differs from `input`, e.g. the mesh inside its bounding
//     mesh): a triangle whose three vertices are not in one hull has them added to the point set
//     of the hull they are nearest to, so it lies in that hull by the same argument.
//  3. Interior: the hulls of surface clusters of a closed surface need not cover the solid (a
//     sphere cut into caps leaves its centre uncovered). The union U of hulls contains the whole
//     surface, so whatever of the solid it misses is a set of voids bounded by hull faces inside
//     the solid. We lay a regular grid over the solid (nodes inside by winding number along
//     vertical rays). Every grid cell whose eight nodes are inside and that no single hull holds
//     goes whole to the hull that must grow least to take it (assign_cells): the hulls then
//     cover every inner cell, and the layer between the inner cells and the surface is spanned
//     by a cluster's hull together with the cells behind it. Grid nodes still uncovered are
//     added to their nearest hull, nearest first in rings of one grid step (cover_interior).
//     Adding a point p at distance r to hull H grows H only within r of H (conv(H + p) lies in
//     the convex set of points within r of H), so the growth stays local. This is a check at
//     the grid's resolution, not a proof: a void thinner than the grid step that holds no node
//     and meets no inner cell (possible only in the layer next to the surface) can remain.
//  4. Finally every input and original triangle and every interior sample is verified against
//     the final hulls; a failure is repaired as in 2 and verified again.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include "decompose_internal.hpp"
#include "safehull/decompose.hpp"
#include "safehull/error.hpp"
#include "solid.hpp"

namespace safehull {

using detail::Plane;
using detail::Polytope;

namespace {

struct HullSet {
  std::vector<std::vector<Vec3>> points;  // what each hull must contain
  std::vector<Polytope> hulls;
  std::vector<std::vector<Plane>> planes;
  std::vector<Box> boxes;
  double thickness = 0.0;

  void rebuild(std::size_t c, const Polytope* given = nullptr) {
    hulls[c] = given ? *given : detail::solid_hull(points[c], thickness);
    planes[c] = detail::face_planes(hulls[c].vertices, hulls[c].faces);
    Box& b = boxes[c];
    b.min = b.max = hulls[c].vertices.empty() ? Vec3::Zero() : hulls[c].vertices[0];
    for (const Vec3& v : hulls[c].vertices) b.min = b.min.cwiseMin(v), b.max = b.max.cwiseMax(v);
  }
  bool contains(std::size_t c, const Vec3& p, double tol) const {
    const Box& b = boxes[c];
    if ((p.array() < b.min.array() - tol).any() || (p.array() > b.max.array() + tol).any())
      return false;
    return detail::plane_excess(planes[c], p) <= tol;
  }
  bool covered(const Vec3& p, double tol) const {
    for (std::size_t c = 0; c < hulls.size(); ++c)
      if (contains(c, p, tol)) return true;
    return false;
  }
  // The hull that must grow least to take in all of `ps` (ties to the lower index).
  std::size_t nearest(const std::vector<Vec3>& ps) const {
    std::size_t best = 0;
    double best_excess = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < hulls.size(); ++c) {
      double e = 0.0;
      for (const Vec3& p : ps) e = std::max(e, detail::plane_excess(planes[c], p));
      if (e < best_excess) best_excess = e, best = c;
    }
    return best;
  }
};

void validate(const Mesh& mesh, const char* what) {
  if (mesh.triangles.empty())
    throw Error("", std::string("decompose: the ") + what + " has no triangles");
  for (const Vec3& v : mesh.vertices)
    if (!v.allFinite())
      throw Error("", std::string("decompose: the ") + what + " has non-finite coordinates");
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Triangle& t : mesh.triangles)
    for (int k : t)
      if (k < 0 || k >= n)
        throw Error("",
                    std::string("decompose: the ") + what + " has an out-of-range vertex index");
}

// A regular grid over the solid, at generic offsets so that no vertical ray meets an edge:
// `points` are the grid nodes inside, `cells` the cells whose eight nodes are all inside (node
// indices), `step` the spacing.
struct Grid {
  std::vector<Vec3> points;
  std::vector<std::array<int, 8>> cells;
  double step = 0.0;
};

Grid interior_grid(const Mesh& mesh, const detail::VerticalRays& rays, int res) {
  Grid g;
  if (res <= 0) return g;
  const Box box = bounding_box(mesh);
  const Vec3 size = box.size();
  g.step = size.maxCoeff() / res;
  if (!(g.step > 0.0)) return g;
  int n[3];
  Vec3 lo;
  for (int a = 0; a < 3; ++a) {
    n[a] = std::max(1, static_cast<int>(std::ceil(size[a] / g.step))) + 1;
    lo[a] = box.min[a] + 0.5 * (size[a] - (n[a] - 1) * g.step);
  }
  lo += g.step * Vec3(0.01234567, -0.00765432, 0.00345678);
  std::vector<int> index(static_cast<std::size_t>(n[0]) * n[1] * n[2], -1);
  auto at = [&](int i, int j, int k) {
    return (static_cast<std::size_t>(k) * n[1] + j) * n[0] + i;
  };
  std::vector<double> zs(n[2]);
  for (int k = 0; k < n[2]; ++k) zs[k] = lo.z() + k * g.step;
  for (int j = 0; j < n[1]; ++j)
    for (int i = 0; i < n[0]; ++i) {
      const double x = lo.x() + i * g.step, y = lo.y() + j * g.step;
      const std::vector<int> w = rays.column(x, y, zs);
      for (int k = 0; k < n[2]; ++k)
        if (w[k] >= 1) {
          index[at(i, j, k)] = static_cast<int>(g.points.size());
          g.points.emplace_back(x, y, zs[k]);
        }
    }
  for (int k = 0; k + 1 < n[2]; ++k)
    for (int j = 0; j + 1 < n[1]; ++j)
      for (int i = 0; i + 1 < n[0]; ++i) {
        std::array<int, 8> c;
        bool all = true;
        for (int q = 0; q < 8 && all; ++q) {
          c[q] = index[at(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1))];
          all = c[q] >= 0;
        }
        if (all) g.cells.push_back(c);
      }
  return g;
}

// Each inner cell not yet inside one hull goes whole (its eight nodes) to the hull that must
// grow least to take it in, so the hulls cover every inner cell, and the layer between the inner
// cells and the surface is spanned by the hull of a cluster and the cells behind it.
void assign_cells(HullSet& set, const Grid& grid, double tol) {
  std::vector<char> touched(set.hulls.size(), 0);
  std::vector<Vec3> corners(8);
  for (const auto& cell : grid.cells) {
    for (int q = 0; q < 8; ++q) corners[q] = grid.points[cell[q]];
    bool inside = false;
    for (std::size_t c = 0; c < set.hulls.size() && !inside; ++c) {
      inside = true;
      for (const Vec3& p : corners) inside = inside && set.contains(c, p, tol);
    }
    if (inside) continue;
    const std::size_t owner = set.nearest(corners);
    set.points[owner].insert(set.points[owner].end(), corners.begin(), corners.end());
    touched[owner] = 1;
  }
  for (std::size_t c = 0; c < set.hulls.size(); ++c)
    if (touched[c]) set.rebuild(c);
}

void cover_interior(HullSet& set, const std::vector<Vec3>& samples, double step, double tol,
                    std::size_t& uncovered_count) {
  std::vector<Vec3> open;
  for (const Vec3& p : samples)
    if (!set.covered(p, tol)) open.push_back(p);
  uncovered_count = open.size();
  for (int ring = 1; !open.empty(); ++ring) {
    const double limit = ring >= 64 ? std::numeric_limits<double>::infinity() : ring * step;
    std::vector<char> touched(set.hulls.size(), 0);
    std::vector<Vec3> keep;
    for (const Vec3& p : open) {
      const std::size_t c = set.nearest({p});
      if (detail::plane_excess(set.planes[c], p) <= limit) {
        set.points[c].push_back(p);
        touched[c] = 1;
      } else {
        keep.push_back(p);
      }
    }
    for (std::size_t c = 0; c < set.hulls.size(); ++c)
      if (touched[c]) set.rebuild(c);
    open.clear();
    for (const Vec3& p : keep)
      if (!set.covered(p, tol)) open.push_back(p);
  }
}

// Adds the triangles of `mesh` not inside one hull to their nearest hull; returns how many.
std::size_t cover_triangles(HullSet& set, const Mesh& mesh, double tol) {
  std::size_t repairs = 0;
  std::vector<char> touched(set.hulls.size(), 0);
  for (const Triangle& t : mesh.triangles) {
    const std::vector<Vec3> corners = {mesh.vertices[t[0]], mesh.vertices[t[1]],
                                       mesh.vertices[t[2]]};
    bool inside = false;
    for (std::size_t c = 0; c < set.hulls.size() && !inside; ++c)
      inside = set.contains(c, corners[0], tol) && set.contains(c, corners[1], tol) &&
               set.contains(c, corners[2], tol);
    if (inside) continue;
    const std::size_t c = set.nearest(corners);
    set.points[c].insert(set.points[c].end(), corners.begin(), corners.end());
    touched[c] = 1;
    ++repairs;
  }
  for (std::size_t c = 0; c < set.hulls.size(); ++c)
    if (touched[c]) set.rebuild(c);
  return repairs;
}

std::vector<Vec3> hull_samples(const Mesh& hull) {
  std::vector<Vec3> out = hull.vertices;
  for (const Triangle& t : hull.triangles) {
    const Vec3& a = hull.vertices[t[0]];
    const Vec3& b = hull.vertices[t[1]];
    const Vec3& c = hull.vertices[t[2]];
    out.push_back((a + b + c) / 3.0);
    out.push_back(0.5 * (a + b));
  }
  return out;
}

}  // namespace

double hull_bulge(const std::vector<ConvexHull>& hulls, const Mesh& closed) {
  const detail::VerticalRays rays(closed);
  std::vector<Vec3> samples;
  for (const ConvexHull& h : hulls) {
    const std::vector<Vec3> s = hull_samples(h.mesh);
    samples.insert(samples.end(), s.begin(), s.end());
  }
  return detail::max_distance_outside(closed, rays, samples);
}

DecomposeResult decompose(const Mesh& input, const DecomposeOptions& options,
                          const Mesh& original) {
  const auto start = std::chrono::steady_clock::now();
  validate(input, "input mesh");
  if (!original.triangles.empty()) validate(original, "original mesh");
  const Topology topology = analyse_topology(input);
  if (topology.boundary_edges || topology.nonmanifold_edges || topology.misoriented_edges)
    throw Error("", "decompose: the input mesh is not closed and consistently oriented (" +
                        std::to_string(topology.boundary_edges) + " boundary, " +
                        std::to_string(topology.nonmanifold_edges) + " non-manifold, " +
                        std::to_string(topology.misoriented_edges) + " misoriented edges)");
  const Mesh& target = original.triangles.empty() ? input : original;
  const double D = std::max(diagonal(input), diagonal(target));
  const double tol = 1e-12 * D;

  detail::SegmentOptions so;
  so.max_clusters = std::max<std::size_t>(1, options.max_hulls);
  so.concavity = options.concavity > 0.0 ? options.concavity : 0.02 * D;
  so.aspect_weight = options.aspect_weight;
  so.max_hull_vertices = options.max_hull_vertices;
  so.virtual_distance = so.concavity;
  const std::vector<std::vector<int>> clusters = detail::segment(input, so);

  HullSet set;
  const std::size_t n = clusters.size();
  set.points.resize(n);
  set.hulls.resize(n);
  set.planes.resize(n);
  set.boxes.resize(n);
  set.thickness = 1e-6 * D;
  std::vector<int> seen(input.vertices.size(), -1);
  for (std::size_t c = 0; c < n; ++c) {
    for (int t : clusters[c])
      for (int v : input.triangles[t])
        if (seen[v] != static_cast<int>(c)) {
          seen[v] = static_cast<int>(c);
          set.points[c].push_back(input.vertices[v]);
        }
    set.rebuild(c);
  }

  DecomposeResult result;
  result.clusters = n;
  const detail::VerticalRays rays(input);
  const Grid grid = interior_grid(input, rays, options.interior_resolution);
  const std::vector<Vec3>& samples = grid.points;
  result.interior_samples = samples.size();
  assign_cells(set, grid, tol);
  const double step = options.interior_resolution > 0
                          ? bounding_box(input).size().maxCoeff() / options.interior_resolution
                          : D;
  cover_interior(set, samples, step, tol, result.interior_uncovered);

  if (&target != &input) result.original_repairs = cover_triangles(set, target, tol);

  // Reduce, then verify everything against the final hulls; repair and redo what fails.
  std::vector<char> dirty(n, 1);
  for (int pass = 0; pass < 4; ++pass) {
    for (std::size_t c = 0; c < n; ++c) {
      if (!dirty[c]) continue;
      Polytope full = detail::solid_hull(set.points[c], set.thickness);
      Polytope reduced = detail::reduce_vertices(full, options.max_hull_vertices);
      detail::grow_to_contain(reduced, set.points[c], tol);
      set.rebuild(c, &reduced);
      dirty[c] = 0;
    }
    const std::size_t before = std::count(dirty.begin(), dirty.end(), 1);
    auto repair = [&](const std::vector<Vec3>& ps) {
      const std::size_t c = set.nearest(ps);
      set.points[c].insert(set.points[c].end(), ps.begin(), ps.end());
      dirty[c] = 1;
    };
    for (const Mesh* m : {&input, &target})
      for (const Triangle& t : m->triangles) {
        const std::vector<Vec3> ps = {m->vertices[t[0]], m->vertices[t[1]], m->vertices[t[2]]};
        bool ok = false;
        for (std::size_t c = 0; c < n && !ok; ++c)
          ok = set.contains(c, ps[0], 2 * tol) && set.contains(c, ps[1], 2 * tol) &&
               set.contains(c, ps[2], 2 * tol);
        if (!ok) repair(ps);
      }
    for (const Vec3& p : samples)
      if (!set.covered(p, 2 * tol)) repair({p});
    if (std::count(dirty.begin(), dirty.end(), 1) == static_cast<long>(before)) break;
  }

  double volume = 0.0;
  for (std::size_t c = 0; c < n; ++c) {
    ConvexHull h;
    h.mesh.vertices = set.hulls[c].vertices;
    h.mesh.triangles = set.hulls[c].faces;
    volume += signed_volume(h.mesh);
    result.hulls.push_back(std::move(h));
  }
  const double input_volume = std::abs(signed_volume(input));
  result.volume_ratio = input_volume > 0.0 ? volume / input_volume : 0.0;
  std::vector<Vec3> bulge_samples;
  for (const ConvexHull& h : result.hulls) {
    const std::vector<Vec3> s = hull_samples(h.mesh);
    bulge_samples.insert(bulge_samples.end(), s.begin(), s.end());
  }
  result.max_bulge = detail::max_distance_outside(input, rays, bulge_samples);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace safehull
