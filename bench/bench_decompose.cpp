// Bounding convex decomposition on real meshes: time of `decompose` on the bounding mesh (made as
// `safehull decompose` does, outside the timed loop) and hull statistics as counters.
//   ./build/bin/bench_decompose [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "safehull/bounding_mesh.hpp"
#include "safehull/decompose.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"

using namespace safehull;

static std::string data_path(const std::string& relative) {
  const char* env = std::getenv("SAFEHULL_SHARED_DATA");
  return std::string(env && *env ? env : SAFEHULL_SHARED_DATA_DEFAULT) + "/" + relative;
}

struct Prepared {
  Mesh original, closed, bounding;
};

static const Prepared& prepared(const std::string& relative) {
  static std::map<std::string, Prepared> cache;
  auto it = cache.find(relative);
  if (it != cache.end()) return it->second;
  Prepared p;
  p.original = load_mesh(data_path(relative));
  const double epsilon = 0.005 * diagonal(p.original);
  RepairOptions ro;
  ro.wrapper_distance = 0.5 * epsilon;
  const RepairResult repaired = make_closed(p.original, ro);
  std::size_t total = 0;
  for (const Mesh& part : repaired.parts) total += part.vertices.size();
  for (const Mesh& part : repaired.parts) {
    BoundingMeshOptions bm;
    bm.epsilon = epsilon;
    bm.target_vertices =
        std::max<std::size_t>(8, 3000 * part.vertices.size() / std::max<std::size_t>(total, 1));
    const BoundingMeshResult r = bounding_mesh(part, bm);
    for (Mesh* to : {&p.closed, &p.bounding}) {
      const Mesh& from = to == &p.closed ? part : r.mesh;
      const int offset = static_cast<int>(to->vertices.size());
      to->vertices.insert(to->vertices.end(), from.vertices.begin(), from.vertices.end());
      for (const Triangle& t : from.triangles)
        to->triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    }
  }
  return cache.emplace(relative, std::move(p)).first->second;
}

static void BM_decompose(benchmark::State& state, const std::string& relative) {
  if (!std::filesystem::exists(data_path(relative))) {
    state.SkipWithError("shared data absent");
    return;
  }
  const Prepared& p = prepared(relative);
  DecomposeOptions o;
  o.max_hulls = static_cast<std::size_t>(state.range(0));
  o.max_hull_vertices = static_cast<std::size_t>(state.range(0));
  DecomposeResult r;
  for (auto _ : state) {
    r = decompose(p.bounding, o, p.original);
    benchmark::DoNotOptimize(r.hulls.data());
  }
  std::size_t vertices = 0;
  for (const ConvexHull& h : r.hulls) vertices += h.mesh.vertices.size();
  const double diag = diagonal(p.original);
  state.counters["triangles"] = static_cast<double>(p.bounding.triangles.size());
  state.counters["hulls"] = static_cast<double>(r.hulls.size());
  state.counters["vertices"] = static_cast<double>(vertices);
  state.counters["bulge_pct"] = 100.0 * hull_bulge(r.hulls, p.closed) / diag;
  // The honest number: a certified bound over the whole hull surfaces, not samples of them.
  state.counters["certified_pct"] = 100.0 * certified_bulge(r.hulls, p.closed) / diag;
  state.counters["volume_ratio"] = r.volume_ratio;
}

static const std::vector<std::string> kMeshes = {
    "meshes/bunny/bunny.obj",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Body.STL",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Hip1.STL",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Thigh1.STL",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Knee1.STL",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Shin1.STL",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Ankle1.STL",
    "robots/jpl_athlete_t12/urdf/T12/meshes/Foot1.STL",
    "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/collision/"
    "robotiq_arg2f_base_link.stl",
    "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/collision/"
    "robotiq_arg2f_85_inner_knuckle.dae",
    "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/collision/"
    "robotiq_arg2f_85_outer_knuckle.dae",
    "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/collision/"
    "robotiq_arg2f_85_outer_finger.dae",
    "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/collision/"
    "robotiq_arg2f_85_inner_finger.dae",
    "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/visual/"
    "robotiq_arg2f_85_base_link.dae",
};

static const bool registered = [] {
  for (const std::string& m : kMeshes) {
    const std::string name = "decompose/" + std::filesystem::path(m).filename().string();
    benchmark::RegisterBenchmark(name.c_str(), [m](benchmark::State& s) { BM_decompose(s, m); })
        ->Arg(16)
        ->Arg(64)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
  }
  return true;
}();

BENCHMARK_MAIN();
