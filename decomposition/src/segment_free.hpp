// How far each vertex's normal ray runs through empty space before it enters the solid again:
// a bound on the concavity that a ray can witness (see free_half_lengths). Internal.
#pragma once

#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

/// For every vertex v of the closed, outward mesh `mesh`: half the distance along its normal
/// `normals[v]` to the first surface the ray meets, when that surface faces the ray (the ray
/// enters the solid there); infinity when the ray meets nothing or first meets a surface from
/// behind. Every point of the segment up to that hit lies within half its length of one of its
/// two ends, both on the surface, so no hull point on it is farther than this from the solid.
/// `face_normals[t]` is triangle t's unit normal (zero when degenerate).
std::vector<double> free_half_lengths(const Mesh& mesh, const std::vector<Vec3>& normals,
                                      const std::vector<Vec3>& face_normals);

}  // namespace safehull::detail
