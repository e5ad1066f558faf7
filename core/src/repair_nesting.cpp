// Nesting proofs for make_closed: which inward shells are cavities of which closed shell, and
// which closed parts lie inside another part. See repair.cpp for why the proofs suffice.
#include "repair_nesting.hpp"

#include <algorithm>
#include <cmath>

namespace safehull::detail {
namespace {

double winding_number(const Mesh& m, const Vec3& p) {
  double sum = 0.0;
  for (const Triangle& t : m.triangles) {
    const Vec3 a = m.vertices[t[0]] - p, b = m.vertices[t[1]] - p, c = m.vertices[t[2]] - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2.0 * std::atan2(num, den);
  }
  return sum / (4.0 * M_PI);
}

bool box_overlap(const Vec3& alo, const Vec3& ahi, const Vec3& blo, const Vec3& bhi, double tol) {
  for (int k = 0; k < 3; ++k)
    if (alo[k] > bhi[k] + tol || blo[k] > ahi[k] + tol) return false;
  return true;
}

// Conservative: true when segment pq crosses or comes within `tol` of crossing triangle abc,
// and whenever it lies (nearly) in the triangle's plane with overlapping boxes.
bool segment_hits_triangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                           const Vec3& c, double tol) {
  Vec3 n = (b - a).cross(c - a);
  const double len = n.norm();
  if (!(len > 0.0)) return true;  // degenerate: refuse to prove anything
  n /= len;
  const double dp = n.dot(p - a), dq = n.dot(q - a);
  if ((dp > tol && dq > tol) || (dp < -tol && dq < -tol)) return false;
  if (std::abs(dp - dq) <= tol) return true;  // (nearly) coplanar
  const Vec3 x = p + (q - p) * (dp / (dp - dq));
  const Vec3 e[3] = {b - a, c - b, a - c}, o[3] = {a, b, c};
  for (int k = 0; k < 3; ++k) {
    const Vec3 inward = n.cross(e[k]).normalized();
    if (inward.dot(x - o[k]) < -tol) return false;
  }
  return true;
}

bool shells_touch(const Mesh& s, const Mesh& t, double tol, double& work) {
  Vec3 slo, shi, tlo, thi;
  auto box = [](const Mesh& m, const Triangle& tr, Vec3& lo, Vec3& hi) {
    lo = hi = m.vertices[tr[0]];
    for (int k = 1; k < 3; ++k) {
      lo = lo.cwiseMin(m.vertices[tr[k]]);
      hi = hi.cwiseMax(m.vertices[tr[k]]);
    }
  };
  for (const Triangle& a : s.triangles) {
    box(s, a, slo, shi);
    for (const Triangle& b : t.triangles) {
      work += 1.0;
      box(t, b, tlo, thi);
      if (!box_overlap(slo, shi, tlo, thi, tol)) continue;
      const Vec3 A[3] = {s.vertices[a[0]], s.vertices[a[1]], s.vertices[a[2]]};
      const Vec3 B[3] = {t.vertices[b[0]], t.vertices[b[1]], t.vertices[b[2]]};
      for (int k = 0; k < 3; ++k) {
        if (segment_hits_triangle(A[k], A[(k + 1) % 3], B[0], B[1], B[2], tol)) return true;
        if (segment_hits_triangle(B[k], B[(k + 1) % 3], A[0], A[1], A[2], tol)) return true;
      }
    }
  }
  return false;
}

// Work (solid angles plus triangle pairs) allowed for nesting proofs: a proof not attempted
// only keeps a part that could have been dropped, or flips a cavity into a solid.
constexpr double kNestingWork = 5e7;

bool inside_solid(const std::vector<const Mesh*>& solid, const Mesh& m, double& work) {
  for (const Vec3& p : m.vertices) {
    double w = 0.0;
    for (const Mesh* s : solid) {
      w += winding_number(*s, p);
      work += double(s->triangles.size());
    }
    if (!(w > 0.5)) return false;
  }
  return true;
}

}  // namespace

void attach_cavities(std::vector<Shell>& shells, std::vector<char>& inward, double tol,
                     double& work, RepairReport& report) {
  std::vector<int> outer_by_volume;
  for (std::size_t i = 0; i < shells.size(); ++i)
    if (!inward[i]) outer_by_volume.push_back(int(i));
  std::stable_sort(outer_by_volume.begin(), outer_by_volume.end(),
                   [&](int a, int b) { return shells[a].volume < shells[b].volume; });
  for (std::size_t n = 0; n < shells.size(); ++n) {
    if (!inward[n]) continue;
    Shell& cav = shells[n];
    bool placed = false;
    for (int p : outer_by_volume) {
      Shell& out = shells[p];
      const double cost = double(cav.mesh.triangles.size() + cav.mesh.vertices.size()) *
                          double(out.mesh.triangles.size());
      if (out.volume <= -cav.volume || work + cost > kNestingWork) continue;
      if ((cav.lo.array() <= out.lo.array()).any() || (cav.hi.array() >= out.hi.array()).any())
        continue;
      if (!inside_solid({&out.mesh}, cav.mesh, work)) continue;
      if (shells_touch(cav.mesh, out.mesh, tol, work)) continue;
      bool clash = false;
      for (int k : out.cavities) {
        const Mesh& other = shells[k].mesh;
        clash = shells_touch(cav.mesh, other, tol, work) ||
                std::abs(winding_number(other, cav.mesh.vertices[0])) > 0.5 ||
                std::abs(winding_number(cav.mesh, other.vertices[0])) > 0.5;
        if (clash) break;
      }
      if (clash) continue;
      out.cavities.push_back(int(n));
      placed = true;
      ++report.cavities;
      break;
    }
    if (!placed) {
      for (Triangle& t : cav.mesh.triangles) std::swap(t[1], t[2]);
      report.orientation_flips += cav.mesh.triangles.size();
      cav.volume = -cav.volume;
      inward[n] = 0;
    }
  }
}

// Parts: each outward shell with its cavities. Parts proven inside another are dropped.
std::vector<Mesh> assemble_parts(const std::vector<Shell>& shells, const std::vector<char>& inward,
                                 double tol, double& work, RepairReport& report) {
  std::vector<int> order;
  for (std::size_t i = 0; i < shells.size(); ++i)
    if (!inward[i]) order.push_back(int(i));
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return shells[a].volume > shells[b].volume; });
  auto members = [&](int i) {
    std::vector<const Mesh*> m{&shells[i].mesh};
    for (int c : shells[i].cavities) m.push_back(&shells[c].mesh);
    return m;
  };
  std::vector<char> dropped(shells.size(), 0);
  for (std::size_t a = 0; a < order.size(); ++a) {
    const Shell& c = shells[order[a]];
    for (std::size_t b = 0; b < a && !dropped[order[a]]; ++b) {
      const Shell& p = shells[order[b]];
      double cost = 0.0;
      for (const Mesh* m : members(order[a]))
        for (const Mesh* q : members(order[b]))
          cost += double(m->triangles.size() + m->vertices.size()) * double(q->triangles.size());
      if (dropped[order[b]] || work + cost > kNestingWork) continue;
      if ((c.lo.array() <= p.lo.array()).any() || (c.hi.array() >= p.hi.array()).any()) continue;
      const auto solid = members(order[b]);
      bool ok = true;
      for (const Mesh* m : members(order[a])) {
        ok = ok && inside_solid(solid, *m, work);
        for (const Mesh* s : solid) ok = ok && !shells_touch(*m, *s, tol, work);
        if (!ok) break;
      }
      for (int k : p.cavities)
        ok = ok && !(winding_number(c.mesh, shells[k].mesh.vertices[0]) > 0.5);
      if (ok) {
        dropped[order[a]] = 1;
        ++report.nested_dropped;
      }
    }
  }
  std::vector<Mesh> parts;
  for (std::size_t i = 0; i < shells.size(); ++i) {
    if (inward[i] || dropped[i]) continue;
    Mesh part = shells[i].mesh;
    for (int c : shells[i].cavities) {
      const int base = int(part.vertices.size());
      const Mesh& m = shells[c].mesh;
      part.vertices.insert(part.vertices.end(), m.vertices.begin(), m.vertices.end());
      for (Triangle t : m.triangles)
        part.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    }
    parts.push_back(std::move(part));
  }
  return parts;
}

}  // namespace safehull::detail
