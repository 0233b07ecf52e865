#pragma once

#include <memory>

#include "meshmorph/maps/inverse.h"
#include "meshmorph/mesh/mesh.h"

namespace meshmorph::detail {

/// Closest points on a triangle mesh (a bounding volume hierarchy of its triangles).
class ClosestPoint {
 public:
  explicit ClosestPoint(const Mesh& mesh);
  ~ClosestPoint();
  ClosestPoint(const ClosestPoint&) = delete;
  ClosestPoint& operator=(const ClosestPoint&) = delete;

  /// The surface point of the mesh nearest to q, and its position. `hint`, a face likely near q
  /// (the last answer for a point that moved a little), only speeds the search up: the answer is
  /// the same with any hint or none.
  SurfacePoint closest(Vec3 q, Vec3* position = nullptr, std::uint32_t hint = ~0u) const;
  /// The nearest surface point whose face faces `normal` (unit normals' dot product > 0): on a thin
  /// part (a tail, an ear) the nearest point may lie on the other side of the sheet. Searched within
  /// growing boxes up to 2% of the mesh's size; the plain nearest point when no face there faces it.
  /// `hint` as for closest().
  SurfacePoint closest_facing(Vec3 q, Vec3 normal, Vec3* position = nullptr, std::uint32_t hint = ~0u) const;

 private:
  struct Tree;
  const Mesh& mesh_;
  std::unique_ptr<Tree> tree_;
  double size_ = 0;  // the bounding box diagonal
};

/// Barycentric weights of the point of triangle (a, b, c) nearest to p (clamped to the triangle).
Vec3 closest_weights(Vec3 p, Vec3 a, Vec3 b, Vec3 c);

}  // namespace meshmorph::detail
