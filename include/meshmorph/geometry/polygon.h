// Triangulations of simple planar polygons: ear clipping with exact predicates, then Lawson flips
// to the constrained Delaunay triangulation (the polygon's edges are the constraints).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

using LocalTriangle = std::array<std::uint32_t, 3>;  // indices into the polygon's points

/// Triangulates the simple polygon `polygon` (n >= 3 points, counter-clockwise) into n - 2
/// counter-clockwise triangles appended to `out`. Returns false (and appends nothing) when no ear
/// can be found, i.e. the polygon is not simple or not counter-clockwise.
bool triangulate_simple_polygon(std::span<const Vec2> polygon, std::vector<LocalTriangle>& out);

/// Flips interior edges of a triangulation of the polygon until no edge's opposite vertex lies
/// strictly inside the circumcircle of the other triangle (constrained Delaunay). `triangles`
/// must be counter-clockwise triangles over `points`. Returns the number of flips.
std::size_t make_constrained_delaunay(std::span<const Vec2> points, std::vector<LocalTriangle>& triangles);

/// Both of the above: the constrained Delaunay triangulation of a simple counter-clockwise polygon.
bool constrained_delaunay_polygon(std::span<const Vec2> polygon, std::vector<LocalTriangle>& out);

}  // namespace meshmorph
