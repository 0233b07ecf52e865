// Reading, diagnosing and building meshes: bunny00.off (75k faces) and 4x / 16x subdivisions of
// it (300k, 1.2M faces) in each format. Run: build/release/bin/io_bench
#include <benchmark/benchmark.h>

#include <filesystem>

#include "bench_meshes.h"

namespace {

using namespace meshmorph;
namespace fs = std::filesystem;

// bunny00 at level 0, 1, 2 (75k, 300k, 1.2M faces), written once per format into the temp dir.
const fs::path& bench_file(int level, const char* ext) {
  static std::map<std::pair<int, std::string>, fs::path> files;
  auto& p = files[{level, ext}];
  if (p.empty()) {
    PolygonSoup s = read_soup(bench::data_mesh("bunny00.off"));
    for (int i = 0; i < level; ++i) s = bench::subdivide_midpoint(s);
    p = fs::temp_directory_path() / ("meshmorph-bench-bunny-" + std::to_string(level) + "." + ext);
    if (!fs::exists(p)) write_soup(s, p);
  }
  return p;
}

void BM_Read(benchmark::State& state, const char* ext) {
  const fs::path& p = bench_file(static_cast<int>(state.range(0)), ext);
  std::size_t faces = 0;
  for (auto _ : state) {
    PolygonSoup s = read_soup(p);
    faces = s.triangles.size();
    benchmark::DoNotOptimize(s.positions.data());
  }
  state.counters["faces"] = static_cast<double>(faces);
  state.counters["faces/s"] = benchmark::Counter(static_cast<double>(faces), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Load(benchmark::State& state) {
  // read + diagnose + build the halfedge mesh: what every pipeline command does first.
  const fs::path& p = bench_file(static_cast<int>(state.range(0)), "ply");
  std::size_t faces = 0;
  for (auto _ : state) {
    LoadedMesh m = load_mesh(p);
    faces = m.mesh.topology.n_faces();
    benchmark::DoNotOptimize(m.mesh.positions.data());
  }
  state.counters["faces"] = static_cast<double>(faces);
}

void BM_Diagnose(benchmark::State& state) {
  const PolygonSoup s = read_soup(bench_file(static_cast<int>(state.range(0)), "ply"));
  for (auto _ : state) {
    PolygonSoup copy = s;
    benchmark::DoNotOptimize(diagnose(copy).genus);
  }
  state.counters["faces"] = static_cast<double>(s.triangles.size());
}

void BM_BuildHalfedge(benchmark::State& state) {
  const PolygonSoup s = read_soup(bench_file(static_cast<int>(state.range(0)), "ply"));
  for (auto _ : state) benchmark::DoNotOptimize(build_mesh(s).topology.n_edges());
  state.counters["faces"] = static_cast<double>(s.triangles.size());
}

void BM_WritePly(benchmark::State& state) {
  const PolygonSoup s = read_soup(bench_file(static_cast<int>(state.range(0)), "ply"));
  const fs::path out = fs::temp_directory_path() / "meshmorph-bench-out.ply";
  for (auto _ : state) write_soup(s, out);
  fs::remove(out);
  state.counters["faces"] = static_cast<double>(s.triangles.size());
}

BENCHMARK_CAPTURE(BM_Read, off, "off")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, obj, "obj")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, ply, "ply")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, stl, "stl")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Diagnose)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildHalfedge)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Load)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WritePly)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
