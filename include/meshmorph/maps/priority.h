// MAPS' removal priority (Lee et al. 1998, §3.2): vertices whose removal affects little area and
// little curvature go first, so flat regions are simplified before sharp ones.
#pragma once

#include <span>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

/// What removing a vertex would affect, from its 1-ring (as for flatten_one_ring).
struct RingMeasures {
  double area = 0;       // total area of the ring's faces
  double curvature = 0;  // |κ1| + |κ2| estimated at the vertex (0 on a plane; 2/R on a sphere of radius R)
};

/// The ring's area and the discrete curvature at its centre: mean curvature H from the cotangent
/// formula (its normal part) and Gaussian curvature K from the angle defect, both over the mixed
/// Voronoi area (Meyer et al. 2003), combined as |κ1| + |κ2| = 2·max(|H|, sqrt(H² − K)). At a
/// boundary vertex the boundary edges get a one-sided cotangent weight and the defect is measured
/// against π.
RingMeasures ring_measures(Vec3 center, std::span<const Vec3> ring, bool boundary);

/// MAPS' priority λ·area/max_area + (1 − λ)·curvature/max_curvature (λ = 1/2 in the paper);
/// lower goes first. The maxima are over the candidates of one level.
inline double removal_priority(const RingMeasures& m, double max_area, double max_curvature, double lambda = 0.5) {
  return lambda * (max_area > 0 ? m.area / max_area : 0) + (1 - lambda) * (max_curvature > 0 ? m.curvature / max_curvature : 0);
}

}  // namespace meshmorph
