// Exact geometric predicates on double coordinates (CGAL's filtered exact predicates, kept out of
// this header for compile time). Every topological decision in meshmorph goes through these.
#pragma once

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

namespace detail {
int orient2d_exact(Vec2 a, Vec2 b, Vec2 c);  // CGAL's exact evaluation
}

/// +1 if a, b, c turn counter-clockwise, -1 if clockwise, 0 if collinear. Exact.
/// A static filter first (Shewchuk's error bound for the plain double determinant: when the
/// determinant is farther from zero than the bound, its sign is exact), inline: it decides almost
/// every call. CGAL's exact evaluation otherwise.
inline int orient2d(Vec2 a, Vec2 b, Vec2 c) {
  const double left = (a.x - c.x) * (b.y - c.y), right = (a.y - c.y) * (b.x - c.x);
  const double det = left - right;
  const double bound = 3.3306690738754716e-16 * (std::abs(left) + std::abs(right));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return detail::orient2d_exact(a, b, c);
}

/// +1 if d lies inside the circle through a, b, c (counter-clockwise), -1 outside, 0 on it. Exact.
/// Precondition: orient2d(a, b, c) > 0.
int incircle(Vec2 a, Vec2 b, Vec2 c, Vec2 d);

/// The sign of det[a; b; c] for barycentric (or homogeneous) coordinates: +1 when the three
/// points are counter-clockwise in the triangle they refer to, 0 when collinear (e.g. all on one
/// edge: a zero weight in every row makes the determinant exactly 0). Exact.
int orient_barycentric(Vec3 a, Vec3 b, Vec3 c);

}  // namespace meshmorph
