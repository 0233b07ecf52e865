#include "meshmorph/maps/priority.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace meshmorph {
namespace {

// Cotangent of the angle at a in triangle (a, b, c).
double cot(Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 u = b - a, v = c - a;
  const double s = norm(cross(u, v));
  return s > 0 ? dot(u, v) / s : 0.0;
}

}  // namespace

RingMeasures ring_measures(Vec3 v, std::span<const Vec3> ring, bool boundary) {
  RingMeasures m;
  const std::size_t k = ring.size();
  const std::size_t faces = boundary ? k - 1 : k;
  if (k < 2 || faces == 0) return m;
  double angle_sum = 0, dual_area = 0;
  Vec3 laplacian;  // Σ_j (cot α_j + cot β_j)(v_j − v) = 4·H·n·dual_area
  Vec3 normal;
  for (std::size_t i = 0; i < faces; ++i) {
    const Vec3 a = ring[i], b = ring[(i + 1) % k];
    const Vec3 n = cross(a - v, b - v);
    const double area = 0.5 * norm(n);
    m.area += area;
    normal += n;
    angle_sum += std::atan2(norm(n), dot(a - v, b - v));
    // Face (v, a, b): the edge v-a is opposite the angle at b, the edge v-b opposite the angle at a.
    const double cot_b = cot(b, v, a), cot_a = cot(a, b, v);
    laplacian += cot_b * (a - v);
    laplacian += cot_a * (b - v);
    // Mixed area (Meyer et al. 2003): the Voronoi part of the face, or a half / a quarter of it
    // when the face is obtuse at v / elsewhere.
    if (dot(a - v, b - v) < 0) dual_area += area / 2;
    else if (dot(v - a, b - a) < 0 || dot(v - b, a - b) < 0) dual_area += area / 4;
    else dual_area += (squared_norm(a - v) * cot_b + squared_norm(b - v) * cot_a) / 8;
  }
  if (!(dual_area > 0)) return m;
  // The normal part only: at a boundary vertex the tangential part measures the boundary's bend.
  const double h = std::abs(dot(laplacian, normalized(normal))) / (4 * dual_area);
  const double gauss = ((boundary ? std::numbers::pi : 2 * std::numbers::pi) - angle_sum) / dual_area;
  m.curvature = 2 * std::max(h, std::sqrt(std::max(0.0, h * h - gauss)));
  return m;
}

}  // namespace meshmorph
