// Building the simplifier's working set from a closed, oriented, manifold mesh: spatial order,
// corner table, quadrics, the triangle grid.
#include "bounding_mesh_simplifier.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <string>

#include "safehull/error.hpp"

namespace safehull::bounding_detail {

// Every third bit: one coordinate's share of a 63-bit Morton code.
static std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// order = the indices 0..key.size()-1 sorted by key (each in [0, range)), ties ascending.
static void counting_order(const std::vector<int>& key, std::size_t range,
                           std::vector<int>& order) {
  std::vector<int> start(range + 1, 0);
  for (int k : key) ++start[std::size_t(k) + 1];
  for (std::size_t k = 0; k < range; ++k) start[k + 1] += start[k];
  order.resize(key.size());
  for (std::size_t i = 0; i < key.size(); ++i)
    order[std::size_t(start[std::size_t(key[i])]++)] = int(i);
}

// order = the indices of code sorted by code (63 bits), ties ascending: a stable radix sort of
// six 11-bit digits, the order of a comparison sort by (code, index) at a third of its work.
static void radix_order(const std::vector<std::uint64_t>& code, std::vector<int>& order) {
  const std::size_t n = code.size();
  std::vector<int> from(n);
  order.resize(n);
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> start(2049);
  for (int shift = 0; shift < 63; shift += 11) {
    std::fill(start.begin(), start.end(), 0);
    for (std::size_t i = 0; i < n; ++i) ++start[((code[i] >> shift) & 2047) + 1];
    for (std::size_t d = 0; d < 2048; ++d) start[d + 1] += start[d];
    from.swap(order);
    for (int i : from) order[std::size_t(start[(code[std::size_t(i)] >> shift) & 2047]++)] = i;
  }
}

Vec3 Simplifier::unit_normal_of_input(int t) const {
  const Triangle& tr = input_.triangles[input_triangle_[t]];
  const Vec3& a = input_.vertices[tr[0]];
  Vec3 n = (input_.vertices[tr[1]] - a).cross(input_.vertices[tr[2]] - a);
  const double len = n.norm();
  return len > 0 ? Vec3(n / len) : Vec3::Zero();
}

// The weight of input triangle i's plane in the quadrics (BoundingMeshOptions::plane_weights).
static double plane_weight(const BoundingMeshOptions& options, int i) {
  return options.plane_weights.empty() ? 1.0 : double(options.plane_weights[std::size_t(i)]);
}

Quadric Simplifier::triangle_quadric(int t) const {
  const Vec3 n = unit_normal_of_input(t);
  return Quadric::plane(n,
                        n.dot(input_.vertices[input_.triangles[input_triangle_[t]][0]] - origin_),
                        plane_weight(options_, input_triangle_[t]));
}

void Simplifier::build() {
  const std::size_t nv = input_.vertices.size(), nt = input_.triangles.size();
  if (nt == 0) throw Error("", "bounding mesh: the mesh has no triangles");
  if (!options_.plane_weights.empty() && options_.plane_weights.size() != nt)
    throw Error("", "bounding mesh: plane_weights needs one weight per triangle");
  for (float w : options_.plane_weights)
    if (!(w > 0.0f && w < 1e30f)) throw Error("", "bounding mesh: plane weights must be positive");
  for (const Vec3& p : input_.vertices)
    if (!p.allFinite()) throw Error("", "bounding mesh: the mesh has non-finite coordinates");
  const Box box = bounding_box(input_);
  origin_ = 0.5 * (box.min + box.max);
  diagonal_ = std::max(box.diagonal(), 1e-300);
  // The clearance must dominate the rounding error of a plane test, about 1e-16 of the largest
  // coordinate, for every coordinate magnitude, and the minimiser's accuracy (it accepts points
  // within 1e-9 of the diagonal; the check in geometry_valid asks for half the clearance). It
  // stays small otherwise: every contraction on a flat region lifts the surface by it, and chains
  // of contractions add up.
  const double magnitude = std::max(box.max.cwiseAbs().maxCoeff(), box.min.cwiseAbs().maxCoeff());
  margin_ = 4e-9 * diagonal_ + 1e-13 * magnitude;
  // Float32 placement: the clearance must also absorb rounding a coordinate (half an ulp each).
  if (options_.float_vertices)
    margin_ = std::max(margin_, 4.0 * std::ldexp(std::max(magnitude, 1e-30), -23));
  tolerance_ = 1e-9 * diagonal_;

  for (const Triangle& tr : input_.triangles)
    for (int v : tr)
      if (v < 0 || std::size_t(v) >= nv)
        throw Error("", "bounding mesh: triangle index out of range");

  // Work in a spatial order: vertices by Morton code (ties by index), triangles by their first
  // vertex in that order. Fan walks and 2-ring updates then touch neighbouring memory; input
  // orders (subdivision, welded triangle soups) often scatter neighbours across the arrays.
  std::vector<int> vertex_order(nv), vertex_rank(nv);
  {
    std::vector<std::uint64_t> code(nv);
    const Vec3 scale = (box.max - box.min).cwiseMax(Vec3::Constant(1e-300)).cwiseInverse();
    for (std::size_t v = 0; v < nv; ++v) {
      const Vec3 f = (input_.vertices[v] - box.min).cwiseProduct(scale) * 2097151.0;
      code[v] = 0;
      for (int i = 0; i < 3; ++i)
        code[v] |= spread_bits(std::uint64_t(std::min(std::max(f[i], 0.0), 2097151.0))) << i;
    }
    radix_order(code, vertex_order);
  }
  for (std::size_t i = 0; i < nv; ++i) vertex_rank[vertex_order[i]] = int(i);
  position_.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) position_[i] = input_.vertices[vertex_order[i]];
  input_triangle_.resize(nt);
  {
    std::vector<int> first(nt);
    for (std::size_t t = 0; t < nt; ++t) {
      const Triangle& tr = input_.triangles[t];
      first[t] = std::min({vertex_rank[tr[0]], vertex_rank[tr[1]], vertex_rank[tr[2]]});
    }
    // A counting sort by first vertex; triangles stay ascending within one, the order of a sort
    // by (first, index) (that sort was 15M of 216M instructions of build on the 41k bumpy sphere).
    counting_order(first, nv, input_triangle_);
  }
  corner_vertex_.resize(3 * nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (int i = 0; i < 3; ++i)
      corner_vertex_[3 * t + i] = vertex_rank[input_.triangles[input_triangle_[t]][i]];

  // Pair up the two corners of every edge: sort directed edges by their undirected key.
  // (In a block: the directed edges are the largest temporary, gone before the rest is built.)
  std::size_t open = 0, nonmanifold = 0, misoriented = 0;
  {
    struct HalfEdge {
      int lo, hi, corner;
      bool forward;
    };
    std::vector<HalfEdge> half(3 * nt);
    std::size_t degenerate = 0;
    for (std::size_t c = 0; c < 3 * nt; ++c) {
      const int u = corner_vertex_[next_corner(int(c))], w = corner_vertex_[prev_corner(int(c))];
      if (u == w) ++degenerate;
      half[c] = {std::min(u, w), std::max(u, w), int(c), u < w};
    }
    if (degenerate) throw Error("", "bounding mesh: the mesh has degenerate triangles");
    // Two stable counting sorts, by hi and then by lo: the order of a full sort by
    // (lo, hi, corner), without the per-vertex comparison sorts that took 10M instructions.
    std::vector<int> order;
    {
      std::vector<int> key(half.size()), by_hi;
      for (std::size_t c = 0; c < half.size(); ++c) key[c] = half[c].hi;
      counting_order(key, nv, by_hi);
      for (std::size_t c = 0; c < half.size(); ++c) key[c] = half[by_hi[c]].lo;
      counting_order(key, nv, order);
      for (int& o : order) o = by_hi[std::size_t(o)];
    }
    auto at = [&](std::size_t i) -> const HalfEdge& { return half[order[i]]; };
    opposite_.assign(3 * nt, -1);
    corner_edge_.assign(3 * nt, -1);
    edge_corner_.reserve(3 * nt / 2);
    for (std::size_t i = 0; i < half.size();) {
      std::size_t j = i;
      while (j < half.size() && at(j).lo == at(i).lo && at(j).hi == at(i).hi) ++j;
      if (j - i == 1) {
        ++open;
      } else if (j - i > 2) {
        ++nonmanifold;
      } else if (at(i).forward == at(i + 1).forward) {
        ++misoriented;
      } else {
        const int e = int(edge_corner_.size());
        const int a = at(i).corner, b = at(i + 1).corner;
        opposite_[a] = b;
        opposite_[b] = a;
        corner_edge_[a] = corner_edge_[b] = e;
        edge_corner_.push_back(a);
      }
      i = j;
    }
  }

  if (open || nonmanifold || misoriented)
    throw Error("", "bounding mesh needs a closed, consistently oriented manifold mesh: " +
                        std::to_string(open) + " boundary edges, " + std::to_string(nonmanifold) +
                        " non-manifold edges, " + std::to_string(misoriented) +
                        " misoriented edges (repair the mesh first)");

  // Every vertex fan must be a single disc: walking around from one corner meets all its corners.
  vertex_corner_.assign(nv, -1);
  std::vector<int> corner_count(nv, 0);
  for (std::size_t c = 0; c < 3 * nt; ++c) {
    corner_count[corner_vertex_[c]]++;
    if (vertex_corner_[corner_vertex_[c]] < 0) vertex_corner_[corner_vertex_[c]] = int(c);
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (vertex_corner_[v] < 0) continue;
    int walked = 0;
    for_corners_around(int(v), [&](int) { ++walked; });
    if (walked != corner_count[v])
      throw Error("", "bounding mesh needs a manifold mesh: vertex " +
                          std::to_string(vertex_order[v]) +
                          " joins several surface sheets (repair the mesh first)");
    ++live_vertices_;
  }
  // Build-time arrays go before the working set is allocated: the peak is the main loop's.
  std::vector<int>().swap(vertex_order);
  std::vector<int>().swap(vertex_rank);
  std::vector<int>().swap(corner_count);
  live_triangles_ = nt;
  live_edges_ = edge_corner_.size();
  const std::size_t ne = edge_corner_.size();

  // Quadrics. Items (triangle planes, edge bevels) are owned by the vertices that span them; a
  // vertex quadric sums the items it owns, an edge quadric those owned by both ends, so that the
  // contraction update Q(k) + Q(r) - Q(k, r) counts each item once (inclusion-exclusion). Sums are
  // made in double and rounded to float once (the vertex sums in a temporary array).
  {
    std::vector<Vec3> normal(nt);
    for (std::size_t t = 0; t < nt; ++t) normal[t] = unit_normal_of_input(int(t));
    auto plane_of = [&](int t) {
      return Quadric::plane(normal[t], normal[t].dot(position_[corner_vertex_[3 * t]] - origin_),
                            plane_weight(options_, input_triangle_[t]));
    };
    std::vector<Quadric> vertex_sum(nv);
    for (std::size_t t = 0; t < nt; ++t) {
      const Quadric q = plane_of(int(t));
      for (int i = 0; i < 3; ++i) vertex_sum[corner_vertex_[3 * t + i]] += q;
    }
    // Reserved and appended: resize would first construct every entry (6.5M instructions).
    edge_quadric_.clear();
    edge_quadric_.reserve(ne);
    for (std::size_t e = 0; e < ne; ++e) {
      const int c = edge_corner_[e];
      Quadric q = plane_of(c / 3) + plane_of(opposite_[c] / 3);
      if (options_.metric == Metric::modified) {
        const int p = corner_vertex_[next_corner(c)], w = corner_vertex_[prev_corner(c)];
        const Quadric b = detail::bevel_quadric(normal[c / 3], normal[opposite_[c] / 3],
                                                position_[p] - origin_, position_[w] - origin_);
        q += b;
        vertex_sum[p] += b;
        vertex_sum[w] += b;
      }
      edge_quadric_.push_back(PackedQuadric::pack(q, edge_anchor(int(e)), diagonal_));
    }
    vertex_quadric_.clear();
    vertex_quadric_.reserve(nv);
    for (std::size_t v = 0; v < nv; ++v)
      vertex_quadric_.push_back(
          PackedQuadric::pack(vertex_sum[v], vertex_anchor(int(v)), diagonal_));
  }

  heap_.reset(ne);
  edge_point_.assign(ne, Vec3::Zero());
  edge_.assign(ne, EdgeState());
  edge_flags_.assign(ne, 0);
  mark_.assign(nv, 0);
  triangle_mark_.assign(nt, 0);
  size_caches(nv, nt);
  rebuild_grid();
}

// A thirty-second of the vertices (of the triangles), as a power of two between 64 and 1024
// (2048) entries: about 2 bytes a triangle, and on the bumpy spheres the hit rates stop growing
// there.
void Simplifier::size_caches(std::size_t vertices, std::size_t triangles) {
  auto entries = [](std::size_t n, std::size_t most) {
    std::size_t size = 64;
    while (size < n / 32 && size < most) size *= 2;
    return size;
  };
  vertex_quadric_cache_.assign(entries(vertices, 1024), VertexQuadricEntry());
  vertex_quadric_mask_ = unsigned(vertex_quadric_cache_.size() - 1);
  plane_cache_.assign(entries(triangles, 2048), PlaneEntry());
  plane_mask_ = unsigned(plane_cache_.size() - 1);
}

void Simplifier::rebuild_grid() {
  // Cells about twice the mean edge length keep a few triangles a cell; the grid is rebuilt
  // whenever the triangle count halves, as triangles grow.
  double total = 0;
  std::size_t count = 0;
  for (std::size_t t = 0; t < triangle_mark_.size(); ++t) {
    if (!alive(int(t))) continue;
    Vec3 lo, hi;
    tri_box(int(t), lo, hi);
    total += (hi - lo).norm();
    ++count;
  }
  const double cell = std::max(count ? 2.0 * total / double(count) : diagonal_, 1e-6 * diagonal_);
  grid_.reset(cell, live_triangles_);
  for (std::size_t t = 0; t < triangle_mark_.size(); ++t) {
    if (!alive(int(t))) continue;
    Vec3 lo, hi;
    tri_box(int(t), lo, hi);
    grid_.insert(int(t), lo, hi);
  }
  grid_built_at_ = live_triangles_;
}

}  // namespace safehull::bounding_detail
