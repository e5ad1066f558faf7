// URDF element parsing shared by the reader and the rewriter (private to the urdf module).
#pragma once

#include <tinyxml2.h>

#include <string>
#include <vector>

#include "safehull/robot.hpp"

namespace safehull::urdf_xml {

/// Load an XML file; throws Error naming it with tinyxml2's message and line on broken XML.
void load_document(tinyxml2::XMLDocument& doc, const std::string& path);

/// The <robot> root element; throws Error when the document has none.
tinyxml2::XMLElement* robot_element(tinyxml2::XMLDocument& doc, const std::string& path);

/// Whitespace-separated numbers in the classic locale ("1e-3", never "1,5"); throws Error naming
/// `where` unless exactly `count` finite numbers are found.
std::vector<double> parse_numbers(const char* text, std::size_t count, const std::string& file,
                                  const std::string& where);

/// <origin xyz rpy>: the URDF convention R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Isometry3d parse_origin(const tinyxml2::XMLElement* origin, const std::string& file,
                               const std::string& where);

/// <geometry>: its first child element must be box, cylinder, sphere or mesh (as urdfdom
/// requires); mesh scale must be exactly three positive numbers. The path is left empty.
Geometry parse_geometry(const tinyxml2::XMLElement* geometry, const std::string& file,
                        const std::string& where);

}  // namespace safehull::urdf_xml
