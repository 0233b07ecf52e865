// Feature points joined by feature lines (docs/correspond.md, "The disk start").
#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <queue>
#include <unordered_set>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/mesh/edge_paths.h"

namespace meshmorph {
namespace {

// The points' distances to one another along the mesh's edges, over the square root of its area.
std::vector<std::vector<double>> point_distances(const Mesh& mesh, const std::vector<std::uint32_t>& points) {
  double area = 0;
  for (Face f : mesh.topology.faces()) area += norm(mesh.face_vector_area(f));
  const double scale = area > 0 ? 1 / std::sqrt(area) : 1.0;
  std::vector<std::vector<double>> d(points.size(), std::vector<double>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) {
    const EdgePaths p = edge_paths(mesh, {points[i]});
    for (std::size_t j = 0; j < points.size(); ++j) d[i][j] = p.distance[points[j]] * scale;
  }
  return d;
}

// The order of the points whose path through them is shortest by `cost`: every order for up to
// eight points, else the nearest neighbour from each start improved by 2-opt.
std::vector<std::size_t> shortest_order(const std::vector<std::vector<double>>& cost) {
  const std::size_t k = cost.size();
  auto length = [&](const std::vector<std::size_t>& o) {
    double l = 0;
    for (std::size_t i = 0; i + 1 < k; ++i) l += cost[o[i]][o[i + 1]];
    return l;
  };
  std::vector<std::size_t> best(k);
  std::iota(best.begin(), best.end(), 0u);
  double best_length = length(best);
  if (k <= 8) {
    std::vector<std::size_t> o = best;
    while (std::next_permutation(o.begin(), o.end()))
      if (o.front() < o.back())  // (each path once, not also reversed)
        if (const double l = length(o); l < best_length) best_length = l, best = o;
    return best;
  }
  for (std::size_t start = 0; start < k; ++start) {
    std::vector<std::size_t> o{start};
    std::vector<char> used(k, 0);
    used[start] = 1;
    while (o.size() < k) {
      std::size_t next = k;
      for (std::size_t j = 0; j < k; ++j)
        if (!used[j] && (next == k || cost[o.back()][j] < cost[o.back()][next])) next = j;
      used[next] = 1;
      o.push_back(next);
    }
    for (bool improved = true; improved;) {
      improved = false;
      for (std::size_t i = 0; i + 1 < k; ++i)
        for (std::size_t j = i + 1; j < k; ++j) {
          std::vector<std::size_t> p = o;
          std::reverse(p.begin() + std::ptrdiff_t(i), p.begin() + std::ptrdiff_t(j) + 1);
          if (length(p) < length(o) - 1e-12) o = std::move(p), improved = true;
        }
    }
    if (const double l = length(o); l < best_length) best_length = l, best = o;
  }
  return best;
}

// The lines of one side: the shortest edge path between consecutive points of the order, off the
// other points and the lines before (`lines`: a torus's loops, else empty; and, where it can, off
// their neighbours too, so that the lines keep apart). The first line leaves its point only toward
// the ring neighbours marked in `first_from` (a sector between the loops), when given. Empty when
// two points cannot be joined so.
std::vector<FeatureLine> join(const Mesh& mesh, const Features& f, const std::vector<std::size_t>& order, std::vector<FeatureLine> lines = {},
                              const std::vector<std::uint32_t>& first_from = {}) {
  const auto& topo = mesh.topology;
  std::vector<char> off(mesh.positions.size(), 0), apart;
  for (std::uint32_t v : f.points) off[v] = 1;
  for (const FeatureLine& l : lines)
    for (std::uint32_t v : l.vertices) off[v] = 1;
  apart = off;
  for (const FeatureLine& l : lines)
    for (std::uint32_t v : l.vertices) topo.for_each_outgoing(Vertex(v), [&](Halfedge h) { apart[topo.to_vertex(h).idx] = 1; });
  for (std::size_t i = 0; i + 1 < order.size(); ++i) {
    const std::uint32_t a = f.points[order[i]], b = f.points[order[i + 1]];
    std::vector<char> sector_off = off, sector_apart = apart;
    if (i == 0 && !first_from.empty()) {  // (only the sector's neighbours of a may start the line)
      topo.for_each_outgoing(Vertex(a), [&](Halfedge h) { sector_off[topo.to_vertex(h).idx] = sector_apart[topo.to_vertex(h).idx] = 1; });
      for (std::uint32_t w : first_from) sector_off[w] = off[w], sector_apart[w] = 0;
    }
    std::vector<std::uint32_t> path = shortest_edge_path(mesh, a, b, sector_apart);
    if (path.empty()) path = shortest_edge_path(mesh, a, b, sector_off);
    if (path.size() < 2) return {};
    for (std::size_t j = 1; j + 1 < path.size(); ++j) {
      off[path[j]] = apart[path[j]] = 1;
      topo.for_each_outgoing(Vertex(path[j]), [&](Halfedge h) { apart[topo.to_vertex(h).idx] = 1; });
    }
    auto name = [&](std::size_t p) { return p < f.point_names.size() && !f.point_names[p].empty() ? f.point_names[p] : "point " + std::to_string(p); };
    lines.push_back({std::move(path), "joined: " + name(order[i]) + " to " + name(order[i + 1])});
  }
  return lines;
}

double lines_length(const Mesh& mesh, const std::vector<FeatureLine>& lines) {
  double l = 0;
  for (const FeatureLine& line : lines)
    for (std::size_t i = 0; i + 1 < line.vertices.size(); ++i) l += norm(mesh.positions[line.vertices[i + 1]] - mesh.positions[line.vertices[i]]);
  return l;
}

// Whether closed edge paths `loop` (one after another, each ended by UINT32_MAX) separate the
// surface: its faces not all joined across the edges off them.
bool separates(const Mesh& mesh, const std::vector<std::uint32_t>& loop) {
  const auto& topo = mesh.topology;
  std::unordered_set<std::uint64_t> cut;
  for (std::size_t i = 0; i + 1 < loop.size(); ++i)
    if (loop[i] != UINT32_MAX && loop[i + 1] != UINT32_MAX) cut.insert((std::uint64_t(std::min(loop[i], loop[i + 1])) << 32) | std::max(loop[i], loop[i + 1]));
  std::vector<char> seen(topo.n_faces(), 0);
  std::vector<Face> stack{Face(0)};
  seen[0] = 1;
  std::size_t reached = 1;
  while (!stack.empty()) {
    const Face f = stack.back();
    stack.pop_back();
    Halfedge h = topo.halfedge(f);
    for (int c = 0; c < 3; ++c, h = topo.next(h)) {
      const std::uint32_t a = topo.from_vertex(h).idx, b = topo.to_vertex(h).idx;
      const Face g = topo.face(HalfedgeMesh::opposite(h));
      if (!g.valid() || seen[g.idx] || cut.count((std::uint64_t(std::min(a, b)) << 32) | std::max(a, b))) continue;
      seen[g.idx] = 1, ++reached;
      stack.push_back(g);
    }
  }
  return reached != topo.n_faces();
}

// How the loops of a bouquet at p sit round it: per step after the first, the sectors of p's ring
// (between consecutive loop ends, counter-clockwise from the first loop's first step) its loop
// leaves and enters by, and, when that is one sector, whether it leaves first.
struct BouquetPlan {
  struct Step {
    std::size_t out = 0, in = 0;
    bool out_first = true;
  };
  std::vector<Step> steps;
};

// 2g loops through vertex p of a closed surface of genus g that cut it into one disk, meeting only
// at p, as closed lines [p, ..., p] (docs/correspond.md, "Joined feature points"). The first: the
// shortest loop through p that does not separate the surface (two shortest edge paths from p and
// an edge: Erickson and Har-Peled; the loop's Z/2 homology by tree-cotree, its intersections with
// the cocycles of the 2g edges left out of both trees). Each next: the shortest edge path off the
// loops before from a sector of p's ring to a sector (seeds in each, their shortest-path forest,
// an edge between two of its trees) that does not separate the surface cut along them; with a
// `plan` (the other side's), between the plan's sectors, so that both sides' loops meet at p in
// the same cyclic order; without, `plan` gets the sectors used. `reversed` runs the first loop the
// other way. Off the vertices marked in `off` but p. Nothing when there are no such loops.
std::optional<std::vector<std::vector<std::uint32_t>>> bouquet_loops(const Mesh& mesh, std::uint32_t p, const std::vector<char>& off, bool reversed, BouquetPlan& plan, bool follow) {
  const auto& topo = mesh.topology;
  const std::size_t nv = mesh.positions.size(), ne = topo.n_edges(), nf = topo.n_faces();
  const std::int64_t chi = std::int64_t(nv) - std::int64_t(ne) + std::int64_t(nf);
  if (chi > 0 || chi < -126 || topo.is_boundary(Vertex(p))) return std::nullopt;  // (closed, genus 1 to 64)
  const std::size_t loops_needed = std::size_t(2 - chi);
  const EdgePaths tree = edge_paths(mesh, {p});
  auto in_tree = [&](std::uint32_t u, std::uint32_t v) { return tree.previous[u] == v || tree.previous[v] == u; };
  auto length = [&](std::uint32_t u, std::uint32_t v) { return norm(mesh.positions[u] - mesh.positions[v]); };
  auto ends = [&](std::uint32_t e) {
    const Halfedge h = HalfedgeMesh::halfedge(Edge(e), 0);
    return std::array<std::uint32_t, 2>{topo.from_vertex(h).idx, topo.to_vertex(h).idx};
  };
  // The cotree: a spanning tree of the faces across edges off the tree, the longest loops first.
  std::vector<double> loop_length(ne, HUGE_VAL);
  std::vector<std::uint32_t> cut;
  for (std::uint32_t e = 0; e < ne; ++e) {
    const auto [u, v] = ends(e);
    if (in_tree(u, v)) continue;
    loop_length[e] = tree.distance[u] + tree.distance[v] + length(u, v);
    if (!std::isfinite(loop_length[e])) return std::nullopt;
    cut.push_back(e);
  }
  std::sort(cut.begin(), cut.end(), [&](std::uint32_t a, std::uint32_t b) { return loop_length[a] > loop_length[b]; });
  std::vector<std::uint32_t> parent(nf);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> dual(nf);  // per face: (face, edge) across the cotree
  std::vector<std::uint32_t> left_out;
  for (std::uint32_t e : cut) {
    const std::uint32_t f = topo.face(HalfedgeMesh::halfedge(Edge(e), 0)).idx, g = topo.face(HalfedgeMesh::halfedge(Edge(e), 1)).idx;
    const std::uint32_t a = find(f), b = find(g);
    if (a == b) {
      left_out.push_back(e);
      continue;
    }
    parent[a] = b;
    dual[f].push_back({g, e});
    dual[g].push_back({f, e});
  }
  if (left_out.size() != loops_needed) return std::nullopt;
  // Each left-out edge's cocycle: it and the cotree path between its faces.
  std::vector<std::uint32_t> up(nf, UINT32_MAX), up_edge(nf, UINT32_MAX), depth(nf, 0);
  std::vector<std::uint32_t> stack{0};
  up[0] = 0;
  while (!stack.empty()) {
    const std::uint32_t f = stack.back();
    stack.pop_back();
    for (auto [g, e] : dual[f])
      if (up[g] == UINT32_MAX) up[g] = f, up_edge[g] = e, depth[g] = depth[f] + 1, stack.push_back(g);
  }
  std::vector<std::array<std::uint64_t, 2>> homology(ne, {0, 0});  // (2g bits)
  for (std::size_t j = 0; j < loops_needed; ++j) {
    const std::uint32_t e = left_out[j];
    homology[e][j / 64] ^= std::uint64_t(1) << (j % 64);
    std::uint32_t f = topo.face(HalfedgeMesh::halfedge(Edge(e), 0)).idx, g = topo.face(HalfedgeMesh::halfedge(Edge(e), 1)).idx;
    while (f != g) {
      if (depth[f] < depth[g]) std::swap(f, g);
      homology[up_edge[f]][j / 64] ^= std::uint64_t(1) << (j % 64);
      f = up[f];
    }
  }
  // The branch of p each vertex's tree path leaves by (p itself its own).
  auto branch = [&](std::uint32_t v) {
    while (v != p && tree.previous[v] != p) v = tree.previous[v];
    return v;
  };
  auto path_to_p = [&](std::uint32_t v) {
    std::vector<std::uint32_t> out{v};
    while (v != p) out.push_back(v = tree.previous[v]);
    return out;
  };
  std::vector<std::uint32_t> order;
  for (std::uint32_t e : cut)
    if (homology[e][0] || homology[e][1]) order.push_back(e);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return loop_length[a] < loop_length[b]; });
  // The first loops to try, shortest first: each of the shortest few cotree edges of nonzero
  // homology whose tree paths leave p apart closes one. (A point whose shortest paths all leave it
  // by one edge, such as a spike's tip, has none: the tree path to one end of such an edge, and
  // back from the other by the shortest edge path off it, when that does not separate the surface.)
  // (Each loop leaves p room on both sides: its two neighbours at p apart in p's ring.)
  std::vector<Vertex> ring;
  topo.ring(Vertex(p), ring);
  const std::size_t k = ring.size();
  auto ring_index = [&](std::uint32_t w) { return std::size_t(std::find(ring.begin(), ring.end(), Vertex(w)) - ring.begin()); };
  auto room = [&](const std::vector<std::uint32_t>& loop) {
    const std::size_t i = ring_index(loop[1]), j = ring_index(loop[loop.size() - 2]);
    return i < k && j < k && i != j && (i + 1) % k != j && (j + 1) % k != i;
  };
  std::vector<std::vector<std::uint32_t>> firsts;
  for (std::uint32_t e : order) {
    if (firsts.size() == 8) break;
    const auto [u, v] = ends(e);
    if (branch(u) == branch(v)) continue;  // (the paths share an edge: no simple loop through p)
    std::vector<std::uint32_t> loop = path_to_p(u);
    std::reverse(loop.begin(), loop.end());
    const std::vector<std::uint32_t> back = path_to_p(v);
    loop.insert(loop.end(), back.begin(), back.end());
    if (std::any_of(loop.begin() + 1, loop.end() - 1, [&](std::uint32_t w) { return off[w] != 0; })) continue;
    if (loop.size() >= 4 && room(loop)) firsts.push_back(std::move(loop));  // (three vertices at least)
  }
  for (std::size_t i = 0; firsts.empty() && i < order.size() && i < 16; ++i) {
    const auto [u, v] = ends(order[i]);
    std::vector<std::uint32_t> loop = path_to_p(u);
    std::reverse(loop.begin(), loop.end());
    std::vector<char> avoid = off, apart;
    for (std::uint32_t w : loop) avoid[w] = 1;
    avoid[p] = 0;
    if (avoid[v] || loop.size() < 2) continue;
    if (const std::size_t i1 = ring_index(loop[1]); i1 < k) avoid[ring[(i1 + 1) % k].idx] = avoid[ring[(i1 + k - 1) % k].idx] = 1;
    apart = avoid;  // (first off the path's neighbours too, so that it leaves p room on both sides)
    for (std::size_t j = 1; j < loop.size(); ++j) topo.for_each_outgoing(Vertex(loop[j]), [&](Halfedge h) { apart[topo.to_vertex(h).idx] = 1; });
    apart[p] = 0;
    std::vector<std::uint32_t> back = shortest_edge_path(mesh, v, p, apart);  // (its ends may be marked)
    if (back.size() < 2) back = shortest_edge_path(mesh, v, p, avoid);
    if (back.size() < 2) continue;
    loop.insert(loop.end(), back.begin(), back.end());
    if (loop.size() >= 4 && room(loop) && !separates(mesh, loop)) firsts.push_back(std::move(loop));
  }
  std::stable_sort(firsts.begin(), firsts.end(), [&](const auto& x, const auto& y) { return lines_length(mesh, {{x, {}}}) < lines_length(mesh, {{y, {}}}); });
  // The loop ends at p, counter-clockwise from the first loop's first step: (ring index, loop, end).
  struct End {
    std::size_t at, loop;
    int end;  // 0: the loop's first step, 1: its last
  };
  auto ends_at_p = [&](const std::vector<std::vector<std::uint32_t>>& loops) {
    std::vector<End> out;
    for (std::size_t i = 0; i < loops.size(); ++i)
      for (int end : {0, 1}) out.push_back({ring_index(end == 0 ? loops[i][1] : loops[i][loops[i].size() - 2]), i, end});
    const std::size_t zero = out[0].at;
    std::sort(out.begin(), out.end(), [&](const End& x, const End& y) { return (x.at + k - zero) % k < (y.at + k - zero) % k; });
    return out;
  };
  // The sector of ring neighbour w (none when w is a loop end).
  auto sector_at = [&](const std::vector<End>& e, std::size_t i) {
    const std::size_t zero = e[0].at, r = (i + k - zero) % k;
    std::size_t s = e.size();
    for (std::size_t j = 0; j < e.size(); ++j) {
      const std::size_t q = (e[j].at + k - zero) % k;
      if (q == r) return e.size();
      if (q < r) s = j;
    }
    return s;
  };
  // The next loop off `loops`, by the plan's step or any (then recorded).
  auto next_loop = [&](const std::vector<std::vector<std::uint32_t>>& loops, std::size_t step) -> std::vector<std::uint32_t> {
    const std::vector<End> e = ends_at_p(loops);
    std::vector<char> blocked = off;
    for (const auto& l : loops)
      for (std::uint32_t w : l) blocked[w] = 1;
    std::vector<std::size_t> sector_of_seed(nv, e.size());
    std::vector<double> dist(nv, HUGE_VAL);
    std::vector<std::uint32_t> prev(nv, UINT32_MAX), root(nv, UINT32_MAX);
    using Item = std::pair<double, std::uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    const BouquetPlan::Step* want = follow ? &plan.steps[step] : nullptr;
    for (std::size_t i = 0; i < k; ++i) {
      const std::uint32_t w = ring[i].idx;
      const std::size_t sec = sector_at(e, i);
      if (blocked[w] || sec == e.size() || (want && sec != want->out && sec != want->in)) continue;
      sector_of_seed[w] = sec;
      dist[w] = length(p, w), root[w] = w;
      queue.push({dist[w], w});
    }
    while (!queue.empty()) {
      const auto [d, u] = queue.top();
      queue.pop();
      if (d > dist[u]) continue;
      topo.for_each_outgoing(Vertex(u), [&](Halfedge h) {
        const std::uint32_t w = topo.to_vertex(h).idx;
        if (blocked[w] || w == p) return;
        if (const double dw = d + length(u, w); dw < dist[w]) dist[w] = dw, prev[w] = u, root[w] = root[u], queue.push({dw, w});
      });
    }
    // Candidates: edges between two trees (of the plan's sectors), shortest first.
    std::vector<std::pair<double, std::uint32_t>> candidates;
    for (std::uint32_t x = 0; x < ne; ++x) {
      const auto [u, v] = ends(x);
      if (root[u] == UINT32_MAX || root[v] == UINT32_MAX || root[u] == root[v]) continue;
      if (want) {
        const std::size_t su = sector_of_seed[root[u]], sv = sector_of_seed[root[v]];
        if (!((su == want->out && sv == want->in) || (su == want->in && sv == want->out))) continue;
      }
      candidates.push_back({dist[u] + length(u, v) + dist[v], x});
    }
    // (Then edges within one tree, whose two paths part after its seed, such as round a handle
    // far from p: the path to one end, and back from the other by the shortest edge path off it
    // to a seed of the sector wanted.)
    const std::size_t between = candidates.size();
    std::vector<std::pair<double, std::uint32_t>> within;
    for (std::uint32_t x = 0; x < ne; ++x) {
      const auto [u, v] = ends(x);
      if (root[u] == UINT32_MAX || root[u] != root[v] || prev[u] == v || prev[v] == u) continue;
      within.push_back({dist[u] + length(u, v) + dist[v], x});
    }
    std::sort(candidates.begin(), candidates.end());
    std::sort(within.begin(), within.end());
    if (within.size() > 32) within.resize(32);
    candidates.insert(candidates.end(), within.begin(), within.end());
    std::vector<std::uint32_t> all;
    for (const auto& l : loops) all.insert(all.end(), l.begin(), l.end()), all.push_back(UINT32_MAX);
    std::size_t tested = 0;
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      if (c < between && ++tested > 4000) continue;
      const auto [u, v] = ends(candidates[c].second);
      std::vector<std::uint32_t> loop{p};
      std::vector<std::uint32_t> half;
      for (std::uint32_t w = u; w != UINT32_MAX; w = prev[w]) half.push_back(w);
      loop.insert(loop.end(), half.rbegin(), half.rend());
      if (c < between) {
        for (std::uint32_t w = v; w != UINT32_MAX; w = prev[w]) loop.push_back(w);
      } else {
        std::vector<char> avoid = blocked;
        for (std::uint32_t w : loop) avoid[w] = 1;
        avoid[p] = 1;
        if (avoid[v]) continue;
        const EdgePaths back = edge_paths(mesh, {v}, HUGE_VAL, UINT32_MAX, avoid);
        const std::size_t s_out = sector_of_seed[root[u]];
        std::uint32_t best = UINT32_MAX;
        for (std::size_t i = 0; i < k; ++i) {
          const std::uint32_t w = ring[i].idx;
          const std::size_t sec = sector_at(e, i);
          if (avoid[w] || sec == e.size() || !std::isfinite(back.distance[w])) continue;
          if (want && !((s_out == want->out && sec == want->in) || (s_out == want->in && sec == want->out))) continue;
          if (best == UINT32_MAX || back.distance[w] + length(w, p) < back.distance[best] + length(best, p)) best = w;
        }
        if (best == UINT32_MAX) continue;
        sector_of_seed[best] = sector_at(e, ring_index(best));
        std::vector<std::uint32_t> tail;
        for (std::uint32_t w = best; w != UINT32_MAX; w = back.previous[w]) tail.push_back(w);
        loop.insert(loop.end(), tail.rbegin(), tail.rend());
      }
      loop.push_back(p);
      // Its direction: out by the plan's sector (one sector: leaving first as the plan does).
      const std::size_t s_out = sector_of_seed[loop[1]], s_in = sector_of_seed[loop[loop.size() - 2]];
      if (want) {
        if (want->out == want->in) {
          const std::size_t zero = e[0].at;
          const bool out_first = (ring_index(loop[1]) + k - zero) % k < (ring_index(loop[loop.size() - 2]) + k - zero) % k;
          if (out_first != want->out_first) std::reverse(loop.begin(), loop.end());
        } else if (s_out != want->out) {
          std::reverse(loop.begin(), loop.end());
        }
      }
      if (loop.size() < 4) continue;
      std::vector<std::uint32_t> cut_by = all;
      cut_by.insert(cut_by.end(), loop.begin(), loop.end());
      if (separates(mesh, cut_by)) continue;
      if (!want) {
        const std::size_t zero = e[0].at;
        plan.steps.resize(step + 1);
        plan.steps[step] = {s_out, s_in, (ring_index(loop[1]) + k - zero) % k < (ring_index(loop[loop.size() - 2]) + k - zero) % k};
      }
      return loop;
    }
    return {};
  };
  for (std::vector<std::uint32_t>& first : firsts) {
    if (reversed) std::reverse(first.begin(), first.end());
    std::vector<std::vector<std::uint32_t>> loops{first};
    if (!follow) plan.steps.assign(1, {});
    while (loops.size() < loops_needed) {
      std::vector<std::uint32_t> next = next_loop(loops, loops.size());
      if (next.empty()) break;
      loops.push_back(std::move(next));
    }
    if (loops.size() == loops_needed) return loops;
  }
  return std::nullopt;
}

// The sector of p's ring between its lines that ring neighbour w is in: the lines' ring
// neighbours `at` in counter-clockwise order, sector i from at[i] to at[i + 1].
std::size_t sector_of(const Mesh& mesh, std::uint32_t p, const std::vector<std::uint32_t>& at, std::uint32_t w) {
  std::vector<Vertex> ring;
  mesh.topology.ring(Vertex(p), ring);
  std::size_t sector = at.size();
  for (std::size_t n = 0, i = 0; n < 2 * ring.size(); ++n, i = (i + 1) % ring.size()) {
    const auto it = std::find(at.begin(), at.end(), ring[i].idx);
    if (it != at.end()) sector = std::size_t(it - at.begin());
    else if (ring[i].idx == w && sector < at.size()) return sector;
  }
  return at.size();
}

// p's ring neighbours in sector i of `at` (as for sector_of).
std::vector<std::uint32_t> sector(const Mesh& mesh, std::uint32_t p, const std::vector<std::uint32_t>& at, std::size_t i) {
  std::vector<Vertex> ring;
  mesh.topology.ring(Vertex(p), ring);
  std::vector<std::uint32_t> out;
  for (Vertex w : ring)
    if (std::find(at.begin(), at.end(), w.idx) == at.end() && sector_of(mesh, p, at, w.idx) == i) out.push_back(w.idx);
  return out;
}

}  // namespace

std::optional<FeaturePairs> join_feature_points(const Mesh& source, const Mesh& target, const FeaturePairs& features) {
  const std::size_t k = features.source.points.size();
  if (k < 1 || features.target.points.size() != k || !features.source.lines.empty() || !features.target.lines.empty()) return std::nullopt;
  auto chi = [](const Mesh& m) { return std::int64_t(m.topology.n_vertices()) - std::int64_t(m.topology.n_edges()) + std::int64_t(m.topology.n_faces()); };
  const bool handles = chi(source) <= 0 && chi(source) == chi(target) && boundary_loops(source).empty() && boundary_loops(target).empty();
  if (k < 2 && !handles) return std::nullopt;
  const auto ds = point_distances(source, features.source.points), dt = point_distances(target, features.target.points);
  std::vector<std::vector<double>> cost(k, std::vector<double>(k));
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t j = 0; j < k; ++j) {
      cost[i][j] = ds[i][j] + dt[i][j];
      if (!std::isfinite(cost[i][j])) return std::nullopt;  // (two components)
    }
  const std::vector<std::size_t> order = shortest_order(cost);
  FeaturePairs out = features;
  if (!handles) {
    out.source.lines = join(source, features.source, order);
    out.target.lines = join(target, features.target, order);
    if (out.source.lines.empty() || out.target.lines.empty()) return std::nullopt;
    return out;
  }
  // Genus g: 2g loops through the order's first point (bouquet_loops; the target's after the
  // source's plan, so that they meet there in the same cyclic order), then the path through the
  // rest from it, leaving it in the same sector between the loops on both sides. Each side's first
  // loop runs either way: the shortest lines of each side kept.
  struct Joined {
    std::vector<FeatureLine> lines;
    BouquetPlan plan;
    std::size_t sector = 0;
    double length = HUGE_VAL;
  };
  auto joined = [&](const Mesh& m, const Features& f, bool reversed, const Joined* like) -> std::optional<Joined> {
    const std::uint32_t p = f.points[order[0]];
    std::vector<char> off(m.positions.size(), 0);
    for (std::uint32_t v : f.points) off[v] = 1;
    Joined j;
    if (like) j.plan = like->plan;
    const auto loops = bouquet_loops(m, p, off, reversed, j.plan, like != nullptr);
    if (!loops) return std::nullopt;
    const std::string name = order[0] < f.point_names.size() && !f.point_names[order[0]].empty() ? f.point_names[order[0]] : "point " + std::to_string(order[0]);
    for (std::size_t i = 0; i < loops->size(); ++i) j.lines.push_back({(*loops)[i], "joined: loop " + std::to_string(i + 1) + " at " + name});
    if (k > 1) {
      // The loops' ends at p, counter-clockwise from the first loop's first step.
      std::vector<Vertex> ring;
      m.topology.ring(Vertex(p), ring);
      auto index = [&](std::uint32_t w) { return std::size_t(std::find(ring.begin(), ring.end(), Vertex(w)) - ring.begin()); };
      std::vector<std::uint32_t> at;
      for (const auto& l : *loops) at.push_back(l[1]), at.push_back(l[l.size() - 2]);
      const std::size_t zero = index(at[0]), n = ring.size();
      std::sort(at.begin(), at.end(), [&](std::uint32_t x, std::uint32_t y) { return (index(x) + n - zero) % n < (index(y) + n - zero) % n; });
      std::vector<FeatureLine> lines;
      if (like) {
        lines = join(m, f, order, j.lines, sector(m, p, at, like->sector));
        if (lines.empty()) return std::nullopt;
        j.sector = like->sector;
      } else {
        lines = join(m, f, order, j.lines);
        if (lines.empty()) return std::nullopt;
        j.sector = sector_of(m, p, at, lines[loops->size()].vertices[1]);
        if (j.sector >= at.size()) return std::nullopt;
      }
      j.lines = std::move(lines);
    }
    j.length = lines_length(m, j.lines);
    return j;
  };
  std::optional<Joined> s;
  for (bool reversed : {false, true})
    if (auto j = joined(source, features.source, reversed, nullptr); j && (!s || j->length < s->length)) s = std::move(j);
  if (!s) return std::nullopt;
  std::optional<Joined> t;
  for (bool reversed : {false, true})
    if (auto j = joined(target, features.target, reversed, &*s); j && (!t || j->length < t->length)) t = std::move(j);
  if (!t) return std::nullopt;
  out.source.lines = std::move(s->lines);
  out.target.lines = std::move(t->lines);
  return out;
}

}  // namespace meshmorph
