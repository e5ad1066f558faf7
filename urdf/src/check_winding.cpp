// The exact winding number of a closed mesh through a bounding-box hierarchy.
//
// Why it is exact: take the triangles S of a node and the cone C from the node's box centre c
// over S's unmatched (boundary) edges, reversed. S + C is closed and lies in the node's box (the
// box is convex and holds c and every vertex), so for a point p outside the box its winding
// number is 0: w(S, p) = -w(C, p), which costs one solid angle per boundary edge instead of one
// per triangle. Inside the box we descend; at the leaves we sum the triangles themselves.
#include <algorithm>
#include <cmath>

#include "check_detail.hpp"

namespace safehull::check_detail {

namespace {

const int kLeafSize = 8;

// Signed solid angle of triangle (a, b, c) seen from p, halved (Van Oosterom and Strackee).
double half_solid_angle(const Vec3& a0, const Vec3& b0, const Vec3& c0, const Vec3& p) {
  Vec3 a = a0 - p, b = b0 - p, c = c0 - p;
  double la = a.norm(), lb = b.norm(), lc = c.norm();
  double num = a.dot(b.cross(c));
  double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return std::atan2(num, den);
}

bool outside(const Box& box, const Vec3& p) {
  return (p.array() < box.min.array()).any() || (p.array() > box.max.array()).any();
}

}  // namespace

double winding_number(const Mesh& mesh, const Vec3& p) {
  double sum = 0;
  for (const Triangle& t : mesh.triangles)
    sum += half_solid_angle(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]], p);
  return sum / (2 * 3.14159265358979323846);
}

SolidMesh::SolidMesh(Mesh mesh) : mesh_(std::move(mesh)) {
  box_ = bounding_box(mesh_);
  nodes_.reserve(2 * mesh_.triangles.size() / kLeafSize + 2);
  if (!mesh_.triangles.empty()) build(0, int(mesh_.triangles.size()));
}

int SolidMesh::build(int begin, int end) {
  int index = int(nodes_.size());
  nodes_.emplace_back();
  Box box{mesh_.vertices[mesh_.triangles[begin][0]], mesh_.vertices[mesh_.triangles[begin][0]]};
  for (int i = begin; i < end; ++i)
    for (int v : mesh_.triangles[i]) {
      box.min = box.min.cwiseMin(mesh_.vertices[v]);
      box.max = box.max.cwiseMax(mesh_.vertices[v]);
    }
  // Unmatched directed edges: an edge (a, b) cancels against a (b, a) of the same node.
  std::vector<std::array<int, 3>> keyed;  // (min, max, +1 for a < b else -1)
  keyed.reserve(3 * std::size_t(end - begin));
  for (int i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      int a = mesh_.triangles[i][k], b = mesh_.triangles[i][(k + 1) % 3];
      keyed.push_back({std::min(a, b), std::max(a, b), a < b ? 1 : -1});
    }
  std::sort(keyed.begin(), keyed.end());
  int edges_begin = int(edges_.size());
  for (std::size_t i = 0; i < keyed.size();) {
    std::size_t j = i;
    int balance = 0;
    while (j < keyed.size() && keyed[j][0] == keyed[i][0] && keyed[j][1] == keyed[i][1])
      balance += keyed[j++][2];
    for (; balance > 0; --balance) edges_.push_back({keyed[i][0], keyed[i][1]});
    for (; balance < 0; ++balance) edges_.push_back({keyed[i][1], keyed[i][0]});
    i = j;
  }
  Node& node = nodes_[index];
  node.box = box;
  node.centre = 0.5 * (box.min + box.max);
  node.begin = begin;
  node.end = end;
  node.edges_begin = edges_begin;
  node.edges_end = int(edges_.size());
  if (end - begin > kLeafSize) {
    // Median split of the triangle centroids along the box's longest axis.
    int axis = 0;
    Vec3 size = box.size();
    if (size.y() > size[axis]) axis = 1;
    if (size.z() > size[axis]) axis = 2;
    int mid = begin + (end - begin) / 2;
    auto key = [&](const Triangle& t) {
      return mesh_.vertices[t[0]][axis] + mesh_.vertices[t[1]][axis] + mesh_.vertices[t[2]][axis];
    };
    std::nth_element(mesh_.triangles.begin() + begin, mesh_.triangles.begin() + mid,
                     mesh_.triangles.begin() + end,
                     [&](const Triangle& a, const Triangle& b) { return key(a) < key(b); });
    int left = build(begin, mid);
    int right = build(mid, end);
    nodes_[index].left = left;
    nodes_[index].right = right;
  }
  return index;
}

double SolidMesh::node_winding(int index, const Vec3& p) const {
  const Node& node = nodes_[index];
  if (outside(node.box, p)) {
    double sum = 0;
    for (int i = node.edges_begin; i < node.edges_end; ++i)
      sum += half_solid_angle(node.centre, mesh_.vertices[edges_[i][0]],
                              mesh_.vertices[edges_[i][1]], p);
    return sum;
  }
  if (node.left < 0) {
    double sum = 0;
    for (int i = node.begin; i < node.end; ++i) {
      const Triangle& t = mesh_.triangles[i];
      sum += half_solid_angle(mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]], p);
    }
    return sum;
  }
  return node_winding(node.left, p) + node_winding(node.right, p);
}

double SolidMesh::winding_number(const Vec3& p) const {
  if (nodes_.empty()) return 0;
  return node_winding(0, p) / (2 * 3.14159265358979323846);
}

}  // namespace safehull::check_detail
