#include "meshmorph/mesh/mesh.h"

#include <algorithm>
#include <cmath>

#include "meshmorph/errors.h"

namespace meshmorph {

Vec3 Mesh::face_vector_area(Face f) const {
  const auto [a, b, c] = topology.face_vertices(f);
  return 0.5 * cross(position(b) - position(a), position(c) - position(a));
}

BoundingBox Mesh::bounding_box() const {
  BoundingBox box;
  for (const Vec3& p : positions) box.add(p);
  return box;
}

Mesh build_mesh(const PolygonSoup& soup) {
  const std::size_t nv_file = soup.positions.size();
  std::vector<std::uint32_t> new_id(nv_file, Handle<VertexTag>::invalid_index);
  Mesh m;
  for (const auto& t : soup.triangles)
    for (auto v : t) {
      MM_ASSERT(v < nv_file, "triangle refers to a missing vertex");
      new_id[v] = 0;
    }
  for (std::uint32_t v = 0; v < nv_file; ++v) {
    if (new_id[v] == Handle<VertexTag>::invalid_index) continue;
    new_id[v] = static_cast<std::uint32_t>(m.positions.size());
    m.positions.push_back(soup.positions[v]);
    m.input_vertex.push_back(v);
    if (soup.has_colors()) m.colors.push_back(soup.colors[v]);
  }
  std::vector<std::array<std::uint32_t, 3>> tris(soup.triangles.size());
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k) tris[f][k] = new_id[soup.triangles[f][k]];
  m.topology = HalfedgeMesh::from_triangles(m.positions.size(), tris);

  // Corner k of soup triangle f is vertex t[k]; halfedge(f) runs t0 -> t1, so the halfedge whose
  // to_vertex is t[k] is halfedge(f) advanced (k + 2) % 3 times.
  auto corner_halfedge = [&](std::uint32_t f, int k) {
    Halfedge h = m.topology.halfedge(Face(f));
    for (int i = 0; i < (k + 2) % 3; ++i) h = m.topology.next(h);
    return h;
  };
  if (soup.has_uvs()) {
    m.uvs = soup.uvs;
    m.halfedge_uv.assign(m.topology.n_halfedges(), -1);
  }
  if (soup.has_normals()) {
    m.normals = soup.normals;
    m.halfedge_normal.assign(m.topology.n_halfedges(), -1);
  }
  if (soup.has_uvs() || soup.has_normals())
    for (std::uint32_t f = 0; f < tris.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Halfedge h = corner_halfedge(f, k);
        if (soup.has_uvs()) m.halfedge_uv[h.idx] = soup.corner_uv[3 * f + k];
        if (soup.has_normals()) m.halfedge_normal[h.idx] = soup.corner_normal[3 * f + k];
      }
  return m;
}

PolygonSoup to_soup(const Mesh& m) {
  PolygonSoup s;
  s.positions = m.positions;
  s.colors = m.colors;
  s.uvs = m.uvs;
  s.normals = m.normals;
  const std::size_t nf = m.topology.n_faces();
  s.triangles.resize(nf);
  s.face_line.assign(nf, 0);
  if (m.has_uvs()) s.corner_uv.resize(3 * nf);
  if (m.has_normals()) s.corner_normal.resize(3 * nf);
  for (Face f : m.topology.faces()) {
    // halfedge(f) points to corner 1 (see build_mesh).
    Halfedge h = m.topology.halfedge(f);
    for (int i = 0; i < 3; ++i, h = m.topology.next(h)) {
      const int k = (i + 1) % 3;
      s.triangles[f.idx][k] = m.topology.to_vertex(h).idx;
      if (m.has_uvs()) s.corner_uv[3 * f.idx + k] = m.halfedge_uv[h.idx];
      if (m.has_normals()) s.corner_normal[3 * f.idx + k] = m.halfedge_normal[h.idx];
    }
  }
  return s;
}

std::uint32_t nearest_vertex(const Mesh& mesh, Vec3 x) {
  std::uint32_t best = 0;
  double best_d = HUGE_VAL;
  for (std::uint32_t v = 0; v < mesh.positions.size(); ++v) {
    const double d = squared_norm(mesh.positions[v] - x);
    if (d < best_d) best_d = d, best = v;
  }
  return best;
}

std::size_t nearest_among(const Mesh& mesh, Vec3 x, std::span<const std::uint32_t> among) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < among.size(); ++i)
    if (squared_norm(mesh.positions[among[i]] - x) < squared_norm(mesh.positions[among[best]] - x)) best = i;
  return best;
}

std::int64_t euler_characteristic(const Mesh& mesh) {
  const HalfedgeMesh& t = mesh.topology;
  return std::int64_t(t.n_vertices()) - std::int64_t(t.n_edges()) + std::int64_t(t.n_faces());
}

std::vector<std::vector<std::uint32_t>> boundary_loops(const Mesh& mesh) {
  const auto& t = mesh.topology;
  std::vector<char> seen(t.n_halfedges(), 0);
  std::vector<std::vector<std::uint32_t>> loops;
  for (Halfedge h : t.halfedges()) {
    if (!t.is_boundary(h) || seen[h.idx]) continue;
    std::vector<std::uint32_t> loop;
    Halfedge g = h;
    do {  // faceless halfedges run with the surface on their right: walk them backwards
      seen[g.idx] = 1;
      loop.push_back(t.from_vertex(g).idx);
      g = t.next(g);
    } while (g != h);
    std::reverse(loop.begin(), loop.end());
    loops.push_back(std::move(loop));
  }
  return loops;
}

std::vector<std::int64_t> mesh_vertex_ids(const Mesh& mesh) {
  std::uint32_t top = 0;
  for (std::uint32_t f : mesh.input_vertex) top = std::max(top, f);
  std::vector<std::int64_t> id(mesh.input_vertex.empty() ? 0 : std::size_t(top) + 1, -1);
  for (std::uint32_t v = 0; v < mesh.input_vertex.size(); ++v) id[mesh.input_vertex[v]] = v;
  return id;
}

}  // namespace meshmorph
