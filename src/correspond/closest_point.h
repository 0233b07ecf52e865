#pragma once

#include <memory>

#include "meshmorph/maps/inverse.h"
#include "meshmorph/mesh/mesh.h"

namespace meshmorph::detail {

/// Closest points on a triangle mesh (CGAL's AABB tree; CGAL stays inside closest_point.cpp).
class ClosestPoint {
 public:
  explicit ClosestPoint(const Mesh& mesh);
  ~ClosestPoint();
  ClosestPoint(const ClosestPoint&) = delete;
  ClosestPoint& operator=(const ClosestPoint&) = delete;

  /// The surface point of the mesh nearest to q, and its position.
  SurfacePoint closest(Vec3 q, Vec3* position = nullptr) const;

 private:
  struct Tree;
  const Mesh& mesh_;
  std::unique_ptr<Tree> tree_;
};

/// Barycentric weights of the point of triangle (a, b, c) nearest to p (clamped to the triangle).
Vec3 closest_weights(Vec3 p, Vec3 a, Vec3 b, Vec3 c);

}  // namespace meshmorph::detail
