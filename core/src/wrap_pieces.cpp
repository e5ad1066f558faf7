// Thin shells in pieces: where thicken_surface refuses a surface, the surface is cut into pieces
// that it accepts, each thickened into a closed shell of its own.
//
// Why the union contains the surface: every triangle ends in exactly one piece or in `rest`
// (which the caller wraps otherwise), and each shell contains every point of its own piece's
// triangles (wrap_shell.cpp). Nothing else is asked of the pieces: shells of neighbouring pieces
// overlap along their cuts, which is harmless, since each shell is closed, manifold and free of
// self-crossings by itself and make_closed's parts may overlap.
//
// Where to cut:
//  - A vertex whose fan faces no common side (a knife edge where the top and bottom of a plate
//    meet, a sheet folded back onto itself): its fan, in order around the vertex, is split into
//    the fewest runs of consecutive triangles that each face a common side. The largest run
//    stays, the others leave the piece. Taking triangles away never costs another vertex its
//    common side, so the piece left behind has no such vertex; the triangles that left form
//    pieces of their own, split again where they need it.
//  - Triangles whose shells cross where no offset mends it (the surface crosses itself, or two
//    sheets coincide): the piece is regrown from its first triangle across its edges, a
//    triangle joining only when no triangle it crosses is in already; what is left starts the
//    next piece. Triangles whose own shell crosses itself leave for `rest`. The same regrowing,
//    with "uses a directed edge already in" for "crosses", first cuts a surface that is not
//    an oriented manifold along its edges (non-orientable, or several triangles on an edge).
// Every cut leaves pieces strictly smaller than the one cut, so the process ends; a work budget
// (triangles thickened, a multiple of the surface's) sends what is left to `rest`.
#include <algorithm>
#include <array>
#include <cstdint>
#include <deque>
#include <iterator>
#include <numeric>

#include "wrap_shell.hpp"

namespace safehull::detail {
namespace {

// Triangles thickened in all attempts together, at most this many times the surface's (plus a
// constant for small surfaces): a surface that needs more goes to voxels. A strip of 80k
// triangles crossing itself ten times takes 10 shells in 2.2 s (`safehull mesh --epsilon 1%`:
// 1,702 vertices within 0.24% of the diagonal, 8.2 s; with voxels 3,046 within 0.74%, 0.7 s).
constexpr std::size_t kWorkFactor = 8;
constexpr std::size_t kWorkConstant = 20000;
// Start positions tried when splitting a closed fan into runs (each try is O(k) small LPs).
constexpr std::size_t kFanStarts = 8;

std::uint64_t edge_key(int a, int b) {
  return std::uint64_t(std::uint32_t(a)) << 32 | std::uint32_t(b);
}

// Directed edges of a piece, each to its triangle (an oriented surface uses each at most once;
// before the first cut, a broken one may use it more often).
class EdgeIndex {
 public:
  EdgeIndex(const std::vector<Triangle>& tris, const std::vector<int>& piece) {
    edges_.reserve(3 * piece.size());
    for (int t : piece)
      for (int k = 0; k < 3; ++k)
        edges_.emplace_back(edge_key(tris[t][k], tris[t][(k + 1) % 3]), t);
    std::sort(edges_.begin(), edges_.end());
  }
  /// The first triangle running a -> b, or -1.
  int find(int a, int b) const {
    const auto it = first(a, b);
    return it != edges_.end() && it->first == edge_key(a, b) ? it->second : -1;
  }
  /// Calls f(t) for every triangle t running a -> b.
  template <class F>
  void for_each(int a, int b, F&& f) const {
    for (auto it = first(a, b); it != edges_.end() && it->first == edge_key(a, b); ++it)
      f(it->second);
  }
  /// Pairs of triangles running the same directed edge.
  std::vector<std::array<int, 2>> repeats() const {
    std::vector<std::array<int, 2>> out;
    for (std::size_t i = 1; i < edges_.size(); ++i)
      for (std::size_t j = i; j-- > 0 && edges_[j].first == edges_[i].first;)
        out.push_back({edges_[j].second, edges_[i].second});
    return out;
  }

 private:
  std::vector<std::pair<std::uint64_t, int>>::const_iterator first(int a, int b) const {
    return std::lower_bound(edges_.begin(), edges_.end(), std::make_pair(edge_key(a, b), -1));
  }
  std::vector<std::pair<std::uint64_t, int>> edges_;
};

// Pieces of `members` joined across edges (each triangle to the one running its edge backwards).
std::vector<std::vector<int>> components(const std::vector<Triangle>& tris,
                                         std::vector<int> members) {
  std::sort(members.begin(), members.end());
  const EdgeIndex edges(tris, members);
  std::vector<std::vector<int>> out;
  std::vector<int> done;  // sorted members already placed
  std::vector<char> placed(members.size(), 0);
  auto slot = [&](int t) {
    return std::size_t(std::lower_bound(members.begin(), members.end(), t) - members.begin());
  };
  for (std::size_t s = 0; s < members.size(); ++s) {
    if (placed[s]) continue;
    std::vector<int> piece{members[s]};
    placed[s] = 1;
    for (std::size_t q = 0; q < piece.size(); ++q) {
      const Triangle& t = tris[piece[q]];
      for (int k = 0; k < 3; ++k)
        edges.for_each(t[(k + 1) % 3], t[k], [&](int u) {
          if (placed[slot(u)]) return;
          placed[slot(u)] = 1;
          piece.push_back(u);
        });
    }
    std::sort(piece.begin(), piece.end());
    out.push_back(std::move(piece));
  }
  return out;
}

bool common_side(const std::vector<Vec3>& normals) {
  return outward_direction(normals) != Vec3::Zero();
}

// Runs of consecutive triangles of a fan (in order around its vertex; `closed`: the last is next
// to the first) that each face a common side; greedy from a start is optimal for an open fan,
// and a closed one tries a few starts. Returns the run of each triangle.
std::vector<int> split_fan(const std::vector<Vec3>& normals, bool closed) {
  const std::size_t k = normals.size();
  std::vector<int> best;
  std::size_t best_runs = k + 1;
  const std::size_t starts = closed ? std::min(k, kFanStarts) : 1;
  for (std::size_t si = 0; si < starts; ++si) {
    const std::size_t start = si * k / starts;
    std::vector<int> run(k, 0);
    std::vector<Vec3> group;
    int runs = 0;
    for (std::size_t i = 0; i < k; ++i) {
      const std::size_t j = (start + i) % k;
      group.push_back(normals[j]);
      if (group.size() > 1 && !common_side(group)) {
        group.assign(1, normals[j]);
        ++runs;
      }
      run[j] = runs;
    }
    if (std::size_t(runs + 1) < best_runs) best_runs = std::size_t(runs + 1), best = run;
  }
  return best;
}

// Triangles of `piece` to take out so that every vertex of `stuck` keeps only fans that face a
// common side (the largest run of each of its fans stays).
std::vector<int> cut_fans(const std::vector<Vec3>& positions, const std::vector<Triangle>& tris,
                          const std::vector<int>& piece, const std::vector<int>& stuck) {
  const EdgeIndex edges(tris, piece);
  std::vector<std::pair<int, int>> corners;  // (vertex, triangle), by vertex
  for (int t : piece)
    for (int v : tris[t])
      if (std::binary_search(stuck.begin(), stuck.end(), v)) corners.emplace_back(v, t);
  std::sort(corners.begin(), corners.end());
  auto corner_index = [](const Triangle& t, int v) { return t[0] == v ? 0 : t[1] == v ? 1 : 2; };
  auto normal = [&](int t) {
    const Vec3 &a = positions[tris[t][0]], &b = positions[tris[t][1]], &c = positions[tris[t][2]];
    return Vec3((b - a).cross(c - a).normalized());
  };
  // Vertices one after another, each seeing only what the ones before left (two vertices of
  // one edge could otherwise each keep the triangle the other takes out).
  std::vector<char> removed(piece.size(), 0);
  auto gone = [&](int t) {
    return t < 0 ||
           removed[std::size_t(std::lower_bound(piece.begin(), piece.end(), t) - piece.begin())] !=
               0;
  };
  std::vector<int> out;
  for (std::size_t i = 0; i < corners.size();) {
    const int v = corners[i].first;
    std::size_t j = i;
    while (j < corners.size() && corners[j].first == v) ++j;
    std::vector<int> fan_tris;
    for (std::size_t q = i; q < j; ++q)
      if (!gone(corners[q].second)) fan_tris.push_back(corners[q].second);
    std::vector<char> used(fan_tris.size(), 0);
    auto local = [&](int t) {
      return std::size_t(std::lower_bound(fan_tris.begin(), fan_tris.end(), t) - fan_tris.begin());
    };
    // The triangle after t around v runs (x, v) where t runs (v, x); before it, (v, w).
    auto after = [&](int t) {
      const int k = corner_index(tris[t], v);
      const int u = edges.find(tris[t][(k + 1) % 3], v);
      return gone(u) ? -1 : u;
    };
    auto before = [&](int t) {
      const int k = corner_index(tris[t], v);
      const int u = edges.find(v, tris[t][(k + 2) % 3]);
      return gone(u) ? -1 : u;
    };
    for (std::size_t s = 0; s < fan_tris.size(); ++s) {
      if (used[s]) continue;
      // Walk back to the fan's first triangle (or once around), then forward over it.
      int first = fan_tris[s];
      for (std::size_t step = 0; step < fan_tris.size(); ++step) {
        const int b = before(first);
        if (b < 0 || b == fan_tris[s]) break;
        first = b;
      }
      std::vector<int> fan{first};
      used[local(first)] = 1;
      bool closed = false;
      for (int t = after(first); t >= 0; t = after(t)) {
        if (t == first) {
          closed = true;
          break;
        }
        if (used[local(t)]) break;
        used[local(t)] = 1;
        fan.push_back(t);
      }
      std::vector<Vec3> normals;
      for (int t : fan) normals.push_back(normal(t));
      if (common_side(normals)) continue;
      const std::vector<int> run = split_fan(normals, closed);
      const int runs = *std::max_element(run.begin(), run.end()) + 1;
      std::vector<std::size_t> size(std::size_t(runs), 0);
      for (int r : run) ++size[std::size_t(r)];
      const int keep = int(std::max_element(size.begin(), size.end()) - size.begin());
      for (std::size_t q = 0; q < fan.size(); ++q)
        if (run[q] != keep) {
          out.push_back(fan[q]);
          removed[std::size_t(std::lower_bound(piece.begin(), piece.end(), fan[q]) -
                              piece.begin())] = 1;
        }
    }
    i = j;
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// `piece` regrown into parts that hold no crossing pair (pairs as global triangle indices);
// triangles crossing themselves go to `rest`.
std::vector<std::vector<int>> separate(const std::vector<Triangle>& tris,
                                       const std::vector<int>& piece,
                                       const std::vector<std::array<int, 2>>& pairs,
                                       std::vector<int>& rest) {
  std::vector<std::pair<int, int>> conflict;  // both directions, sorted
  for (const auto& p : pairs) {
    if (p[0] == p[1]) continue;
    conflict.emplace_back(p[0], p[1]);
    conflict.emplace_back(p[1], p[0]);
  }
  std::sort(conflict.begin(), conflict.end());
  const EdgeIndex edges(tris, piece);
  auto slot = [&](int t) {
    return std::size_t(std::lower_bound(piece.begin(), piece.end(), t) - piece.begin());
  };
  std::vector<int> region(piece.size(), -1);
  for (const auto& p : pairs)
    if (p[0] == p[1]) {
      region[slot(p[0])] = -2;
      rest.push_back(p[0]);
    }
  auto fits = [&](int t, int r) {
    auto it = std::lower_bound(conflict.begin(), conflict.end(), std::make_pair(t, -1));
    for (; it != conflict.end() && it->first == t; ++it)
      if (region[slot(it->second)] == r) return false;
    return true;
  };
  std::vector<std::vector<int>> out;
  for (std::size_t s = 0; s < piece.size(); ++s) {
    if (region[s] != -1) continue;
    const int r = int(out.size());
    std::vector<int> part{piece[s]};
    region[s] = r;
    for (std::size_t q = 0; q < part.size(); ++q) {
      const Triangle& t = tris[part[q]];
      for (int k = 0; k < 3; ++k)
        edges.for_each(t[(k + 1) % 3], t[k], [&](int u) {
          if (region[slot(u)] != -1 || !fits(u, r)) return;
          region[slot(u)] = r;
          part.push_back(u);
        });
    }
    std::sort(part.begin(), part.end());
    out.push_back(std::move(part));
  }
  return out;
}

}  // namespace

ShellPieces thicken_in_pieces(const std::vector<Vec3>& positions, std::vector<Triangle> triangles,
                              double offset, double slack) {
  ShellPieces out;
  const std::size_t n = triangles.size();
  double moved = 0.0;
  std::vector<int> all;
  std::vector<Triangle> flipped = triangles;
  if (flip_caps(positions, flipped, slack, moved)) {
    out.surface = std::move(flipped);
    all.resize(n);
    std::iota(all.begin(), all.end(), 0);
  } else {  // no flips: the zero-area triangles go to `rest`, the others on
    out.surface = std::move(triangles);
    moved = 0.0;
    for (std::size_t t = 0; t < n; ++t) {
      std::vector<Triangle> one{out.surface[t]};  // alone, it "flips" only when it has area
      double h = 0.0;
      if (flip_caps(positions, one, 0.0, h))
        all.push_back(int(t));
      else
        out.rest.push_back(int(t));
    }
  }
  const std::vector<Triangle>& tris = out.surface;
  std::deque<std::vector<int>> work;
  // A surface that is not an oriented manifold along its edges (non-orientable, or several
  // triangles on one edge) is first cut into pieces that use each directed edge once.
  const std::vector<std::array<int, 2>> repeats = EdgeIndex(tris, all).repeats();
  if (all.empty())
    return out;
  else if (repeats.empty())
    work.push_back(std::move(all));
  else
    for (auto& p : separate(tris, all, repeats, out.rest)) work.push_back(std::move(p));
  std::size_t spent = 0;
  const std::size_t allowance = kWorkFactor * n + kWorkConstant;
  while (!work.empty()) {
    std::vector<int> piece = std::move(work.front());
    work.pop_front();
    if (spent + piece.size() > allowance) {
      out.rest.insert(out.rest.end(), piece.begin(), piece.end());
      continue;
    }
    spent += piece.size();
    std::vector<Triangle> local;
    local.reserve(piece.size());
    for (int t : piece) local.push_back(tris[t]);
    ShellWrap shell = thicken_surface(positions, std::move(local), offset, 0.0);
    if (!shell.mesh.triangles.empty()) {
      shell.extra_distance = (shell.extra_distance + moved) * (1.0 + 1e-12);
      out.shells.push_back(std::move(shell));
      continue;
    }
    std::vector<std::vector<int>> parts;
    const std::size_t rest_before = out.rest.size();
    if (!shell.stuck.empty()) {
      const std::vector<int> cut = cut_fans(positions, tris, piece, shell.stuck);
      std::vector<int> kept;
      std::set_difference(piece.begin(), piece.end(), cut.begin(), cut.end(),
                          std::back_inserter(kept));
      if (!cut.empty() && !kept.empty()) {
        parts = components(tris, kept);
        for (auto& p : components(tris, cut)) parts.push_back(std::move(p));
      }
    } else if (!shell.crossing.empty()) {
      for (auto& p : shell.crossing) p = {piece[p[0]], piece[p[1]]};
      parts = separate(tris, piece, shell.crossing, out.rest);
    }
    if (parts.empty()) {  // refused for another reason: nothing to cut
      out.rest.resize(rest_before);
      out.rest.insert(out.rest.end(), piece.begin(), piece.end());
      continue;
    }
    for (auto& p : parts) work.push_back(std::move(p));
  }
  std::sort(out.rest.begin(), out.rest.end());
  return out;
}

}  // namespace safehull::detail
