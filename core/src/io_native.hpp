// safehull's own readers for STL, OBJ, OFF and PLY (internal to io.cpp).
//
// assimp keeps coordinates as float: a double-precision file (safehull's own output among them)
// would come back moved by up to half a float ulp, and an enclosing mesh could then cut its
// input. These readers parse doubles, correctly rounded. They also keep malformed STL, OFF and
// PLY files away from assimp, whose PLY reader loops forever on a header without end_header and
// whose STL reader leaks memory on a truncated ASCII file.
#pragma once

#include <string>
#include <string_view>

#include "safehull/mesh.hpp"

namespace safehull::detail {

/// Triangle-only OBJ ("v", "f" with three corners; normals, texture coordinates, groups,
/// materials, lines and points skipped). Returns false, leaving `mesh` unspecified, when the
/// file needs assimp: polygons, free-form geometry, continuation lines, unknown statements.
/// Throws Error naming `path` for a malformed vertex or face.
bool read_obj(const std::string& path, std::string_view text, Mesh& mesh);

/// OFF and its colour/normal/texture variants (COFF, NOFF, STOFF...); polygons are split into
/// fans. Throws Error naming `path` when the file is malformed or uses 4OFF, nOFF or binary OFF.
void read_off(const std::string& path, std::string_view text, Mesh& mesh);

/// PLY, ASCII or binary of either byte order, any scalar property types: vertex x, y, z, and
/// faces ("vertex_indices" or "vertex_index", polygons split into fans) or triangle strips.
/// Throws Error naming `path` when the file is malformed.
void read_ply(const std::string& path, std::string_view text, Mesh& mesh);

/// STL, binary (float32, told apart by its size of 84 + 50 n bytes, whatever its header says)
/// or ASCII (several solids allowed). Throws Error naming `path` when the file is neither, is
/// truncated or malformed.
void read_stl(const std::string& path, std::string_view text, Mesh& mesh);

}  // namespace safehull::detail
