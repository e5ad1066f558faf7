// Generated test solids: closed, outward-oriented, manifold meshes with known volumes.
//
// Every generator is verified in tests/core/test_checkers.cpp with the independent checkers
// (topology, signed volume against the formula given here, winding number inside and outside).
// Flat-faced solids are built on a lattice of cells, so their faces are finely subdivided into
// grid triangles: good input for simplification, which has room to contract them.
#pragma once

#include <string>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::test {

/// Icosahedron subdivided `subdivisions` times (20 * 4^s triangles), vertices on the sphere.
/// Volume: slightly below 4/3 pi r^3 (inscribed polyhedron).
Mesh icosphere(int subdivisions, double radius = 1.0);

/// Latitude-longitude sphere: `slices` around z (>= 3), `stacks` from pole to pole (>= 2).
Mesh uv_sphere(int slices, int stacks, double radius = 1.0);

/// Torus around z: major radius R, tube radius r (< R), nu segments around z, nv around the tube.
/// Genus 1. Volume: close to 2 pi^2 R r^2.
Mesh torus(double R, double r, int nu, int nv);

/// Axis-aligned box centred at the origin, each edge split into `subdivisions` segments.
/// Volume: size.x * size.y * size.z.
Mesh box(const Vec3& size, int subdivisions = 1);

/// Plate of width x depth x thickness (centred, thickness along z) with two square through holes
/// of side `hole`, centred at x = -width/4 and x = +width/4, y = 0. Genus 2.
/// Volume: (width * depth - 2 hole^2) * thickness. Requires hole < depth and hole < width/2.
/// `subdivisions`: grid segments per `thickness`-long stretch (at least one per face piece).
Mesh box_with_through_holes(double width = 4.0, double depth = 2.0, double thickness = 0.5,
                            double hole = 0.8, int subdivisions = 2);

/// Thin plate width x height x thickness (thickness along z), `subdivisions` segments along the
/// width and height, one across the thickness. Volume: width * height * thickness.
Mesh thin_plate(double width, double height, double thickness, int subdivisions);

/// A prism over a footprint of square cells: `rows[0]` is the top row (largest y), '#' marks a
/// filled cell. The footprint is centred in x and y, the prism spans z in [-height/2, height/2].
/// Each cell side is split into `subdivisions` segments, the height into about height/cell times
/// that. Volume: (number of '#') * cell^2 * height. Cells touching only at a corner are not allowed
/// (that would be a non-manifold vertex).
Mesh extrude_cells(const std::vector<std::string>& rows, double cell, double height,
                   int subdivisions = 2);

/// Footprint "#..", "#..", "###": 5 cells. Volume 5 cell^2 height.
Mesh l_shape(double cell = 1.0, double height = 1.0, int subdivisions = 2);
/// Footprint "#.#", "#.#", "###": 7 cells. Volume 7 cell^2 height.
Mesh u_shape(double cell = 1.0, double height = 1.0, int subdivisions = 2);
/// Three prongs on a handle: "#.#.#" x3, "#####", "..#.." x2: 16 cells. Volume 16 cell^2 height.
Mesh fork_shape(double cell = 1.0, double height = 1.0, int subdivisions = 2);
/// The footprints above, for tests that need the cell count.
std::vector<std::string> l_footprint();
std::vector<std::string> u_footprint();
std::vector<std::string> fork_footprint();

/// Cube of side `outer` with a centred cubic cavity of side `inner` (< outer): two nested shells,
/// the inner one facing into the cavity. Volume: outer^3 - inner^3.
Mesh hollow_box(double outer = 2.0, double inner = 1.0, int subdivisions = 4);
/// An open box (a cup): `outer` cube with an `inner`-wide square well open at the top (+z).
Mesh open_box(double outer = 2.0, double inner = 1.0, int subdivisions = 4);

/// Helpers for building test scenes.
Mesh translated(Mesh mesh, const Vec3& offset);
Mesh scaled(Mesh mesh, double factor);
/// Reverses every triangle (the solid turned inside out).
Mesh inverted(Mesh mesh);
/// Both meshes as one (disjoint union of their triangle lists).
Mesh merged(const Mesh& a, const Mesh& b);
/// An open surface: `mesh` without the triangles whose centroid lies at or above height `z`,
/// and without the vertices only those used.
Mesh cut_above(Mesh mesh, double z);

}  // namespace safehull::test
