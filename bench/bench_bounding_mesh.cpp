// Bounding mesh against meshoptimizer's meshopt_simplify on the same in-memory input and target
// (file I/O excluded), with contractions per second, peak memory per input triangle and the
// certified distance of the result (computed after the timed run, in % of the diagonal).
// Arguments: 6 and 7 are the bumpy spheres (41k and 164k vertices) reduced to 1,000 vertices, 0
// the closed bunny of the shared data (1.8k vertices) reduced to 400, as in the tests.
// BM_bounding_mesh_relaxed: the same in the relaxed greedy order (order_slack = 4).
//   ./build/bin/bench_bounding_mesh [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <meshoptimizer.h>
#include <sys/resource.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <string>

#include "safehull/bounding_mesh.hpp"
#include "safehull/distance.hpp"
#include "safehull/io.hpp"

using namespace safehull;

// Live heap bytes, counted by replacing the global operator new/delete: the peak while
// bounding_mesh runs is its own working set, whatever the loader or earlier runs left in the
// process's peak RSS. (Eigen's fixed-size vectors and every std container allocate through new.)
static std::atomic<std::size_t> g_live{0}, g_peak{0};

static void* counted_alloc(std::size_t n) {
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  const std::size_t live = g_live += malloc_usable_size(p);
  std::size_t peak = g_peak.load();
  while (live > peak && !g_peak.compare_exchange_weak(peak, live)) {
  }
  return p;
}
static void counted_free(void* p) {
  if (!p) return;
  g_live -= malloc_usable_size(p);
  std::free(p);
}
void* operator new(std::size_t n) {
  return counted_alloc(n);
}
void* operator new[](std::size_t n) {
  return counted_alloc(n);
}
void operator delete(void* p) noexcept {
  counted_free(p);
}
void operator delete[](void* p) noexcept {
  counted_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  counted_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  counted_free(p);
}

static std::string data_path(const std::string& relative) {
  const char* env = std::getenv("SAFEHULL_SHARED_DATA");
  return std::string(env && *env ? env : SAFEHULL_SHARED_DATA_DEFAULT) + "/" + relative;
}

static const Mesh& bumpy(int level) {
  static Mesh meshes[3];
  Mesh& m = meshes[level == 0 ? 2 : level - 6];
  if (m.triangles.empty())
    m = load_mesh(level == 0 ? data_path("meshes/bunny/bunny.obj")
                             : data_path("meshes/bumpy/bumpy_s" + std::to_string(level) + ".off"));
  return m;
}

static std::size_t target_vertices(int level) {
  return level == 0 ? 400 : 1000;
}

static double peak_rss_bytes() {
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return 1024.0 * double(usage.ru_maxrss);
}

static void run_bounding_mesh(benchmark::State& state, double order_slack) {
  const Mesh& m = bumpy(int(state.range(0)));
  // The process peak before simplifying (libraries, the loaded mesh): the peak grows from here
  // only when bounding_mesh needs more.
  const double before = peak_rss_bytes();
  const std::size_t heap_before = g_live.load();
  g_peak = heap_before;
  BoundingMeshOptions o;
  o.target_vertices = target_vertices(int(state.range(0)));
  o.certify_distance = false;
  o.order_slack = order_slack;
  BoundingMeshResult r;
  for (auto _ : state) {
    r = bounding_mesh(m, o);
    benchmark::DoNotOptimize(r.mesh.vertices.data());
  }
  state.counters["contractions_per_s"] =
      benchmark::Counter(double(r.contractions) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["output_vertices"] = double(r.mesh.vertices.size());
  state.counters["solves_per_contraction"] = double(r.evaluations) / double(r.contractions);
  const double after = peak_rss_bytes();
  const double nt = double(m.triangles.size());
  state.counters["peak_bytes_per_triangle"] = after / nt;
  state.counters["peak_growth_per_triangle"] = (after - before) / nt;
  // The input mesh's own arrays (24 B a vertex, 12 B a triangle) plus what bounding_mesh adds:
  // the memory simplifying this mesh needs, per input triangle.
  const double input_bytes =
      double(m.vertices.size() * sizeof(Vec3) + m.triangles.size() * sizeof(Triangle));
  state.counters["growth_plus_input_per_triangle"] = (after - before + input_bytes) / nt;
  // The same with the heap peak of bounding_mesh itself (counted allocations, from the live heap
  // at its start), which no earlier peak of the process can hide.
  state.counters["heap_peak_plus_input_per_triangle"] =
      (double(g_peak.load() - heap_before) + input_bytes) / nt;
  const double bound = one_sided_distance(r.mesh, m, 0.05).upper;
  state.counters["distance_bound"] = bound;
  state.counters["distance_pct_diag"] = 100.0 * bound / diagonal(m);
}

static void BM_bounding_mesh(benchmark::State& state) {
  run_bounding_mesh(state, 0.0);
}

// The relaxed greedy order (BoundingMeshOptions::order_slack), the second argument in percent.
static void BM_bounding_mesh_relaxed(benchmark::State& state) {
  run_bounding_mesh(state, double(state.range(1)) / 100.0);
}

static void BM_meshopt_simplify(benchmark::State& state) {
  const Mesh& m = bumpy(int(state.range(0)));
  std::vector<float> positions;
  for (const Vec3& v : m.vertices)
    positions.insert(positions.end(), {float(v.x()), float(v.y()), float(v.z())});
  std::vector<unsigned> indices;
  for (const Triangle& t : m.triangles)
    indices.insert(indices.end(), {unsigned(t[0]), unsigned(t[1]), unsigned(t[2])});
  std::vector<unsigned> out(indices.size());
  // meshopt targets an index count: n vertices of a closed mesh are about 2n triangles.
  const std::size_t target_indices = 3 * 2 * target_vertices(int(state.range(0)));
  std::size_t n = 0;
  for (auto _ : state) {
    n = meshopt_simplify(out.data(), indices.data(), indices.size(), positions.data(),
                         m.vertices.size(), sizeof(float) * 3, target_indices, 1.0f, 0, nullptr);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["output_triangles"] = double(n / 3);
}

BENCHMARK(BM_bounding_mesh)->Arg(6)->Arg(7)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_bounding_mesh_relaxed)
    ->Args({6, 400})
    ->Args({7, 400})
    ->Args({0, 400})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_meshopt_simplify)->Arg(6)->Arg(7)->Arg(0)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
