#include "meshmorph/maps/one_ring.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "meshmorph/geometry/angle.h"
#include "meshmorph/geometry/predicates.h"

namespace meshmorph {

namespace {

// The least a flattening may draw a neighbour in against the farthest, beyond the ring's own
// proportions (below).
constexpr double kFlattenSqueeze = 1e-3;

// The shared work: angles at v between consecutive neighbours, then neighbour k at radius
// r_k^a and angle scale[sector]·φ_k, sectors separated at the indices in `cuts`.
FlattenedRing flatten(Vec3 center, std::span<const Vec3> ring, bool closed, std::size_t split) {
  FlattenedRing f;
  const std::size_t k = ring.size();
  const std::size_t n_angles = closed ? k : k - 1;
  if (k < (closed ? 3u : 2u)) return f;
  if (k > 256) return f;
  double radius[256], angle[256];  // no allocation per removal
  bool degenerate = false;
  for (std::size_t i = 0; i < k; ++i) {
    radius[i] = norm(ring[i] - center);
    degenerate = degenerate || !(radius[i] > 0);
  }
  double side_angle[2] = {0, 0};
  for (std::size_t i = 0; i < n_angles; ++i) {
    const Vec3 a = ring[i] - center, b = ring[i + 1 < k ? i + 1 : 0] - center;
    // atan2 of |a x b| and a.b is accurate for small and large angles alike.
    angle[i] = angle_between(a, b);
    f.total_angle += angle[i];
    side_angle[split && i >= split ? 1 : 0] += angle[i];
  }
  if (degenerate || !(f.total_angle > 0) || (split && !(side_angle[1] > 0))) return f;
  const double full = closed ? 2 * std::numbers::pi : std::numbers::pi;
  f.exponent = full / f.total_angle;
  // Angle scale per side: one side for a plain ring, two half disks around a split.
  const double scale[2] = {split ? std::numbers::pi / side_angle[0] : f.exponent, split ? std::numbers::pi / side_angle[1] : f.exponent};
  f.points.resize(k);
  double phi = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const double r = std::pow(radius[i], f.exponent);
    f.points[i] = {r * std::cos(phi), r * std::sin(phi)};
    if (i < n_angles) phi += scale[split && i >= split ? 1 : 0] * angle[i];
  }
  // Land exactly on the axes (cos and sin of π are not exact).
  f.points[0].y = 0;
  if (!closed) f.points[k - 1] = {-std::pow(radius[k - 1], f.exponent), 0.0};
  if (split) f.points[split] = {-std::pow(radius[split], f.exponent), 0.0};
  f.valid = true;
  // z^a with a > 1 draws the near neighbours in towards v by (r / r_max)^(a - 1) against the far:
  // past kFlattenSqueeze the faces at v turn to slivers that the levels above cannot undo
  // (boeing's boundary spikes, a ≈ 10: two boundary vertices 0.13 apart came out 3e-11 apart on
  // their base edge, a winding off by 1.1e-6, `meshmorph maps` stopped on an internal error).
  if (f.exponent > 1) {
    const double lo = *std::min_element(radius, radius + k), hi = *std::max_element(radius, radius + k);
    if (!(std::pow(lo / hi, f.exponent - 1) >= kFlattenSqueeze)) f.valid = false;
  }
  for (std::size_t i = 0; i < n_angles; ++i) {
    const double s = scale[split && i >= split ? 1 : 0];
    if (!(s * angle[i] < std::numbers::pi) || orient2d({0, 0}, f.points[i], f.points[i + 1 < k ? i + 1 : 0]) <= 0) f.valid = false;
  }
  return f;
}

}  // namespace

FlattenedRing flatten_one_ring(Vec3 center, std::span<const Vec3> ring, bool boundary) {
  return flatten(center, ring, !boundary, 0);
}

FlattenedRing flatten_one_ring_split(Vec3 center, std::span<const Vec3> ring, std::size_t split) {
  if (split == 0 || split >= ring.size()) return {};
  return flatten(center, ring, true, split);
}

}  // namespace meshmorph
