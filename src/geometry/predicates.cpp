#include "meshmorph/geometry/predicates.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace meshmorph {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
K::Point_2 p(Vec2 v) { return {v.x, v.y}; }
}  // namespace

int orient2d(Vec2 a, Vec2 b, Vec2 c) { return static_cast<int>(CGAL::orientation(p(a), p(b), p(c))); }

int incircle(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
  return static_cast<int>(CGAL::side_of_oriented_circle(p(a), p(b), p(c), p(d)));
}

}  // namespace meshmorph
