// The mesh every pipeline stage works on: halfedge connectivity, positions and attributes.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/mesh/halfedge_mesh.h"
#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph {

/// A manifold, consistently oriented triangle mesh. Connectivity and geometry are kept apart:
/// `topology` knows nothing of positions. Corner attributes are indexed per halfedge: the corner of
/// face(h) at to_vertex(h) uses uvs[halfedge_uv[h]] (-1 for none and on boundary halfedges).
struct Mesh {
  HalfedgeMesh topology;
  std::vector<Vec3> positions;  // #V

  std::vector<Vec2> uvs;
  std::vector<std::int32_t> halfedge_uv;  // #H or empty
  std::vector<Vec3> normals;
  std::vector<std::int32_t> halfedge_normal;  // #H or empty
  std::vector<Color> colors;                  // #V or empty

  std::vector<std::uint32_t> input_vertex;  // #V: the vertex's 0-based index in the file it came from

  bool has_uvs() const { return !halfedge_uv.empty(); }
  bool has_normals() const { return !halfedge_normal.empty(); }
  bool has_colors() const { return !colors.empty(); }

  Vec3 position(Vertex v) const { return positions[v.idx]; }
  /// Vector area (half the cross product) of a face; its norm is the area.
  Vec3 face_vector_area(Face f) const;
  BoundingBox bounding_box() const;
};

/// Builds a Mesh from a soup whose surface is manifold and consistently oriented (see diagnose(),
/// which repairs orientation). Unreferenced vertices are dropped; Mesh::input_vertex keeps the file
/// ids. Throws TopologyError when the soup is not manifold.
Mesh build_mesh(const PolygonSoup& soup);

/// The Mesh vertex of every file vertex id up to the largest one a face uses (Mesh::input_vertex
/// inverted; -1 for a file vertex no face uses).
std::vector<std::int64_t> mesh_vertex_ids(const Mesh& mesh);

/// The vertex nearest to x (by a scan of every vertex: for snapping a few points, not for many;
/// ties go to the lower id).
std::uint32_t nearest_vertex(const Mesh& mesh, Vec3 x);
/// The place in `among` (vertex ids, not empty) of the one nearest to x (ties go to the first).
std::size_t nearest_among(const Mesh& mesh, Vec3 x, std::span<const std::uint32_t> among);

/// The boundary loops as vertex sequences, the surface on the left of each step.
std::vector<std::vector<std::uint32_t>> boundary_loops(const Mesh& mesh);

/// V - E + F of the mesh's connectivity (2 - 2g - b for one component of genus g with b boundary loops).
std::int64_t euler_characteristic(const Mesh& mesh);

/// The soup of a mesh: positions, triangles in face order, corner attributes. Inverse of build_mesh
/// up to unreferenced vertices.
PolygonSoup to_soup(const Mesh& mesh);

}  // namespace meshmorph
