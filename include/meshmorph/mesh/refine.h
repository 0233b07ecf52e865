// Refinements of a mesh that keep its surface: every new triangle inside one input triangle.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/mesh/mesh.h"

namespace meshmorph {

/// A mesh refined within its faces. The input's vertices keep their ids (they come first); every
/// face lies in one input face, where its corners have the given barycentric weights, and the faces
/// in an input face tile it.
struct Refinement {
  Mesh mesh;
  std::vector<std::uint32_t> parent;         // per face: the input face it lies in
  std::vector<std::array<Vec3, 3>> corners;  // per face: its corners' barycentric weights in the parent
  std::size_t input_vertices = 0;
};

/// Flat midpoint refinement, repeated until there are at least `min_faces` faces: each triangle
/// into four, the new vertices at its edges' midpoints. Every new triangle is similar to its
/// parent (a sliver stays a sliver).
Refinement refine_flat(const Mesh& mesh, std::size_t min_faces);

/// A refinement of about `faces` faces of nearly even size and good shape where the input faces
/// allow it: every input edge cut into equal pieces no longer than the edge length h of `faces`
/// equilateral triangles of the mesh's area, points of a triangular lattice of spacing h in each
/// face (none nearer than h/2 to its edges), each face triangulated by a constrained Delaunay
/// triangulation of its points in its plane. Only the input's own small angles stay. Needs faces of
/// positive area (a face of none throws std::invalid_argument).
Refinement refine_within_faces(const Mesh& mesh, std::size_t faces);

}  // namespace meshmorph
