#include "meshmorph/mesh/halfedge_mesh.h"

#include <string>

#include "meshmorph/errors.h"

namespace meshmorph {

HalfedgeMesh HalfedgeMesh::from_triangles(std::size_t n_vertices,
                                          std::span<const std::array<std::uint32_t, 3>> faces) {
  const std::size_t nf = faces.size();
  const std::size_t n_corners = 3 * nf;
  MM_ASSERT(n_corners < std::numeric_limits<std::uint32_t>::max() / 2, "mesh too large for 32-bit halfedge ids");

  // Outgoing face halfedges per vertex in compressed rows: corner c = 3f + k goes from
  // faces[f][k] to faces[f][(k + 1) % 3].
  std::vector<std::uint32_t> row(n_vertices + 1, 0);
  for (const auto& t : faces)
    for (int k = 0; k < 3; ++k) {
      if (t[k] >= n_vertices) throw TopologyError("face refers to vertex " + std::to_string(t[k]) + " of " + std::to_string(n_vertices));
      ++row[t[k] + 1];
    }
  for (std::size_t v = 0; v < n_vertices; ++v) row[v + 1] += row[v];
  std::vector<std::uint32_t> out(n_corners);
  {
    std::vector<std::uint32_t> fill(row.begin(), row.end() - 1);
    for (std::uint32_t c = 0; c < n_corners; ++c) out[fill[faces[c / 3][c % 3]]++] = c;
  }
  auto corner_from = [&](std::uint32_t c) { return faces[c / 3][c % 3]; };
  auto corner_to = [&](std::uint32_t c) { return faces[c / 3][(c % 3 + 1) % 3]; };
  // The corner going a -> b, or invalid; throws if there are two (the edge is used twice in one direction).
  auto find_corner = [&](std::uint32_t a, std::uint32_t b) {
    std::uint32_t found = Halfedge::invalid_index;
    for (std::uint32_t i = row[a]; i < row[a + 1]; ++i)
      if (corner_to(out[i]) == b) {
        if (found != Halfedge::invalid_index)
          throw TopologyError("edge (" + std::to_string(a) + ", " + std::to_string(b) +
                              ") is traversed twice in the same direction (non-manifold or inconsistently oriented)");
        found = out[i];
      }
    return found;
  };

  HalfedgeMesh m;
  std::vector<std::uint32_t> corner_halfedge(n_corners, Halfedge::invalid_index);
  m.to_.reserve(n_corners + n_corners / 8);
  m.face_.reserve(m.to_.capacity());
  for (std::uint32_t c = 0; c < n_corners; ++c) {
    if (corner_halfedge[c] != Halfedge::invalid_index) continue;
    const std::uint32_t a = corner_from(c), b = corner_to(c);
    if (a == b) throw TopologyError("face " + std::to_string(c / 3) + " repeats vertex " + std::to_string(a));
    const std::uint32_t opp = find_corner(b, a);
    find_corner(a, b);  // throws when a -> b is used by a second face
    const auto h = static_cast<std::uint32_t>(m.to_.size());
    corner_halfedge[c] = h;
    m.to_.push_back(Vertex(b));
    m.face_.push_back(Face(c / 3));
    m.to_.push_back(Vertex(a));
    if (opp != Halfedge::invalid_index) {
      corner_halfedge[opp] = h + 1;
      m.face_.push_back(Face(opp / 3));
    } else {
      m.face_.push_back(Face());
    }
  }
  const std::size_t nh = m.to_.size();
  m.next_.assign(nh, Halfedge());
  m.prev_.assign(nh, Halfedge());
  m.face_halfedge_.resize(nf);
  m.vertex_halfedge_.assign(n_vertices, Halfedge());
  for (std::uint32_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const Halfedge h(corner_halfedge[3 * f + k]);
      const Halfedge n(corner_halfedge[3 * f + (k + 1) % 3]);
      m.next_[h.idx] = n;
      m.prev_[n.idx] = h;
    }
    m.face_halfedge_[f] = Halfedge(corner_halfedge[3 * f]);
  }
  // Outgoing halfedge per vertex: the boundary one where there is one (exactly one, or the vertex
  // is not manifold).
  for (std::uint32_t h = 0; h < nh; ++h) {
    const Vertex from = m.to_[h ^ 1u];
    if (!m.face_[h].valid()) {
      if (m.vertex_halfedge_[from.idx].valid() && m.is_boundary(m.vertex_halfedge_[from.idx]))
        throw TopologyError("vertex " + std::to_string(from.idx) + " is not manifold (two boundary fans)");
      m.vertex_halfedge_[from.idx] = Halfedge(h);
    } else if (!m.vertex_halfedge_[from.idx].valid()) {
      m.vertex_halfedge_[from.idx] = Halfedge(h);
    }
  }
  for (std::uint32_t h = 0; h < nh; ++h) {
    if (m.face_[h].valid()) continue;
    const Halfedge n = m.vertex_halfedge_[m.to_[h].idx];
    m.next_[h] = n;
    m.prev_[n.idx] = Halfedge(h);
  }
  // Every outgoing halfedge of a vertex must be reached by rotating around it (one fan).
  for (std::uint32_t v = 0; v < n_vertices; ++v) {
    if (!m.vertex_halfedge_[v].valid()) continue;
    std::size_t count = 0;
    const std::size_t expected = row[v + 1] - row[v] + (m.is_boundary(Vertex(v)) ? 1 : 0);
    m.for_each_outgoing(Vertex(v), [&](Halfedge) { ++count; });
    if (count != expected)
      throw TopologyError("vertex " + std::to_string(v) + " is not manifold (its faces form more than one fan)");
  }
  return m;
}

void HalfedgeMesh::ring(Vertex v, std::vector<Vertex>& out) const {
  out.clear();
  const Halfedge last = halfedge(v);
  if (!last.valid()) return;
  // An interior vertex starts anywhere; a boundary vertex just after its boundary halfedge, which
  // then comes last (the hole lies between it and the first).
  const Halfedge first = is_boundary(last) ? ccw_rotated(last) : last;
  Halfedge h = first;
  do {
    out.push_back(to_vertex(h));
    h = ccw_rotated(h);
  } while (h != first);
}

std::size_t HalfedgeMesh::valence(Vertex v) const {
  std::size_t n = 0;
  for_each_outgoing(v, [&](Halfedge) { ++n; });
  return n;
}

}  // namespace meshmorph
