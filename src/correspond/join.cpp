// Feature points joined by feature lines, and of genus g cut graphs through them handle by handle
// (docs/correspond.md, "Joined feature points").
#include <algorithm>
#include <cmath>
#include <functional>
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
// other points and the lines before (`lines`: the handles' loops and links, else empty; and, where
// it can, off their neighbours too, so that the lines keep apart). The first line leaves its point only toward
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

double path_length(const Mesh& mesh, const std::vector<std::uint32_t>& path) {
  double l = 0;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) l += norm(mesh.positions[path[i + 1]] - mesh.positions[path[i]]);
  return l;
}

// Whether closed edge path `loop` separates the surface: its faces not all joined across the
// edges off it.
bool separates(const Mesh& mesh, const std::vector<std::uint32_t>& loop) {
  const auto& topo = mesh.topology;
  std::unordered_set<std::uint64_t> cut;
  for (std::size_t i = 0; i + 1 < loop.size(); ++i)
    cut.insert(edge_key(loop[i], loop[i + 1]));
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
      if (!g.valid() || seen[g.idx] || cut.count(edge_key(a, b))) continue;
      seen[g.idx] = 1, ++reached;
      stack.push_back(g);
    }
  }
  return reached != topo.n_faces();
}

using Homology = std::array<std::uint64_t, 2>;  // Z/2 classes of up to 128 cocycles (2g of them)

// The shortest edge path from a to b off `blocked` (which may mark a and b), leaving a by one of
// `from` (a's ring neighbours) and entering b by one of `to`: [a, ..., b], or empty.
std::vector<std::uint32_t> path_between(const Mesh& mesh, std::uint32_t a, const std::vector<std::uint32_t>& from, std::uint32_t b,
                                        const std::vector<std::uint32_t>& to, const std::vector<char>& blocked) {
  const auto& topo = mesh.topology;
  const std::size_t nv = mesh.positions.size();
  auto length = [&](std::uint32_t u, std::uint32_t v) { return norm(mesh.positions[u] - mesh.positions[v]); };
  std::vector<double> dist(nv, HUGE_VAL);
  std::vector<std::uint32_t> prev(nv, UINT32_MAX);
  std::vector<char> goal(nv, 0);
  for (std::uint32_t w : to)
    if (!blocked[w]) goal[w] = 1;
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (std::uint32_t w : from)
    if (!blocked[w] && length(a, w) < dist[w]) dist[w] = length(a, w), queue.push({dist[w], w});
  double best = HUGE_VAL;
  std::uint32_t last = UINT32_MAX;
  while (!queue.empty()) {
    const auto [d, u] = queue.top();
    queue.pop();
    if (d > dist[u] || d >= best) continue;
    if (goal[u] && d + length(u, b) < best) best = d + length(u, b), last = u;
    topo.for_each_outgoing(Vertex(u), [&](Halfedge h) {
      const std::uint32_t w = topo.to_vertex(h).idx;
      if (blocked[w] || w == a || w == b) return;
      if (const double dw = d + length(u, w); dw < dist[w]) dist[w] = dw, prev[w] = u, queue.push({dw, w});
    });
  }
  if (last == UINT32_MAX) return {};
  std::vector<std::uint32_t> path{b};
  for (std::uint32_t w = last; w != UINT32_MAX; w = prev[w]) path.push_back(w);
  path.push_back(a);
  std::reverse(path.begin(), path.end());
  return path;
}

// The loop through p that crosses closed line `first` there: the shortest edge path off it (and
// off `blocked`) from p's ring on its left (counter-clockwise from its first step) to its right,
// closed at p, so that the ends meet at p first out, second out, first in, second in,
// counter-clockwise. Empty when there is none.
std::vector<std::uint32_t> crossing_loop(const Mesh& mesh, std::uint32_t p, const std::vector<std::uint32_t>& first, std::vector<char> blocked) {
  std::vector<Vertex> ring;
  mesh.topology.ring(Vertex(p), ring);
  const std::size_t k = ring.size();
  auto index = [&](std::uint32_t w) { return std::size_t(std::find(ring.begin(), ring.end(), Vertex(w)) - ring.begin()); };
  const std::size_t ia = index(first[1]), ib = index(first[first.size() - 2]);
  if (ia >= k || ib >= k) return {};
  std::vector<std::uint32_t> left, right;
  for (std::size_t i = (ia + 1) % k; i != ib; i = (i + 1) % k) left.push_back(ring[i].idx);
  for (std::size_t i = (ib + 1) % k; i != ia; i = (i + 1) % k) right.push_back(ring[i].idx);
  for (std::uint32_t w : first) blocked[w] = 1;
  std::vector<std::uint32_t> second = path_between(mesh, p, left, p, right, blocked);
  return second.size() >= 4 ? second : std::vector<std::uint32_t>{};
}

// The first handle's two loops through vertex p of a closed surface of genus g ≥ 1, crossing only
// at p, as closed lines [p, ..., p] (docs/correspond.md, "Joined feature points"); on a torus they
// cut it into one disk. The first: the shortest loop through p that does not separate the surface
// (two shortest edge paths from p and an edge: Erickson and Har-Peled; the loop's Z/2 homology by
// tree-cotree, its intersections with the cocycles of the 2g edges left out of both trees). The
// second: crossing_loop. `cocycles` gets each edge's cocycles. Off the vertices marked in `off` but
// p. Nothing when there are no such loops.
std::optional<std::array<std::vector<std::uint32_t>, 2>> first_handle_loops(const Mesh& mesh, std::uint32_t p, const std::vector<char>& off,
                                                                            std::vector<Homology>& cocycles) {
  const auto& topo = mesh.topology;
  const std::size_t ne = topo.n_edges(), nf = topo.n_faces();
  const std::int64_t chi = euler_characteristic(mesh);
  if (chi > 0 || chi < -126 || topo.is_boundary(Vertex(p))) return std::nullopt;  // (closed, genus 1 to 64)
  const std::size_t genus2 = std::size_t(2 - chi);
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
  if (left_out.size() != genus2) return std::nullopt;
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
  std::vector<Homology> homology(ne, {0, 0});  // per edge: the cocycles through it (none for tree edges)
  for (std::size_t j = 0; j < genus2; ++j) {
    const std::uint32_t e = left_out[j];
    homology[e][j / 64] ^= std::uint64_t(1) << (j % 64);
    std::uint32_t f = topo.face(HalfedgeMesh::halfedge(Edge(e), 0)).idx, g = topo.face(HalfedgeMesh::halfedge(Edge(e), 1)).idx;
    while (f != g) {
      if (depth[f] < depth[g]) std::swap(f, g);
      homology[up_edge[f]][j / 64] ^= std::uint64_t(1) << (j % 64);
      f = up[f];
    }
  }
  cocycles = homology;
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
  std::stable_sort(firsts.begin(), firsts.end(), [&](const auto& x, const auto& y) { return path_length(mesh, x) < path_length(mesh, y); });
  for (std::vector<std::uint32_t>& first : firsts) {
    if (std::vector<std::uint32_t> second = crossing_loop(mesh, p, first, off); !second.empty())
      return std::array<std::vector<std::uint32_t>, 2>{std::move(first), std::move(second)};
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

// The ring neighbours of v where lines end, counter-clockwise from the first line's first end at
// v (in the lines' order: the same on both sides), for sector_of and sector.
std::vector<std::uint32_t> line_ends_at(const Mesh& mesh, std::uint32_t v, const std::vector<FeatureLine>& lines) {
  std::vector<std::uint32_t> at;
  for (const FeatureLine& l : lines) {
    const auto& x = l.vertices;
    if (x.front() == v) at.push_back(x[1]);
    if (x.back() == v) at.push_back(x[x.size() - 2]);
  }
  if (at.empty()) return at;
  std::vector<Vertex> ring;
  mesh.topology.ring(Vertex(v), ring);
  auto index = [&](std::uint32_t w) { return std::size_t(std::find(ring.begin(), ring.end(), Vertex(w)) - ring.begin()); };
  const std::size_t zero = index(at[0]), n = ring.size();
  std::sort(at.begin(), at.end(), [&](std::uint32_t x, std::uint32_t y) { return (index(x) + n - zero) % n < (index(y) + n - zero) % n; });
  return at;
}

// A handle's two loops through q off `blocked`, for the join of genus g after the first handle:
// the shortest loop through q of nonzero Z/2 homology (by `cocycles`, per edge; off the lines
// before, on a surface cut along a connected graph with one face left, that is a loop that does not
// separate what is left), its two paths leaving q apart, then crossing_loop; only a first loop
// shorter than `shorter_than`. Nothing when q has none.
std::optional<std::array<std::vector<std::uint32_t>, 2>> handle_loops(const Mesh& mesh, std::uint32_t q, const std::vector<char>& blocked,
                                                                      const std::vector<Homology>& cocycles, double shorter_than = HUGE_VAL) {
  const auto& topo = mesh.topology;
  const std::size_t nv = mesh.positions.size(), ne = topo.n_edges();
  // (A loop shorter than `shorter_than` has its far edge within half of that: no farther search.)
  const EdgePaths tree = edge_paths(mesh, {q}, 0.5 * shorter_than, UINT32_MAX, blocked);
  auto length = [&](std::uint32_t u, std::uint32_t v) { return norm(mesh.positions[u] - mesh.positions[v]); };
  // The tree from q, parents before children.
  std::vector<std::uint32_t> child_begin(nv + 1, 0), children, by_distance{q};
  for (std::uint32_t v = 0; v < nv; ++v)
    if (tree.previous[v] != UINT32_MAX) ++child_begin[tree.previous[v] + 1];
  for (std::size_t v = 0; v < nv; ++v) child_begin[v + 1] += child_begin[v];
  children.resize(child_begin[nv]);
  {
    std::vector<std::uint32_t> fill(child_begin.begin(), child_begin.end() - 1);
    for (std::uint32_t v = 0; v < nv; ++v)
      if (tree.previous[v] != UINT32_MAX) children[fill[tree.previous[v]]++] = v;
  }
  for (std::size_t i = 0; i < by_distance.size(); ++i)
    for (std::uint32_t j = child_begin[by_distance[i]]; j < child_begin[by_distance[i] + 1]; ++j) by_distance.push_back(children[j]);
  auto edge_of = [&](std::uint32_t u, std::uint32_t v) {
    std::uint32_t e = UINT32_MAX;
    topo.for_each_outgoing(Vertex(u), [&](Halfedge h) {
      if (topo.to_vertex(h).idx == v) e = HalfedgeMesh::edge(h).idx;
    });
    return e;
  };
  std::vector<Homology> along(nv, {0, 0});  // the classes of the tree path from q
  std::vector<std::uint32_t> branch(nv, UINT32_MAX);
  for (std::uint32_t v : by_distance) {
    const std::uint32_t u = tree.previous[v];
    if (u == UINT32_MAX) {
      branch[v] = v;
      continue;
    }
    const Homology& c = cocycles[edge_of(u, v)];
    along[v] = {along[u][0] ^ c[0], along[u][1] ^ c[1]};
    branch[v] = u == q ? v : branch[u];
  }
  std::vector<Vertex> ring;
  topo.ring(Vertex(q), ring);
  const std::size_t k = ring.size();
  auto ring_index = [&](std::uint32_t w) { return std::size_t(std::find(ring.begin(), ring.end(), Vertex(w)) - ring.begin()); };
  std::vector<std::pair<double, std::uint32_t>> candidates;
  for (std::uint32_t e = 0; e < ne; ++e) {
    const Halfedge h = HalfedgeMesh::halfedge(Edge(e), 0);
    const std::uint32_t u = topo.from_vertex(h).idx, v = topo.to_vertex(h).idx;
    if (!std::isfinite(tree.distance[u]) || !std::isfinite(tree.distance[v]) || tree.previous[u] == v || tree.previous[v] == u) continue;
    if (u == q || v == q || branch[u] == branch[v]) continue;
    const Homology c{along[u][0] ^ along[v][0] ^ cocycles[e][0], along[u][1] ^ along[v][1] ^ cocycles[e][1]};
    // (Both ends within half the bound, where the distances are final: a loop shorter than the
    // bound has them there, d(u) <= d(v) + |uv| giving d(u) <= its length / 2.)
    const double loop = tree.distance[u] + length(u, v) + tree.distance[v];
    if ((c[0] || c[1]) && loop < shorter_than && tree.distance[u] <= 0.5 * shorter_than && tree.distance[v] <= 0.5 * shorter_than)
      candidates.push_back({loop, e});
  }
  std::sort(candidates.begin(), candidates.end());
  for (std::size_t c = 0; c < candidates.size() && c < 8; ++c) {
    const Halfedge h = HalfedgeMesh::halfedge(Edge(candidates[c].second), 0);
    std::vector<std::uint32_t> a;
    for (std::uint32_t w = topo.from_vertex(h).idx; w != UINT32_MAX; w = tree.previous[w]) a.push_back(w);
    std::reverse(a.begin(), a.end());
    for (std::uint32_t w = topo.to_vertex(h).idx; w != UINT32_MAX; w = tree.previous[w]) a.push_back(w);
    const std::size_t ia = ring_index(a[1]), ib = ring_index(a[a.size() - 2]);
    if (ia >= k || ib >= k || (ia + 1) % k == ib || (ib + 1) % k == ia) continue;  // (room on both sides)
    if (std::vector<std::uint32_t> b = crossing_loop(mesh, q, a, blocked); !b.empty())
      return std::array<std::vector<std::uint32_t>, 2>{std::move(a), std::move(b)};
  }
  return std::nullopt;
}

}  // namespace

namespace {

// The shortest edge path from a vertex of `from` to one of `to` (both sets apart), off `avoid`
// (which must not mark them): [a, ..., b], or empty.
std::vector<std::uint32_t> path_between_sets(const Mesh& mesh, const std::vector<std::uint32_t>& from, const std::vector<std::uint32_t>& to,
                                             const std::vector<char>& avoid) {
  if (from.empty() || to.empty()) return {};
  const EdgePaths p = edge_paths(mesh, from, HUGE_VAL, to.size() == 1 ? to[0] : UINT32_MAX, avoid);
  std::uint32_t end = UINT32_MAX;
  for (std::uint32_t w : to)
    if (p.distance[w] < HUGE_VAL && (end == UINT32_MAX || p.distance[w] < p.distance[end])) end = w;
  if (end == UINT32_MAX) return {};
  std::vector<std::uint32_t> path{end};
  while (p.previous[path.back()] != UINT32_MAX) path.push_back(p.previous[path.back()]);
  if (path.size() < 2) return {};
  return {path.rbegin(), path.rend()};
}

// The join of a surface of genus 0 with boundary loops (an annulus, a sphere with holes): one path
// through the loops and the feature points off them — a tree whose nodes are the loops and the
// points, in the order shortest on both meshes together, as for points alone — that cuts the
// surface into one disk. Each line the shortest edge path between its nodes (off the other loops,
// points and lines, and where it can off the lines' neighbours); a line's end on a loop becomes a
// feature point, on both sides. Loops pair by the feature points on them, else by where they lie in
// their meshes' bounding boxes. A loop's first end on the target is free (the shortest path's);
// later ends on it, and ends on a loop with feature points, go where the loop's pairs so far map
// the source end by arc length (the loops run the same way round, the surface on their left: the
// meshes oriented alike), so that the points on each loop keep their cyclic order. Nothing when the
// loops or points cannot be joined so.
std::optional<FeaturePairs> join_bounded(const Mesh& source, const Mesh& target, const FeaturePairs& features) {
  const Mesh* mesh[2] = {&source, &target};
  const Features* f[2] = {&features.source, &features.target};
  std::vector<std::vector<std::uint32_t>> loops[2] = {boundary_loops(source), boundary_loops(target)};
  const std::size_t nl = loops[0].size();
  if (nl == 0 || loops[1].size() != nl || nl > 64) return std::nullopt;
  const std::size_t k = features.source.points.size();
  std::vector<std::int64_t> loop_of[2];  // per vertex: its loop, or -1
  std::vector<double> arc[2];            // per boundary vertex: its arc along its loop
  std::vector<double> loop_length[2];
  for (int side = 0; side < 2; ++side) {
    loop_of[side].assign(mesh[side]->positions.size(), -1);
    arc[side].assign(mesh[side]->positions.size(), 0);
    for (std::size_t l = 0; l < nl; ++l) {
      double run = 0;
      const auto& loop = loops[side][l];
      for (std::size_t i = 0; i < loop.size(); ++i) {
        loop_of[side][loop[i]] = std::int64_t(l), arc[side][loop[i]] = run;
        run += norm(mesh[side]->positions[loop[(i + 1) % loop.size()]] - mesh[side]->positions[loop[i]]);
      }
      loop_length[side].push_back(run);
    }
  }
  // Pairs on the loops, (source vertex, target vertex) per source loop; the loops' pairing.
  std::vector<std::vector<std::array<std::uint32_t, 2>>> anchors(nl);
  std::vector<std::size_t> pair(nl, nl);
  std::vector<char> used(nl, 0);
  std::vector<std::size_t> interior;  // the feature points off the loops
  for (std::size_t i = 0; i < k; ++i) {
    const std::int64_t a = loop_of[0][features.source.points[i]], b = loop_of[1][features.target.points[i]];
    if ((a < 0) != (b < 0)) return std::nullopt;
    if (a < 0) {
      interior.push_back(i);
      continue;
    }
    if (pair[std::size_t(a)] != nl ? pair[std::size_t(a)] != std::size_t(b) : used[std::size_t(b)]) return std::nullopt;
    pair[std::size_t(a)] = std::size_t(b), used[std::size_t(b)] = 1;
    anchors[std::size_t(a)].push_back({features.source.points[i], features.target.points[i]});
  }
  auto place_in_box = [](const Mesh& m, const std::vector<std::uint32_t>& loop) {
    const BoundingBox box = m.bounding_box();
    Vec3 c;
    for (std::uint32_t v : loop) c += m.positions[v];
    c = c / double(loop.size());
    Vec3 out;
    for (int a = 0; a < 3; ++a) out[a] = box.max[a] > box.min[a] ? (c[a] - box.min[a]) / (box.max[a] - box.min[a]) : 0.5;
    return out;
  };
  for (std::size_t l = 0; l < nl; ++l) {
    if (pair[l] != nl) continue;
    const Vec3 c = place_in_box(source, loops[0][l]);
    std::size_t best = nl;
    double bd = HUGE_VAL;
    for (std::size_t j = 0; j < nl; ++j)
      if (!used[j]) {
        const double d = norm(place_in_box(target, loops[1][j]) - c);
        if (d < bd) bd = d, best = j;
      }
    pair[l] = best, used[best] = 1;
  }
  // The nodes: the loops (by source loop), then the points off them; their distances.
  const std::size_t nn = nl + interior.size();
  if (nn < 2) return std::nullopt;
  auto node_vertices = [&](int side, std::size_t node) -> std::vector<std::uint32_t> {
    if (node >= nl) return {f[side]->points[interior[node - nl]]};
    return loops[side][side == 0 ? node : pair[node]];
  };
  std::vector<std::vector<double>> cost(nn, std::vector<double>(nn, 0));
  for (int side = 0; side < 2; ++side) {
    double area = 0;
    for (Face g : mesh[side]->topology.faces()) area += norm(mesh[side]->face_vector_area(g));
    const double scale = area > 0 ? 1 / std::sqrt(area) : 1.0;
    for (std::size_t i = 0; i < nn; ++i) {
      const EdgePaths p = edge_paths(*mesh[side], node_vertices(side, i));
      for (std::size_t j = 0; j < nn; ++j) {
        double d = HUGE_VAL;
        for (std::uint32_t w : node_vertices(side, j)) d = std::min(d, p.distance[w]);
        if (!std::isfinite(d)) return std::nullopt;  // (two components)
        cost[i][j] += d * scale;
      }
    }
  }
  const std::vector<std::size_t> order = shortest_order(cost);
  // Where a source loop vertex goes on its paired target loop by the loop's pairs so far (none:
  // free), among the target loop's vertices strictly between the pairs around it.
  auto mapped_end = [&](std::size_t l, std::uint32_t v) -> std::optional<std::uint32_t> {
    const auto& an = anchors[l];
    const auto& tl = loops[1][pair[l]];
    const double ls = loop_length[0][l], lt = loop_length[1][pair[l]];
    auto s_of = [&](std::uint32_t w) { return std::fmod(arc[0][w] - arc[0][an[0][0]] + 2 * ls, ls); };  // from the first pair
    auto t_of = [&](std::uint32_t w) { return std::fmod(arc[1][w] - arc[1][an[0][1]] + 2 * lt, lt); };
    const double s = s_of(v);
    double s0 = 0, s1 = ls, t0 = 0, t1 = lt;  // the pairs around s, relative to the first
    for (const auto& a : an) {
      const double sa = s_of(a[0]), ta = t_of(a[1]);
      if (sa <= s && sa >= s0) s0 = sa, t0 = ta;
      if (sa > s && sa < s1) s1 = sa, t1 = ta;
    }
    if (s1 <= s0 || t1 <= t0) return std::nullopt;
    const double t = t0 + (s - s0) / (s1 - s0) * (t1 - t0);
    std::optional<std::uint32_t> best;
    double bd = HUGE_VAL;
    for (std::uint32_t w : tl) {
      const double tw = t_of(w);
      if (tw > t0 && tw < t1 && std::abs(tw - t) < bd) bd = std::abs(tw - t), best = w;
    }
    return best;
  };
  FeaturePairs out = features;
  for (Features* side : {&out.source, &out.target}) side->point_names.resize(side->points.size());  // (the new points named)
  std::vector<char> off[2], apart[2];
  for (int side = 0; side < 2; ++side) {
    off[side].assign(mesh[side]->positions.size(), 0);
    for (std::uint32_t v : f[side]->points) off[side][v] = 1;
    for (std::size_t l = 0; l < nl; ++l)
      for (std::uint32_t v : loops[side][l]) off[side][v] = 1;
    apart[side] = off[side];
  }
  auto name = [&](std::size_t node) {
    if (node < nl) return "loop " + std::to_string(node + 1);
    const std::size_t p = interior[node - nl];
    return p < features.source.point_names.size() && !features.source.point_names[p].empty() ? features.source.point_names[p] : "point " + std::to_string(p);
  };
  for (std::size_t i = 0; i + 1 < nn; ++i) {
    const std::size_t x = order[i], y = order[i + 1];
    std::vector<std::uint32_t> path[2];
    for (int side = 0; side < 2; ++side) {
      const Mesh& m = *mesh[side];
      // A loop node's ends: its vertices that are no pair's and whose loop neighbours are none
      // (on the target, the one its pairs map the source's end to, once they have one).
      auto ends = [&](std::size_t node) -> std::optional<std::vector<std::uint32_t>> {
        if (node >= nl) return node_vertices(side, node);
        const std::size_t l = node;
        if (side == 1 && !anchors[l].empty()) {
          const std::uint32_t v = path[0][node == x ? 0 : path[0].size() - 1];
          const auto w = mapped_end(l, v);
          if (!w) return std::nullopt;
          return std::vector<std::uint32_t>{*w};
        }
        const auto& loop = loops[side][side == 0 ? l : pair[l]];
        std::vector<char> taken(loop.size(), 0);
        for (const auto& a : anchors[l])
          for (std::size_t j = 0; j < loop.size(); ++j)
            if (loop[j] == a[std::size_t(side)]) taken[j] = 1;
        std::vector<std::uint32_t> out;
        for (std::size_t j = 0; j < loop.size(); ++j)
          if (!taken[j] && !taken[(j + 1) % loop.size()] && !taken[(j + loop.size() - 1) % loop.size()]) out.push_back(loop[j]);
        return out;
      };
      const auto from = ends(x), to = ends(y);
      if (!from || !to) return std::nullopt;
      for (const std::vector<char>* avoid : {&apart[side], &off[side]}) {
        std::vector<char> a = *avoid;
        for (std::uint32_t v : *from) a[v] = 0;
        for (std::uint32_t v : *to) a[v] = 0;
        path[side] = path_between_sets(m, *from, *to, a);
        if (!path[side].empty()) break;
      }
      if (path[side].empty()) return std::nullopt;
    }
    for (int side = 0; side < 2; ++side) {
      const Mesh& m = *mesh[side];
      const auto& topo = m.topology;
      for (std::size_t j = 1; j + 1 < path[side].size(); ++j) {
        off[side][path[side][j]] = apart[side][path[side][j]] = 1;
        topo.for_each_outgoing(Vertex(path[side][j]), [&](Halfedge h) { apart[side][topo.to_vertex(h).idx] = 1; });
      }
    }
    // The ends on loops: new pairs there, and feature points.
    for (const auto& [node, at] : {std::pair<std::size_t, std::size_t>{x, 0}, {y, 1}}) {
      if (node >= nl) continue;
      const std::uint32_t vs = at == 0 ? path[0].front() : path[0].back(), vt = at == 0 ? path[1].front() : path[1].back();
      anchors[node].push_back({vs, vt});
      out.source.points.push_back(vs);
      out.target.points.push_back(vt);
      const std::string n = "joined: " + name(node) + " to " + (at == 0 ? name(y) : name(x));
      out.source.point_names.push_back(n);
      out.target.point_names.push_back(n);
    }
    const std::string line = "joined: " + name(x) + " to " + name(y);
    out.source.lines.push_back({std::move(path[0]), line});
    out.target.lines.push_back({std::move(path[1]), line});
  }
  return out;
}

std::optional<FeaturePairs> join_one_way(const Mesh& source, const Mesh& target, const FeaturePairs& features) {
  const std::size_t k = features.source.points.size();
  if (features.target.points.size() != k || !features.source.lines.empty() || !features.target.lines.empty()) return std::nullopt;
  const std::int64_t chi = euler_characteristic(source);
  if (chi != euler_characteristic(target)) return std::nullopt;
  if (const std::size_t b = boundary_loops(source).size(); b > 0 || !boundary_loops(target).empty()) {
    if (std::int64_t(b) != 2 - chi) return std::nullopt;  // (genus 0 only)
    return join_bounded(source, target, features);
  }
  if (k < 1) return std::nullopt;
  const bool handles = chi <= 0 && chi == euler_characteristic(target) && boundary_loops(source).empty() && boundary_loops(target).empty();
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
  // Genus g, both sides together, handle by handle. The first handle: two loops through the order's
  // first point (first_handle_loops; they cross there alike on both sides: first out, second out,
  // first in, second in). Each next: two loops through one of
  // the other feature points when its pair has room for them (in the order), else through a new
  // point off the lines before (handle_loops, of a sample of vertices with room, the shortest first
  // loops first) and a path from it to the point of the handle before, entering that by the same
  // sector on both sides (tried for every sector the source's can) and leaving the new point by
  // the same sector too: the target's loops there are relabelled to make it so (their cyclic order
  // is the same under each of four relabellings, which turn its sectors round). New handles' points
  // become feature points. Then the path through the feature points that are no handle's from the
  // first, leaving it in the same sector on both sides.
  const std::size_t genus = std::size_t((2 - chi) / 2);
  struct Side {
    const Mesh& m;
    const Features& f;
    std::vector<char> off;  // the feature points
    std::vector<Homology> cocycles;
    std::vector<FeatureLine> lines;
    std::vector<std::uint32_t> handles;  // the handles' points after the first
    std::uint32_t p = 0, last = 0;
  };
  Side sides[2]{{source, features.source, {}, {}, {}, {}}, {target, features.target, {}, {}, {}, {}}};
  for (Side& side : sides) {
    side.p = side.last = side.f.points[order[0]];
    side.off.assign(side.m.positions.size(), 0);
    for (std::uint32_t v : side.f.points) side.off[v] = 1;
    // (Its first loop run the other way gives the same two loops reversed, as long: one way only.)
    const auto best = first_handle_loops(side.m, side.p, side.off, side.cocycles);
    if (!best) return std::nullopt;
    const std::string name = order[0] < side.f.point_names.size() && !side.f.point_names[order[0]].empty() ? side.f.point_names[order[0]] : "point " + std::to_string(order[0]);
    for (std::size_t l = 0; l < 2; ++l) side.lines.push_back({(*best)[l], "joined: loop " + std::to_string(l + 1) + " at " + name});
  }
  struct Found {
    double length;
    std::uint32_t q;
    std::array<std::vector<std::uint32_t>, 2> loops;
  };
  auto blocked_of = [](const Side& side) {
    std::vector<char> blocked = side.off;
    for (const FeatureLine& l : side.lines)
      for (std::uint32_t v : l.vertices) blocked[v] = 1;
    return blocked;
  };
  // The candidates for a handle's point: off the lines and their neighbours, with enough edges
  // (a sample, the more the smaller the mesh: each costs a shortest-path tree), shortest loops first.
  auto candidates = [&](const Side& side, std::size_t handle) {
    const auto& topo = side.m.topology;
    const std::vector<char> blocked = blocked_of(side);
    const std::size_t edges_needed = handle < genus ? 6 : 5;
    std::vector<std::uint32_t> points;
    for (Vertex v : topo.vertices()) {
      if (blocked[v.idx] || topo.valence(v) < edges_needed) continue;
      bool room = true;
      topo.for_each_outgoing(v, [&](Halfedge h) { room = room && !blocked[topo.to_vertex(h).idx]; });
      if (room) points.push_back(v.idx);
    }
    std::vector<Found> found;
    const std::size_t samples = std::clamp<std::size_t>(1000000 / std::max<std::size_t>(1, side.m.positions.size()), 16, 256);
    const std::size_t stride = std::max<std::size_t>(1, points.size() / samples);
    // (Only loops shorter than the eighth shortest so far are looked for.)
    auto by_length = [](const Found& x, const Found& y) { return x.length < y.length || (x.length == y.length && x.q < y.q); };
    for (std::size_t i = 0; i < points.size(); i += stride) {
      const double shorter_than = found.size() < 8 ? HUGE_VAL : found[7].length;
      if (auto h = handle_loops(side.m, points[i], blocked, side.cocycles, shorter_than)) {
        found.push_back({path_length(side.m, (*h)[0]), points[i], std::move(*h)});
        std::sort(found.begin(), found.end(), by_length);
        if (found.size() > 8) found.resize(8);
      }
    }
    return found;
  };
  // The path from a handle's point q (loops hl) to the side's last handle point, entering it by
  // sector `into`: [q, ..., last], or empty; `leaves`: the sector at q it leaves by.
  auto link = [&](const Side& side, const Found& c, std::size_t into, std::size_t& leaves) {
    const auto& topo = side.m.topology;
    std::vector<char> cut = blocked_of(side);
    for (const auto& l : c.loops)
      for (std::uint32_t v : l) cut[v] = 1;
    const std::vector<std::uint32_t> at_q = line_ends_at(side.m, c.q, {{c.loops[0], {}}, {c.loops[1], {}}}), at_last = line_ends_at(side.m, side.last, side.lines);
    std::vector<std::uint32_t> from;
    topo.for_each_outgoing(Vertex(c.q), [&](Halfedge h) {
      if (std::find(at_q.begin(), at_q.end(), topo.to_vertex(h).idx) == at_q.end()) from.push_back(topo.to_vertex(h).idx);
    });
    std::vector<std::uint32_t> path = path_between(side.m, c.q, from, side.last, sector(side.m, side.last, at_last, into), cut);
    if (path.size() >= 2) leaves = sector_of(side.m, c.q, at_q, path[1]);
    return path;
  };
  // The loops of a handle relabelled so that sector i becomes sector i - t (the first loop's first
  // end moves t ends round, counter-clockwise; the cyclic order stays first out, second out, first
  // in, second in).
  auto relabel = [](std::array<std::vector<std::uint32_t>, 2> l, std::size_t t) {
    auto rev = [](std::vector<std::uint32_t> x) { std::reverse(x.begin(), x.end()); return x; };
    switch (t % 4) {
      case 1: return std::array<std::vector<std::uint32_t>, 2>{l[1], rev(l[0])};
      case 2: return std::array<std::vector<std::uint32_t>, 2>{rev(l[0]), rev(l[1])};
      case 3: return std::array<std::vector<std::uint32_t>, 2>{rev(l[1]), l[0]};
      default: return l;
    }
  };
  // The handle loops through feature point `index` on one side, when it is off the lines.
  auto at_feature = [&](const Side& side, std::size_t index) -> std::optional<Found> {
    const std::uint32_t q = side.f.points[index];
    std::vector<char> blocked = blocked_of(side);
    for (const FeatureLine& l : side.lines)
      if (std::find(l.vertices.begin(), l.vertices.end(), q) != l.vertices.end()) return std::nullopt;
    blocked[q] = 0;
    auto h = handle_loops(side.m, q, blocked, side.cocycles);
    if (!h) return std::nullopt;
    return Found{path_length(side.m, (*h)[0]), q, std::move(*h)};
  };
  std::vector<std::size_t> used;  // the feature points (indices) that are handles' points after the first
  // Handle by handle, each with a few choices to fall back on when a later one finds no room.
  std::function<bool(std::size_t)> place = [&](std::size_t handle) -> bool {
    if (handle > genus) return true;
    // The other feature points first, each as a pair (the user's say where the handles go), then
    // the sampled vertices.
    struct Attempt {
      std::vector<Found> cs, ct;
      std::size_t feature;
    };
    std::vector<Attempt> attempts;
    for (std::size_t o = 1; o < order.size(); ++o) {
      if (std::find(used.begin(), used.end(), order[o]) != used.end()) continue;
      auto fs = at_feature(sides[0], order[o]), ft = at_feature(sides[1], order[o]);
      if (fs && ft) attempts.push_back({{std::move(*fs)}, {std::move(*ft)}, order[o]});
    }
    attempts.push_back({candidates(sides[0], handle), candidates(sides[1], handle), SIZE_MAX});
    const std::size_t into_sectors = line_ends_at(sides[0].m, sides[0].last, sides[0].lines).size();
    // (Into the first point, which has only its own loops yet, the target's may enter by any
    // sector: its loops are relabelled to match.)
    const bool turn_first = handle == 2;
    std::size_t tries = 0;
    for (const auto& [cs, ct, feature] : attempts) {
      for (std::size_t i = 0; i < cs.size() && i < 4; ++i) {
        // The source's paths into each sector of its last handle point, shortest first.
        std::vector<std::pair<double, std::size_t>> into;
        std::vector<std::vector<std::uint32_t>> paths(into_sectors);
        std::vector<std::size_t> leaves(into_sectors, 0);
        for (std::size_t sec = 0; sec < into_sectors; ++sec) {
          paths[sec] = link(sides[0], cs[i], sec, leaves[sec]);
          if (paths[sec].size() >= 2) into.push_back({path_length(sides[0].m, paths[sec]), sec});
        }
        std::sort(into.begin(), into.end());
        for (std::size_t j = 0; j < ct.size(); ++j)
          for (const auto& [len, sec] : into)
            for (std::size_t turn = 0; turn < (turn_first ? 4u : 1u); ++turn) {
              const std::size_t sec_t = (sec + turn) % 4;
              std::size_t leaves_t = 0;
              std::vector<std::uint32_t> path_t = link(sides[1], ct[j], turn_first ? sec_t : sec, leaves_t);
              if (path_t.size() < 2) continue;
              const std::vector<FeatureLine> saved_lines[2] = {sides[0].lines, sides[1].lines};
              const std::vector<std::uint32_t> saved_handles[2] = {sides[0].handles, sides[1].handles};
              const std::uint32_t saved_last[2] = {sides[0].last, sides[1].last};
              if (turn) {  // (sector sec_t of the first point becomes sec)
                const auto l = relabel({sides[1].lines[0].vertices, sides[1].lines[1].vertices}, turn);
                sides[1].lines[0].vertices = l[0];
                sides[1].lines[1].vertices = l[1];
              }
              // The target's loops at its new point relabelled so that its path leaves by the source's sector.
              const auto loops_t = relabel(ct[j].loops, (leaves_t + 4 - leaves[sec]) % 4);
              const std::string here = "handle " + std::to_string(handle);
              const std::string to = handle == 2 ? "the first" : "handle " + std::to_string(handle - 1);
              const std::array<std::vector<std::uint32_t>, 2>* lp[2] = {&cs[i].loops, &loops_t};
              const std::vector<std::uint32_t>* ls[2] = {&paths[sec], &path_t};
              const std::uint32_t qs[2] = {cs[i].q, ct[j].q};
              for (int side = 0; side < 2; ++side) {
                sides[side].lines.push_back({(*lp[side])[0], "joined: loop 1 of " + here});
                sides[side].lines.push_back({(*lp[side])[1], "joined: loop 2 of " + here});
                sides[side].lines.push_back({*ls[side], "joined: " + here + " to " + to});
                if (feature == SIZE_MAX) sides[side].handles.push_back(qs[side]);
                sides[side].last = qs[side];
              }
              if (feature != SIZE_MAX) used.push_back(feature);
              if (place(handle + 1)) return true;
              if (feature != SIZE_MAX) used.pop_back();
              for (int side = 0; side < 2; ++side)
                sides[side].lines = saved_lines[side], sides[side].handles = saved_handles[side], sides[side].last = saved_last[side];
              if (++tries == 6) return false;
            }
      }
    }
    return false;
  };
  if (!place(2)) return std::nullopt;
  // (The path through the points that are no handle's, from the first: a tree off the cut graph.)
  std::vector<std::size_t> rest;
  for (std::size_t o : order)
    if (std::find(used.begin(), used.end(), o) == used.end()) rest.push_back(o);
  if (rest.size() > 1) {
    const std::vector<std::uint32_t> at = line_ends_at(sides[0].m, sides[0].p, sides[0].lines);
    const std::size_t before = sides[0].lines.size();
    std::vector<FeatureLine> ls = join(sides[0].m, sides[0].f, rest, sides[0].lines);
    if (ls.empty()) return std::nullopt;
    const std::size_t sec = sector_of(sides[0].m, sides[0].p, at, ls[before].vertices[1]);
    if (sec >= at.size()) return std::nullopt;
    const std::vector<std::uint32_t> at_t = line_ends_at(sides[1].m, sides[1].p, sides[1].lines);
    std::vector<FeatureLine> lt = join(sides[1].m, sides[1].f, rest, sides[1].lines, sector(sides[1].m, sides[1].p, at_t, sec));
    if (lt.empty()) return std::nullopt;
    sides[0].lines = std::move(ls);
    sides[1].lines = std::move(lt);
  }
  out.source.lines = std::move(sides[0].lines);
  out.target.lines = std::move(sides[1].lines);
  for (Features* side : {&out.source, &out.target}) side->point_names.resize(side->points.size());  // (the new points named)
  for (std::size_t i = 0; i < sides[0].handles.size(); ++i) {
    out.source.points.push_back(sides[0].handles[i]);
    out.target.points.push_back(sides[1].handles[i]);
    out.source.point_names.push_back("joined: handle " + std::to_string(i + 2));
    out.target.point_names.push_back("joined: handle " + std::to_string(i + 2));
  }
  return out;
}

}  // namespace

// (Of genus g the join's choices follow its source; when it finds no room, it is made from the
// target.)
std::optional<FeaturePairs> join_feature_points(const Mesh& source, const Mesh& target, const FeaturePairs& features) {
  if (auto j = join_one_way(source, target, features)) return j;
  if (euler_characteristic(source) == 2 || !features.pins.empty()) return std::nullopt;  // (pins belong to the source)
  if (auto j = join_one_way(target, source, turned_round(features))) return turned_round(*j);
  return std::nullopt;
}

}  // namespace meshmorph
