// Winding numbers (exact and hierarchical) and deterministic sampling.
#include <algorithm>
#include <cmath>
#include <random>

#include "checkers.hpp"
#include "parallel.hpp"

namespace safehull::test {

namespace {
const double kPi = 3.14159265358979323846;
}

double solid_angle(const Vec3& a0, const Vec3& b0, const Vec3& c0, const Vec3& p) {
  const Vec3 a = a0 - p, b = b0 - p, c = c0 - p;
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double det = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2.0 * std::atan2(det, den);
}

double winding_number(const Mesh& mesh, const Vec3& p) {
  double sum = 0.0;
  for (const Triangle& t : mesh.triangles)
    sum += solid_angle(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]], p);
  return sum / (4.0 * kPi);
}

// ---- Hierarchy ----------------------------------------------------------------------------

struct WindingNumber::Tree {
  struct Node {
    Vec3 lo, hi, centre;
    int begin = 0, end = 0;           // triangle range in `order`
    int left = -1, right = -1;        // children, -1 for a leaf
    int fan_begin = 0, fan_end = -1;  // boundary edges in `fan`; fan_end < 0: no fan stored
  };
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;  // in tree order
  std::vector<Node> nodes;
  std::vector<std::array<int, 2>> fan;  // directed boundary edges of the nodes that keep one
  bool closed = false;  // every edge cancels: the winding number is a signed crossing count
  double scale = 0.0;   // bounding-box diagonal

  static constexpr int kLeaf = 8;

  // Net directed boundary of a set of edges: opposite edges cancel, what is left is the boundary
  // of the triangles as they orient it (an edge used twice in one direction stays twice).
  static std::vector<std::array<int, 2>> net_boundary(std::vector<std::array<int, 2>> edges) {
    std::vector<std::array<int, 3>> keyed;  // (lo, hi, +1 when lo -> hi)
    keyed.reserve(edges.size());
    for (const auto& e : edges)
      keyed.push_back(e[0] < e[1] ? std::array<int, 3>{e[0], e[1], 1}
                                  : std::array<int, 3>{e[1], e[0], -1});
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::array<int, 2>> out;
    for (std::size_t i = 0; i < keyed.size();) {
      std::size_t j = i;
      int net = 0;
      while (j < keyed.size() && keyed[j][0] == keyed[i][0] && keyed[j][1] == keyed[i][1])
        net += keyed[j++][2];
      for (int k = 0; k < std::abs(net); ++k)
        out.push_back(net > 0 ? std::array<int, 2>{keyed[i][0], keyed[i][1]}
                              : std::array<int, 2>{keyed[i][1], keyed[i][0]});
      i = j;
    }
    return out;
  }

  std::vector<std::array<int, 2>> build(int node, std::vector<Vec3>& centroids) {
    Node& n0 = nodes[node];
    Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
    Vec3 clo = lo, chi = hi;
    for (int t = n0.begin; t < n0.end; ++t) {
      for (int i : triangles[t]) {
        lo = lo.cwiseMin(vertices[i]);
        hi = hi.cwiseMax(vertices[i]);
      }
      clo = clo.cwiseMin(centroids[t]);
      chi = chi.cwiseMax(centroids[t]);
    }
    n0.lo = lo;
    n0.hi = hi;
    n0.centre = (lo + hi) / 2;
    std::vector<std::array<int, 2>> boundary;
    const int count = n0.end - n0.begin;
    if (count <= kLeaf) {
      for (int t = n0.begin; t < n0.end; ++t)
        for (int k = 0; k < 3; ++k)
          boundary.push_back({triangles[t][k], triangles[t][(k + 1) % 3]});
      return net_boundary(std::move(boundary));
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const int begin = n0.begin, end = n0.end, mid = begin + count / 2;
    // Sort a permutation with a total order (coordinate, then index): a deterministic split.
    std::vector<int> perm(count);
    for (int i = 0; i < count; ++i) perm[i] = begin + i;
    std::nth_element(perm.begin(), perm.begin() + (mid - begin), perm.end(), [&](int a, int b) {
      return centroids[a][axis] != centroids[b][axis] ? centroids[a][axis] < centroids[b][axis]
                                                      : a < b;
    });
    std::vector<Triangle> tris(count);
    std::vector<Vec3> cents(count);
    for (int i = 0; i < count; ++i) {
      tris[i] = triangles[perm[i]];
      cents[i] = centroids[perm[i]];
    }
    std::copy(tris.begin(), tris.end(), triangles.begin() + begin);
    std::copy(cents.begin(), cents.end(), centroids.begin() + begin);
    const int left = static_cast<int>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[left].begin = begin;
    nodes[left].end = mid;
    nodes[left + 1].begin = mid;
    nodes[left + 1].end = end;
    nodes[node].left = left;
    nodes[node].right = left + 1;
    boundary = build(left, centroids);
    std::vector<std::array<int, 2>> right = build(left + 1, centroids);
    boundary.insert(boundary.end(), right.begin(), right.end());
    boundary = net_boundary(std::move(boundary));
    // A fan is worth keeping only when it is cheaper than the triangles it replaces.
    if (boundary.size() < static_cast<std::size_t>(count)) {
      nodes[node].fan_begin = static_cast<int>(fan.size());
      fan.insert(fan.end(), boundary.begin(), boundary.end());
      nodes[node].fan_end = static_cast<int>(fan.size());
    }
    return boundary;
  }

  // Signed crossings of the ray p + t d (t > 0) with the triangles: +1 leaving through a front
  // side, -1 entering. For a closed mesh this is the winding number, exactly, when the ray is in
  // general position; false when a hit is too near an edge, a vertex, p itself or the ray runs
  // along a triangle's plane (then another direction is tried).
  bool crossings(const Vec3& p, const Vec3& d, double& w) const {
    const Vec3 inv = d.cwiseInverse();
    const double margin = 1e-9, near = 1e-10 * scale;
    int count = 0;
    int stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top) {
      const Node& n = nodes[stack[--top]];
      // Slab test against [lo, hi] for t in [0, inf).
      const Vec3 t0 = (n.lo - p).cwiseProduct(inv), t1 = (n.hi - p).cwiseProduct(inv);
      const double enter = t0.cwiseMin(t1).maxCoeff(), leave = t0.cwiseMax(t1).minCoeff();
      if (!(leave >= std::max(enter, 0.0) - near)) continue;
      if (n.left >= 0) {
        stack[top++] = n.left;
        stack[top++] = n.right;
        continue;
      }
      for (int t = n.begin; t < n.end; ++t) {
        const Triangle& tri = triangles[t];
        // Edge functions d . ((u - p) x (v - p)), evaluated per edge with its endpoints in index
        // order and negated for the other direction: the two triangles of an edge see exactly
        // opposite values, so a ray can never slip between them or hit both (watertight).
        bool ambiguous = false, pos = false, neg = false;
        for (int k = 0; k < 3; ++k) {
          const int i = tri[k], j = tri[(k + 1) % 3];
          const Vec3 u = vertices[std::min(i, j)] - p, v = vertices[std::max(i, j)] - p;
          const double value = d.dot(u.cross(v));
          const double f = i < j ? value : -value;
          if (std::abs(value) <= margin * u.norm() * v.norm())
            ambiguous = true;
          else
            (f > 0 ? pos : neg) = true;
        }
        if (pos && neg) continue;  // the ray's line clearly misses the triangle
        const Vec3& a = vertices[tri[0]];
        const Vec3 nrm = (vertices[tri[1]] - a).cross(vertices[tri[2]] - a);
        const double len = nrm.norm(), dn = d.dot(nrm);
        if (len == 0) {
          if (ambiguous) return false;
          continue;
        }
        const double height = nrm.dot(a - p);  // t * (d . n) at the plane
        if (std::abs(dn) <= 1e-12 * len) {
          // Parallel to the plane: harmless unless the ray runs inside it.
          if (std::abs(height) <= near * len) return false;
          continue;
        }
        const double tt = height / dn;
        if (tt < -near) continue;  // behind p
        if (ambiguous || tt < near) return false;
        count += dn > 0 ? 1 : -1;  // leaving through the front side
      }
    }
    w = count;
    return true;
  }

  double query(const Vec3& p) const {
    if (closed) {
      // Fixed directions with no simple relation to axes or to each other.
      static const double dirs[3][3] = {
          {0.5773502691896258, 0.6154797086703873, 0.5366563145999495},
          {-0.3826834323650898, 0.8660254037844386, -0.3217505543966422},
          {0.7071067811865476, -0.2588190451025208, -0.6580370064762462}};
      for (const auto& dir : dirs) {
        double w = 0.0;
        if (crossings(p, Vec3(dir[0], dir[1], dir[2]).normalized(), w)) return w;
      }
    }
    return exact_query(p);
  }

  double exact_query(const Vec3& p) const {
    double sum = 0.0;
    int stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top) {
      const Node& n = nodes[stack[--top]];
      const bool outside = (p.array() < n.lo.array()).any() || (p.array() > n.hi.array()).any();
      if (outside && n.fan_end >= 0) {
        for (int e = n.fan_begin; e < n.fan_end; ++e)
          sum += solid_angle(n.centre, vertices[fan[e][0]], vertices[fan[e][1]], p);
      } else if (n.left < 0) {
        for (int t = n.begin; t < n.end; ++t) {
          const Triangle& tri = triangles[t];
          sum += solid_angle(vertices[tri[0]], vertices[tri[1]], vertices[tri[2]], p);
        }
      } else {
        stack[top++] = n.left;
        stack[top++] = n.right;
      }
    }
    return sum / (4.0 * kPi);
  }
};

WindingNumber::WindingNumber(const Mesh& mesh) : tree_(std::make_unique<Tree>()) {
  tree_->vertices = mesh.vertices;
  tree_->triangles = mesh.triangles;
  if (mesh.triangles.empty()) return;
  // Triangle soups (unwelded STL) have no shared edges, so no boundary would ever cancel: give
  // exactly equal positions one index. The geometry, and so every winding number, is unchanged.
  {
    std::vector<int> order(mesh.vertices.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    auto less = [&](int a, int b) {
      const Vec3 &p = mesh.vertices[a], &q = mesh.vertices[b];
      if (p.x() != q.x()) return p.x() < q.x();
      if (p.y() != q.y()) return p.y() < q.y();
      if (p.z() != q.z()) return p.z() < q.z();
      return a < b;
    };
    std::sort(order.begin(), order.end(), less);
    std::vector<int> canonical(mesh.vertices.size());
    for (std::size_t i = 0; i < order.size(); ++i)
      canonical[order[i]] = (i > 0 && mesh.vertices[order[i]] == mesh.vertices[order[i - 1]])
                                ? canonical[order[i - 1]]
                                : order[i];
    for (Triangle& t : tree_->triangles)
      for (int& i : t) i = canonical[i];
  }
  std::vector<Vec3> centroids;
  centroids.reserve(mesh.triangles.size());
  for (const Triangle& t : mesh.triangles)
    centroids.push_back((mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0);
  tree_->nodes.emplace_back();
  tree_->nodes[0].begin = 0;
  tree_->nodes[0].end = static_cast<int>(mesh.triangles.size());
  tree_->closed = tree_->build(0, centroids).empty();
  tree_->scale = (tree_->nodes[0].hi - tree_->nodes[0].lo).norm();
}

WindingNumber::~WindingNumber() = default;
WindingNumber::WindingNumber(WindingNumber&&) noexcept = default;
WindingNumber& WindingNumber::operator=(WindingNumber&&) noexcept = default;

double WindingNumber::operator()(const Vec3& p) const {
  return tree_->nodes.empty() ? 0.0 : tree_->query(p);
}

std::vector<double> winding_numbers(const Mesh& mesh, const std::vector<Vec3>& points,
                                    unsigned threads) {
  std::vector<double> out(points.size(), 0.0);
  if (points.empty()) return out;
  const WindingNumber w(mesh);
  detail::parallel_for(points.size(), threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out[i] = w(points[i]);
  });
  return out;
}

// ---- Sampling -----------------------------------------------------------------------------

struct Random::Engine {
  std::mt19937 gen;
};

Random::Random(std::uint32_t seed) : engine_(std::make_unique<Engine>()) {
  engine_->gen.seed(seed);
}
Random::~Random() = default;

double Random::uniform() {
  // 27 + 26 random bits make a 53-bit mantissa (as genrand_res53 in the reference MT code).
  const double a = static_cast<double>(engine_->gen() >> 5);
  const double b = static_cast<double>(engine_->gen() >> 6);
  return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0);
}

Vec3 Random::in_box(const Vec3& lo, const Vec3& hi) {
  const double x = uniform(lo.x(), hi.x());
  const double y = uniform(lo.y(), hi.y());
  const double z = uniform(lo.z(), hi.z());
  return Vec3(x, y, z);
}

std::vector<Vec3> sample_surface(const Mesh& mesh, std::size_t n, std::uint32_t seed) {
  std::vector<Vec3> out;
  if (mesh.triangles.empty()) return out;
  std::vector<double> cumulative;
  cumulative.reserve(mesh.triangles.size());
  double total = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  if (!(total > 0))  // all degenerate: pick triangles uniformly
    for (std::size_t i = 0; i < cumulative.size(); ++i) cumulative[i] = total = double(i + 1);
  Random random(seed);
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double pick = random.uniform() * total;
    std::size_t i =
        std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin();
    i = std::min(i, cumulative.size() - 1);
    const Triangle& t = mesh.triangles[i];
    const double s = std::sqrt(random.uniform()), r = random.uniform();
    out.push_back((1 - s) * mesh.vertices[t[0]] + s * (1 - r) * mesh.vertices[t[1]] +
                  s * r * mesh.vertices[t[2]]);
  }
  return out;
}

std::vector<Vec3> sample_interior(const Mesh& closed, std::size_t n, std::uint32_t seed) {
  std::vector<Vec3> out;
  if (closed.triangles.empty() || n == 0) return out;
  const Box box = bounding_box(closed);
  const WindingNumber w(closed);
  Random random(seed);
  const std::size_t budget = 1000 * n + 10000;
  std::size_t tried = 0;
  while (out.size() < n && tried < budget) {
    const std::size_t batch = std::min(budget - tried, std::max<std::size_t>(2 * n, 256));
    std::vector<Vec3> candidates(batch);
    for (Vec3& c : candidates) c = random.in_box(box.min, box.max);
    std::vector<double> inside(batch);
    detail::parallel_for(batch, 0, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) inside[i] = w(candidates[i]);
    });
    for (std::size_t i = 0; i < batch && out.size() < n; ++i)
      if (inside[i] >= 0.5) out.push_back(candidates[i]);
    tried += batch;
  }
  return out;
}

}  // namespace safehull::test
