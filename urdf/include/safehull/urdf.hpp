// The URDF rewriter: a robot in, the same robot out with conservative, light collision geometry.
//
// Every <collision> whose geometry is a mesh becomes one <collision> per convex hull of its
// bounding convex decomposition (or one bounding mesh): load (scale applied) -> make_closed ->
// bounding_mesh per closed part -> decompose with the loaded mesh as what must be contained. The
// rest of the document is kept as it was (comments, unknown and namespaced tags, <gazebo>,
// <transmission>, attribute order); tinyxml2 re-indents on save.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "safehull/robot.hpp"

namespace safehull {

enum class ConvertMode {
  hulls,  ///< bounding convex decomposition: one <collision> and one mesh file per hull
  mesh    ///< one bounding mesh (closed, not convex) per collision mesh
};

enum class ConvertSource {
  collision,  ///< each mesh <collision> is converted on its own, keeping its <origin>
  visual      ///< a link's mesh collisions are replaced by geometry that contains all its visual
              ///< meshes (in the link frame, identity origin); links without visual meshes fall
              ///< back to their collision meshes; links without mesh collisions are kept
};

struct ConvertOptions {
  ConvertMode mode = ConvertMode::hulls;
  ConvertSource source = ConvertSource::collision;
  ResolveOptions resolve;
  /// Non-empty: new meshes are referenced as package://PACKAGE/meshes/... (OUTPUT_DIR is then the
  /// package's root); empty: relative to the new URDF.
  std::string package;
  /// Bounding mesh tolerance: a fraction of each mesh's bounding-box diagonal when
  /// `epsilon_relative`, else metres. Default 1% of the diagonal.
  double epsilon = 0.01;
  bool epsilon_relative = true;
  std::size_t max_hulls = 16;          ///< per collision mesh (per link with source visual)
  std::size_t max_hull_vertices = 32;  ///< per hull
  /// Lightness: a mesh's hulls together keep at most this fraction of its (welded) vertices,
  /// but never fewer than 48 vertices: low-poly CAD meshes then get fewer, smaller hulls
  /// (hulls = budget / 12 at most, vertices per hull = budget / hulls), dense ones are limited
  /// by the two caps above. 0 turns the budget off (tightest result within the caps).
  double vertex_ratio = 0.2;
  unsigned jobs = 0;  ///< worker threads; 0: std::thread::hardware_concurrency
  /// A mesh that does not resolve or load is kept as it was (with a warning) instead of failing.
  /// Visual meshes that the conversion does not read (source collision) are always treated so.
  bool skip_missing = false;
  /// Called with (meshes done, meshes total), serialised under a lock, from worker threads.
  std::function<void(std::size_t, std::size_t)> progress;
};

struct LinkReport {
  std::string link;
  std::size_t input_meshes = 0;     ///< mesh elements converted for this link
  std::size_t input_triangles = 0;  ///< of the loaded meshes (after welding)
  std::size_t input_vertices = 0;
  std::size_t hulls = 0;     ///< output <collision> elements made from meshes
  std::size_t vertices = 0;  ///< total vertices of the output meshes
  /// Certified upper bound of the distance from any point of the output surfaces to the input
  /// triangles (metres): hulls measured against the input by branch and bound; a bounding mesh
  /// by its own certificate plus the repair wrapper's distance. Nothing can come closer to the
  /// output than to the input by more than this.
  double distance_bound = 0.0;
  double diagonal = 0.0;  ///< largest bounding-box diagonal of the link's input meshes (metres)
  double seconds = 0.0;   ///< processing time; 0 for a link that reuses another link's meshes
  bool shared = false;    ///< reuses meshes made for an earlier link (same content and scale)
  std::vector<std::string> files;  ///< output mesh files, relative to OUTPUT_DIR
};

struct ConversionReport {
  std::string output_urdf;        ///< OUTPUT_DIR/<robot>.urdf
  std::vector<LinkReport> links;  ///< links with converted meshes, in document order
  std::vector<std::string> warnings;
  std::size_t unique_meshes = 0;  ///< meshes actually processed after de-duplication
  double seconds = 0.0;           ///< wall time of the whole conversion
};

/// Convert `input_urdf` into OUTPUT_DIR/<robot>.urdf and OUTPUT_DIR/meshes/<link>_<n>.obj (OBJ:
/// exact coordinates, metres, one convex hull per file in hull mode). Mesh filenames of kept
/// elements that were relative are rewritten relative to the new URDF so they name the same
/// files. Throws Error (before anything is written) for broken XML, a missing mesh that the
/// conversion reads (unless skip_missing), a bad scale, unknown geometry, or an output that would
/// overwrite an input.
ConversionReport convert_urdf(const std::string& input_urdf, const std::string& output_dir,
                              const ConvertOptions& options = {});

/// A file name stem made from an untrusted name: [A-Za-z0-9_-] only, never empty.
std::string sanitize_name(const std::string& name);

}  // namespace safehull
