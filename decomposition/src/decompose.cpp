// The decomposition pipeline: segment, cover, hull, reduce, verify.
//
// Containment argument.
//  1. Surface: each input triangle belongs to one cluster, whose point set holds its three
//     vertices; the cluster's hull contains them, hence the triangle (convexity). Reduction only
//     grows a hull, and grow_to_contain then scales it about an interior point until every point
//     of its set is inside to within 1e-12 of the diagonal, measured on the final coordinates.
//     A cluster's set may also hold a point inside the solid behind it (inner_apex): a larger
//     set only grows the hull, and the hull then reaches into the solid, which costs no bulge.
//  2. Original triangles (when `original` differs from `input`, e.g. the mesh inside its bounding
//     mesh): a triangle whose three vertices are not in one hull has them added to the point set
//     of the hull they are nearest to, so it lies in that hull by the same argument (before the
//     reduction, or after it, against the reduced hulls: see decompose).
//  3. Interior: the hulls of surface clusters of a closed surface need not cover the solid (a
//     sphere cut into caps leaves its centre uncovered). uncovered_pieces (cover.cpp) finds the
//     exact uncovered part of the reduced hulls' union as convex pieces, and each piece's
//     vertices join one hull (the one that must grow least, or of the few that must grow least
//     the one whose new faces leave the solid least: see cover_clusters), which then contains
//     the piece by convexity. That hull is rebuilt from its previous vertices and the pieces, so
//     repairs only ever add coverage.
//  4. Finally every input and original triangle, and the interior, are verified against the
//     final hulls; a failure is repaired as in 2 and 3 and verified again, and a result that
//     cannot be verified is an error, never an output.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include "decompose_internal.hpp"
#include "safehull/decompose.hpp"
#include "safehull/distance.hpp"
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
  // How far hull c must grow to take in all of `ps` (its largest plane excess over them), or
  // some value >= `cap` once it reaches that.
  double excess(std::size_t c, const std::vector<Vec3>& ps, double cap) const {
    double e = 0.0;
    for (const Vec3& p : ps)
      for (const Plane& pl : planes[c]) {
        e = std::max(e, pl.n.dot(p) - pl.d);
        if (e >= cap) return e;
      }
    return e;
  }
  // The hull that must grow least to take in all of `ps` (ties to the lower index).
  std::size_t nearest(const std::vector<Vec3>& ps) const {
    std::size_t best = 0;
    double best_excess = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < hulls.size(); ++c) {
      const double e = excess(c, ps, best_excess);
      if (e < best_excess) best_excess = e, best = c;
    }
    return best;
  }
};

// Lexicographic order of point sets (sizes first), for ReducedHulls' map.
struct PointsLess {
  bool operator()(const std::vector<Vec3>& a, const std::vector<Vec3>& b) const {
    if (a.size() != b.size()) return a.size() < b.size();
    for (std::size_t i = 0; i < a.size(); ++i)
      for (int k = 0; k < 3; ++k)
        if (a[i][k] != b[i][k]) return a[i][k] < b[i][k];
    return false;
  }
};

// A void search of uncovered_pieces over the whole grid: the pieces, and the cells that held them.
struct VoidSearch {
  std::vector<std::vector<Vec3>> pieces;
  std::vector<char> cells;
};

// What the trials of one decompose call (the void rule of cover_clusters, the near
// segmentation, rebalancing, spending) share, as they share most clusters.
// `hulls`: the reduced hull of each point set made. The reduction of a cluster's points to the
// vertex cap is most of what making their hulls costs: a trial then only reduces the clusters it
// changed. A reused hull contains its points as a fresh one would; it may differ from one reduced
// now, as the reduction also depends on the worst bulge reached so far (reduce_vertices), but
// the trials run in a fixed order, so the output is still deterministic.
// The rest is what hulls_of_clusters computes the same way from the same input whatever trial
// asks (so the output does not change): the input's distance and ray structures, each
// cluster's inner apex, and the first void search of each set of hulls, which the two void
// rules of cover_clusters both make on the same hulls (keyed by their exact coordinates and
// faces, see hull_set_key).
// `repair_first`: whether the triangles of the original not in one cluster's hull join their
// nearest cluster before the reduction (else after it, against the reduced hulls); see
// decompose. The trials of one call share it with the hulls.
struct ReducedHulls {
  std::map<std::vector<Vec3>, Polytope, PointsLess> hulls;
  std::map<std::vector<int>, std::optional<Vec3>> apexes;
  std::map<std::vector<double>, VoidSearch> voids;
  std::optional<detail::OutsideBound> outside;
  std::optional<detail::VerticalRays> rays;
  bool repair_first = true;
  // refine_clusters of each set of clusters (with its threshold): the refinement depends on the
  // bounding mesh alone, and the late repairs (see decompose) refine the same clusters again.
  using Clusters = std::vector<std::vector<int>>;
  // The second refinement is made the first time a trial needs it (most never do: the first
  // one meets the goal), from what refine_clusters left in `pending`.
  struct Refined {
    Clusters clusters, deeper;  // refine_clusters' result and its second refinement
    double floor = 0.0, deep_floor = 0.0;
    std::shared_ptr<detail::RefineCache> pending;
  };
  std::map<std::pair<Clusters, double>, Refined> refined;
  std::optional<Clusters> spent;  // the segmentation of spend_hulls, made once for the same reason
};

// The exact vertices and faces of `hulls`, flattened (sizes first), as a key of a void search.
static std::vector<double> hull_set_key(const std::vector<Polytope>& hulls) {
  std::vector<double> key;
  for (const Polytope& h : hulls) {
    key.push_back(static_cast<double>(h.vertices.size()));
    key.push_back(static_cast<double>(h.faces.size()));
    for (const Vec3& v : h.vertices) key.insert(key.end(), v.data(), v.data() + 3);
    for (const Triangle& t : h.faces)
      for (int k : t) key.push_back(k);
  }
  return key;
}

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

// Probes of triangle (a, b, c) on a barycentric grid of `m` steps a side, its corners left out.
// The faces a hull grows by can be long and thin across a recess: their centroid and edge
// midpoints alone miss where they dive outside the solid (the Robotiq 2F-85 base).
template <typename F>
static bool probe_face(const Vec3& a, const Vec3& b, const Vec3& c, int m, F&& visit) {
  for (int i = 0; i <= m; ++i)
    for (int j = 0; i + j <= m; ++j) {
      const int k = m - i - j;
      if (i == m || j == m || k == m) continue;
      if (!visit(Vec3((i * a + j * b + k * c) / static_cast<double>(m)))) return false;
    }
  return true;
}

constexpr int kProbeSteps = 4;  // probe_face grid of the faces a hull grows by

// How far the faces added by taking `piece` into the hull of `vertices` leave the solid, probed
// on a grid (some value above `floor` as soon as one probe exceeds it); `grown` receives the
// vertices of the grown hull.
static double growth_bulge(const std::vector<Vec3>& vertices, const std::vector<Vec3>& piece,
                           const detail::OutsideBound& outside, double floor,
                           std::vector<Vec3>& grown) {
  std::vector<Vec3> pts = vertices;
  const int base = static_cast<int>(pts.size());
  pts.insert(pts.end(), piece.begin(), piece.end());
  const detail::Hull3 h = detail::convex_hull(pts, detail::hull_epsilon(pts));
  grown.clear();
  if (h.dimension < 3) return std::numeric_limits<double>::infinity();
  for (int i : h.vertices) grown.push_back(pts[i]);
  double worst = 0.0;
  for (const Triangle& t : h.faces) {
    if (t[0] < base && t[1] < base && t[2] < base) continue;  // a face of the hull as it was
    const bool below = probe_face(pts[t[0]], pts[t[1]], pts[t[2]], kProbeSteps, [&](const Vec3& p) {
      worst = std::max(worst, outside(p, worst));
      return worst <= floor;
    });
    if (!below) return worst;
  }
  return worst;
}

constexpr std::size_t kVoidCandidates = 3;  // hulls of least excess a void piece may join

// Which hull takes the void piece `piece`: of the `candidates` that must grow least to take it
// (by plane excess), the one whose grown faces leave the solid least (ties to less excess).
// `grown[c]` holds the vertices of hull c with the pieces it took so far (empty: set.hulls[c] as it
// is), and receives the winner's grown hull. The least excess alone can grow a hull across a
// recess: a small step beyond a face, whose new faces from the far rim bridge the recess.
static std::size_t void_recipient(const HullSet& set, const std::vector<Vec3>& piece,
                                  const detail::OutsideBound& outside, std::size_t candidates,
                                  std::vector<std::vector<Vec3>>& grown) {
  // The candidates, kept sorted by (excess, index); a hull that cannot beat the last stops early.
  std::vector<std::pair<double, std::size_t>> keyed;
  for (std::size_t c = 0; c < set.hulls.size(); ++c) {
    const bool full = keyed.size() == candidates;
    const double cap = full ? keyed.back().first : std::numeric_limits<double>::infinity();
    const double e = set.excess(c, piece, cap);
    if (full && e >= cap) continue;
    if (full) keyed.pop_back();
    keyed.emplace(std::upper_bound(keyed.begin(), keyed.end(), std::make_pair(e, c)), e, c);
  }
  const std::size_t k = keyed.size();
  std::size_t best = keyed[0].second;
  double best_bulge = std::numeric_limits<double>::infinity();
  std::vector<Vec3> candidate, winner;
  for (std::size_t i = 0; i < k; ++i) {
    const std::size_t c = keyed[i].second;
    const std::vector<Vec3>& now = grown[c].empty() ? set.hulls[c].vertices : grown[c];
    const double b = growth_bulge(now, piece, outside, best_bulge, candidate);
    if (b < best_bulge) best_bulge = b, best = c, winner.swap(candidate);
  }
  if (!winner.empty()) grown[best] = std::move(winner);
  return best;
}

}  // namespace

namespace detail {

// Probes of the faces of the hull of `points` (only those through point `q` when q >= 0):
// centroids and edge midpoints; the largest outside distance, or some value above `floor` as
// soon as one exceeds it.
static double apex_bulge(const std::vector<Vec3>& points, int q, const OutsideBound& outside,
                         double floor) {
  const Hull3 hull = convex_hull(points, hull_epsilon(points));
  if (hull.dimension < 3) return std::numeric_limits<double>::infinity();
  double worst = floor;
  for (const Triangle& t : hull.faces) {
    if (q >= 0 && t[0] != q && t[1] != q && t[2] != q) continue;
    const Vec3 &a = points[t[0]], &b = points[t[1]], &c = points[t[2]];
    if (q >= 0) {
      // The faces through the apex span the cluster's rim to a point deep inside: probed on a
      // grid, as a hull grown over a void is (sparse probes let a 1% cluster take a 2.1% apex).
      if (!probe_face(a, b, c, kProbeSteps, [&](const Vec3& p) {
            worst = std::max(worst, outside(p, worst));
            return worst <= floor;
          }))
        return worst;
      continue;
    }
    for (const Vec3& p :
         {Vec3((a + b + c) / 3.0), Vec3(0.5 * (a + b)), Vec3(0.5 * (b + c)), Vec3(0.5 * (c + a))}) {
      worst = std::max(worst, outside(p, worst));
      if (q >= 0 && worst > floor) return worst;
    }
  }
  return worst;
}

bool inner_apex(const Mesh& mesh, const std::vector<int>& triangles, const OutsideBound& outside,
                Vec3& apex) {
  Vec3 normal = Vec3::Zero(), centre = Vec3::Zero();
  double area = 0.0;
  std::vector<Vec3> corners;
  Box box;
  box.min = box.max = mesh.vertices[mesh.triangles[triangles[0]][0]];
  for (int t : triangles) {
    const Vec3 &a = mesh.vertices[mesh.triangles[t][0]], &b = mesh.vertices[mesh.triangles[t][1]],
               &c = mesh.vertices[mesh.triangles[t][2]];
    const Vec3 n = (b - a).cross(c - a);
    normal += n;
    area += n.norm();
    centre += n.norm() * (a + b + c) / 3.0;
    for (const Vec3* v : {&a, &b, &c}) {
      corners.push_back(*v);
      box.min = box.min.cwiseMin(*v), box.max = box.max.cwiseMax(*v);
    }
  }
  // A cluster that turns around (nearly closed) has no side to be behind.
  if (!(area > 0.0) || normal.norm() < 0.25 * area) return false;
  normal.normalize();
  centre /= area;
  const double L = box.diagonal();
  // Depths along the inward normal up to where the line leaves the solid; of those up to
  // half way through, the deepest whose faces stay in.
  std::vector<double> depths;
  for (double s = 0.125 * L; s <= 4.0 * L; s *= 1.4) {
    if (outside(centre - s * normal) > 0.0) break;
    depths.push_back(s);
  }
  if (depths.empty()) return false;
  const double through = depths.back();
  const Hull3 hull = convex_hull(corners, hull_epsilon(corners));
  if (hull.dimension < 3) return false;
  std::vector<Vec3> points;
  for (int i : hull.vertices) points.push_back(corners[i]);
  // How far the cluster's own hull leaves the solid, probed the same way (the apex's faces
  // then may do as much).
  const double own = std::max(apex_bulge(points, -1, outside, 0.0), 1e-4 * L);
  const int q = static_cast<int>(points.size());
  points.emplace_back();
  for (auto it = depths.rbegin(); it != depths.rend(); ++it) {
    if (*it > 0.5 * through + 1e-12 * L) continue;
    points.back() = centre - *it * normal;
    if (apex_bulge(points, q, outside, own) <= own) {
      apex = points.back();
      return true;
    }
  }
  return false;
}

}  // namespace detail

double hull_bulge(const std::vector<ConvexHull>& hulls, const Mesh& closed) {
  const detail::VerticalRays rays(closed);
  std::vector<Vec3> samples;
  for (const ConvexHull& h : hulls) {
    const std::vector<Vec3> s = hull_samples(h.mesh);
    samples.insert(samples.end(), s.begin(), s.end());
  }
  return detail::max_distance_outside(closed, rays, samples);
}

// A certified bound of how far the hulls leave `closed`, refined until it is within 5% of
// itself or within `absolute` (mesh units): a caller that only compares the bound with a
// threshold need not refine a small one to 5% of itself, which is slow.
static DistanceBounds bulge_bounds(const std::vector<ConvexHull>& hulls, const Mesh& closed,
                                   double absolute) {
  const detail::VerticalRays rays(closed);
  Mesh surfaces;
  for (const ConvexHull& h : hulls) append_mesh(surfaces, h.mesh);
  const auto inside = [&](const Vec3& p) { return rays.winding(p) >= 1; };
  return one_sided_distance(surfaces, closed, 0.05, inside, absolute);
}

// Whether the certified bulge of `hulls` beyond `closed` is below `bound`. Proving a small
// bulge small is quick, refining it to 5% of itself is not (every hull face on the surface is
// cut into pieces that fine): a coarse bound decides unless `bound` lies between its bounds.
static bool bulge_below(const std::vector<ConvexHull>& hulls, const Mesh& closed, double bound) {
  DistanceBounds b = bulge_bounds(hulls, closed, 0.5 * bound);
  if (b.upper >= bound && b.lower < bound) b = bulge_bounds(hulls, closed, 0.05 * bound);
  return b.upper < bound;
}

double certified_bulge(const std::vector<ConvexHull>& hulls, const Mesh& closed) {
  return bulge_bounds(hulls, closed, 0.0).upper;
}

// The concavity threshold, relative to the requested one, of the segmentation that spends the
// remaining hulls (see decompose): small enough that only merges of nearly flat unions go on
// below the cap. Measured on the ATHLETE knee (16/16) and the Robotiq base (64/64).
constexpr double kSpendConcavity = 0.05;

// The vertices of the triangles `cluster` of `mesh`, each once, in order of first use.
static std::vector<Vec3> cluster_points(const Mesh& mesh, const std::vector<int>& cluster) {
  std::vector<char> seen(mesh.vertices.size(), 0);
  std::vector<Vec3> out;
  for (int t : cluster)
    for (int v : mesh.triangles[t])
      if (!seen[v]) seen[v] = 1, out.push_back(mesh.vertices[v]);
  return out;
}

// Hulls of the clusters of `input`, reduced to the vertex cap, repaired until they contain
// every triangle of `input` and `target` and cover the solid, then verified (see the top).
// `candidates` > 0: void pieces go to the hull void_recipient chooses of that many, else to the
// nearest.
static DecomposeResult hulls_of_clusters(const Mesh& input, const Mesh& target,
                                         const DecomposeOptions& options,
                                         const std::vector<std::vector<int>>& clusters, double D,
                                         std::size_t candidates, ReducedHulls& reduced_hulls) {
  const double tol = 1e-12 * D;
  if (!reduced_hulls.outside) reduced_hulls.outside.emplace(input);
  if (!reduced_hulls.rays) reduced_hulls.rays.emplace(input);
  const detail::OutsideBound& outside = *reduced_hulls.outside;
  HullSet set;
  const std::size_t n = clusters.size();
  set.points.resize(n);
  set.hulls.resize(n);
  set.planes.resize(n);
  set.boxes.resize(n);
  set.thickness = 1e-6 * D;
  for (std::size_t c = 0; c < n; ++c) {
    set.points[c] = cluster_points(input, clusters[c]);
    auto apex = reduced_hulls.apexes.find(clusters[c]);
    if (apex == reduced_hulls.apexes.end()) {
      Vec3 p;
      std::optional<Vec3> found;
      if (detail::inner_apex(input, clusters[c], outside, p)) found = p;
      apex = reduced_hulls.apexes.emplace(clusters[c], found).first;
    }
    if (apex->second) set.points[c].push_back(*apex->second);
    set.rebuild(c);
  }

  DecomposeResult result;
  result.clusters = n;
  const detail::VerticalRays& rays = *reduced_hulls.rays;
  const double sliver = 1e-9 * D;
  // Interior voids go, piece by piece, to the hull that must grow least to take them. The new
  // hull is that of the old one and the pieces, so hulls only grow: what they cover stays
  // covered, and one repair pass fills every void found.
  // A later search then only needs the grid cells that held voids, as long as every hull
  // rebuilt since was rebuilt from a point set holding its previous vertices (so it contains
  // the previous hull); any other rebuild may uncover something anywhere: a full search.
  std::vector<char> holds(n, 0);  // points[c] holds the vertices of hulls[c]
  std::vector<char> void_cells;   // cells that held voids at the last search
  bool grown_only = false;        // every hull rebuilt since that search contains its old self
  auto cover_voids = [&](std::vector<char>& touched) {
    if (options.interior_resolution <= 0) return std::size_t{0};
    std::vector<std::vector<Vec3>> voids;
    if (grown_only) {
      voids = detail::uncovered_pieces(set.hulls, set.planes, set.boxes, input, rays,
                                       options.interior_resolution, tol, sliver, &void_cells);
    } else {
      std::vector<double> key = hull_set_key(set.hulls);
      auto known = reduced_hulls.voids.find(key);
      if (known == reduced_hulls.voids.end()) {
        VoidSearch search;
        search.pieces =
            detail::uncovered_pieces(set.hulls, set.planes, set.boxes, input, rays,
                                     options.interior_resolution, tol, sliver, &search.cells);
        known = reduced_hulls.voids.emplace(std::move(key), std::move(search)).first;
      }
      voids = known->second.pieces;
      void_cells = known->second.cells;
    }
    grown_only = true;
    std::vector<char> kept(n, 0);
    std::vector<std::vector<Vec3>> grown(n);
    for (const std::vector<Vec3>& piece : voids) {
      const std::size_t c =
          candidates ? void_recipient(set, piece, outside, candidates, grown) : set.nearest(piece);
      if (!kept[c]) {
        // The hull stands for its point set from now on: it contains them all, and it keeps
        // the new hull small, so the reduction that follows is quick and stays local.
        set.points[c] = set.hulls[c].vertices;
        kept[c] = 1;
        holds[c] = 1;
      }
      set.points[c].insert(set.points[c].end(), piece.begin(), piece.end());
      touched[c] = 1;
    }
    return voids.size();
  };

  if (&target != &input && reduced_hulls.repair_first)
    result.original_repairs = cover_triangles(set, target, tol);

  // Reduce, then verify everything against the final hulls; repair and redo what fails. Every
  // hull ends up containing its point set, so a repair is never undone by a later pass.
  std::vector<char> dirty(n, 1);
  double worst = 0.0;  // the largest probed bulge of a reduced hull so far (see reduce_vertices)
  bool verified = false;
  for (int pass = 0; pass < 8 && !verified; ++pass) {
    for (std::size_t c = 0; c < n; ++c) {
      if (!dirty[c]) continue;
      if (!holds[c]) grown_only = false;
      holds[c] = 0;
      auto known = reduced_hulls.hulls.find(set.points[c]);
      if (known == reduced_hulls.hulls.end()) {
        Polytope full = detail::solid_hull(set.points[c], set.thickness);
        Polytope reduced =
            detail::reduce_vertices(full, options.max_hull_vertices, &outside, &worst);
        // Qhull re-hulls the reduced vertices: the quickhull inside the reduction may leave a
        // triangle that does not support the rest when vertices are nearly coplanar. The hull
        // of the vertices contains the polytope, so containment only gains.
        Polytope convex;
        if (detail::qhull_polytope(reduced.vertices, convex)) reduced = std::move(convex);
        detail::grow_to_contain(reduced, set.points[c], tol);
        known = reduced_hulls.hulls.emplace(set.points[c], std::move(reduced)).first;
      }
      set.rebuild(c, &known->second);
      dirty[c] = 0;
    }
    auto repair = [&](const std::vector<Vec3>& ps) {
      const std::size_t c = set.nearest(ps);
      set.points[c].insert(set.points[c].end(), ps.begin(), ps.end());
      dirty[c] = 1;
    };
    for (const Mesh* m : {&input, &target}) {
      if (m == &target && &target == &input) break;
      for (const Triangle& t : m->triangles) {
        const std::vector<Vec3> ps = {m->vertices[t[0]], m->vertices[t[1]], m->vertices[t[2]]};
        bool ok = false;
        for (std::size_t c = 0; c < n && !ok; ++c)
          ok = set.contains(c, ps[0], 2 * tol) && set.contains(c, ps[1], 2 * tol) &&
               set.contains(c, ps[2], 2 * tol);
        if (ok) continue;
        repair(ps);
        if (pass == 0 && m != &input && !reduced_hulls.repair_first) ++result.original_repairs;
      }
    }
    // The void search needs the surface inside the hulls; a pass that had to repair triangles
    // checks the interior on the next one. Voids are looked for among the reduced hulls, which
    // are larger than the clusters' hulls and have few faces: fewer voids, found faster.
    if (std::count(dirty.begin(), dirty.end(), 1) == 0) {
      const std::size_t found = cover_voids(dirty);
      if (result.interior_uncovered == 0) result.interior_uncovered = found;
    }
    verified = std::count(dirty.begin(), dirty.end(), 1) == 0;
  }
  if (!verified)
    throw Error("", "decompose: the hulls could not be made to cover the input (8 repair passes)");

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
  result.max_bulge = hull_bulge(result.hulls, input);
  return result;
}

// Hulls of the clusters as hulls_of_clusters makes them, with void pieces given to the nearest
// hull; when there were voids and the result bulges more than `goal`, made again with the pieces
// given by growth (void_recipient), and the smaller certified bulge kept. Neither rule is better
// everywhere: the nearest hull can grow across a recess (the Robotiq 2F-85 base: 3.0% against
// 1.2%), while the probes of the growth do not see what the reduction to the vertex cap makes
// of a hull that took more pieces (the bunny at 16/16: 3.0% against 2.87%).
static DecomposeResult cover_clusters(const Mesh& input, const Mesh& target,
                                      const DecomposeOptions& options,
                                      const std::vector<std::vector<int>>& clusters, double D,
                                      double goal, ReducedHulls& reduced_hulls,
                                      double rescue = 0.0) {
  DecomposeResult nearest =
      hulls_of_clusters(input, target, options, clusters, D, 0, reduced_hulls);
  if (nearest.interior_uncovered == 0 || bulge_below(nearest.hulls, input, goal)) return nearest;
  DecomposeResult result = std::move(nearest);
  double bulge = certified_bulge(result.hulls, input);
  // Of the few hulls that must grow least; then, given `rescue` (a rebalanced segmentation, see
  // cover_segmentation) and when that result is not below it nor `goal`, of all hulls: the
  // pieces a halved cluster leaves between its halves can grow a neighbour of least excess across
  // a pocket where a farther hull takes them flat (the Robotiq 2F-85 visual base through
  // safehull decompose: its rebalanced round covers at 3.34% with three candidates, 2.88% with
  // all). Only to rescue a round that would not be kept: tried on every round, it changed which
  // rounds the bunny kept (2.7715% -> 2.7720% at 16/16).
  std::vector<std::size_t> tries = {kVoidCandidates};
  if (rescue > 0.0 && clusters.size() > kVoidCandidates) tries.push_back(clusters.size());
  for (const std::size_t candidates : tries) {
    if (candidates > kVoidCandidates && (bulge < goal || bulge < rescue)) break;
    // A trial that cannot be verified is dropped: the result is verified already.
    try {
      DecomposeResult grown =
          hulls_of_clusters(input, target, options, clusters, D, candidates, reduced_hulls);
      if (bulge_below(grown.hulls, input, bulge)) {
        result = std::move(grown);
        if (candidates < clusters.size()) bulge = certified_bulge(result.hulls, input);
      }
    } catch (const Error&) {
    }
  }
  return result;
}

// The least gain, in thresholds, of the certified bulge (against the solid decomposed, the
// bounding mesh) for which the hulls of refined clusters replace those of the segmentation's: a
// smaller one need not hold against the part inside it. Measured on the demo's base: 4.1765% ->
// 4.1737% against its bounding mesh was 4.20% -> 4.26% against the part; the gripper palm gains
// 0.59% (4.47% -> 3.89%).
constexpr double kRefinedGain = 0.05;

// Hulls of the clusters as cover_clusters makes them, and of the clusters refined at their worst
// boundary (refine_clusters) when that moved anything: those of the refined clusters are kept
// when their certified bulge is smaller by kRefinedGain thresholds (both verified); then, where
// the result still misses `goal`, those of the second refinement that refine_clusters gives, the
// same way. The refinement lowers the largest bulge of the clusters' own hulls, which the
// reduction to the vertex cap and the void pieces need not follow.
static DecomposeResult cover_refined(const Mesh& input, const Mesh& target,
                                     const DecomposeOptions& options,
                                     const std::vector<std::vector<int>>& clusters, double D,
                                     double goal, ReducedHulls& reduced_hulls,
                                     std::vector<std::vector<int>>* used = nullptr) {
  DecomposeResult result = cover_clusters(input, target, options, clusters, D, goal, reduced_hulls);
  if (used) *used = clusters;
  auto known = reduced_hulls.refined.find({clusters, goal});
  if (known == reduced_hulls.refined.end()) {
    ReducedHulls::Refined r;
    r.clusters = detail::refine_clusters(input, clusters, goal, &r.floor, &r.pending);
    known = reduced_hulls.refined.emplace(std::make_pair(clusters, goal), std::move(r)).first;
  }
  ReducedHulls::Refined& entry = known->second;
  std::vector<std::vector<int>> refined = entry.clusters;
  const double floor = entry.floor;
  if (refined == clusters) return result;
  // Hulls that contain the refined clusters bulge at least as far as their grid maximum: when
  // that is no less than the result's certified bulge, they cannot do better.
  // A trial that cannot be verified is dropped: the first result is verified already.
  auto trial = [&](std::vector<std::vector<int>>& candidate, double lowest) {
    const double bulge = certified_bulge(result.hulls, input);
    if (lowest >= bulge) return;
    try {
      DecomposeResult other =
          cover_clusters(input, target, options, candidate, D, goal, reduced_hulls);
      if (bulge_below(other.hulls, input, bulge - kRefinedGain * goal)) {
        result = std::move(other);
        if (used) *used = std::move(candidate);
      }
    } catch (const Error&) {
    }
  };
  trial(refined, floor);
  // Where the result still misses the threshold, the refinement that also takes on clusters
  // below its usual gate (the demo's upper arm at 16/16: 3.49% -> 3.15%).
  if (!entry.pending && entry.deeper.empty()) return result;
  if (bulge_below(result.hulls, input, goal)) return result;
  if (entry.pending) {
    entry.deeper = detail::refine_deeper(*entry.pending, &entry.deep_floor);
    entry.pending.reset();
  }
  std::vector<std::vector<int>> deeper = entry.deeper;
  if (!deeper.empty()) trial(deeper, entry.deep_floor);
  return result;
}

// The retry of decompose below the cap: the hulls of a segmentation with the spending
// threshold replace `result` (of certified bulge `bulge`) when their certified bulge is smaller.
static void spend_hulls(const Mesh& input, const Mesh& target, const DecomposeOptions& options,
                        const detail::SegmentOptions& so, double D, double bulge,
                        DecomposeResult& result, ReducedHulls& reduced_hulls) {
  detail::SegmentOptions spend = so;
  spend.concavity = kSpendConcavity * so.concavity;
  // A trial that cannot be verified is dropped: the first result is verified already.
  try {
    if (!reduced_hulls.spent) reduced_hulls.spent = detail::segment(input, spend);
    DecomposeResult spent =
        cover_refined(input, target, options, *reduced_hulls.spent, D, so.concavity, reduced_hulls);
    if (bulge_below(spent.hulls, input, bulge)) result = std::move(spent);
  } catch (const Error&) {
  }
}

// How many of the pairs ranked by their sampled bulge rebalance_clusters prices exactly.
constexpr std::size_t kRebalancePairs = 8;

// The least gain, relative to the worst hull's bulge, a round of rebalance_clusters must be
// able to make to be tried: the bunny's rounds gain 2% and 1%.
constexpr double kRebalanceGain = 0.01;

// How closely, relative to the threshold, rebalance_clusters bounds the bulge of hulls.
constexpr double kRebalanceTolerance = 0.05;

// At most how many rounds of rebalance_clusters decompose runs.
constexpr int kRebalanceRounds = 3;

// The two halves of the triangles `cluster` of `mesh` on either side of the median of their
// centroids along the longest side of the centroids' box: a cut across the cluster's long
// direction, the one that most shortens what its hull must span. Ties are broken by triangle
// index, so the split is deterministic. Both halves ascending.
static std::array<std::vector<int>, 2> halve_cluster(const Mesh& mesh,
                                                     const std::vector<int>& cluster) {
  std::vector<Vec3> centroids;
  centroids.reserve(cluster.size());
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (int t : cluster) {
    const Triangle& tri = mesh.triangles[t];
    const Vec3 c = (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0;
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
    centroids.push_back(c);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  std::vector<std::pair<double, int>> order;
  order.reserve(cluster.size());
  for (std::size_t i = 0; i < cluster.size(); ++i)
    order.emplace_back(centroids[i][axis], cluster[i]);
  std::sort(order.begin(), order.end());
  std::array<std::vector<int>, 2> halves;
  for (std::size_t i = 0; i < order.size(); ++i)
    halves[2 * i < order.size() ? 0 : 1].push_back(order[i].second);
  for (std::vector<int>& h : halves) std::sort(h.begin(), h.end());
  return halves;
}

// Pairs (i < j, ascending) of `clusters` of `mesh` that may merge: those that share a mesh
// edge (neighbours in the dual graph), and those of different connected components whose
// vertex boxes lie within `reach` of each other (the segmentation's virtual dual edges join
// such components). Two clusters apart on one surface leave the solid between them when merged.
static std::vector<std::pair<std::size_t, std::size_t>> mergeable_pairs(
    const Mesh& mesh, const std::vector<std::vector<int>>& clusters, double reach) {
  std::vector<int> label(mesh.triangles.size(), -1);
  for (std::size_t c = 0; c < clusters.size(); ++c)
    for (int t : clusters[c]) label[t] = static_cast<int>(c);
  // Each edge as its sorted vertex pair with the triangle it came from; a sort puts the two
  // triangles of an edge side by side.
  std::vector<std::pair<std::pair<int, int>, int>> edges;
  edges.reserve(3 * mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
      edges.push_back({{std::min(a, b), std::max(a, b)}, static_cast<int>(t)});
    }
  std::sort(edges.begin(), edges.end());
  std::vector<int> parent(mesh.triangles.size());
  for (std::size_t t = 0; t < parent.size(); ++t) parent[t] = static_cast<int>(t);
  const auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t k = 1; k < edges.size(); ++k) {
    if (edges[k].first != edges[k - 1].first) continue;
    const int s = edges[k - 1].second, t = edges[k].second;
    parent[find(s)] = find(t);
    const int a = label[s], b = label[t];
    if (a >= 0 && b >= 0 && a != b) pairs.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::vector<Box> boxes(clusters.size());
  std::vector<std::vector<int>> components(clusters.size());
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    Box& b = boxes[c];
    b.min = b.max = mesh.vertices[mesh.triangles[clusters[c][0]][0]];
    for (int t : clusters[c]) {
      for (int v : mesh.triangles[t])
        b.min = b.min.cwiseMin(mesh.vertices[v]), b.max = b.max.cwiseMax(mesh.vertices[v]);
      components[c].push_back(find(t));
    }
    std::sort(components[c].begin(), components[c].end());
    components[c].erase(std::unique(components[c].begin(), components[c].end()),
                        components[c].end());
  }
  for (std::size_t i = 0; i < clusters.size(); ++i)
    for (std::size_t j = i + 1; j < clusters.size(); ++j) {
      const Vec3 gap = (boxes[i].min - boxes[j].max).cwiseMax(boxes[j].min - boxes[i].max);
      if (gap.cwiseMax(0.0).norm() > reach) continue;
      if (components[i] != components[j]) pairs.emplace_back(i, j);
    }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

// What the rounds of rebalance_clusters share: the input's ray and distance structures, and
// each pair's prices by the two clusters' triangles, for the pairs a round leaves alone keep
// them.
struct Rebalancing {
  using Key = std::pair<std::vector<int>, std::vector<int>>;
  Rebalancing(const Mesh& input, double goal)
      : rays(input), outside(input), absolute(kRebalanceTolerance * goal) {}
  // A certified bound of the bulge of `hulls`, refined to within `absolute`: hulls and unions
  // are compared with each other and with the threshold, and refining the bound of a hull that
  // lies on the surface to 5% of its small bulge takes seconds (the ATHLETE body).
  double bulge(const std::vector<ConvexHull>& hulls, const Mesh& input) const {
    return bulge_bounds(hulls, input, absolute).upper;
  }
  detail::VerticalRays rays;
  detail::OutsideBound outside;
  double absolute;                // mesh units
  std::map<Key, double> sampled;  // sampled bulge of the union's exact hull
  std::map<Key, double> reduced;  // certified bulge of the union's hull reduced to the cap
  // Certified bulge of each hull by its vertices: most hulls of a kept round are those of the
  // round before, and certifying them all again is most of what finding the worst costs.
  std::map<std::vector<Vec3>, double, PointsLess> hulls;
};

// The hull of `points` reduced to `max_vertices` as a ConvexHull (exact when 0).
static ConvexHull union_hull(const std::vector<Vec3>& points, double thickness,
                             std::size_t max_vertices, const detail::OutsideBound& outside) {
  detail::Polytope p = detail::solid_hull(points, thickness);
  if (max_vertices > 0) p = detail::reduce_vertices(p, max_vertices, &outside);
  ConvexHull h;
  h.mesh.vertices = std::move(p.vertices);
  h.mesh.triangles = std::move(p.faces);
  return h;
}

// At the hull cap: `clusters` with the cluster of the worst hull of `result` halved
// (halve_cluster) and the two others whose union, reduced to the vertex cap, bulges least
// merged, so the count stays; empty when no union bulges less than the worst hull. A cluster of
// many triangles can be concave only a little yet lose much to the reduction to the vertex cap
// (the demo's wrist_pitch: a cluster of 867 triangles, exact hull 1.7%, reduced 4.8%), which the
// segmentation, pricing merges by their clusters' exact hulls, does not see.
static std::vector<std::vector<int>> rebalance_clusters(
    const Mesh& input, const std::vector<std::vector<int>>& clusters, const DecomposeResult& result,
    double D, double reach, std::size_t max_hull_vertices, Rebalancing& state) {
  const std::size_t n = clusters.size();
  if (n < 3 || result.hulls.size() != n) return {};
  std::size_t worst = 0;
  double worst_bulge = -1.0;
  for (std::size_t c = 0; c < n; ++c) {
    auto it = state.hulls.find(result.hulls[c].mesh.vertices);
    if (it == state.hulls.end())
      it = state.hulls.emplace(result.hulls[c].mesh.vertices, state.bulge({result.hulls[c]}, input))
               .first;
    if (it->second > worst_bulge) worst_bulge = it->second, worst = c;
  }
  const auto bulge_of = [&](std::size_t c) {
    return state.hulls.at(result.hulls[c].mesh.vertices);
  };
  double second = 0.0;
  for (std::size_t c = 0; c < n; ++c)
    if (c != worst) second = std::max(second, bulge_of(c));
  // A round lowers the bound to no less than the next worst hull's (unless that one is merged):
  // not worth a cover when that is within kRebalanceGain of the worst (the ATHLETE hip and body,
  // whose two worst hulls are mirror images, and the Robotiq base's second round).
  if (clusters[worst].size() < 2 || second > (1.0 - kRebalanceGain) * worst_bulge) return {};
  std::vector<std::vector<Vec3>> points(n);
  for (std::size_t c = 0; c < n; ++c) points[c] = cluster_points(input, clusters[c]);
  const auto both = [&](std::size_t i, std::size_t j) {
    std::vector<Vec3> ps = points[i];
    ps.insert(ps.end(), points[j].begin(), points[j].end());
    return ps;
  };
  // Pairs are priced by the certified bulge of their union's hull reduced to the vertex cap, as
  // the pipeline reduces it: the exact hull of two large clusters has its vertices on the
  // surface, and its sampled bulge says nothing of what the reduction costs (the wrist_pitch:
  // 0.01% sampled, 5.3% after). That pricing is slow, so the pairs that may merge
  // (mergeable_pairs) are first ranked by the sampled bulge of their exact union and only the
  // few best are priced; both prices are kept for later rounds.
  std::vector<std::pair<double, std::pair<std::size_t, std::size_t>>> ranked;
  for (const auto& [i, j] : mergeable_pairs(input, clusters, reach)) {
    if (i == worst || j == worst) continue;
    const Rebalancing::Key key{clusters[i], clusters[j]};
    auto it = state.sampled.find(key);
    if (it == state.sampled.end()) {
      const ConvexHull h = union_hull(both(i, j), 1e-6 * D, 0, state.outside);
      const double b = detail::max_distance_outside(input, state.rays, hull_samples(h.mesh));
      it = state.sampled.emplace(key, b).first;
    }
    ranked.push_back({it->second, {i, j}});
  }
  std::sort(ranked.begin(), ranked.end());
  double best = worst_bulge;
  std::size_t bi = n, bj = n;
  for (std::size_t k = 0; k < std::min<std::size_t>(kRebalancePairs, ranked.size()); ++k) {
    const auto [i, j] = ranked[k].second;
    const Rebalancing::Key key{clusters[i], clusters[j]};
    auto it = state.reduced.find(key);
    if (it == state.reduced.end()) {
      const ConvexHull h = union_hull(both(i, j), 1e-6 * D, max_hull_vertices, state.outside);
      it = state.reduced.emplace(key, state.bulge({h}, input)).first;
    }
    if (it->second < best) best = it->second, bi = i, bj = j;
  }
  if (bi == n) return {};
  // What the round can reach by the same prices, the halves included: the hulls it keeps, the
  // merged pair and the two halves, each reduced to the cap. A round that cannot beat the worst
  // hull is not covered (the bunny's third round: a half bulges 2.9%).
  std::array<std::vector<int>, 2> halves = halve_cluster(input, clusters[worst]);
  double reach_bulge = best;
  for (std::size_t c = 0; c < n; ++c)
    if (c != worst && c != bi && c != bj) reach_bulge = std::max(reach_bulge, bulge_of(c));
  for (const std::vector<int>& h : halves) {
    if (reach_bulge >= worst_bulge) break;
    const ConvexHull hull =
        union_hull(cluster_points(input, h), 1e-6 * D, max_hull_vertices, state.outside);
    reach_bulge = std::max(reach_bulge, state.bulge({hull}, input));
  }
  if (reach_bulge >= worst_bulge) return {};
  std::vector<std::vector<int>> out;
  for (std::size_t c = 0; c < n; ++c)
    if (c != worst && c != bi && c != bj) out.push_back(clusters[c]);
  std::vector<int> merged = clusters[bi];
  merged.insert(merged.end(), clusters[bj].begin(), clusters[bj].end());
  std::sort(merged.begin(), merged.end());
  out.push_back(std::move(merged));
  for (std::vector<int>& h : halves) out.push_back(std::move(h));
  // The order of segment: ascending by first triangle.
  std::sort(out.begin(), out.end());
  return out;
}

// How cover_segmentation's first trial (the segmentation's clusters, refined) compares across
// its calls: `hulls` receives its hulls; with `beat` given, the trials stop after it unless its
// certified bulge is below `beat`.
struct FirstTrial {
  std::vector<ConvexHull> hulls;
  std::optional<double> beat;
};

// The hulls of the segmentation `clusters` (and of its variant `near`) after every trial of
// decompose: refinement, the near segmentation, rebalancing at the cap, spending below it.
static DecomposeResult cover_segmentation(const Mesh& input, const Mesh& target,
                                          const DecomposeOptions& options,
                                          const detail::SegmentOptions& so, double D,
                                          const std::vector<std::vector<int>>& clusters,
                                          const std::vector<std::vector<int>>& near,
                                          ReducedHulls& reduced_hulls, FirstTrial& first,
                                          std::optional<Rebalancing>& rebalancing) {
  std::vector<std::vector<int>> current;
  DecomposeResult result =
      cover_refined(input, target, options, clusters, D, so.concavity, reduced_hulls, &current);
  if (first.beat && !bulge_below(result.hulls, input, *first.beat)) return result;
  first.hulls = result.hulls;
  // Below the hull cap the segmentation merges while a union's concavity (along the normals of
  // its points, on the clusters' exact hulls) stays within the threshold; the final hulls,
  // reduced to the vertex cap and grown by the repairs, can still leave the solid farther. When
  // hulls were left unused and the result misses the threshold, the segmentation is run again
  // with a threshold that lets it merge only to the cap, and the result with the smaller
  // certified bulge kept: never a worse bound, and both are verified to contain.
  // The miss is decided on the certified bulge: the sampled one (vertices, edge midpoints,
  // centroids) misses faces that dive into a cavity between their samples, which is how the
  // worst hulls of a nearly convex part leave it (the ATHLETE body: 1.1% sampled, 2.1%
  // certified, so no retry, which takes it to 0.03%).
  // Most results under the cap bulge far less than the threshold, and bulge_below proves that
  // without refining their bound. Spending is decided on the usual segmentation's result.
  const bool spend =
      clusters.size() < so.max_clusters && !bulge_below(result.hulls, input, so.concavity);
  // The segmentation whose last merges were priced by their hulls' exact bulge, when it differs:
  // the result with the smaller certified bulge is kept (both verified). Either wins on some
  // parts: the demo's shoulder 3.3% against 6.3%, the bunny 2.9% against 3.6% at 16/16.
  if (!near.empty() && near != clusters) {
    try {
      std::vector<std::vector<int>> used;
      DecomposeResult other =
          cover_refined(input, target, options, near, D, so.concavity, reduced_hulls, &used);
      if (bulge_below(other.hulls, input, certified_bulge(result.hulls, input))) {
        result = std::move(other);
        current = std::move(used);
      }
    } catch (const Error&) {
    }
  }
  // At the cap and missing the threshold: the worst hull's cluster halved, two others merged
  // (rebalance_clusters), kept when its certified bulge is smaller (both verified); again from
  // the kept one, a few rounds, as the next worst hull may be halved the same way.
  for (int round = 0; round < kRebalanceRounds && clusters.size() == so.max_clusters &&
                      !bulge_below(result.hulls, input, so.concavity);
       ++round) {
    if (!rebalancing) rebalancing.emplace(input, so.concavity);
    std::vector<std::vector<int>> rebalanced = rebalance_clusters(
        input, current, result, D, so.virtual_distance, options.max_hull_vertices, *rebalancing);
    if (rebalanced.empty()) break;
    bool kept = false;
    try {
      const double now = certified_bulge(result.hulls, input);
      DecomposeResult other =
          cover_clusters(input, target, options, rebalanced, D, so.concavity, reduced_hulls, now);
      if (bulge_below(other.hulls, input, now)) {
        result = std::move(other);
        current = std::move(rebalanced);
        kept = true;
      }
    } catch (const Error&) {
    }
    if (!kept) break;
  }
  if (spend)
    spend_hulls(input, target, options, so, D, certified_bulge(result.hulls, input), result,
                reduced_hulls);
  return result;
}

// The least gain, in thresholds, of the certified bulge (against the bounding mesh) for which
// the hulls with the original's triangles repaired after the reduction replace those repaired
// before it (as kRefinedGain: a smaller one need not hold against the part).
constexpr double kLateRepairGain = 0.05;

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

  detail::SegmentOptions so;
  so.max_clusters = std::max<std::size_t>(1, options.max_hulls);
  so.concavity = options.concavity > 0.0 ? options.concavity : 0.02 * D;
  so.aspect_weight = options.aspect_weight;
  so.max_hull_vertices = options.max_hull_vertices;
  so.virtual_distance = so.concavity;
  std::vector<std::vector<int>> near;
  const std::vector<std::vector<int>> clusters = detail::segment(input, so, &near);
  ReducedHulls reduced_hulls;
  FirstTrial first;
  // What rebalance_clusters prices depends on clusters and hulls alone: shared by both passes.
  std::optional<Rebalancing> rebalancing;
  DecomposeResult result = cover_segmentation(input, target, options, so, D, clusters, near,
                                              reduced_hulls, first, rebalancing);
  // The triangles of the original (the part inside its bounding mesh) that no cluster's hull
  // holds cross a cluster's rim; added to the nearest cluster before the reduction, their
  // corners change what the collapses start from, and the reduced hull can bulge far more than
  // the cluster's own (the Robotiq 2F-85 visual base at 16/16: a hull of 2.60% exact, reduced
  // 2.64% without them and 3.51% with them). The reduced hulls are larger and hold most of them
  // already, so repairing after the reduction grows fewer hulls, but neither order is better on
  // every part (the demo's forearm: 3.01% first, 3.03% after): when the result misses the
  // threshold, the hulls are made again with the repairs after the reduction, and the result
  // with the smaller certified bulge kept (both verified).
  // That second pass cost as much as the first and was rarely kept. Where it was kept, its
  // first trial (the segmentation's clusters, refined) already did better than the first pass's
  // did (against the bounding mesh: the demo's base 4.14% against 4.20%, wrist pitch 4.00%
  // against 4.17%, the Robotiq 2F-85 visual base in bench_decompose 3.00% against 3.52%); where
  // it does not, it stops after that trial (measured: it was then never kept, as on the demo's
  // gripper palm, shoulder, tool flange, upper arm and wrist roll, the visual base through
  // safehull decompose 3.92% against 3.53%).
  if (&target != &input && !bulge_below(result.hulls, input, so.concavity)) {
    const double bulge = certified_bulge(result.hulls, input);
    reduced_hulls.repair_first = false;
    first.beat = certified_bulge(first.hulls, input);
    // A trial that cannot be verified is dropped: the first result is verified already.
    try {
      DecomposeResult late = cover_segmentation(input, target, options, so, D, clusters, near,
                                                reduced_hulls, first, rebalancing);
      if (bulge_below(late.hulls, input, bulge - kLateRepairGain * so.concavity))
        result = std::move(late);
    } catch (const Error&) {
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace safehull
