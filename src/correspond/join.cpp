// Feature points joined by feature lines (docs/correspond.md, "The disk start").
#include <algorithm>
#include <cmath>
#include <numeric>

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
// other points and the lines before (and, where it can, off their neighbours too, so that the
// lines keep apart). Empty when two points cannot be joined so.
std::vector<FeatureLine> join(const Mesh& mesh, const Features& f, const std::vector<std::size_t>& order) {
  const auto& topo = mesh.topology;
  std::vector<char> off(mesh.positions.size(), 0), apart;
  for (std::uint32_t v : f.points) off[v] = 1;
  apart = off;
  std::vector<FeatureLine> lines;
  for (std::size_t i = 0; i + 1 < order.size(); ++i) {
    const std::uint32_t a = f.points[order[i]], b = f.points[order[i + 1]];
    std::vector<std::uint32_t> path = shortest_edge_path(mesh, a, b, apart);
    if (path.empty()) path = shortest_edge_path(mesh, a, b, off);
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

}  // namespace

std::optional<FeaturePairs> join_feature_points(const Mesh& source, const Mesh& target, const FeaturePairs& features) {
  const std::size_t k = features.source.points.size();
  if (k < 2 || features.target.points.size() != k || !features.source.lines.empty() || !features.target.lines.empty()) return std::nullopt;
  const auto ds = point_distances(source, features.source.points), dt = point_distances(target, features.target.points);
  std::vector<std::vector<double>> cost(k, std::vector<double>(k));
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t j = 0; j < k; ++j) {
      cost[i][j] = ds[i][j] + dt[i][j];
      if (!std::isfinite(cost[i][j])) return std::nullopt;  // (two components)
    }
  const std::vector<std::size_t> order = shortest_order(cost);
  FeaturePairs out = features;
  out.source.lines = join(source, features.source, order);
  out.target.lines = join(target, features.target, order);
  if (out.source.lines.empty() || out.target.lines.empty()) return std::nullopt;
  return out;
}

}  // namespace meshmorph
