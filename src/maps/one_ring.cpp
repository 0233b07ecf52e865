#include "meshmorph/maps/one_ring.h"

#include <cmath>
#include <numbers>

#include "meshmorph/geometry/predicates.h"

namespace meshmorph {

FlattenedRing flatten_one_ring(Vec3 center, std::span<const Vec3> ring, bool boundary) {
  FlattenedRing f;
  const std::size_t k = ring.size();
  const std::size_t n_angles = boundary ? k - 1 : k;
  if (k < (boundary ? 2u : 3u)) return f;
  std::vector<double> radius(k), phi(k, 0.0);
  bool degenerate = false;
  for (std::size_t i = 0; i < k; ++i) {
    radius[i] = norm(ring[i] - center);
    degenerate = degenerate || !(radius[i] > 0);
  }
  std::vector<double> angle(n_angles);
  for (std::size_t i = 0; i < n_angles; ++i) {
    const Vec3 a = ring[i] - center, b = ring[(i + 1) % k] - center;
    // atan2 of |a x b| and a.b is accurate for small and large angles alike.
    angle[i] = std::atan2(norm(cross(a, b)), dot(a, b));
    f.total_angle += angle[i];
    if (i + 1 < k) phi[i + 1] = phi[i] + angle[i];
  }
  if (degenerate || !(f.total_angle > 0)) return f;
  f.exponent = (boundary ? std::numbers::pi : 2 * std::numbers::pi) / f.total_angle;
  f.points.resize(k);
  for (std::size_t i = 0; i < k; ++i) {
    const double r = std::pow(radius[i], f.exponent), t = f.exponent * phi[i];
    f.points[i] = {r * std::cos(t), r * std::sin(t)};
  }
  if (boundary) {  // land exactly on the axes (cos and sin of π are not exact)
    f.points[0].y = 0;
    f.points[k - 1] = {-std::pow(radius[k - 1], f.exponent), 0.0};
  }
  f.valid = true;
  for (std::size_t i = 0; i < n_angles; ++i)
    if (!(f.exponent * angle[i] < std::numbers::pi) || orient2d({0, 0}, f.points[i], f.points[(i + 1) % k]) <= 0) f.valid = false;
  return f;
}

}  // namespace meshmorph
