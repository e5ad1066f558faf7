// Reading URDFs the way urdfdom and ROS tools read them: the same required fields, classic-locale
// numbers, package:// through explicit maps, the environment, then the file system.
#include "safehull/robot.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <locale>
#include <sstream>

#include "safehull/error.hpp"
#include "urdf_xml.hpp"

namespace fs = std::filesystem;

namespace safehull {

namespace {

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

// The <name> of a package.xml, or empty; a tiny parse so that a folder named differently from
// its package (common in checkouts) still resolves.
std::string package_xml_name(const fs::path& dir) {
  fs::path manifest = dir / "package.xml";
  if (!is_file(manifest)) return "";
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(manifest.string().c_str()) != tinyxml2::XML_SUCCESS) return "";
  const tinyxml2::XMLElement* root = doc.FirstChildElement("package");
  const tinyxml2::XMLElement* name = root ? root->FirstChildElement("name") : nullptr;
  if (!name || !name->GetText()) return "";
  std::string text = name->GetText();
  size_t b = text.find_first_not_of(" \t\r\n"), e = text.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? "" : text.substr(b, e - b + 1);
}

bool is_package_dir(const fs::path& dir, const std::string& name) {
  if (!is_file(dir / "package.xml")) return false;
  return dir.filename() == name || package_xml_name(dir) == name;
}

std::vector<std::string> split_paths(const char* value) {
  std::vector<std::string> out;
  if (!value) return out;
  std::string s = value;
  size_t start = 0;
  while (start <= s.size()) {
    size_t end = s.find(':', start);
    if (end == std::string::npos) end = s.size();
    if (end > start) out.push_back(s.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

// rospack crawls ROS_PACKAGE_PATH entries for package.xml files; a bounded depth keeps a huge
// workspace from stalling us while still finding src/<repo>/<package> layouts.
fs::path crawl_for_package(const fs::path& root, const std::string& name, int depth) {
  if (is_package_dir(root, name)) return root;
  if (depth == 0 || !is_dir(root)) return {};
  std::vector<fs::path> children;
  std::error_code ec;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_directory(ec) && it->path().filename().string()[0] != '.')
      children.push_back(it->path());
  }
  std::sort(children.begin(), children.end());  // stable answer when two packages share a name
  for (const fs::path& child : children) {
    fs::path found = crawl_for_package(child, name, depth - 1);
    if (!found.empty()) return found;
  }
  return {};
}

std::string percent_decode(const std::string& s) {
  std::string out;
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out.push_back(char(hex(s[i + 1]) * 16 + hex(s[i + 2])));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

fs::path resolve_package(const std::string& package, const std::string& rest,
                         const fs::path& urdf_dir, const ResolveOptions& options,
                         std::vector<std::string>& tried) {
  auto attempt = [&](const fs::path& dir) -> bool {
    fs::path p = dir / rest;
    tried.push_back(p.string());
    return is_file(p);
  };
  for (const auto& [name, dir] : options.package_paths)
    if (name == package && attempt(dir)) return fs::path(dir) / rest;
  if (options.use_environment) {
    for (const std::string& entry : split_paths(std::getenv("ROS_PACKAGE_PATH"))) {
      fs::path dir = crawl_for_package(entry, package, 3);
      if (!dir.empty() && attempt(dir)) return dir / rest;
    }
    for (const std::string& prefix : split_paths(std::getenv("AMENT_PREFIX_PATH"))) {
      fs::path dir = fs::path(prefix) / "share" / package;
      if (attempt(dir)) return dir / rest;
    }
  }
  if (options.search_upward) {
    std::error_code ec;
    fs::path dir = fs::absolute(urdf_dir, ec).lexically_normal();
    for (;;) {
      if (is_package_dir(dir, package) && attempt(dir)) return dir / rest;
      if (is_package_dir(dir / package, package) && attempt(dir / package))
        return dir / package / rest;
      if (!dir.has_relative_path()) break;
      fs::path parent = dir.parent_path();
      if (parent == dir) break;
      dir = parent;
    }
  }
  return {};
}

}  // namespace

std::string resolve_mesh_path(const std::string& filename, const std::string& urdf_path,
                              const ResolveOptions& options) {
  fs::path urdf_dir = fs::path(urdf_path).parent_path();
  if (urdf_dir.empty()) urdf_dir = ".";
  std::vector<std::string> tried;
  fs::path found;
  const std::string package_scheme = "package://", file_scheme = "file://";
  if (filename.empty()) throw Error(urdf_path, "empty mesh filename");
  if (filename.compare(0, package_scheme.size(), package_scheme) == 0) {
    std::string rest = filename.substr(package_scheme.size());
    size_t slash = rest.find('/');
    if (slash == std::string::npos || slash == 0)
      throw Error(urdf_path, "mesh '" + filename + "': malformed package:// URI");
    found =
        resolve_package(rest.substr(0, slash), rest.substr(slash + 1), urdf_dir, options, tried);
  } else if (filename.compare(0, file_scheme.size(), file_scheme) == 0) {
    std::string rest = filename.substr(file_scheme.size());
    if (rest.compare(0, 9, "localhost") == 0) rest = rest.substr(9);
    fs::path p = percent_decode(rest);
    if (p.is_relative()) p = urdf_dir / p;
    tried.push_back(p.string());
    if (is_file(p)) found = p;
  } else {
    fs::path p = filename;
    if (p.is_relative()) p = urdf_dir / p;
    tried.push_back(p.string());
    if (is_file(p)) found = p;
  }
  if (found.empty()) {
    std::string message = "mesh '" + filename + "' not found";
    if (!tried.empty()) {
      message += " (tried";
      for (size_t i = 0; i < tried.size() && i < 4; ++i) message += " " + tried[i];
      if (tried.size() > 4) message += " ...";
      message += ")";
    } else {
      message += " (no package path for it: use --package-path NAME=DIR)";
    }
    throw Error(urdf_path, message);
  }
  return found.lexically_normal().string();
}

namespace {

void read_geometry(const tinyxml2::XMLElement* element, const std::string& where,
                   const std::string& urdf_path, const ResolveOptions& options, bool skip_missing,
                   GeometryElement& out) {
  const char* name = element->Attribute("name");
  out.name = name ? name : "";
  if (const tinyxml2::XMLElement* origin = element->FirstChildElement("origin"))
    out.origin = urdf_xml::parse_origin(origin, urdf_path, where);
  const tinyxml2::XMLElement* geometry = element->FirstChildElement("geometry");
  if (!geometry) throw Error(urdf_path, where + ": no <geometry>");
  out.geometry = urdf_xml::parse_geometry(geometry, urdf_path, where);
  if (out.geometry.kind == Geometry::Kind::mesh) {
    try {
      out.geometry.path = resolve_mesh_path(out.geometry.filename, urdf_path, options);
    } catch (const Error& e) {
      if (!skip_missing) throw Error(urdf_path, where + ": " + e.problem());
    }
  }
}

}  // namespace

Robot read_robot(const std::string& urdf_path, const ResolveOptions& options, bool skip_missing) {
  tinyxml2::XMLDocument doc;
  urdf_xml::load_document(doc, urdf_path);
  const tinyxml2::XMLElement* root = urdf_xml::robot_element(doc, urdf_path);
  Robot robot;
  robot.path = urdf_path;
  robot.name = root->Attribute("name") ? root->Attribute("name") : "";
  for (const tinyxml2::XMLElement* link = root->FirstChildElement("link"); link;
       link = link->NextSiblingElement("link")) {
    Link out;
    const char* name = link->Attribute("name");
    if (!name || !*name) throw Error(urdf_path, "a <link> has no name");
    out.name = name;
    for (const char* kind : {"collision", "visual"}) {
      auto& list = std::string(kind) == "collision" ? out.collisions : out.visuals;
      int index = 0;
      for (const tinyxml2::XMLElement* e = link->FirstChildElement(kind); e;
           e = e->NextSiblingElement(kind), ++index) {
        GeometryElement element;
        std::string where =
            "link '" + out.name + "' " + kind + " " + std::to_string(index) +
            (e->Attribute("name") ? " '" + std::string(e->Attribute("name")) + "'" : "");
        read_geometry(e, where, urdf_path, options, skip_missing, element);
        list.push_back(std::move(element));
      }
    }
    robot.links.push_back(std::move(out));
  }
  return robot;
}

Mesh load_geometry_mesh(const Geometry& geometry, const LoadOptions& options) {
  if (geometry.kind != Geometry::Kind::mesh) throw Error(geometry.filename, "not a mesh geometry");
  if (geometry.path.empty()) throw Error(geometry.filename, "mesh file not resolved");
  Mesh mesh = load_mesh(geometry.path, options);
  for (Vec3& v : mesh.vertices) v = v.cwiseProduct(geometry.scale);
  check_coordinates(mesh, geometry.path);
  return mesh;
}

}  // namespace safehull
