// Reading a robot: the links of a URDF, their visual and collision geometry, and mesh files
// resolved the way ROS tools resolve them.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

#include "safehull/io.hpp"
#include "safehull/mesh.hpp"

namespace safehull {

struct ResolveOptions {
  std::vector<std::pair<std::string, std::string>>
      package_paths;            ///< NAME=DIR, tried first, in order
  bool use_environment = true;  ///< ROS_PACKAGE_PATH, then AMENT_PREFIX_PATH (<prefix>/share/NAME)
  bool search_upward = true;    ///< a folder NAME holding package.xml, upward from the URDF
};

/// Resolve a URDF mesh filename (package://, file://, relative to the URDF's folder). Throws Error
/// naming the URDF and the filename when it does not resolve to an existing file.
std::string resolve_mesh_path(const std::string& filename, const std::string& urdf_path,
                              const ResolveOptions& options);

struct Geometry {
  enum class Kind { mesh, box, cylinder, sphere };
  Kind kind = Kind::mesh;
  std::string filename;  ///< as written in the URDF (mesh only)
  std::string path;      ///< resolved file (mesh only; empty when missing and skip_missing)
  Vec3 scale = Vec3::Ones();
  Vec3 size = Vec3::Zero();       ///< box
  double radius = 0, length = 0;  ///< cylinder (radius, length), sphere (radius)
};

struct GeometryElement {
  std::string name;  ///< the element's name attribute (may be empty)
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< in the link frame
  Geometry geometry;
};

struct Link {
  std::string name;
  std::vector<GeometryElement> collisions;
  std::vector<GeometryElement> visuals;
};

struct Robot {
  std::string name;
  std::string path;         ///< the URDF file
  std::vector<Link> links;  ///< in document order
};

/// Parse a URDF (tinyxml2): links, their visual and collision elements, resolved mesh paths. Throws
/// Error naming the file for broken XML, a missing mesh (unless skip_missing), a bad scale (not
/// exactly three positive numbers), unknown geometry.
Robot read_robot(const std::string& urdf_path, const ResolveOptions& options,
                 bool skip_missing = false);

/// The triangles of a mesh geometry with its scale applied, in the element's own frame (apply
/// `origin` to get the link frame).
Mesh load_geometry_mesh(const Geometry& geometry, const LoadOptions& options = {});

}  // namespace safehull
