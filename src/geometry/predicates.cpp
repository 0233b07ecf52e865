#include "meshmorph/geometry/predicates.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <cmath>

namespace meshmorph {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
K::Point_2 p(Vec2 v) { return {v.x, v.y}; }
}  // namespace

// The filters are Shewchuk's error bounds for the plain double determinants (when the determinant
// is farther from zero than the bound, its sign is exact), CGAL's exact evaluation otherwise. The
// filter is most of the speed: CGAL's interval filter switches rounding modes.
int detail::orient2d_exact(Vec2 a, Vec2 b, Vec2 c) { return static_cast<int>(CGAL::orientation(p(a), p(b), p(c))); }

int incircle(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
  const double adx = a.x - d.x, ady = a.y - d.y, bdx = b.x - d.x, bdy = b.y - d.y, cdx = c.x - d.x, cdy = c.y - d.y;
  const double bc = bdx * cdy - cdx * bdy, ca = cdx * ady - adx * cdy, ab = adx * bdy - bdx * ady;
  const double al = adx * adx + ady * ady, bl = bdx * bdx + bdy * bdy, cl = cdx * cdx + cdy * cdy;
  const double det = al * bc + bl * ca + cl * ab;
  const double permanent = (std::abs(bdx * cdy) + std::abs(cdx * bdy)) * al + (std::abs(cdx * ady) + std::abs(adx * cdy)) * bl +
                           (std::abs(adx * bdy) + std::abs(bdx * ady)) * cl;
  const double bound = 1.1102230246251577e-15 * permanent;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return static_cast<int>(CGAL::side_of_oriented_circle(p(a), p(b), p(c), p(d)));
}

int orient_barycentric(Vec3 a, Vec3 b, Vec3 c) {
  const double m1 = b.y * c.z - b.z * c.y, m2 = b.x * c.z - b.z * c.x, m3 = b.x * c.y - b.y * c.x;
  const double det = a.x * m1 - a.y * m2 + a.z * m3;
  const double permanent = std::abs(a.x) * (std::abs(b.y * c.z) + std::abs(b.z * c.y)) +
                           std::abs(a.y) * (std::abs(b.x * c.z) + std::abs(b.z * c.x)) +
                           std::abs(a.z) * (std::abs(b.x * c.y) + std::abs(b.y * c.x));
  // Shewchuk's bound for a 3x3 determinant of doubles: (7 + 56 eps) eps times the permanent.
  const double bound = 7.771561172376103e-16 * permanent;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  const K::Vector_3 u(a.x, a.y, a.z), v(b.x, b.y, b.z), w(c.x, c.y, c.z);
  return static_cast<int>(K().orientation_3_object()(u, v, w));
}

}  // namespace meshmorph
