// Shortest paths along mesh edges (Dijkstra, edge lengths): region weights of the spatial control,
// the editor's feature lines.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "meshmorph/mesh/mesh.h"

namespace meshmorph {

struct EdgePaths {
  std::vector<double> distance;         // #V: from the nearest seed, HUGE_VAL where not reached
  std::vector<std::uint32_t> previous;  // #V: the vertex before on that path, UINT32_MAX for seeds and unreached
};

/// Distances from `seeds` along edges; vertices farther than `max_distance` are not expanded, and
/// the search stops once `target` (if given) is settled. Vertices marked in `avoid` (#V, or empty)
/// are never entered, except `target`.
EdgePaths edge_paths(const Mesh& mesh, const std::vector<std::uint32_t>& seeds, double max_distance = HUGE_VAL,
                     std::uint32_t target = UINT32_MAX, const std::vector<char>& avoid = {});

/// The shortest path along mesh edges from vertex `from` to vertex `to`, both ends included (a
/// feature line), through no vertex marked in `avoid` but its ends; empty when no path joins them.
std::vector<std::uint32_t> shortest_edge_path(const Mesh& mesh, std::uint32_t from, std::uint32_t to, const std::vector<char>& avoid = {});

}  // namespace meshmorph
