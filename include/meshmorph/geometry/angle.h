// A cheaper atan2 for the many angles of meshes (within 1e-12 of std::atan2).
#pragma once

#include <cmath>
#include <numbers>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

/// atan2(y, x) for y >= 0, in [0, π], within 1e-12 of std::atan2: reduced to |t| <= tan(π/12) (an
/// octant, then a shift by π/6), then the Taylor series to t^17.
inline double angle_of(double y, double x) {
  constexpr double pi = std::numbers::pi;
  const double ax = std::abs(x);
  if (y == 0 && ax == 0) return 0;
  const bool swap = y > ax;
  double t = swap ? ax / y : y / ax;  // in [0, 1]
  double base = 0;
  if (t > 0.2679491924311227) {  // tan(π/12): shift by π/6
    t = (1.7320508075688772 * t - 1) / (t + 1.7320508075688772);
    base = pi / 6;
  }
  const double t2 = t * t;
  const double poly =
      t * (1 + t2 * (-1.0 / 3 + t2 * (1.0 / 5 + t2 * (-1.0 / 7 + t2 * (1.0 / 9 + t2 * (-1.0 / 11 + t2 * (1.0 / 13 + t2 * (-1.0 / 15 + t2 * (1.0 / 17)))))))));
  double a = base + poly;     // atan(t) in [0, π/4]
  if (swap) a = pi / 2 - a;   // atan(y / |x|) in [0, π/2]
  return x < 0 ? pi - a : a;
}

/// The angle between two vectors, in [0, π].
inline double angle_between(Vec3 a, Vec3 b) { return angle_of(norm(cross(a, b)), dot(a, b)); }

}  // namespace meshmorph
