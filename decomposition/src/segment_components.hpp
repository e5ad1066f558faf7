// Dual edges between the connected components of a mesh, for the segmentation (segment.cpp):
// virtual edges between nearby components, and facing edges across the walls of hollow parts.
#pragma once

#include <utility>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

class OutsideBound;

/// Triangle pairs (a, b) of different components to join by dual edges of no shared length, in
/// the order they are to be added. `component` labels each triangle with one of `components`;
/// components closer than `reach` are joined, and a spanning tree joins the rest.
std::vector<std::pair<int, int>> component_edges(const Mesh& mesh,
                                                 const std::vector<int>& component, int components,
                                                 const std::vector<Vec3>& face_normals,
                                                 double reach, const OutsideBound& outside);

}  // namespace safehull::detail
