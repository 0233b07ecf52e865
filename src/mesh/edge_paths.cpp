#include "meshmorph/mesh/edge_paths.h"

#include <functional>
#include <queue>
#include <utility>
#include <vector>

namespace meshmorph {

EdgePaths edge_paths(const Mesh& mesh, const std::vector<std::uint32_t>& seeds, double max_distance, std::uint32_t target,
                     const std::vector<char>& avoid) {
  const auto& topo = mesh.topology;
  EdgePaths out{std::vector<double>(mesh.positions.size(), HUGE_VAL), std::vector<std::uint32_t>(mesh.positions.size(), UINT32_MAX)};
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  for (std::uint32_t s : seeds) out.distance[s] = 0, q.push({0, s});
  while (!q.empty()) {
    const auto [d, v] = q.top();
    q.pop();
    if (d > out.distance[v] || d > max_distance) continue;
    if (v == target) break;
    topo.for_each_outgoing(Vertex(v), [&](Halfedge h) {
      const std::uint32_t w = topo.to_vertex(h).idx;
      if (!avoid.empty() && avoid[w] && w != target) return;
      const double nd = d + norm(mesh.positions[w] - mesh.positions[v]);
      if (nd < out.distance[w]) out.distance[w] = nd, out.previous[w] = v, q.push({nd, w});
    });
  }
  return out;
}

std::vector<std::uint32_t> shortest_edge_path(const Mesh& mesh, std::uint32_t from, std::uint32_t to, const std::vector<char>& avoid) {
  const EdgePaths p = edge_paths(mesh, {from}, HUGE_VAL, to, avoid);
  if (p.distance[to] == HUGE_VAL) return {};
  std::vector<std::uint32_t> path{to};
  while (path.back() != from) path.push_back(p.previous[path.back()]);
  return {path.rbegin(), path.rend()};
}

}  // namespace meshmorph
