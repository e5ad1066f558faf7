// The segmentation of walled parts: a hollow box, a cup, a plate with through holes. Their
// clusters must be wall slabs (an outer face with the inner face behind it), whose hulls stay
// inside the solid, not patches that wrap a corner and whose hulls cut through the cavity.
// Every check measures the hulls against the solid with the independent checkers (winding
// number, brute-force distance), never with the decomposition's own distance code.
#include <catch2/catch.hpp>

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <random>

#include "checkers.hpp"
#include "decompose_internal.hpp"
#include "safehull/decompose.hpp"
#include "safehull/io.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

// Largest distance outside `solid` over `points` (0 for points inside or on it).
double farthest_outside(const Mesh& solid, const std::vector<Vec3>& points) {
  const WindingNumber winding(solid);
  double worst = 0.0;
  for (const Vec3& p : points)
    if (winding(p) < 0.5) worst = std::max(worst, point_mesh_distance(solid, p));
  return worst;
}

// Points of the convex hull of `points` without building it: convex combinations of four of
// them, with random weights. Every one lies in the hull, and where the hull passes through a
// cavity a fair share of them lands there.
std::vector<Vec3> hull_points(const std::vector<Vec3>& points, std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, points.size() - 1);
  std::exponential_distribution<double> weight(1.0);
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 p = Vec3::Zero();
    double total = 0.0;
    for (int k = 0; k < 4; ++k) {
      const double w = weight(rng);
      p += w * points[pick(rng)];
      total += w;
    }
    out.push_back(p / total);
  }
  return out;
}

std::vector<std::vector<int>> clusters_of(const Mesh& mesh, std::size_t cap) {
  detail::SegmentOptions so;
  so.max_clusters = cap;
  so.max_hull_vertices = cap;
  so.concavity = 0.02 * diagonal(mesh);  // decompose's default
  so.aspect_weight = 1e-4;
  so.virtual_distance = so.concavity;
  return detail::segment(mesh, so);
}

struct Walled {
  const char* name;
  Mesh mesh;
};

std::vector<Walled> walled() {
  return {{"hollow box", hollow_box(2.0, 1.2, 4)},
          {"open box", open_box(2.0, 1.2, 4)},
          {"plate with holes", box_with_through_holes()}};
}

// Points of the hull of `points` on chords between pairs of them (at most `n` points, spread
// over the set, at a quarter, half and three quarters of each chord): where a hull bridges a
// hole, its chords cross it, while combinations of many points gather near the centroid.
std::vector<Vec3> chord_points(std::vector<Vec3> points, std::size_t n) {
  std::sort(points.begin(), points.end(), [](const Vec3& a, const Vec3& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  std::vector<Vec3> spread;
  for (std::size_t i = 0; i < n && i < points.size(); ++i)
    spread.push_back(points[i * points.size() / std::min(n, points.size())]);
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < spread.size(); ++i)
    for (std::size_t j = i + 1; j < spread.size(); ++j)
      for (double t : {0.25, 0.5, 0.75}) out.push_back((1.0 - t) * spread[i] + t * spread[j]);
  return out;
}

// A ring: the rectangle [r, R] x [0, h] of the (radius, z) plane revolved about z in n steps,
// each of its four sides split into `bands`. Closed and outward-oriented.
Mesh ring(double R, double r, double h, int n, int bands) {
  std::vector<std::pair<double, double>> profile;  // (radius, z), counter-clockwise
  for (int k = 0; k < bands; ++k) profile.emplace_back(R, h * k / bands);
  for (int k = 0; k < bands; ++k) profile.emplace_back(R - (R - r) * k / bands, h);
  for (int k = 0; k < bands; ++k) profile.emplace_back(r, h - h * k / bands);
  for (int k = 0; k < bands; ++k) profile.emplace_back(r + (R - r) * k / bands, 0.0);
  const int p = static_cast<int>(profile.size());
  Mesh m;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    for (const auto& [radius, z] : profile)
      m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), z);
  }
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < p; ++k) {
      const int a = i * p + k, b = i * p + (k + 1) % p;
      const int c = (i + 1) % n * p + k, d = (i + 1) % n * p + (k + 1) % p;
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
    }
  return m;
}

}  // namespace

TEST_CASE("segment: a ring's clusters do not bridge its bore", "[decomposition]") {
  // A wide flat ring (the demo base's flange): two half rings of its outer wall and top face
  // have a hull that spans the bore, yet their normals see nothing and four samples per hull
  // face missed it (clusters bulged 5.1% of the diagonal into the bore, at both caps). Their
  // hulls are probed along chords, which cross the bore where a hull bridges it.
  const Mesh m = ring(3.0, 1.0, 1.0, 64, 4);
  REQUIRE(check_topology(m).ok());
  REQUIRE(signed_volume(m) == Approx(M_PI * (9.0 - 1.0)).epsilon(0.01));
  for (std::size_t cap : {16, 32}) {
    INFO("cap " << cap);
    const auto clusters = clusters_of(m, cap);
    double worst = 0.0;
    for (std::size_t c = 0; c < clusters.size(); ++c) {
      std::vector<Vec3> points;
      for (int t : clusters[c])
        for (int v : m.triangles[t]) points.push_back(m.vertices[v]);
      worst = std::max(worst, farthest_outside(m, chord_points(points, 48)));
    }
    CHECK(worst <= 0.03 * diagonal(m));
  }
}

TEST_CASE("segment: walled parts split into clusters whose hulls stay in the solid",
          "[decomposition]") {
  for (const Walled& s : walled())
    for (std::size_t cap : {16, 64}) {
      INFO(s.name << " at a cap of " << cap);
      const auto clusters = clusters_of(s.mesh, cap);
      REQUIRE(!clusters.empty());
      REQUIRE(clusters.size() <= cap);
      // A partition of the triangles.
      std::vector<int> owner(s.mesh.triangles.size(), -1);
      for (std::size_t c = 0; c < clusters.size(); ++c)
        for (int t : clusters[c]) {
          REQUIRE(owner.at(t) == -1);
          owner[t] = static_cast<int>(c);
        }
      CHECK(std::count(owner.begin(), owner.end(), -1) == 0);
      // Each cluster's hull inside the solid: these shapes have wall slabs whose hulls do not
      // leave it at all, and the clustering stops (well below either cap) before a merge that
      // would bulge past its 2% threshold.
      double worst = 0.0;
      for (std::size_t c = 0; c < clusters.size(); ++c) {
        std::vector<Vec3> points;
        for (int t : clusters[c])
          for (int v : s.mesh.triangles[t]) points.push_back(s.mesh.vertices[v]);
        worst = std::max(worst, farthest_outside(s.mesh, hull_points(points, 400, 17 + c)));
      }
      CHECK(worst <= 1e-9 * diagonal(s.mesh));
    }
}

TEST_CASE("segment: deterministic, also across separate shells", "[decomposition]") {
  const Mesh m = hollow_box(2.0, 1.2, 4);  // two shells: joined by facing edges
  CHECK(clusters_of(m, 16) == clusters_of(m, 16));
  const Mesh two = merged(hollow_box(2.0, 1.2, 4), translated(torus(1.0, 0.3, 24, 8), {3, 0, 0}));
  CHECK(clusters_of(two, 16) == clusters_of(two, 16));
}

TEST_CASE("decompose: walled parts meet the bulge targets", "[decomposition]") {
  // Issue 4: at most 3% of the diagonal at 16 hulls of 16 vertices, 2% at 64 of 64. Hull
  // surfaces sampled densely and measured against the solid independently (the certified
  // bound, in the [.report] table, takes seconds where hulls lie on the surface).
  for (const Walled& s : walled())
    for (std::size_t cap : {16, 64}) {
      INFO(s.name << " at " << cap << " hulls of " << cap << " vertices");
      DecomposeOptions o;
      o.max_hulls = cap;
      o.max_hull_vertices = cap;
      const DecomposeResult r = decompose(s.mesh, o);
      const double target = (cap == 16 ? 0.03 : 0.02) * diagonal(s.mesh);
      std::vector<Vec3> samples;
      for (const ConvexHull& h : r.hulls) {
        const std::vector<Vec3> on = sample_surface(h.mesh, 2000, 5);
        samples.insert(samples.end(), on.begin(), on.end());
        samples.insert(samples.end(), h.mesh.vertices.begin(), h.mesh.vertices.end());
      }
      CHECK(farthest_outside(s.mesh, samples) <= target);
    }
}

// The slotted bar of the refine_clusters tests, and the largest distance outside it of the
// clusters' hulls, sampled (chords and convex combinations) and measured by winding number and
// surface distance: independent of the bulge refine_clusters computes.
static Mesh slotted_bar() {
  return extrude_cells({"####.####", "####.####", "####.####", "####.####", "#########"}, 1.0, 0.25,
                       2);
}

static double worst_sampled_hull(const Mesh& bar, const std::vector<std::vector<int>>& clusters) {
  double w = 0.0;
  for (const std::vector<int>& c : clusters) {
    std::vector<Vec3> points;
    for (int t : c)
      for (int v : bar.triangles[t]) points.push_back(bar.vertices[v]);
    std::vector<Vec3> samples = chord_points(points, 60);
    for (const Vec3& p : hull_points(points, 2000, 11)) samples.push_back(p);
    w = std::max(w, farthest_outside(bar, samples));
  }
  return w;
}

// `clusters` is a partition of `bar`'s triangles into `count` sorted, non-empty clusters.
static void check_partition(const Mesh& bar, const std::vector<std::vector<int>>& clusters,
                            std::size_t count) {
  REQUIRE(clusters.size() == count);
  std::vector<int> all;
  for (const std::vector<int>& c : clusters) {
    REQUIRE(!c.empty());
    CHECK(std::is_sorted(c.begin(), c.end()));
    all.insert(all.end(), c.begin(), c.end());
  }
  std::sort(all.begin(), all.end());
  std::vector<int> every(bar.triangles.size());
  for (std::size_t t = 0; t < every.size(); ++t) every[t] = static_cast<int>(t);
  CHECK(all == every);  // a partition of the same triangles
}

// refine_clusters, checked: deterministic, and a partition of the same triangles into as many
// sorted, non-empty clusters.
static std::vector<std::vector<int>> checked_refinement(
    const Mesh& bar, const std::vector<std::vector<int>>& clusters, double threshold) {
  const std::vector<std::vector<int>> refined = detail::refine_clusters(bar, clusters, threshold);
  CHECK(refined == detail::refine_clusters(bar, clusters, threshold));  // deterministic
  check_partition(bar, refined, clusters.size());
  return refined;
}

// A slotted bar: two prongs either side of a slot one cell wide on a base. Three clusters
// (each prong, the base) keep their hulls in the solid; here the left prong's cluster also holds
// a small patch of the slot's far wall, as a greedy merge can leave it, and its hull bridges the
// slot. refine_clusters moves the patch back. Checked independently: the partition, and the
// clusters' hulls sampled (chords and convex combinations) against the solid by winding number
// and surface distance.
// The bar's clusters: the left prong with a patch of the slot's far wall, the right prong, the
// base.
static std::vector<std::vector<int>> slot_patch_clusters(const Mesh& bar) {
  std::vector<std::vector<int>> clusters(3);  // left prong and patch, right prong, base
  for (int t = 0; t < static_cast<int>(bar.triangles.size()); ++t) {
    Vec3 lo = bar.vertices[bar.triangles[t][0]], hi = lo, centre = Vec3::Zero();
    for (int v : bar.triangles[t]) {
      lo = lo.cwiseMin(bar.vertices[v]);
      hi = hi.cwiseMax(bar.vertices[v]);
      centre += bar.vertices[v] / 3.0;
    }
    const bool left = hi.x() <= -0.5 + 1e-9 && lo.y() >= -1.5 - 1e-9;
    const bool right = lo.x() >= 0.5 - 1e-9 && lo.y() >= -1.5 - 1e-9;
    const bool patch = right && centre.x() < 0.5 + 1e-9 && centre.y() > 1.5 && centre.y() < 2.0;
    clusters[left || patch ? 0 : right ? 1 : 2].push_back(t);
  }
  return clusters;
}

TEST_CASE("refine_clusters: a patch across a slot goes back to its own side", "[decomposition]") {
  const Mesh bar = slotted_bar();
  const double D = diagonal(bar);
  const std::vector<std::vector<int>> clusters = slot_patch_clusters(bar);
  const double before = worst_sampled_hull(bar, clusters);
  REQUIRE(before > 0.03 * D);  // the slot is 1 wide, the diagonal 10.3

  const double threshold = 0.02 * D;  // decompose's default
  const std::vector<std::vector<int>> refined = checked_refinement(bar, clusters, threshold);
  const double after = worst_sampled_hull(bar, refined);
  CHECK(after <= 0.005 * D);

  // The clusters of the segmentation itself, at the same cap, are left as they are: they do
  // not bridge the slot.
  const std::vector<std::vector<int>> own = clusters_of(bar, 3);
  CHECK(detail::refine_clusters(bar, own, threshold) == own);
}

// The same bar, the left prong's cluster now holding a patch at the far end of the right
// prong's outer wall, 4.5 cells from the slot its hull bridges: no triangle of the cluster near
// the hull's worst point (over the slot) can take that point out of the hull, but those around
// a corner of the face holding it can (the demo's base: a bottom triangle 54 mm from where its
// cluster's hull bridged the flange's overhang, 4.2% -> 4.0%). Checked as above.
// The second refinement, made later from what refine_clusters left (decompose makes it only
// where a trial needs it): the first result is the same as without it, the state outlives the
// call (the caches it keeps refer to each other, so they must not have moved), and the second
// refinement is deterministic, new, and a partition of the same triangles into as many sorted,
// non-empty clusters. Nothing is left where nothing moved.
TEST_CASE("refine_deeper: made later from the state refine_clusters leaves", "[decomposition]") {
  const Mesh bar = slotted_bar();
  const std::vector<std::vector<int>> clusters = slot_patch_clusters(bar);
  const double threshold = 0.01 * diagonal(bar);  // lower than the default, for deeper moves
  auto deeper = [&](std::vector<std::vector<int>>* first, double* largest) {
    std::shared_ptr<detail::RefineCache> cache;
    *first = detail::refine_clusters(bar, clusters, threshold, nullptr, &cache);
    REQUIRE(cache);
    return detail::refine_deeper(*cache, largest);
  };
  std::vector<std::vector<int>> first, again;
  double largest = -1.0, largest_again = -1.0;
  const std::vector<std::vector<int>> deep = deeper(&first, &largest);
  CHECK(first == detail::refine_clusters(bar, clusters, threshold));
  CHECK(deep == deeper(&again, &largest_again));  // deterministic
  CHECK(largest == largest_again);
  CHECK(largest >= 0.0);
  if (!deep.empty()) {
    CHECK(deep != first);
    check_partition(bar, deep, clusters.size());
  }
  std::shared_ptr<detail::RefineCache> none;
  const std::vector<std::vector<int>> own = clusters_of(bar, 3);
  CHECK(detail::refine_clusters(bar, own, 0.02 * diagonal(bar), nullptr, &none) == own);
  CHECK(!none);
}

TEST_CASE("refine_clusters: a far patch the worst face reaches goes back to its own side",
          "[decomposition]") {
  const Mesh bar = slotted_bar();
  const double D = diagonal(bar);
  std::vector<std::vector<int>> clusters(3);  // left prong and patch, right prong, base
  for (int t = 0; t < static_cast<int>(bar.triangles.size()); ++t) {
    Vec3 lo = bar.vertices[bar.triangles[t][0]], hi = lo;
    for (int v : bar.triangles[t]) {
      lo = lo.cwiseMin(bar.vertices[v]);
      hi = hi.cwiseMax(bar.vertices[v]);
    }
    const bool left = hi.x() <= -0.5 + 1e-9 && lo.y() >= -1.5 - 1e-9;
    const bool right = lo.x() >= 0.5 - 1e-9 && lo.y() >= -1.5 - 1e-9;
    const bool patch = right && lo.x() >= 4.5 - 1e-9 && lo.y() >= 2.0 - 1e-9;
    clusters[left || patch ? 0 : right ? 1 : 2].push_back(t);
  }
  REQUIRE(!clusters[0].empty());
  const double before = worst_sampled_hull(bar, clusters);
  REQUIRE(before > 0.04 * D);  // half the slot's width, 0.5, against a diagonal of 10.3

  const double threshold = 0.02 * D;  // decompose's default
  const std::vector<std::vector<int>> refined = checked_refinement(bar, clusters, threshold);
  CHECK(worst_sampled_hull(bar, refined) <= 0.005 * D);
}

TEST_CASE("segment: bunny table and the 10k torus time", "[.report]") {
  // The bunny beside the generated shapes of test_decompose's table; the time of a 10k-triangle
  // decomposition as the fastest of three runs (the machine is shared).
  const std::string path = shared_path("meshes/bunny/bunny.obj");
  if (path.empty()) {
    WARN("no shared data: bunny rows skipped");
  } else {
    const Mesh bunny = load_mesh(path);
    for (std::size_t cap : {16, 64}) {
      DecomposeOptions o;
      o.max_hulls = cap;
      o.max_hull_vertices = cap;
      const DecomposeResult r = decompose(bunny, o);
      std::size_t vertices = 0;
      for (const ConvexHull& h : r.hulls) vertices += h.mesh.vertices.size();
      const double D = diagonal(bunny);
      std::printf("%-18s %6zu %6zu %6zu %9.3f %10.3f %8.3f %8.3f  (%zu/%zu)\n", "bunny",
                  bunny.triangles.size(), r.hulls.size(), vertices, 100.0 * r.max_bulge / D,
                  100.0 * certified_bulge(r.hulls, bunny) / D, r.volume_ratio, r.seconds, cap, cap);
    }
  }
  const Mesh torus10k = torus(1.0, 0.3, 160, 32);
  double best = 1e300, cpu = 1e300;
  for (int run = 0; run < 3; ++run) {
    const std::clock_t start = std::clock();
    best = std::min(best, decompose(torus10k, {}).seconds);
    cpu = std::min(cpu, static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC);
  }
  std::printf("torus 10k decompose (defaults), fastest of 3: %.3f s (%.3f s of CPU)\n", best, cpu);
  double segment_cpu = 1e300;
  for (int run = 0; run < 3; ++run) {
    const std::clock_t start = std::clock();
    detail::SegmentOptions so;  // as decompose sets them for the defaults
    so.concavity = so.virtual_distance = 0.02 * diagonal(torus10k);
    so.aspect_weight = DecomposeOptions{}.aspect_weight;
    detail::segment(torus10k, so);
    segment_cpu = std::min(segment_cpu, static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC);
  }
  std::printf("  of which the segmentation: %.3f s of CPU\n", segment_cpu);
}
