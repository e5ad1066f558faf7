// safehull::Mesh — an indexed triangle mesh, the value every stage passes on.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross(), used with Vec3 everywhere
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace safehull {

using Vec3 = Eigen::Vector3d;
using Triangle = std::array<int, 3>;  ///< vertex indices, counter-clockwise seen from outside

/// An indexed triangle mesh in its own units. Plain data: any vertex/triangle lists are allowed;
/// functions that need a closed manifold say so and check it.
struct Mesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
};

struct Box {
  Vec3 min = Vec3::Constant(0.0);
  Vec3 max = Vec3::Constant(0.0);
  Vec3 size() const { return max - min; }
  double diagonal() const { return (max - min).norm(); }
};

/// Bounding box of the vertices referenced by triangles (all vertices if there are no triangles).
Box bounding_box(const Mesh& mesh);

/// Length of the bounding-box diagonal: the unit of every relative tolerance in safehull.
double diagonal(const Mesh& mesh);

/// Largest coordinate magnitude safehull accepts. Its predicates and quadrics multiply up to
/// four coordinates; beyond this they could overflow. (A robot in millimetres stays below 1e9.)
constexpr double kMaxCoordinate = 1e18;

/// Throws Error(file, ...) for a vertex coordinate that is NaN, infinite or beyond
/// kMaxCoordinate in magnitude (a wrong scale or unit, usually).
void check_coordinates(const Mesh& mesh, const std::string& file);

/// Merge vertices closer than `tolerance` (absolute, mesh units), drop triangles that become
/// degenerate (two equal indices) and unreferenced vertices. Deterministic: the surviving
/// vertex of a cluster is the one with the smallest input index. Returns the number of vertices
/// merged away.
///
/// Greedy in index order (not union-find): each vertex joins the smallest-index earlier
/// survivor within distance <= `tolerance`, so no vertex moves further than `tolerance` and
/// chains of near neighbours never collapse. Survivors keep their relative input order.
/// `tolerance` 0 merges equal positions only (-0 equals +0); a negative one merges nothing but
/// still drops degenerate triangles and unreferenced vertices. Non-finite vertices never merge.
std::size_t weld_vertices(Mesh& mesh, double tolerance);

/// Facts about the topology of a mesh, for validation and reports.
struct Topology {
  std::size_t boundary_edges = 0;        ///< edges with one triangle
  std::size_t nonmanifold_edges = 0;     ///< edges with three or more triangles
  std::size_t nonmanifold_vertices = 0;  ///< vertices whose triangle fan is not one disc
  std::size_t misoriented_edges = 0;     ///< edges whose two triangles use it in the same direction
  std::size_t degenerate_triangles = 0;  ///< repeated index
  std::size_t components = 0;            ///< edge-connected components
  bool closed_manifold() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && nonmanifold_vertices == 0 &&
           misoriented_edges == 0 && degenerate_triangles == 0;
  }
};
/// Degenerate triangles are counted and otherwise ignored (no edges, no component). A vertex
/// counts as non-manifold when its triangles fall into several edge-connected fans (bow-tie);
/// the ends of a non-manifold edge are reported through `nonmanifold_edges` only.
Topology analyse_topology(const Mesh& mesh);

/// Signed volume (positive for a closed mesh oriented outward).
double signed_volume(const Mesh& mesh);

/// Appends `from` to `to` (vertices after `to`'s, triangles re-indexed): one mesh of several.
void append_mesh(Mesh& to, const Mesh& from);

}  // namespace safehull
