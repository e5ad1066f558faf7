#include "shapes.hpp"

#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>
#include <utility>

namespace safehull::test {

namespace {

const double kPi = 3.14159265358979323846;

// One axis of a lattice: cell c spans [coord[c], coord[c+1]] and lies in breakpoint interval
// interval[c]. The solid's shape is decided per interval, the lattice only refines the faces.
struct Axis {
  std::vector<double> coord;
  std::vector<int> interval;
};

Axis make_axis(const std::vector<double>& breaks, double step) {
  Axis axis;
  axis.coord.push_back(breaks[0]);
  for (std::size_t i = 0; i + 1 < breaks.size(); ++i) {
    const double length = breaks[i + 1] - breaks[i];
    if (!(length > 0)) throw std::invalid_argument("shapes: breakpoints must increase");
    int n = std::max(1, static_cast<int>(std::ceil(length / step - 1e-9)));
    for (int k = 1; k <= n; ++k) {
      // The last point is the breakpoint itself, so intervals meet exactly.
      axis.coord.push_back(k == n ? breaks[i + 1] : breaks[i] + length * k / n);
      axis.interval.push_back(static_cast<int>(i));
    }
  }
  return axis;
}

// The boundary of a union of lattice cells: one quad (two triangles) per face between a filled
// and an empty cell, oriented away from the filled one. Vertices are shared through the lattice
// index, so the result is closed; it is manifold when no two filled cells touch only along an
// edge or at a corner.
Mesh lattice_solid(const Axis& x, const Axis& y, const Axis& z,
                   const std::function<bool(int, int, int)>& filled_interval) {
  const int n[3] = {static_cast<int>(x.interval.size()), static_cast<int>(y.interval.size()),
                    static_cast<int>(z.interval.size())};
  auto filled = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2]) return false;
    return filled_interval(x.interval[i], y.interval[j], z.interval[k]);
  };
  Mesh mesh;
  std::vector<int> index(static_cast<std::size_t>(n[0] + 1) * (n[1] + 1) * (n[2] + 1), -1);
  auto vertex = [&](const int c[3]) {
    std::size_t key = (static_cast<std::size_t>(c[2]) * (n[1] + 1) + c[1]) * (n[0] + 1) + c[0];
    if (index[key] < 0) {
      index[key] = static_cast<int>(mesh.vertices.size());
      mesh.vertices.emplace_back(x.coord[c[0]], y.coord[c[1]], z.coord[c[2]]);
    }
    return index[key];
  };
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        if (!filled(i, j, k)) continue;
        const int cell[3] = {i, j, k};
        for (int a = 0; a < 3; ++a)
          for (int side = 0; side < 2; ++side) {
            int nb[3] = {i, j, k};
            nb[a] += side ? 1 : -1;
            if (filled(nb[0], nb[1], nb[2])) continue;
            // Corners in the plane of the face, counter-clockwise around +e_a (e_b x e_c = e_a).
            const int b = (a + 1) % 3, c = (a + 2) % 3;
            const int offsets[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
            int quad[4];
            for (int q = 0; q < 4; ++q) {
              int p[3] = {cell[0], cell[1], cell[2]};
              p[a] += side;
              p[b] += offsets[q][0];
              p[c] += offsets[q][1];
              quad[q] = vertex(p);
            }
            if (side == 0) std::swap(quad[1], quad[3]);
            mesh.triangles.push_back({quad[0], quad[1], quad[2]});
            mesh.triangles.push_back({quad[0], quad[2], quad[3]});
          }
      }
  return mesh;
}

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("shapes: ") + what);
}

}  // namespace

Mesh icosphere(int subdivisions, double radius) {
  require(subdivisions >= 0 && subdivisions <= 9, "icosphere subdivisions out of range");
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Mesh mesh;
  const double base[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                              {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                              {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const auto& v : base) mesh.vertices.push_back(Vec3(v[0], v[1], v[2]).normalized());
  mesh.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      int id = static_cast<int>(mesh.vertices.size());
      mesh.vertices.push_back((mesh.vertices[a] + mesh.vertices[b]).normalized());
      midpoints.emplace(key, id);
      return id;
    };
    std::vector<Triangle> finer;
    finer.reserve(mesh.triangles.size() * 4);
    for (const Triangle& tri : mesh.triangles) {
      int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
          ca = midpoint(tri[2], tri[0]);
      finer.push_back({tri[0], ab, ca});
      finer.push_back({tri[1], bc, ab});
      finer.push_back({tri[2], ca, bc});
      finer.push_back({ab, bc, ca});
    }
    mesh.triangles.swap(finer);
  }
  for (Vec3& v : mesh.vertices) v *= radius;
  return mesh;
}

Mesh uv_sphere(int slices, int stacks, double radius) {
  require(slices >= 3 && stacks >= 2, "uv_sphere needs slices >= 3 and stacks >= 2");
  Mesh mesh;
  mesh.vertices.emplace_back(0, 0, radius);
  for (int i = 1; i < stacks; ++i) {
    const double theta = kPi * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double phi = 2 * kPi * j / slices;
      mesh.vertices.emplace_back(radius * std::sin(theta) * std::cos(phi),
                                 radius * std::sin(theta) * std::sin(phi),
                                 radius * std::cos(theta));
    }
  }
  const int south = static_cast<int>(mesh.vertices.size());
  mesh.vertices.emplace_back(0, 0, -radius);
  auto ring = [&](int i, int j) { return 1 + (i - 1) * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) mesh.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i + 1 < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < slices; ++j)
    mesh.triangles.push_back({south, ring(stacks - 1, j + 1), ring(stacks - 1, j)});
  return mesh;
}

Mesh torus(double R, double r, int nu, int nv) {
  require(r > 0 && r < R && nu >= 3 && nv >= 3, "torus needs 0 < r < R, nu, nv >= 3");
  Mesh mesh;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
      mesh.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u),
                                 (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  // d/du x d/dv points away from the tube's axis: (u, v) -> (u+1, v) -> (u+1, v+1) is outward.
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return mesh;
}

Mesh box(const Vec3& size, int subdivisions) {
  require(size.minCoeff() > 0 && subdivisions >= 1, "box needs a positive size");
  Axis axes[3];
  for (int a = 0; a < 3; ++a)
    axes[a] = make_axis({-size[a] / 2, size[a] / 2}, size[a] / subdivisions);
  return lattice_solid(axes[0], axes[1], axes[2], [](int, int, int) { return true; });
}

Mesh box_with_through_holes(double width, double depth, double thickness, double hole,
                            int subdivisions) {
  require(width > 0 && depth > 0 && thickness > 0 && hole > 0 && subdivisions >= 1,
          "box_with_through_holes needs positive sizes");
  require(hole < depth && hole < width / 2, "box_with_through_holes: holes do not fit");
  const double w = width / 2, c = width / 4, h = hole / 2;
  const double step = thickness / subdivisions;
  Axis x = make_axis({-w, -c - h, -c + h, c - h, c + h, w}, step);
  Axis y = make_axis({-depth / 2, -h, h, depth / 2}, step);
  Axis z = make_axis({-thickness / 2, thickness / 2}, step);
  return lattice_solid(x, y, z,
                       [](int ix, int iy, int) { return !(iy == 1 && (ix == 1 || ix == 3)); });
}

Mesh thin_plate(double width, double height, double thickness, int subdivisions) {
  require(width > 0 && height > 0 && thickness > 0 && subdivisions >= 1,
          "thin_plate needs positive sizes");
  Axis x = make_axis({-width / 2, width / 2}, width / subdivisions);
  Axis y = make_axis({-height / 2, height / 2}, height / subdivisions);
  Axis z = make_axis({-thickness / 2, thickness / 2}, thickness);
  return lattice_solid(x, y, z, [](int, int, int) { return true; });
}

Mesh extrude_cells(const std::vector<std::string>& rows, double cell, double height,
                   int subdivisions) {
  require(!rows.empty() && cell > 0 && height > 0 && subdivisions >= 1,
          "extrude_cells needs a footprint and positive sizes");
  std::size_t columns = 0;
  for (const std::string& row : rows) columns = std::max(columns, row.size());
  const int nx = static_cast<int>(columns), ny = static_cast<int>(rows.size());
  std::vector<double> bx, by;
  for (int i = 0; i <= nx; ++i) bx.push_back((i - nx / 2.0) * cell);
  for (int j = 0; j <= ny; ++j) by.push_back((j - ny / 2.0) * cell);
  const double step = cell / subdivisions;
  Axis x = make_axis(bx, step), y = make_axis(by, step);
  Axis z = make_axis({-height / 2, height / 2}, step);
  auto at = [&](int ix, int iy) {
    if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return false;
    const std::string& row = rows[ny - 1 - iy];  // row 0 is the top (largest y)
    return static_cast<std::size_t>(ix) < row.size() && row[ix] == '#';
  };
  for (int iy = 0; iy + 1 < ny; ++iy)
    for (int ix = 0; ix + 1 < nx; ++ix) {
      const bool a = at(ix, iy), b = at(ix + 1, iy), c = at(ix, iy + 1), d = at(ix + 1, iy + 1);
      require(!((a && d && !b && !c) || (b && c && !a && !d)),
              "extrude_cells: cells touching only at a corner");
    }
  return lattice_solid(x, y, z, [&](int ix, int iy, int) { return at(ix, iy); });
}

std::vector<std::string> l_footprint() {
  return {"#..", "#..", "###"};
}
std::vector<std::string> u_footprint() {
  return {"#.#", "#.#", "###"};
}
std::vector<std::string> fork_footprint() {
  return {"#.#.#", "#.#.#", "#.#.#", "#####", "..#..", "..#.."};
}

Mesh l_shape(double cell, double height, int subdivisions) {
  return extrude_cells(l_footprint(), cell, height, subdivisions);
}
Mesh u_shape(double cell, double height, int subdivisions) {
  return extrude_cells(u_footprint(), cell, height, subdivisions);
}
Mesh fork_shape(double cell, double height, int subdivisions) {
  return extrude_cells(fork_footprint(), cell, height, subdivisions);
}

Mesh hollow_box(double outer, double inner, int subdivisions) {
  require(inner > 0 && inner < outer && subdivisions >= 1, "hollow_box needs 0 < inner < outer");
  Axis a = make_axis({-outer / 2, -inner / 2, inner / 2, outer / 2}, outer / subdivisions);
  return lattice_solid(a, a, a, [](int i, int j, int k) { return !(i == 1 && j == 1 && k == 1); });
}

Mesh open_box(double outer, double inner, int subdivisions) {
  require(inner > 0 && inner < outer && subdivisions >= 1, "open_box needs 0 < inner < outer");
  Axis a = make_axis({-outer / 2, -inner / 2, inner / 2, outer / 2}, outer / subdivisions);
  return lattice_solid(a, a, a, [](int i, int j, int k) { return !(i == 1 && j == 1 && k >= 1); });
}

Mesh translated(Mesh mesh, const Vec3& offset) {
  for (Vec3& v : mesh.vertices) v += offset;
  return mesh;
}

Mesh scaled(Mesh mesh, double factor) {
  for (Vec3& v : mesh.vertices) v *= factor;
  return mesh;
}

Mesh inverted(Mesh mesh) {
  for (Triangle& t : mesh.triangles) std::swap(t[1], t[2]);
  return mesh;
}

Mesh merged(const Mesh& a, const Mesh& b) {
  Mesh out = a;
  const int offset = static_cast<int>(a.vertices.size());
  out.vertices.insert(out.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Triangle t : b.triangles) {
    for (int& i : t) i += offset;
    out.triangles.push_back(t);
  }
  return out;
}

Mesh cut_above(Mesh mesh, double z) {
  std::vector<Triangle> kept;
  for (const Triangle& t : mesh.triangles)
    if (mesh.vertices[t[0]].z() + mesh.vertices[t[1]].z() + mesh.vertices[t[2]].z() < 3 * z)
      kept.push_back(t);
  mesh.triangles = std::move(kept);
  // A vertex no triangle uses is none of the input's: it would only count in input_vertices.
  std::vector<int> index(mesh.vertices.size(), -1);
  std::vector<Vec3> used;
  for (Triangle& t : mesh.triangles)
    for (int& v : t) {
      if (index[v] < 0) {
        index[v] = int(used.size());
        used.push_back(mesh.vertices[v]);
      }
      v = index[v];
    }
  mesh.vertices = std::move(used);
  return mesh;
}

}  // namespace safehull::test
