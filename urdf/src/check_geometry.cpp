// FCL geometry of one link for safehull check: meshes as BVHModel<OBBRSS> or validated
// fcl::Convex, primitives as FCL shapes, plus what the probes need (inside tests, a surface to
// sample, a bounding box).
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/math/bv/OBBRSS.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "check_detail.hpp"
#include "safehull/error.hpp"

namespace safehull::check_detail {

namespace {

std::string describe(const GeometryElement& element) {
  std::string what =
      element.geometry.filename.empty() ? std::string("primitive") : element.geometry.filename;
  if (!element.name.empty()) what = "'" + element.name + "' (" + what + ")";
  return what;
}

std::string format_g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Keep only referenced vertices: fcl::Convex takes the support over every vertex it is given.
Mesh compact(const Mesh& in) {
  Mesh out;
  std::vector<int> map(in.vertices.size(), -1);
  out.triangles.reserve(in.triangles.size());
  for (const Triangle& t : in.triangles) {
    Triangle r;
    for (int k = 0; k < 3; ++k) {
      int& m = map[t[k]];
      if (m < 0) {
        m = int(out.vertices.size());
        out.vertices.push_back(in.vertices[t[k]]);
      }
      r[k] = m;
    }
    out.triangles.push_back(r);
  }
  return out;
}

// Largest height of a vertex above the plane of any triangle: 0 (to rounding) for a convex mesh.
double convexity_defect(const Mesh& mesh) {
  double worst = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    Vec3 n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    double len = n.norm();
    if (!(len > 0)) continue;  // sliver: its neighbours carry the plane
    n /= len;
    for (const Vec3& v : mesh.vertices) worst = std::max(worst, n.dot(v - a));
  }
  return worst;
}

std::shared_ptr<fcl::CollisionGeometry<double>> make_bvh(const Mesh& mesh) {
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSS<double>>>();
  std::vector<fcl::Vector3<double>> points(mesh.vertices.begin(), mesh.vertices.end());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const Triangle& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
  model->beginModel(int(triangles.size()), int(points.size()));
  model->addSubModel(points, triangles);
  model->endModel();
  model->computeLocalAABB();
  return model;
}

// fcl::Convex of a closed convex mesh, or null with the reason in `why`.
std::shared_ptr<fcl::CollisionGeometry<double>> make_convex(const Mesh& mesh, std::string& why) {
  Topology topology = analyse_topology(mesh);
  if (topology.boundary_edges || topology.nonmanifold_edges || topology.misoriented_edges ||
      topology.nonmanifold_vertices) {
    why = "not closed (" + std::to_string(topology.boundary_edges) + " boundary, " +
          std::to_string(topology.nonmanifold_edges) + " non-manifold, " +
          std::to_string(topology.misoriented_edges) + " misoriented edges)";
    return nullptr;
  }
  if (topology.components != 1) {
    why = std::to_string(topology.components) + " components";
    return nullptr;
  }
  // Relative to the mesh's own size: the converter writes OBJ with exact doubles, so a true hull
  // is convex to rounding; FCL would silently use the hull of the vertices of anything else.
  double defect = convexity_defect(mesh);
  if (defect > 1e-9 * std::max(diagonal(mesh), 1e-300)) {
    why = "not convex (a vertex " + format_g(defect) + " m above a face plane)";
    return nullptr;
  }
  auto vertices = std::make_shared<std::vector<fcl::Vector3<double>>>(mesh.vertices.begin(),
                                                                      mesh.vertices.end());
  auto faces = std::make_shared<std::vector<int>>();
  faces->reserve(4 * mesh.triangles.size());
  for (const Triangle& t : mesh.triangles) faces->insert(faces->end(), {3, t[0], t[1], t[2]});
  auto convex =
      std::make_shared<fcl::Convex<double>>(vertices, int(mesh.triangles.size()), faces, false);
  double volume = convex->computeVolume();
  if (!(volume > 0)) {
    why = "volume " + format_g(volume) + " (inverted or flat)";
    return nullptr;
  }
  convex->computeLocalAABB();
  return convex;
}

void add_triangle(Mesh& mesh, const Vec3& a, const Vec3& b, const Vec3& c) {
  int base = int(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), {a, b, c});
  mesh.triangles.push_back({base, base + 1, base + 2});
}

// A coarse triangulation of a primitive in its own frame, only to place probes near it.
Mesh tessellate(const Geometry& g) {
  Mesh mesh;
  const double pi = 3.14159265358979323846;
  if (g.kind == Geometry::Kind::box) {
    Vec3 h = 0.5 * g.size;
    for (int axis = 0; axis < 3; ++axis)
      for (int sign = -1; sign <= 1; sign += 2) {
        int u = (axis + 1) % 3, v = (axis + 2) % 3;
        Vec3 c[4];
        for (int k = 0; k < 4; ++k) {
          c[k][axis] = sign * h[axis];
          c[k][u] = ((k == 1 || k == 2) ? 1 : -1) * h[u];
          c[k][v] = (k >= 2 ? 1 : -1) * h[v] * sign;
        }
        add_triangle(mesh, c[0], c[1], c[2]);
        add_triangle(mesh, c[0], c[2], c[3]);
      }
  } else if (g.kind == Geometry::Kind::sphere) {
    const int rings = 8, segments = 16;
    auto at = [&](int i, int j) {
      double theta = pi * i / rings, phi = 2 * pi * j / segments;
      return Vec3(g.radius * std::sin(theta) * std::cos(phi),
                  g.radius * std::sin(theta) * std::sin(phi), g.radius * std::cos(theta));
    };
    for (int i = 0; i < rings; ++i)
      for (int j = 0; j < segments; ++j) {
        if (i > 0) add_triangle(mesh, at(i, j), at(i + 1, j), at(i, j + 1));
        if (i + 1 < rings) add_triangle(mesh, at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
      }
  } else if (g.kind == Geometry::Kind::cylinder) {
    const int segments = 24;
    double z = 0.5 * g.length;
    for (int j = 0; j < segments; ++j) {
      double a0 = 2 * pi * j / segments, a1 = 2 * pi * (j + 1) / segments;
      Vec3 p0(g.radius * std::cos(a0), g.radius * std::sin(a0), 0);
      Vec3 p1(g.radius * std::cos(a1), g.radius * std::sin(a1), 0);
      Vec3 up(0, 0, z);
      add_triangle(mesh, p0 - up, p1 - up, p1 + up);
      add_triangle(mesh, p0 - up, p1 + up, p0 + up);
      add_triangle(mesh, up, p0 + up, p1 + up);
      add_triangle(mesh, -up, p1 - up, p0 - up);
    }
  }
  return mesh;
}

Vec3 local_half_extent(const Geometry& g) {
  if (g.kind == Geometry::Kind::box) return 0.5 * g.size;
  if (g.kind == Geometry::Kind::sphere) return Vec3::Constant(g.radius);
  return Vec3(g.radius, g.radius, 0.5 * g.length);
}

void grow(Box& box, bool& first, const Vec3& p) {
  if (first) {
    box.min = box.max = p;
    first = false;
  } else {
    box.min = box.min.cwiseMin(p);
    box.max = box.max.cwiseMax(p);
  }
}

}  // namespace

LinkGeometry build_link_geometry(const std::vector<GeometryElement>& elements, bool convex_meshes) {
  LinkGeometry out;
  bool first = true;
  for (const GeometryElement& element : elements) {
    const Geometry& g = element.geometry;
    Element e;
    e.pose = element.origin;
    Mesh surface;
    if (g.kind == Geometry::Kind::mesh) {
      if (g.path.empty()) {
        out.notes.push_back(describe(element) + ": mesh not found, skipped");
        continue;
      }
      // Exact welding only: a tolerant weld would move the original's vertices by up to its
      // tolerance, far more than the check's own tolerance.
      LoadOptions exact;
      exact.weld_tolerance = 0.0;
      Mesh mesh = compact(load_geometry_mesh(g, exact));
      out.summary.triangles += mesh.triangles.size();
      out.summary.vertices += mesh.vertices.size();
      std::string why;
      if (convex_meshes) e.geometry = make_convex(mesh, why);
      if (e.geometry) {
        e.type = Element::Type::convex;
        ++out.summary.convex;
      } else {
        e.type = Element::Type::bvh;
        e.geometry = make_bvh(mesh);
        ++out.summary.bvh;
        if (convex_meshes)
          out.notes.push_back(describe(element) + ": " + why + ", used as BVHModel");
        // The inside test may weld tolerantly: it only decides for points that are clear of the
        // surface by at least a probe's size.
        Mesh welded = mesh;
        weld_vertices(welded, 1e-6 * diagonal(mesh));
        Topology t = analyse_topology(welded);
        if (!t.boundary_edges && !t.nonmanifold_edges && !t.misoriented_edges &&
            !welded.triangles.empty()) {
          e.solid = std::make_shared<SolidMesh>(std::move(welded));
          ++out.summary.solid;
        } else {
          out.notes.push_back(describe(element) + ": open or non-manifold (" +
                              std::to_string(t.boundary_edges) + " boundary, " +
                              std::to_string(t.nonmanifold_edges) +
                              " non-manifold edges), checked as a surface");
        }
      }
      surface = std::move(mesh);
    } else {
      e.type = Element::Type::primitive;
      ++out.summary.primitives;
      if (g.kind == Geometry::Kind::box)
        e.geometry = std::make_shared<fcl::Box<double>>(g.size.x(), g.size.y(), g.size.z());
      else if (g.kind == Geometry::Kind::sphere)
        e.geometry = std::make_shared<fcl::Sphere<double>>(g.radius);
      else
        e.geometry = std::make_shared<fcl::Cylinder<double>>(g.radius, g.length);
      e.geometry->computeLocalAABB();
      surface = tessellate(g);
      Vec3 h = local_half_extent(g);
      bool first_corner = true;
      for (int k = 0; k < 8; ++k) {
        Vec3 corner = element.origin * Vec3((k & 1) ? h.x() : -h.x(), (k & 2) ? h.y() : -h.y(),
                                            (k & 4) ? h.z() : -h.z());
        grow(out.box, first, corner);
        grow(e.box, first_corner, corner);
      }
    }
    int base = int(out.surface.vertices.size());
    bool first_vertex = true;
    for (const Vec3& v : surface.vertices) {
      Vec3 p = element.origin * v;
      out.surface.vertices.push_back(p);
      if (g.kind == Geometry::Kind::mesh) {
        grow(out.box, first, p);
        grow(e.box, first_vertex, p);
      }
    }
    for (const Triangle& t : surface.triangles)
      out.surface.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    e.centre = 0.5 * (e.box.min + e.box.max);
    if (e.type == Element::Type::convex)
      e.points.assign(out.surface.vertices.begin() + base, out.surface.vertices.end());
    if (g.kind == Geometry::Kind::mesh) {
      for (std::size_t k = std::size_t(base); k < out.surface.vertices.size(); ++k)
        e.radius = std::max(e.radius, (out.surface.vertices[k] - e.centre).norm());
    } else {
      e.radius = 0.5 * (e.box.max - e.box.min).norm();  // a tessellation lies inside the shape
    }
    e.radius *= 1 + 1e-12;  // the sphere is a lower bound: round outward
    out.elements.push_back(std::move(e));
  }
  out.summary.elements = out.elements.size();
  out.empty = out.elements.empty();
  double total = 0;
  out.cdf.reserve(out.surface.triangles.size());
  for (const Triangle& t : out.surface.triangles) {
    const Vec3& a = out.surface.vertices[t[0]];
    total += 0.5 * (out.surface.vertices[t[1]] - a).cross(out.surface.vertices[t[2]] - a).norm();
    out.cdf.push_back(total);
  }
  return out;
}

double element_support(const Element& e, const Vec3& u) {
  if (e.points.empty()) return u.dot(e.centre) + e.radius * u.norm();
  double best = -std::numeric_limits<double>::infinity();
  for (const Vec3& p : e.points) best = std::max(best, u.dot(p));
  return best;
}

double axis_gap(const Element& a, const Element& b, const Eigen::Isometry3d& pose,
                const Vec3& axis) {
  // The lowest point of the moved b along the axis: u.t - max over b of (-R^T u).x.
  double low_b =
      axis.dot(pose.translation()) - element_support(b, -(pose.linear().transpose() * axis));
  return std::max(low_b - element_support(a, axis), 0.0);
}

SurfaceSample sample_surface(const LinkGeometry& geometry, double u0, double u1, double u2) {
  SurfaceSample s{Vec3::Zero(), Vec3::UnitZ()};
  if (geometry.cdf.empty() || !(geometry.cdf.back() > 0)) return s;
  double target = u0 * geometry.cdf.back();
  std::size_t i = std::size_t(std::upper_bound(geometry.cdf.begin(), geometry.cdf.end(), target) -
                              geometry.cdf.begin());
  i = std::min(i, geometry.cdf.size() - 1);
  const Triangle& t = geometry.surface.triangles[i];
  const Vec3& a = geometry.surface.vertices[t[0]];
  const Vec3& b = geometry.surface.vertices[t[1]];
  const Vec3& c = geometry.surface.vertices[t[2]];
  double r = std::sqrt(u1);
  s.point = (1 - r) * a + r * (1 - u2) * b + r * u2 * c;
  Vec3 n = (b - a).cross(c - a);
  if (n.norm() > 0) s.normal = n.normalized();
  return s;
}

}  // namespace safehull::check_detail
