// make_closed: repair that does not move the surface, then a conservative wrapper for the rest.
//
// Stages, and why each keeps every input point inside or on the union of the parts:
//  1. Tolerant weld: each vertex joins the smallest-index representative within the tolerance
//     (no chaining), so no point moves farther than the tolerance; the largest move is reported
//     as part of the extra distance.
//  2. Triangles with a repeated index after welding are points or segments. They are dropped only
//     when that point or segment is a vertex or an edge of a kept triangle; otherwise they go to
//     the wrapper. Triangles with the same vertex set (in either orientation) keep the first
//     copy: the copies cover the same points. Zero-area triangles with three distinct vertices
//     stay, since removing them would open a closed surface.
//  3. Components: triangles joined across edges with exactly two triangles, so non-manifold edges
//     split the surface. Each component is oriented by BFS; it passes through when, within the
//     component, every edge has two triangles used in opposite directions. Vertices whose
//     triangles form several fans get one copy per fan (the surface then touches itself there
//     but is a manifold). A closed component bounds a solid and contains its own triangles.
//  4. Orientation outward by signed volume, except for an inverted shell proven to be a cavity
//     of a closed shell (all its vertices inside by winding number, no triangle of it touching or
//     crossing that shell or its other cavities): it stays inward, in the same part as its outer
//     shell (a hollow box is one part with two shells). Inverted shells not proven so are flipped.
//     A part whose shells all lie strictly inside another part's solid (same proof), and that
//     holds none of that part's cavities, is dropped: its triangles are inside the container.
//     Everything else is kept as its own part: overlaps between parts are harmless, the union
//     contains every part. Why the proof suffices: a connected surface whose vertices are all
//     strictly inside a solid and which nowhere touches its boundary lies inside it entirely.
//     Proofs are attempted only within a fixed work budget; one not attempted keeps the part
//     (or flips the shell), which is conservative.
//  5. Components that are closed but for holes whose caps (fans from the loop centroid) stay
//     within the wrapper budget of the input are capped and pass through as closed ones.
//  6. Components that are open, or broken (non-orientable, several triangles on an edge, or
//     closed but flat), become thin closed shells, the surface thickened by a fraction of the
//     budget to both sides (wrap_shell.cpp): they contain the component and have about twice
//     its vertices. Where one shell cannot be built (fans that face no common side, sheets that
//     cross, edges used twice the same way), the component is cut into pieces that each get a
//     shell of their own (wrap_pieces.cpp); the shells overlap at the cuts, which the union
//     allows.
//  7. What no shell holds (zero-area triangles that cannot be flipped away, pieces refused for
//     other reasons) and degenerate triangles not covered by kept ones, in their input
//     coordinates (welded ones where a cap flip moved them), go to the voxel wrapper
//     (wrap_voxels.cpp), which contains them.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <unordered_map>

#include "repair_nesting.hpp"
#include "safehull/disjoint_sets.hpp"
#include "safehull/error.hpp"
#include "safehull/repair.hpp"
#include "wrap_shell.hpp"
#include "wrap_voxels.hpp"

namespace safehull {
namespace {

// The thin shell's offset, as a fraction of the wrapper budget: what it does not use is left to
// the bounding mesh that simplifies it (see core/src/bounding_parts.cpp). Measured against a
// quarter (`safehull mesh`, certified % of the diagonal): kuka KR210 base at --vertices 1000
// 1.08 -> 0.73, at 500 10.9 -> 5.3; Wuson at --epsilon 1% 0.49 -> 0.41, at 1000 1.09 -> 0.86;
// sphereWithHole 0.125 -> 0.031; but Wuson at 500 7.2 -> 10.1 and 3DSMaxExport at 500
// 1.01 -> 1.09.
constexpr double kShellOffset = 0.0625;
// The quadric weight of a shell's side strips: with unit weights the few side planes let
// contractions flare the open edge outward (an icosphere with a cap cut off, at 1000 vertices:
// 1.21% of the diagonal, 0.53% with 10, no better with 100; the epsilon stop barely changes).
constexpr float kSideWeight = 10.0f;

struct Weld {
  std::vector<int> rep;
  std::size_t merged = 0;
  double max_shift = 0.0;
};

// Each used vertex, in index order, joins the smallest-index representative within `tol`
// (representatives never move). Cells of size >= 2 tol: the tolerance ball of a vertex spans at
// most two cells per axis.
Weld weld(const std::vector<Vec3>& v, const std::vector<char>& used, double tol) {
  Weld w;
  w.rep.resize(v.size());
  std::iota(w.rep.begin(), w.rep.end(), 0);
  if (tol < 0.0) return w;
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  for (std::size_t i = 0; i < v.size(); ++i)
    if (used[i]) {
      lo = lo.cwiseMin(v[i]);
      hi = hi.cwiseMax(v[i]);
    }
  constexpr std::int64_t kCells = (std::int64_t(1) << 21) - 1;
  double s = std::max(2.0 * tol, (hi - lo).maxCoeff() / double(kCells - 2));
  if (!(s > 0.0)) s = 1.0;
  auto cell = [&](double x, int a) {
    return std::clamp<std::int64_t>(std::int64_t(std::floor((x - lo[a]) / s)), 0, kCells - 1);
  };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return std::uint64_t(x) << 42 | std::uint64_t(y) << 21 | std::uint64_t(z);
  };
  std::vector<std::pair<std::uint64_t, int>> sorted;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (used[i])
      sorted.emplace_back(key(cell(v[i].x(), 0), cell(v[i].y(), 1), cell(v[i].z(), 2)), int(i));
  std::sort(sorted.begin(), sorted.end());
  std::unordered_map<std::uint64_t, std::pair<std::size_t, std::size_t>> range;
  range.reserve(sorted.size());
  for (std::size_t i = 0; i < sorted.size();) {
    std::size_t j = i;
    while (j < sorted.size() && sorted[j].first == sorted[i].first) ++j;
    range.emplace(sorted[i].first, std::make_pair(i, j));
    i = j;
  }
  std::vector<char> is_rep(v.size(), 0);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!used[i]) continue;
    int best = -1;
    double best_d = 0.0;
    std::int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = cell(v[i][a] - tol, a);
      c1[a] = cell(v[i][a] + tol, a);
    }
    for (std::int64_t x = c0[0]; x <= c1[0]; ++x)
      for (std::int64_t y = c0[1]; y <= c1[1]; ++y)
        for (std::int64_t z = c0[2]; z <= c1[2]; ++z) {
          auto it = range.find(key(x, y, z));
          if (it == range.end()) continue;
          for (std::size_t k = it->second.first; k < it->second.second; ++k) {
            const int j = sorted[k].second;
            if (j >= int(i) || !is_rep[j] || (best >= 0 && j > best)) continue;
            const double d = (v[j] - v[i]).norm();
            if (d <= tol) best = j, best_d = d;
          }
        }
    if (best < 0) {
      is_rep[i] = 1;
    } else {
      w.rep[i] = best;
      ++w.merged;
      w.max_shift = std::max(w.max_shift, best_d);
    }
  }
  return w;
}

struct HalfEdge {
  int lo, hi, tri;
  bool forward;  ///< the triangle runs lo -> hi
  bool operator<(const HalfEdge& o) const {
    return lo != o.lo ? lo < o.lo : hi != o.hi ? hi < o.hi : tri < o.tri;
  }
};

// Caps each boundary loop of a component that is closed but for holes with a fan from the
// loop's centroid c, oriented like the component. A cap triangle (c, a, b) lies within
// max(|c - a|, |c - b|) of its loop edge ab (distance to a segment is convex and zero at a and
// b), so the caps add at most the largest centroid-to-vertex distance, which must stay within
// `budget`. Fails (the component goes to the wrapper) for larger loops and for vertices where
// boundary loops meet.
bool cap_holes(const std::vector<std::array<int, 2>>& edges, double budget,
               std::vector<Vec3>& positions, std::vector<Triangle>& caps, double& extra) {
  std::vector<std::array<int, 2>> sorted = edges;  // by start vertex
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t i = 1; i < sorted.size(); ++i)
    if (sorted[i][0] == sorted[i - 1][0]) return false;
  auto next_of = [&](int v) -> long {
    const auto it = std::lower_bound(sorted.begin(), sorted.end(), std::array<int, 2>{v, -1});
    return (it != sorted.end() && (*it)[0] == v) ? long(it - sorted.begin()) : -1;
  };
  std::vector<char> done(sorted.size(), 0);
  std::vector<std::vector<int>> loops;
  for (std::size_t s = 0; s < sorted.size(); ++s) {
    if (done[s]) continue;
    std::vector<int> loop;
    long cur = long(s);
    do {
      if (done[cur]) return false;
      done[cur] = 1;
      loop.push_back(sorted[cur][0]);
      cur = next_of(sorted[cur][1]);
      if (cur < 0) return false;
    } while (cur != long(s));
    loops.push_back(std::move(loop));
  }
  for (const auto& loop : loops) {
    Vec3 c = Vec3::Zero();
    for (int v : loop) c += positions[v];
    c /= double(loop.size());
    double r = 0.0;
    for (int v : loop) r = std::max(r, (positions[v] - c).norm());
    if (!(r <= budget)) return false;
    extra = std::max(extra, r * (1.0 + 1e-12));
  }
  for (const auto& loop : loops) {
    Vec3 c = Vec3::Zero();
    for (int v : loop) c += positions[v];
    const int ci = int(positions.size());
    positions.push_back(c / double(loop.size()));
    for (std::size_t i = 0; i < loop.size(); ++i)
      caps.push_back({loop[(i + 1) % loop.size()], loop[i], ci});
  }
  return true;
}

}  // namespace

RepairResult make_closed(const Mesh& input, const RepairOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  RepairResult result;
  RepairReport& report = result.report;
  const std::size_t nv = input.vertices.size(), nt = input.triangles.size();
  if (nt == 0) throw Error("", "mesh has no triangles");
  result.input_vertices = nv;
  std::vector<char> used(nv, 0);
  for (std::size_t i = 0; i < nt; ++i)
    for (int v : input.triangles[i]) {
      if (v < 0 || std::size_t(v) >= nv)
        throw Error("", "triangle " + std::to_string(i) + " uses vertex " + std::to_string(v) +
                            ", which does not exist");
      used[v] = 1;
    }
  for (std::size_t i = 0; i < nv; ++i) {
    if (!used[i]) {
      ++report.unreferenced_removed;
    } else if (!input.vertices[i].allFinite()) {
      throw Error("", "vertex " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  const double diag = diagonal(input);
  const double weld_tol = options.weld_tolerance < 0.0 ? -1.0 : options.weld_tolerance * diag;
  const Weld w = weld(input.vertices, used, weld_tol);
  report.vertices_welded = w.merged;

  // ---- Stage 2: degenerate and duplicate triangles.
  std::vector<Triangle> welded(nt);
  std::vector<int> degenerate, candidates;
  for (std::size_t i = 0; i < nt; ++i) {
    const Triangle& t = input.triangles[i];
    welded[i] = {w.rep[t[0]], w.rep[t[1]], w.rep[t[2]]};
    const Triangle& r = welded[i];
    if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2])
      degenerate.push_back(int(i));
    else
      candidates.push_back(int(i));
  }
  // Sorted vertex sets, with the input index last so that the first copy comes first.
  std::vector<std::pair<Triangle, int>> keyed;
  keyed.reserve(candidates.size());
  for (int i : candidates) {
    Triangle k = welded[i];
    std::sort(k.begin(), k.end());
    keyed.emplace_back(k, i);
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<int> source;  // input triangle of each kept triangle
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    if (i > 0 && keyed[i].first == keyed[i - 1].first) {
      ++report.duplicates_removed;
      continue;
    }
    source.push_back(keyed[i].second);
  }
  std::sort(source.begin(), source.end());
  const int kt = int(source.size());
  std::vector<Triangle> tri(kt);
  for (int t = 0; t < kt; ++t) tri[t] = welded[source[t]];

  // ---- Stage 3: edges, components, orientation.
  std::vector<HalfEdge> he;
  he.reserve(3 * std::size_t(kt));
  for (int t = 0; t < kt; ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = tri[t][k], b = tri[t][(k + 1) % 3];
      he.push_back({std::min(a, b), std::max(a, b), t, a < b});
    }
  std::sort(he.begin(), he.end());
  std::vector<std::pair<std::size_t, std::size_t>> groups;  // [begin, end) in he per edge
  for (std::size_t i = 0; i < he.size();) {
    std::size_t j = i;
    while (j < he.size() && he[j].lo == he[i].lo && he[j].hi == he[i].hi) ++j;
    groups.emplace_back(i, j);
    i = j;
  }

  // Neighbours across two-triangle edges (at most three), and whether they run it the same way.
  std::vector<std::array<std::pair<int, bool>, 3>> nb(kt);
  std::vector<std::uint8_t> nb_count(kt, 0);
  DisjointSets sets(kt);
  for (const auto& g : groups) {
    const std::size_t count = g.second - g.first;
    if (count >= 3) ++report.nonmanifold_splits;
    if (count != 2) continue;
    const HalfEdge &a = he[g.first], &b = he[g.first + 1];
    nb[a.tri][nb_count[a.tri]++] = {b.tri, a.forward == b.forward};
    nb[b.tri][nb_count[b.tri]++] = {a.tri, a.forward == b.forward};
    sets.unite(a.tri, b.tri);
  }
  std::vector<int> comp(kt, -1);
  int ncomp = 0;
  std::vector<int> comp_of_root(kt, -1);
  for (int t = 0; t < kt; ++t) {
    const int r = sets.find(t);
    if (comp_of_root[r] < 0) comp_of_root[r] = ncomp++;
    comp[t] = comp_of_root[r];
  }
  report.components = std::size_t(ncomp);
  std::vector<char> flip(kt, 0), seen(kt, 0), open(ncomp, 0);  // open: 1 holes, 2 broken
  std::vector<std::vector<std::array<int, 2>>> boundary(ncomp);
  for (int s = 0; s < kt; ++s) {  // BFS from each component's first triangle
    if (seen[s]) continue;
    std::vector<int> queue{s};
    seen[s] = 1;
    for (std::size_t h = 0; h < queue.size(); ++h) {
      const int t = queue[h];
      for (int k = 0; k < nb_count[t]; ++k) {
        const auto [u, same] = nb[t][k];
        const char want = char(flip[t] ^ char(same));
        if (!seen[u]) {
          seen[u] = 1;
          flip[u] = want;
          queue.push_back(u);
        } else if (flip[u] != want) {
          open[comp[t]] = 2;  // non-orientable
        }
      }
    }
  }
  for (const auto& g : groups) {
    const std::size_t count = g.second - g.first;
    if (count == 1) {  // a boundary edge, in the direction its oriented triangle runs it
      const HalfEdge& e = he[g.first];
      const int c = comp[e.tri];
      open[c] = std::max<char>(open[c], 1);
      if (e.forward != bool(flip[e.tri]))
        boundary[c].push_back({e.lo, e.hi});
      else
        boundary[c].push_back({e.hi, e.lo});
    }
    if (count < 3) continue;
    // A non-manifold edge: within each component it must still have exactly two triangles,
    // used in opposite directions.
    std::vector<std::pair<int, int>> tally;  // component, signed direction sum
    std::vector<int> counts;
    for (std::size_t k = g.first; k < g.second; ++k) {
      const int c = comp[he[k].tri];
      const int dir = (he[k].forward != bool(flip[he[k].tri])) ? 1 : -1;
      std::size_t j = 0;
      while (j < tally.size() && tally[j].first != c) ++j;
      if (j == tally.size()) tally.emplace_back(c, 0), counts.push_back(0);
      tally[j].second += dir;
      ++counts[j];
    }
    for (std::size_t j = 0; j < tally.size(); ++j)
      if (counts[j] != 2 || tally[j].second != 0) open[tally[j].first] = 2;
  }

  // ---- Components closed but for small holes get caps.
  std::vector<Vec3> positions = input.vertices;
  const double budget = options.wrapper_distance > 0.0 ? options.wrapper_distance : 0.005 * diag;
  for (int c = 0; c < ncomp; ++c) {
    if (open[c] != 1) continue;
    std::vector<Triangle> caps;
    double cap_extra = 0.0;
    const std::size_t before = positions.size();
    if (!cap_holes(boundary[c], budget - w.max_shift, positions, caps, cap_extra)) continue;
    open[c] = 0;
    ++report.components_capped;
    report.holes_capped += positions.size() - before;
    report.extra_distance = std::max(report.extra_distance, cap_extra + w.max_shift);
    for (const Triangle& t : caps) {
      tri.push_back(t);
      comp.push_back(c);
      flip.push_back(0);
      source.push_back(-1);
    }
  }

  // ---- Closed components become shells; vertices split per fan.
  std::vector<std::vector<int>> members(ncomp);
  for (int t = 0; t < int(tri.size()); ++t) members[comp[t]].push_back(t);
  std::vector<detail::Shell> shells;
  std::vector<char> inward;
  std::vector<int> wrap_comps;
  std::vector<int> copies(positions.size(), 0);
  std::vector<Mesh> thickened;
  std::vector<double> thickened_extra;
  std::vector<std::vector<float>> thickened_weights;
  std::vector<int> partial_inputs;       // input triangles the shells of a component leave
  std::vector<Triangle> partial_welded;  // the same, moved by a cap flip (welded positions)
  std::size_t partial_components = 0;
  const double shell_offset = kShellOffset * (budget - w.max_shift);
  // Thin shells for component c, oriented as the BFS left it; true when they hold all of it or
  // all but triangles already queued for the voxel wrapper.
  auto thicken = [&](int c) {
    std::vector<Triangle> sheet;
    for (int t : members[c]) {
      Triangle tr = tri[t];
      if (flip[t]) std::swap(tr[1], tr[2]);
      sheet.push_back(tr);
    }
    detail::ShellPieces pieces =
        detail::thicken_in_pieces(positions, sheet, shell_offset, std::max(weld_tol, 0.0));
    for (detail::ShellWrap& shell : pieces.shells) {
      std::vector<float> weights(shell.mesh.triangles.size(), 1.0f);
      std::fill(weights.begin() + long(shell.first_side), weights.end(), kSideWeight);
      thickened_weights.push_back(std::move(weights));
      thickened.push_back(std::move(shell.mesh));
      thickened_extra.push_back(shell.extra_distance + w.max_shift);
    }
    report.shells += pieces.shells.size();
    if (pieces.rest.empty()) {
      ++report.components_thickened;
      return true;
    }
    if (pieces.rest.size() < sheet.size()) {
      // What the shells leave goes to the voxel wrapper: in input coordinates where a
      // triangle is the input's, else (moved by a cap flip) in welded ones.
      for (int i : pieces.rest) {
        const int t = members[c][std::size_t(i)];
        if (pieces.surface[std::size_t(i)] == sheet[std::size_t(i)] && source[t] >= 0)
          partial_inputs.push_back(source[t]);
        else
          partial_welded.push_back(pieces.surface[std::size_t(i)]);
      }
      ++partial_components;
      return true;
    }
    return false;
  };
  for (int c = 0; c < ncomp; ++c) {
    // Open or broken: thin shells, in pieces where one shell cannot be built.
    if (open[c] && thicken(c)) continue;
    if (open[c]) {
      wrap_comps.push_back(c);
      continue;
    }
    const std::vector<int>& ts = members[c];
    const int m = int(ts.size());
    std::vector<Triangle> local(m);
    for (int i = 0; i < m; ++i) {
      local[i] = tri[ts[i]];
      if (flip[ts[i]]) {
        std::swap(local[i][1], local[i][2]);
        ++report.orientation_flips;
      }
    }
    std::vector<std::pair<std::uint64_t, int>> directed;  // (a, b) key -> corner 3 i + k of a
    directed.reserve(3 * std::size_t(m));
    auto dkey = [](int a, int b) {
      return std::uint64_t(std::uint32_t(a)) << 32 | std::uint32_t(b);
    };
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < 3; ++k)
        directed.emplace_back(dkey(local[i][k], local[i][(k + 1) % 3]), 3 * i + k);
    std::sort(directed.begin(), directed.end());
    detail::Shell shell;
    shell.mesh.triangles.resize(m);
    std::vector<int> corner_vertex(3 * std::size_t(m), -1);
    for (int start = 0; start < 3 * m; ++start) {
      if (corner_vertex[start] >= 0) continue;
      const int v = local[start / 3][start % 3];
      const int id = int(shell.mesh.vertices.size());
      shell.mesh.vertices.push_back(positions[v]);
      if (copies[v]++ > 0) ++report.nonmanifold_splits;
      int cur = start;
      do {
        corner_vertex[cur] = id;
        const int x = local[cur / 3][(cur % 3 + 1) % 3];
        const auto it =
            std::lower_bound(directed.begin(), directed.end(), std::make_pair(dkey(x, v), -1));
        const int k2 = it->second;  // corner of x in the neighbour across (v, x)
        cur = 3 * (k2 / 3) + (k2 % 3 + 1) % 3;
      } while (cur != start);
    }
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < 3; ++k) shell.mesh.triangles[i][k] = corner_vertex[3 * i + k];
    const Box box = bounding_box(shell.mesh);
    shell.lo = box.min;
    shell.hi = box.max;
    shell.volume = signed_volume(shell.mesh);
    const double d = box.diagonal();
    if (!(std::abs(shell.volume) > 1e-12 * d * d * d)) {  // flat: bounds no solid
      if (!thicken(c)) wrap_comps.push_back(c);
      continue;
    }
    inward.push_back(shell.volume < 0.0);
    shells.push_back(std::move(shell));
    ++report.components_closed;
  }
  std::sort(wrap_comps.begin(), wrap_comps.end());
  report.components_wrapped = wrap_comps.size() + report.components_thickened + partial_components;

  // ---- Stage 4: cavities, outward orientation, nested parts.
  double work = 0.0;
  const double touch_tol = 1e-9 * diag;
  detail::attach_cavities(shells, inward, touch_tol, work, report);
  result.parts = detail::assemble_parts(shells, inward, touch_tol, work, report);
  // Closed parts moved by the weld, capped ones also by their caps (within the same bound).
  report.extra_distance = std::max(report.extra_distance, w.max_shift);
  result.part_extra.assign(result.parts.size(), report.extra_distance);
  result.part_plane_weights.resize(result.parts.size());
  for (std::size_t i = 0; i < thickened.size(); ++i) {
    result.parts.push_back(std::move(thickened[i]));
    result.part_extra.push_back(thickened_extra[i]);
    result.part_plane_weights.push_back(std::move(thickened_weights[i]));
    report.extra_distance = std::max(report.extra_distance, thickened_extra[i]);
  }

  // ---- Stage 5: everything else goes to the wrapper, in input coordinates.
  std::vector<std::array<Vec3, 3>> loose;
  auto add_input = [&](int i) {
    const Triangle& t = input.triangles[i];
    loose.push_back({input.vertices[t[0]], input.vertices[t[1]], input.vertices[t[2]]});
  };
  for (int c : wrap_comps)
    for (int t : members[c])
      if (source[t] >= 0) add_input(source[t]);
  for (int i : partial_inputs) add_input(i);
  for (const Triangle& t : partial_welded)
    loose.push_back({positions[t[0]], positions[t[1]], positions[t[2]]});
  std::vector<char> vertex_used(positions.size(), 0);
  for (const Triangle& t : tri)
    for (int v : t) vertex_used[v] = 1;
  for (int i : degenerate) {
    const Triangle& r = welded[i];
    const int a = r[0], b = r[0] != r[1] ? r[1] : r[2];
    bool covered;
    if (a == b) {
      covered = vertex_used[a] != 0;
    } else {
      const HalfEdge probe{std::min(a, b), std::max(a, b), -1, false};
      const auto it = std::lower_bound(he.begin(), he.end(), probe);
      covered = it != he.end() && it->lo == probe.lo && it->hi == probe.hi;
    }
    if (covered)
      ++report.degenerate_removed;
    else
      add_input(i);
  }
  report.extra_distance = std::max(report.extra_distance, w.max_shift);
  result.part_voxels.assign(result.parts.size(), 0);
  if (!loose.empty()) {
    detail::VoxelWrap wrap = detail::wrap_with_voxels(loose, budget);
    report.wrapped_triangles = loose.size();
    report.voxel_size = wrap.voxel_size;
    report.extra_distance = std::max(report.extra_distance, wrap.extra_distance);
    for (Mesh& m : wrap.parts) {
      result.parts.push_back(std::move(m));
      result.part_extra.push_back(wrap.extra_distance);
      result.part_plane_weights.emplace_back();
      result.part_voxels.push_back(1);
    }
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace safehull
