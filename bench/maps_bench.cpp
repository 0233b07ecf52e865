// MAPS: hierarchy + Π + the Π⁻¹ index, single-threaded, on real meshes and subdivisions of them
// (about 10k, 50k, 75k, 100k, 300k and 1.2M faces). Reports time per stage and peak memory.
// Run: build/release/bin/maps_bench [--benchmark_filter=bunny]
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>

#include "bench_meshes.h"
#include "meshmorph/maps/inverse.h"
#include "meshmorph/maps/maps.h"

namespace {

using namespace meshmorph;

long peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024;
}

const Mesh& bench_mesh(const std::string& name, int subdivisions) {
  static std::map<std::pair<std::string, int>, Mesh> cache;
  auto& m = cache[{name, subdivisions}];
  if (m.positions.empty()) {
    PolygonSoup s = read_soup(bench::data_mesh(name));
    for (int i = 0; i < subdivisions; ++i) s = bench::subdivide_midpoint(s);
    diagnose(s);
    m = build_mesh(s);
  }
  return m;
}

void BM_Maps(benchmark::State& state, const char* name, int subdivisions) {
  const Mesh& m = bench_mesh(name, subdivisions);
  std::size_t base = 0;
  double hierarchy = 0, index = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const Parameterization p = build_maps(m);
    const auto t1 = std::chrono::steady_clock::now();
    const ParameterizationIndex inv(m, p);
    const auto t2 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(inv.entries());
    base = p.base.vertex.size();
    hierarchy = std::chrono::duration<double>(t1 - t0).count();
    index = std::chrono::duration<double>(t2 - t1).count();
  }
  state.counters["faces"] = static_cast<double>(m.topology.n_faces());
  state.counters["base_vertices"] = static_cast<double>(base);
  state.counters["hierarchy_s"] = hierarchy;
  state.counters["index_s"] = index;
  state.counters["peak_MB"] = static_cast<double>(peak_rss_mb());
}

BENCHMARK_CAPTURE(BM_Maps, homer_10k, "homer.off", 0)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_CAPTURE(BM_Maps, armadillo_52k, "armadillo.off", 0)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK_CAPTURE(BM_Maps, bunny00_75k, "bunny00.off", 0)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_CAPTURE(BM_Maps, mannequin_devil_104k, "mannequin-devil.off", 1)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Maps, bunny00_300k, "bunny00.off", 1)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Maps, bunny00_1200k, "bunny00.off", 2)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
