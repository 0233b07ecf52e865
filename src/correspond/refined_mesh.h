#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "meshmorph/mesh/mesh.h"

namespace meshmorph::detail {

/// A refinement of a triangle mesh that grows by face and edge splits: a corner table (halfedge
/// 3f+i runs from corner i to corner i+1 of face f, the face on its left). Every refined face stays
/// inside one face of the original mesh (its parent), whose weights at the corners it keeps.
class RefinedMesh {
 public:
  static constexpr std::uint32_t none = 0xffffffffu;

  /// The mesh itself; `reverse` flips every face's orientation.
  RefinedMesh(const Mesh& mesh, bool reverse);

  std::size_t n_vertices() const { return position_.size(); }
  std::size_t n_faces() const { return face_.size(); }

  Vec3 position(std::uint32_t v) const { return position_[v]; }
  const std::array<std::uint32_t, 3>& face(std::uint32_t f) const { return face_[f]; }
  std::uint32_t parent(std::uint32_t f) const { return parent_[f]; }
  const std::array<Vec3, 3>& parent_bary(std::uint32_t f) const { return parent_bary_[f]; }
  std::uint32_t opposite(std::uint32_t h) const { return opposite_[h]; }
  std::uint32_t from(std::uint32_t h) const { return face_[h / 3][h % 3]; }
  std::uint32_t to(std::uint32_t h) const { return face_[h / 3][(h % 3 + 1) % 3]; }
  static std::uint32_t next(std::uint32_t h) { return h - h % 3 + (h % 3 + 1) % 3; }
  static std::uint32_t prev(std::uint32_t h) { return h - h % 3 + (h % 3 + 2) % 3; }

  /// The neighbours of v in counter-clockwise order; for a boundary vertex the fan starts at the
  /// neighbour across the outgoing boundary edge and ends at the one across the incoming one.
  /// Returns whether the ring is closed.
  bool ring(std::uint32_t v, std::vector<std::uint32_t>& out) const;

  /// A halfedge from a to b, or none.
  std::uint32_t find_halfedge(std::uint32_t a, std::uint32_t b) const;

  /// Faces of the original mesh's face `parent` (its refinement), in the order they were made; the
  /// list is valid until the next call or split.
  const std::vector<std::uint32_t>& children(std::uint32_t parent);

  /// Inserts a vertex inside face f at weights w of its corners; returns it.
  std::uint32_t split_face(std::uint32_t f, Vec3 w);
  /// Inserts a vertex on the edge of halfedge h at from + t (to - from); returns it.
  std::uint32_t split_edge(std::uint32_t h, double t);
  /// Inserts a vertex on the edge a-b at a + t (b - a), whichever way its halfedge runs; returns
  /// it, or none when a and b are not joined.
  std::uint32_t split_edge_between(std::uint32_t a, std::uint32_t b, double t);

 private:
  struct NewFace {
    std::array<std::uint32_t, 3> v;
    std::uint32_t parent;
    std::array<Vec3, 3> bary;
  };
  // Replaces the faces `old` (reusing their slots) by `fresh`, which must cover the same patch.
  void replace(const std::vector<std::uint32_t>& old, const std::vector<NewFace>& fresh,
               const std::vector<std::uint64_t>& new_boundary = {});
  std::uint32_t add_vertex(Vec3 p);

  std::vector<Vec3> position_;
  std::vector<std::uint32_t> vertex_halfedge_;  // an outgoing halfedge
  std::vector<std::array<std::uint32_t, 3>> face_;
  std::vector<std::uint32_t> parent_;
  std::vector<std::array<Vec3, 3>> parent_bary_;
  std::vector<std::uint32_t> opposite_;
  // Per original face, its refined faces as (generation << 32 | face), in the order they were made.
  // A face slot's generation grows when it is replaced, so a stale entry is told by its generation
  // and dropped on the next look (no linear erase per split: parents cut into thousands of faces).
  std::vector<std::vector<std::uint64_t>> children_;
  std::vector<std::uint32_t> generation_;  // #faces
  std::vector<std::uint32_t> children_out_;
};

}  // namespace meshmorph::detail
