// The per-mesh pipeline of the rewriter (private to the urdf module).
#pragma once

#include <string>
#include <vector>

#include "safehull/mesh.hpp"
#include "safehull/urdf.hpp"

namespace safehull::urdf_pipeline {

struct Result {
  std::vector<Mesh> outputs;  ///< hulls (mode hulls) or one bounding mesh (mode mesh)
  double distance_bound = 0.0;
  double diagonal = 0.0;
  std::size_t input_triangles = 0, input_vertices = 0;
  double seconds = 0.0;
  std::string warning;  ///< non-empty: what was done instead of the requested mode, and why
};

/// make_closed -> bounding_mesh per closed part -> decompose (with `original` as what must be
/// contained). `name` is used in error messages.
Result process(const Mesh& original, const ConvertOptions& options, const std::string& name);

}  // namespace safehull::urdf_pipeline
