#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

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

/// Of the triangles tried, the one that holds a point best: the largest smallest weight of the
/// point in it (>= 0 inside). Triangles of zero area are passed over.
struct BestTriangle {
  static constexpr std::uint32_t none = 0xffffffffu;
  std::uint32_t id = none;
  double score = -1e300;  // the point's smallest weight in `id`
  Vec3 weights;           // its weights there
  void consider(std::uint32_t g, Vec2 x, Vec2 a, Vec2 b, Vec2 c) {
    if (cross(b - a, c - a) == 0) return;
    const Vec3 w = barycentric_weights(x, a, b, c);
    const double m = min_weight(w);
    if (m > score) score = m, id = g, weights = w;
  }
};

/// A parameter in [0, 1] rounded to a multiple of 2^-53, so that 1 - t is exact: a point at t on
/// the edge between the barycentric corners (1,0) and (0,1) gets the exact coordinates (1 - t, t),
/// and the same point seen from the face across the edge (parameter 1 - t) is the same point.
inline double quantize_edge_parameter(double t) {
  return std::ldexp(std::nearbyint(std::ldexp(std::clamp(t, 0.0, 1.0), 53)), -53);
}

}  // namespace meshmorph
