// The morph end to end, single-threaded, from reading the files to writing the .glb: read,
// correspond, metamesh, certificate, write. Pairs of different connectivity made by the remesh
// tool (tests/tools/remesh.cpp, cached in the temp directory): issue 5's sizes, 21k <-> 22k,
// bunny00 (75k) <-> a 70k remesh, 100k <-> 101k. Counters: seconds per stage, metamesh size
// against the crossing estimate, peak memory.
// Run: build/release/bin/morph_bench [--benchmark_filter=bunny]
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "bench_meshes.h"
#include "line_edits.h"
#include "meshmorph/correspond/correspond.h"
#include "meshmorph/mesh/edge_paths.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh.h"
#include "meshmorph/morph/morph.h"

namespace {

using namespace meshmorph;
namespace fs = std::filesystem;

long peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024;
}

// A remesh of a libcgal-demo mesh with `faces` faces (within 1 %), or the mesh itself for faces = 0.
std::string input(const std::string& name, int faces) {
  if (faces == 0) return bench::data_mesh(name);
  const fs::path out = fs::temp_directory_path() / ("meshmorph_bench_exact_" + std::to_string(faces) + "_" + name);
  if (!fs::exists(out)) {
    const std::string cmd = std::string(MESHMORPH_REMESH) + " " + bench::data_mesh(name) + " " + out.string() + " " + std::to_string(faces) + " --exact 2>/dev/null";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("remesh failed: " + cmd);
  }
  return out.string();
}

double since(std::chrono::steady_clock::time_point& t) {
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}

void BM_Morph(benchmark::State& state, const char* name, int source_faces, int target_faces) {
  const std::string sp = input(name, source_faces), tp = input(name, target_faces);
  const fs::path glb = fs::temp_directory_path() / "meshmorph_bench.glb";
  double read = 0, corr = 0, meta = 0, cert = 0, write = 0;
  std::size_t sf = 0, tf = 0, mf = 0, est = 0;
  bool holds = false;
  for (auto _ : state) {
    auto t = std::chrono::steady_clock::now();
    const Mesh s = load_mesh(sp).mesh, tm = load_mesh(tp).mesh;
    read = since(t);
    const Correspondence c = correspond(s, tm);
    corr = since(t);
    MetameshStats st;
    const Metamesh m = build_metamesh(s, tm, c, &st);
    meta = since(t);
    holds = certify(s, tm, m).holds();
    cert = since(t);
    write_morph_glb(morph_glb(m, s, tm, Schedule{}, nullptr, 2.0, "bench", "target"), glb);
    write = since(t);
    sf = s.topology.n_faces(), tf = tm.topology.n_faces(), mf = m.faces.size(), est = st.estimate_faces;
  }
  if (!holds) state.SkipWithError("the certificate does not hold");
  state.counters["source_faces"] = double(sf);
  state.counters["target_faces"] = double(tf);
  state.counters["metamesh_faces"] = double(mf);
  state.counters["size_vs_estimate"] = double(mf) / double(est);
  state.counters["read_s"] = read;
  state.counters["correspond_s"] = corr;
  state.counters["metamesh_s"] = meta;
  state.counters["certificate_s"] = cert;
  state.counters["write_s"] = write;
  state.counters["peak_MB"] = double(peak_rss_mb());
}

// Times the re-solve of `features` and `pins` from `first` (kept state): incremental with Arg 1,
// M0 from the start with Arg 0 (MAPS and trees reused).
void time_resolves(benchmark::State& state, const Mesh& s, const Mesh& t, const Correspondence& first, const FeaturePairs& features,
                   const std::vector<Pin>& pins) {
  CorrespondOptions reuse;
  reuse.reuse = &first;
  reuse.keep_state = true;
  reuse.incremental = state.range(0) != 0;
  std::size_t flipped = 0;
  std::string resolve;
  for (auto _ : state) {
    const Correspondence c = correspond(s, t, features, pins, reuse);
    flipped = c.stats.flipped;
    resolve = c.stats.resolve;
    state.counters["regions"] = double(c.stats.resolved_regions);
    state.counters["maps_s"] = c.stats.seconds_maps;
    state.counters["align_s"] = c.stats.seconds_align;
    state.counters["dense_s"] = c.stats.seconds_dense;
    state.counters["trace_s"] = c.stats.seconds_trace;
    state.counters["embed_s"] = c.stats.seconds_embed;
  }
  if (flipped) state.SkipWithError("the re-solved map has flipped triangles");
  state.SetLabel(resolve);
  state.counters["source_faces"] = double(s.topology.n_faces());
  state.counters["target_faces"] = double(t.topology.n_faces());
  state.counters["first_correspond_s"] = first.stats.seconds_maps + first.stats.seconds_align + first.stats.seconds_trace + first.stats.seconds_embed +
                                         first.stats.seconds_dense;
}

// The editor's re-solve after one pin (issue 4 point 5, target <= 100 ms for 20k-face pairs): the
// correspondence again with the MAPS and the alignment of the first run reused. The pin moves one
// base vertex half way towards the centre of the target face its image lies in.
void BM_ReSolveAfterPin(benchmark::State& state, const char* name, int source_faces, int target_faces) {
  const Mesh s = load_mesh(input(name, source_faces)).mesh, t = load_mesh(input(name, target_faces)).mesh;
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, {}, {}, keep);
  Pin pin;
  pin.base_vertex = 0;
  const SurfacePoint image = first.map[first.source_param.base.vertex[0]];
  pin.target = {image.face, 0.5 * image.bary + Vec3{1.0 / 6, 1.0 / 6, 1.0 / 6}};
  time_resolves(state, s, t, first, {}, {pin});
}

// The editor's re-solve after one feature change (issue 4 point 5): a feature point's target moved
// one edge over. Its source vertex stays, so MAPS and the trees are reused; incremental (Arg 1)
// re-solves the star of its base vertex, Arg 0 solves M0 (and the alignment) from the start. With
// `on_boundary` (a mesh with a boundary), the point is on the boundary and its target moves two
// boundary vertices along: incremental places the loop's chain anew and re-solves the stars of
// its base vertices.
void BM_ReSolveAfterFeatureMove(benchmark::State& state, const char* name, int source_faces, int target_faces, bool on_boundary) {
  const Mesh s = load_mesh(input(name, source_faces)).mesh, t = load_mesh(input(name, target_faces)).mesh;
  // One feature pair: a source vertex and the target vertex nearest to it (the same surface).
  auto v = static_cast<std::uint32_t>(s.positions.size() / 3);
  std::uint32_t w = nearest_vertex(t, s.positions[v]);
  // With `on_boundary`: the first boundary vertex, and on the target's (first) loop the vertex nearest to it.
  const std::vector<std::uint32_t> loop = on_boundary ? boundary_loops(t).front() : std::vector<std::uint32_t>{};
  std::size_t at = 0;
  if (on_boundary) {
    for (v = 0; !s.topology.is_boundary(Vertex(v));) ++v;
    at = nearest_among(t, s.positions[v], loop);
    w = loop[at];
  }
  FeaturePairs f;
  f.source.points = {v};
  f.target.points = {w};
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  FeaturePairs moved = f;
  if (on_boundary) {
    moved.target.points[0] = loop[(at + loop.size() - 2) % loop.size()];  // two boundary vertices along
  } else {
    moved.target.points[0] = t.topology.to_vertex(t.topology.halfedge(Vertex(w))).idx;
  }
  time_resolves(state, s, t, first, moved, {});
}

// The editor's re-solve after a feature point is removed (issue 4 point 5): two feature pairs, the
// second dropped. The kept MAPS still has its vertex as a base vertex, so incremental (Arg 1)
// re-solves that vertex's star from the closest-point guess; Arg 0 is the full solve, MAPS anew.
void BM_ReSolveAfterFeatureRemoval(benchmark::State& state, const char* name, int source_faces, int target_faces) {
  const Mesh s = load_mesh(input(name, source_faces)).mesh, t = load_mesh(input(name, target_faces)).mesh;
  FeaturePairs f;
  for (const std::size_t share : {3, 2}) {  // source vertices a third and half way through the file
    const auto v = static_cast<std::uint32_t>(s.positions.size() / share);
    f.source.points.push_back(v);
    f.target.points.push_back(nearest_vertex(t, s.positions[v]));
  }
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  FeaturePairs fewer = f;
  fewer.source.points.pop_back();
  fewer.target.points.pop_back();
  time_resolves(state, s, t, first, fewer, {});
}

// The editor's re-solve after feature points are added (issue 4 point 5): one feature pair, then
// `count` more at vertices that are no base vertices. Incremental (Arg 1) splits the base face
// holding each in three (insert_base_vertex), one after the other, and traces the three new paths
// inside that face's region, when the split keeps every chart valid and the target vertex is off
// the traced paths; Arg 0 makes MAPS anew and solves in full. The vertices: the first from a fifth
// of the way through the file (then every 97th on) for which that holds, so that the local case is
// timed; the label says which ran. With `far`, each is paired with a target vertex 2-4 % of the
// diagonal away, outside the region its split makes: out of the star's reach, so incremental solves
// M0 in full on the kept MAPS with the splits. With `pinned`, the first map holds a pin too (a base
// vertex half way to the centre of its image's face), kept by the re-solve: the split keeps every
// base vertex's id.
void BM_ReSolveAfterFeatureAddition(benchmark::State& state, const char* name, int source_faces, int target_faces, int count, bool far,
                                    bool pinned = false) {
  const Mesh s = load_mesh(input(name, source_faces)).mesh, t = load_mesh(input(name, target_faces)).mesh;
  auto nearest = [&](Vec3 x) { return nearest_vertex(t, x); };
  FeaturePairs f;
  f.source.points = {static_cast<std::uint32_t>(s.positions.size() / 3)};
  f.target.points = {nearest(s.positions[f.source.points[0]])};
  CorrespondOptions keep;
  keep.keep_state = true;
  std::vector<Pin> pins;
  if (pinned) {  // (MAPS is deterministic: the pin's base vertex is the same in the solve with it)
    const Correspondence unpinned = correspond(s, t, f, {}, keep);
    std::uint32_t b = 0;
    while (unpinned.source_param.base.vertex[b] == f.source.points[0]) ++b;
    const SurfacePoint image = unpinned.map[unpinned.source_param.base.vertex[b]];
    pins.push_back({b, {image.face, 0.5 * image.bary + Vec3{1.0 / 6, 1.0 / 6, 1.0 / 6}}});
  }
  const Correspondence first = correspond(s, t, f, pins, keep);
  std::set<std::uint32_t> on_paths;
  for (const auto& path : first.target.paths) on_paths.insert(path.begin(), path.end());
  const double diag = t.bounding_box().diagonal();
  // The target of v: the nearest vertex, or with `far` one 2-4 % away outside v's base face's region.
  auto target_of = [&](std::uint32_t v) -> std::uint32_t {
    const std::uint32_t near = nearest(s.positions[v]);
    if (!far) return on_paths.count(near) ? std::uint32_t(-1) : near;
    const std::uint32_t face = first.source_param.point[v].face;
    for (std::uint32_t w = 0; w < t.positions.size(); ++w) {
      const double d = norm(t.positions[w] - s.positions[v]) / diag;
      if (d < 0.02 || d > 0.04 || on_paths.count(w) || t.topology.is_boundary(Vertex(w))) continue;
      for (std::size_t g = 0; g < first.target.faces.size(); ++g) {
        const auto& c = first.target.faces[g];
        if (c[0] == w || c[1] == w || c[2] == w) {
          if (first.target.region[g] != face) return w;
          break;
        }
      }
    }
    return std::uint32_t(-1);
  };
  FeaturePairs more = f;
  auto v = static_cast<std::uint32_t>(s.positions.size() / 5);
  std::size_t skipped = 0;
  for (int added = 0; added < count; v += 97) {
    std::uint32_t w;
    Parameterization p = first.source_param;
    if (first.source_param.base_vertex_of[v] >= 0 || (w = target_of(v)) == std::uint32_t(-1) || !insert_base_vertex(s, p, v)) {
      ++skipped, v -= 96;
      continue;
    }
    more.source.points.push_back(v);
    more.target.points.push_back(w);
    ++added;
  }
  state.counters["vertices_skipped"] = double(skipped);
  time_resolves(state, s, t, first, more, pins);
}

// The editor's re-solve after a feature line's target side changed (issue 4 point 5): one line
// along source edges (from a vertex a third of the way through the file, about 20 edges), paired
// with the target's edge path between the vertices nearest its ends; then the target side ends
// one vertex earlier. The source features are the same, so MAPS is reused; incremental (Arg 1)
// re-solves the stars of the chain's base vertices, Arg 0 solves M0 in full.
void BM_ReSolveAfterLineChange(benchmark::State& state, const char* name, int source_faces, int target_faces, int source_side = 0) {
  const Mesh s = load_mesh(input(name, source_faces)).mesh, t = load_mesh(input(name, target_faces)).mesh;
  const auto a = static_cast<std::uint32_t>(s.positions.size() / 3);
  const EdgePaths from_a = edge_paths(s, {a});
  double edge = 0;  // the mean edge length at a
  std::size_t valence = 0;
  s.topology.for_each_outgoing(Vertex(a), [&](Halfedge h) { edge += norm(s.positions[s.topology.to_vertex(h).idx] - s.positions[a]), ++valence; });
  edge /= double(valence);
  std::uint32_t b = a;
  for (std::uint32_t v = 0; v < s.positions.size(); ++v)  // the vertex about 20 edges away
    if (std::abs(from_a.distance[v] - 20 * edge) < std::abs(from_a.distance[b] - 20 * edge)) b = v;
  FeaturePairs f;
  f.source.lines.push_back({shortest_edge_path(s, a, b), "line"});
  f.target.lines.push_back({shortest_edge_path(t, nearest_vertex(t, s.positions[a]), nearest_vertex(t, s.positions[b])), "line"});
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  FeaturePairs changed = f;
  // With `source_side` the source side changes instead: 1 it ends one vertex earlier (the kept MAPS
  // holds the shorter line once the base edge at its new end is split there), 2 it goes two
  // vertices further, straight on, 3 it is drawn anew between a neighbour of each old end off
  // the line (both: its new vertices inserted into the kept MAPS, make_base_chain); then the chain
  // is placed anew.
  auto& line = changed.source.lines[0].vertices;
  if (source_side == 0) changed.target.lines[0].vertices.pop_back();
  if (source_side == 1) line.pop_back();
  if (source_side == 2) line = test::extend_straight(s, line, 2);
  if (source_side == 3) line = shortest_edge_path(s, test::off_line(s, line, line.front()), test::off_line(s, line, line.back()));
  state.counters["line_edges"] = double(f.source.lines[0].vertices.size() - 1);
  time_resolves(state, s, t, first, changed, {});
}

// Arg 1: incremental (the editor's default), 0: M0 from the start with MAPS, alignment and trees reused.
BENCHMARK_CAPTURE(BM_ReSolveAfterPin, bunny_21k_21k, "bunny00.off", 21000, 22000)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(40);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureMove, bunny_21k_21k, "bunny00.off", 21000, 22000, false)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureRemoval, bunny_21k_21k, "bunny00.off", 21000, 22000)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureMove, boundary_mannequin_21k_22k, "mannequin-devil.off", 21000, 22000, true)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterLineChange, bunny_21k_21k, "bunny00.off", 21000, 22000)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterLineChange, source_side_bunny_21k_21k, "bunny00.off", 21000, 22000, 1)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(10);
BENCHMARK_CAPTURE(BM_ReSolveAfterLineChange, lengthened_source_side_bunny_21k_21k, "bunny00.off", 21000, 22000, 2)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(10);
BENCHMARK_CAPTURE(BM_ReSolveAfterLineChange, redrawn_source_side_bunny_21k_21k, "bunny00.off", 21000, 22000, 3)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(10);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureAddition, bunny_21k_21k, "bunny00.off", 21000, 22000, 1, false)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureAddition, two_bunny_21k_21k, "bunny00.off", 21000, 22000, 2, false)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureAddition, far_bunny_21k_21k, "bunny00.off", 21000, 22000, 1, true)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_ReSolveAfterFeatureAddition, pinned_bunny_21k_21k, "bunny00.off", 21000, 22000, 1, false, true)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);

BENCHMARK_CAPTURE(BM_Morph, bunny_21k_21k, "bunny00.off", 21000, 22000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Morph, bunny00_75k_70k, "bunny00.off", 0, 70000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Morph, mannequin_100k_100k, "mannequin-devil.off", 100000, 101000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
