// The conformal flattening of a vertex's 1-ring used by MAPS to retriangulate the hole a vertex
// removal leaves (Lee, Sweldens, Schröder, Cowsar, Dobkin 1998, §3.3; paper §3.1).
#pragma once

#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

/// The 1-ring of v mapped by z^a: neighbour k goes to r_k^a · exp(i·a·φ_k), where r_k = |v_k − v|,
/// φ_k is the sum of the angles at v between consecutive neighbours before k, and a = 2π/Θ for an
/// interior vertex (the ring fills a disk) or π/Θ for a boundary vertex (a half disk), Θ being the
/// total angle at v. v itself goes to the origin.
struct FlattenedRing {
  std::vector<Vec2> points;  // #K: the neighbours' images, counter-clockwise from the positive x-axis
  double exponent = 1;       // a
  double total_angle = 0;    // Θ, the sum of the face angles at v
  /// Every flattened triangle (0, μ_k, μ_k+1) is positively oriented (each face angle times a is
  /// below π) and no ring edge is degenerate: the flattening is a valid chart of the ring.
  bool valid = false;
};

/// Flattens the ring `ring` (K neighbour positions in counter-clockwise order around `center`,
/// as HalfedgeMesh::ring gives them: the faces are (v, r_i, r_i+1)). For an interior vertex the ring
/// is closed (K faces, K >= 3); for a boundary vertex it runs from one boundary neighbour to the
/// other (K − 1 faces, K >= 2), and its first and last points land on the positive and negative
/// x-axis.
FlattenedRing flatten_one_ring(Vec3 center, std::span<const Vec3> ring, bool boundary);

/// The flattening of an interior vertex on a feature line whose two line neighbours are r_0 and
/// r_split (0 < split < K): each side of the line is mapped to a half disk, so that r_0 lands on
/// the positive and r_split on the negative x-axis and the segment between them passes through the
/// origin (the removed vertex). Angles are scaled per side (π/Θ_side); radii use a = 2π/Θ.
FlattenedRing flatten_one_ring_split(Vec3 center, std::span<const Vec3> ring, std::size_t split);

}  // namespace meshmorph
