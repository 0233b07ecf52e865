// Π and Π⁻¹ for every point (paper §3.1: "The map Π⁻¹ can also be computed for every point on the
// base domain using a point location algorithm").
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "meshmorph/maps/maps.h"

namespace meshmorph {

/// A point on the fine mesh: a Mesh face and the weights of its face_vertices.
struct SurfacePoint {
  std::uint32_t face = 0;
  Vec3 bary;
};

/// Π (fine surface → base domain) and Π⁻¹ (base domain → fine surface), linear on every fine
/// triangle in its base chart. Built once per parameterization: each fine triangle's corners are
/// expressed in the barycentric frame of every base face its chart covers, and each base face gets
/// a bucket grid of the fine triangles over it, so that Π⁻¹ is a point location without scans.
class ParameterizationIndex {
 public:
  /// Precondition: count_inverted_triangles(mesh, param) == 0. Keeps references to both.
  ParameterizationIndex(const Mesh& mesh, const Parameterization& param);

  /// Π of a fine surface point.
  BasePoint to_base(SurfacePoint p) const;
  /// Π⁻¹ of a base point: the fine triangle over it and the weights of its corners.
  SurfacePoint to_surface(BasePoint b) const;
  /// The 3D position of a fine surface point.
  Vec3 position(SurfacePoint p) const;
  /// The 3D position of a base point on the base domain (its base triangle, flat).
  Vec3 base_position(BasePoint b) const;

  /// The mesh and parameterization it indexes (by reference).
  const Mesh& mesh() const { return mesh_; }
  const Parameterization& parameterization() const { return param_; }

  /// Fine triangles registered over base faces (at least #F; straddling triangles count per face).
  std::size_t entries() const { return entries_.size(); }

  /// A fine triangle in the barycentric frame (w1, w2) of one base face its chart covers.
  struct Entry {
    std::uint32_t fine_face, base_face;
    Vec2 corner[3];  // the corners (in face_vertices order) in the base face's frame
  };
  /// The base faces a fine triangle's chart covers, with its corners in each face's frame.
  std::span<const Entry> charts(std::uint32_t fine_face) const {
    return {entries_.data() + fine_begin_[fine_face], entries_.data() + fine_begin_[fine_face + 1]};
  }

 private:
  const Mesh& mesh_;
  const Parameterization& param_;
  std::vector<Entry> entries_;            // grouped by fine face
  std::vector<std::uint32_t> fine_begin_;  // #F + 1 offsets into entries_
  // Per base face a k x k grid over its barycentric square; cells list entries.
  std::vector<std::uint32_t> grid_size_;                 // #BF: k
  std::vector<std::uint32_t> grid_first_cell_;           // #BF + 1 offsets into cell_begin_
  std::vector<std::uint32_t> cell_begin_, cell_entries_;  // CSR of entries per cell
};

}  // namespace meshmorph
