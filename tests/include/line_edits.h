// The editor's edits of a feature line's source path, made by hand for tests and benchmarks:
// lengthened straight on, and a vertex next to the line to draw it anew from.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "meshmorph/mesh/mesh.h"

namespace meshmorph::test {

/// `path` lengthened by `k` vertices at its back (or front), straight on: each time the neighbour
/// of the end most in the direction the path arrives there, off the path.
inline std::vector<std::uint32_t> extend_straight(const Mesh& m, std::vector<std::uint32_t> path, std::size_t k, bool at_front = false) {
  if (at_front) std::reverse(path.begin(), path.end());
  for (std::size_t i = 0; i < k; ++i) {
    const std::uint32_t e = path.back(), p = path[path.size() - 2];
    std::uint32_t next = e;
    double best = -1e300;
    m.topology.for_each_outgoing(Vertex(e), [&](Halfedge h) {
      const std::uint32_t n = m.topology.to_vertex(h).idx;
      if (std::find(path.begin(), path.end(), n) != path.end()) return;
      const double d = dot(normalized(m.positions[n] - m.positions[e]), normalized(m.positions[e] - m.positions[p]));
      if (d > best) best = d, next = n;
    });
    path.push_back(next);
  }
  if (at_front) std::reverse(path.begin(), path.end());
  return path;
}

/// The first neighbour of v (in its outgoing order) that is not on `line`; v when there is none.
inline std::uint32_t off_line(const Mesh& m, const std::vector<std::uint32_t>& line, std::uint32_t v) {
  std::uint32_t out = v;
  m.topology.for_each_outgoing(Vertex(v), [&](Halfedge h) {
    const std::uint32_t n = m.topology.to_vertex(h).idx;
    if (out == v && std::find(line.begin(), line.end(), n) == line.end()) out = n;
  });
  return out;
}

}  // namespace meshmorph::test
