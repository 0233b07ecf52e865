#pragma once

#include <algorithm>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

/// Barycentric weights of x in the triangle (a, b, c), in doubles (negative outside).
inline Vec3 barycentric_weights(Vec2 x, Vec2 a, Vec2 b, Vec2 c) {
  const double d = cross(b - a, c - a);
  return {cross(b - x, c - x) / d, cross(c - x, a - x) / d, cross(a - x, b - x) / d};
}

/// Weights clamped to be non-negative and renormalized to sum to 1 (a point just outside by
/// rounding moved onto the triangle).
inline Vec3 clamp_normalize(Vec3 w) {
  w = {std::max(w.x, 0.0), std::max(w.y, 0.0), std::max(w.z, 0.0)};
  return w / (w.x + w.y + w.z);
}

inline double min_weight(Vec3 w) { return std::min({w.x, w.y, w.z}); }

}  // namespace meshmorph
