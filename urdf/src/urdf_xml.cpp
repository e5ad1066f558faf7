#include "urdf_xml.hpp"

#include <cmath>
#include <locale>
#include <sstream>

#include "safehull/error.hpp"

namespace safehull::urdf_xml {

void load_document(tinyxml2::XMLDocument& doc, const std::string& path) {
  tinyxml2::XMLError status = doc.LoadFile(path.c_str());
  if (status == tinyxml2::XML_ERROR_FILE_NOT_FOUND ||
      status == tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED)
    throw Error(path, "cannot open the URDF");
  if (status != tinyxml2::XML_SUCCESS) {
    std::string message = doc.ErrorStr() ? doc.ErrorStr() : "unknown error";
    throw Error(path, "broken XML: " + message);
  }
}

tinyxml2::XMLElement* robot_element(tinyxml2::XMLDocument& doc, const std::string& path) {
  tinyxml2::XMLElement* root = doc.RootElement();
  if (!root || std::string(root->Name()) != "robot")
    throw Error(path, "not a URDF: the root element is not <robot>");
  return root;
}

std::vector<double> parse_numbers(const char* text, std::size_t count, const std::string& file,
                                  const std::string& where) {
  std::vector<double> out;
  std::istringstream in(text ? text : "");
  in.imbue(std::locale::classic());
  std::string token;
  while (in >> token) {
    std::istringstream number(token);
    number.imbue(std::locale::classic());
    double v = 0;
    number >> v;
    if (number.fail() || !number.eof() || !std::isfinite(v))
      throw Error(file, where + ": '" + token + "' is not a number");
    if (std::abs(v) > kMaxCoordinate)  // lengths squared and multiplied must stay finite
      throw Error(file, where + ": '" + token + "' is beyond 1e18 in magnitude");
    out.push_back(v);
  }
  if (out.size() != count)
    throw Error(file, where + ": expected " + std::to_string(count) + " numbers, got '" +
                          std::string(text ? text : "") + "'");
  return out;
}

Eigen::Isometry3d parse_origin(const tinyxml2::XMLElement* origin, const std::string& file,
                               const std::string& where) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (const char* xyz = origin->Attribute("xyz")) {
    auto v = parse_numbers(xyz, 3, file, where + " origin xyz");
    t.translation() = Vec3(v[0], v[1], v[2]);
  }
  if (const char* rpy = origin->Attribute("rpy")) {
    auto v = parse_numbers(rpy, 3, file, where + " origin rpy");
    t.linear() = (Eigen::AngleAxisd(v[2], Vec3::UnitZ()) * Eigen::AngleAxisd(v[1], Vec3::UnitY()) *
                  Eigen::AngleAxisd(v[0], Vec3::UnitX()))
                     .toRotationMatrix();
  }
  return t;
}

static double positive(const tinyxml2::XMLElement* e, const char* attribute,
                       const std::string& file, const std::string& where) {
  const char* text = e->Attribute(attribute);
  if (!text) throw Error(file, where + ": <" + e->Name() + "> has no " + attribute + " attribute");
  double v = parse_numbers(text, 1, file, where + " " + e->Name() + " " + attribute)[0];
  if (!(v > 0)) throw Error(file, where + ": " + e->Name() + " " + attribute + " must be positive");
  return v;
}

Geometry parse_geometry(const tinyxml2::XMLElement* geometry, const std::string& file,
                        const std::string& where) {
  const tinyxml2::XMLElement* shape = geometry->FirstChildElement();
  if (!shape) throw Error(file, where + ": empty <geometry>");
  Geometry g;
  std::string kind = shape->Name();
  if (kind == "mesh") {
    g.kind = Geometry::Kind::mesh;
    const char* filename = shape->Attribute("filename");
    if (!filename || !*filename) throw Error(file, where + ": <mesh> has no filename");
    g.filename = filename;
    if (const char* scale = shape->Attribute("scale")) {
      auto v = parse_numbers(scale, 3, file, where + " mesh scale");
      if (!(v[0] > 0 && v[1] > 0 && v[2] > 0))
        throw Error(file, where + ": mesh scale '" + scale + "' must be three positive numbers");
      g.scale = Vec3(v[0], v[1], v[2]);
    }
  } else if (kind == "box") {
    g.kind = Geometry::Kind::box;
    const char* size = shape->Attribute("size");
    if (!size) throw Error(file, where + ": <box> has no size");
    auto v = parse_numbers(size, 3, file, where + " box size");
    if (!(v[0] > 0 && v[1] > 0 && v[2] > 0))
      throw Error(file, where + ": box size must be three positive numbers");
    g.size = Vec3(v[0], v[1], v[2]);
  } else if (kind == "cylinder") {
    g.kind = Geometry::Kind::cylinder;
    g.radius = positive(shape, "radius", file, where);
    g.length = positive(shape, "length", file, where);
  } else if (kind == "sphere") {
    g.kind = Geometry::Kind::sphere;
    g.radius = positive(shape, "radius", file, where);
  } else {
    throw Error(file, where + ": unknown geometry <" + kind +
                          "> (urdfdom accepts box, cylinder, sphere, mesh)");
  }
  return g;
}

}  // namespace safehull::urdf_xml
