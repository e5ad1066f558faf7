// Loading and saving meshes.
#pragma once

#include <string>

#include "safehull/mesh.hpp"

namespace safehull {

struct LoadOptions {
  /// Weld vertices closer than this fraction of the bounding-box diagonal (STL and DAE import
  /// give about six copies of each vertex, and many CAD parts only close after tolerant welding).
  /// 0 welds exactly equal positions only; negative disables welding.
  double weld_tolerance = 1e-6;
};

/// Load every triangle of a mesh file through assimp (STL, OBJ, PLY, OFF, DAE, glTF, ...).
/// Node transforms are baked in, lines and points dropped, polygons triangulated, units applied,
/// Collada up-axis ignored (as ROS tools do). Throws Error naming the file for a missing or
/// unreadable file, no triangles, or non-finite coordinates.
///
/// STL (binary told from ASCII by its size), OFF, PLY and triangle-only OBJ files (safehull's
/// own outputs among them) are read by safehull itself, OBJ/OFF/PLY exactly in double precision
/// and OFF/PLY polygons as fans; everything else (DAE, glTF/GLB, OBJ with polygons, ...) goes
/// through assimp, which keeps positions and node matrices in float (about 1e-7 relative
/// error). The extension is matched case-insensitively. Vertices are then welded with
/// `weld_vertices` at `weld_tolerance` times the bounding-box diagonal.
Mesh load_mesh(const std::string& path, const LoadOptions& options = {});

/// Write a mesh; the format follows the extension: .stl (binary), .obj, .off, .ply (binary).
/// OBJ and OFF are written with round-trip precision ("%.17g"), PLY with double coordinates;
/// STL rounds to float32 to nearest, so a caller that needs the promise rounds outward first
/// (see `round_to_float`). Same mesh, same bytes. Written to a temporary file and renamed: a
/// failed write leaves no file. Throws Error naming the file on an unknown extension, an index
/// out of range or a failed write.
void save_mesh(const std::string& path, const Mesh& mesh);

/// Write `contents` to `path` atomically (temporary file in the same folder, then rename; the
/// temporary file is removed on failure). The file is created with mode 0644. Throws Error.
void write_file_atomic(const std::string& path, const std::string& contents);

}  // namespace safehull
