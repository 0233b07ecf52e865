#include "meshmorph/mesh/polygon_soup.h"

#include "meshmorph/geometry/polygon.h"

namespace meshmorph {

void triangulate_polygon(std::span<const Vec3> p, std::vector<std::array<std::uint32_t, 3>>& out) {
  const auto n = static_cast<std::uint32_t>(p.size());
  if (n == 3) {
    out.push_back({0, 1, 2});
    return;
  }
  // Newell normal and a 2D frame in its plane.
  Vec3 normal;
  for (std::uint32_t i = 0; i < n; ++i) {
    const Vec3 a = p[i], b = p[(i + 1) % n];
    normal += Vec3{(a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y)};
  }
  const double len = norm(normal);
  auto fan = [&] {
    for (std::uint32_t i = 1; i + 1 < n; ++i) out.push_back({0, i, i + 1});
  };
  if (!(len > 0)) return fan();
  normal = normal / len;
  const Vec3 ref = std::abs(normal.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  const Vec3 u = normalized(cross(ref, normal)), w = cross(normal, u);
  std::vector<Vec2> q(n);
  for (std::uint32_t i = 0; i < n; ++i) q[i] = {dot(p[i], u), dot(p[i], w)};

  // The polygon is counter-clockwise in (u, w) by the choice of normal.
  if (!constrained_delaunay_polygon(q, out)) fan();  // degenerate or self-intersecting polygon
}

}  // namespace meshmorph
