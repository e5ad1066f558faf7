// Bounding mesh against meshoptimizer's meshopt_simplify on the same in-memory input and target
// (file I/O excluded), with contractions per second, peak memory per input triangle and the
// certified distance of the result (computed after the timed run, in % of the diagonal).
// Arguments: 6 and 7 are the bumpy spheres (41k and 164k vertices) reduced to 1,000 vertices, 0
// the closed bunny of the shared data (1.8k vertices) reduced to 400, as in the tests.
//   ./build/bin/bench_bounding_mesh [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <meshoptimizer.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "safehull/bounding_mesh.hpp"
#include "safehull/distance.hpp"
#include "safehull/io.hpp"

using namespace safehull;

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

static void BM_bounding_mesh(benchmark::State& state) {
  const Mesh& m = bumpy(int(state.range(0)));
  // The process peak before simplifying (libraries, the loaded mesh): the peak grows from here
  // only when bounding_mesh needs more.
  const double before = peak_rss_bytes();
  BoundingMeshOptions o;
  o.target_vertices = target_vertices(int(state.range(0)));
  o.certify_distance = false;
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
  state.counters["peak_bytes_per_triangle"] = after / double(m.triangles.size());
  state.counters["peak_growth_per_triangle"] = (after - before) / double(m.triangles.size());
  const double bound = one_sided_distance(r.mesh, m, 0.05).upper;
  state.counters["distance_bound"] = bound;
  state.counters["distance_pct_diag"] = 100.0 * bound / diagonal(m);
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
BENCHMARK(BM_meshopt_simplify)->Arg(6)->Arg(7)->Arg(0)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
