// Spherical charts of genus-0 base domains, for an initial M0 between dissimilar shapes: two
// charts, one rotated onto the other, compose to a homeomorphism between the base domains, so the
// images of the source base vertices keep every cyclic order (the closest-point guess folds where
// one shape is no bump on the other: a sphere onto a cow's legs). Private to correspond/.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/maps/maps.h"

namespace meshmorph::detail {

/// A closed genus-0 triangle mesh (a base domain) on the unit sphere: a Tutte embedding (uniform
/// weights) of the mesh without the star of one vertex (the pole; its ring on a circle) lifted by inverse
/// stereographic projection, then Möbius transformations that centre the vertices. The faces are
/// the lifts of the planar triangles (curved), the pole's faces the lifts of the plane outside the
/// ring, so the chart is a homeomorphism by Tutte's theorem, whatever the mesh.
class SphereChart {
 public:
  /// Nothing when the mesh is not a closed genus-0 surface.
  static std::optional<SphereChart> build(std::size_t n_vertices, std::span<const std::array<std::uint32_t, 3>> faces);

  Vec3 vertex(std::uint32_t v) const { return vertex_[v]; }
  /// The direction of a point of the mesh (face and barycentric weights).
  Vec3 direction(const BasePoint& p) const;
  /// The point of the mesh at a direction.
  BasePoint locate(Vec3 y) const;

 private:
  Vec3 lift(Vec2 z) const;     // plane -> sphere, through the Möbius maps
  Vec2 unlift(Vec3 y) const;   // sphere -> plane (the pole: a huge z)
  std::vector<std::array<std::uint32_t, 3>> faces_;
  std::vector<Vec2> z_;                 // planar Tutte positions (the pole's unused)
  std::uint32_t pole_ = 0;
  std::vector<std::uint32_t> ring_;     // the pole's ring, in the order placed on the circle
  std::vector<std::uint32_t> ring_face_;  // the pole's face over ring edge (ring_[i], ring_[i+1])
  Vec2 centre_{0, 0};                   // the ring's centroid: the outside is parameterized along rays from it
  std::vector<Vec3> centring_;          // the Möbius maps applied after the lift, in order
  std::vector<Vec3> vertex_;
};

/// An orientation-preserving Möbius map of the unit sphere: x ↦ R (a ⊕ x), a boost by a (|a| < 1,
/// Möbius addition in the unit ball) then a rotation R (row-major 3x3). A homeomorphism of the sphere.
struct SphereMobius {
  Vec3 a;
  std::array<double, 9> r{1, 0, 0, 0, 1, 0, 0, 0, 1};
  Vec3 operator()(Vec3 x) const;
};

/// The Möbius map (boost at most `max_boost`) minimizing Σ w_i |T(a_i) − b_i|² over points on the unit
/// sphere, from the identity by Levenberg–Marquardt. Three points with distinct images are matched
/// exactly when the weights allow it.
SphereMobius fit_mobius(std::span<const Vec3> a, std::span<const Vec3> b, std::span<const double> w, double max_boost = 0.9);

/// The rotation R (row-major 3x3) minimizing Σ w_i |R a_i − b_i|² (Kabsch).
std::array<double, 9> best_rotation(std::span<const Vec3> a, std::span<const Vec3> b, std::span<const double> w);
Vec3 rotate(const std::array<double, 9>& r, Vec3 v);

}  // namespace meshmorph::detail
