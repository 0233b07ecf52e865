#include "meshmorph/maps/priority.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace meshmorph {

RingMeasures ring_measures(Vec3 v, std::span<const Vec3> ring, bool boundary) {
  RingMeasures m;
  const std::size_t k = ring.size();
  const std::size_t faces = boundary ? k - 1 : k;
  if (k < 2 || faces == 0) return m;
  double angle_sum = 0, dual_area = 0;
  Vec3 laplacian;  // Σ_j (cot α_j + cot β_j)(v_j − v) = 4·H·n·dual_area
  Vec3 normal;
  for (std::size_t i = 0; i < faces; ++i) {
    const Vec3 a = ring[i], b = ring[i + 1 < k ? i + 1 : 0];
    const Vec3 va = a - v, vb = b - v, ab = b - a;
    const Vec3 n = cross(va, vb);
    const double twice_area = norm(n);  // |cross| of any two edges of the face
    const double area = 0.5 * twice_area;
    m.area += area;
    normal += n;
    const double dot_v = dot(va, vb), dot_a = -dot(va, ab), dot_b = dot(vb, ab);  // at v, at a, at b
    angle_sum += std::atan2(twice_area, dot_v);
    // Face (v, a, b): the edge v-a is opposite the angle at b, the edge v-b opposite the angle at a.
    const double cot_b = twice_area > 0 ? dot_b / twice_area : 0.0, cot_a = twice_area > 0 ? dot_a / twice_area : 0.0;
    laplacian += cot_b * va;
    laplacian += cot_a * vb;
    // Mixed area (Meyer et al. 2003): the Voronoi part of the face, or a half / a quarter of it
    // when the face is obtuse at v / elsewhere.
    if (dot_v < 0) dual_area += area / 2;
    else if (dot_a < 0 || dot_b < 0) dual_area += area / 4;
    else dual_area += (squared_norm(va) * cot_b + squared_norm(vb) * cot_a) / 8;
  }
  if (!(dual_area > 0)) return m;
  // The normal part only: at a boundary vertex the tangential part measures the boundary's bend.
  const double h = std::abs(dot(laplacian, normalized(normal))) / (4 * dual_area);
  const double gauss = ((boundary ? std::numbers::pi : 2 * std::numbers::pi) - angle_sum) / dual_area;
  m.curvature = 2 * std::max(h, std::sqrt(std::max(0.0, h * h - gauss)));
  return m;
}

}  // namespace meshmorph
