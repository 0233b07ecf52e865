#include "meshmorph/mesh/polygon_soup.h"

#include <numeric>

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

  // Ear clipping: the polygon is counter-clockwise in (u, w) by the choice of normal.
  std::vector<std::uint32_t> ring(n);
  std::iota(ring.begin(), ring.end(), 0u);
  const std::size_t first = out.size();
  auto inside = [&](Vec2 x, Vec2 a, Vec2 b, Vec2 c) {
    return cross(b - a, x - a) >= 0 && cross(c - b, x - b) >= 0 && cross(a - c, x - c) >= 0;
  };
  while (ring.size() > 3) {
    const std::size_t m = ring.size();
    bool clipped = false;
    for (std::size_t i = 0; i < m && !clipped; ++i) {
      const std::uint32_t ia = ring[(i + m - 1) % m], ib = ring[i], ic = ring[(i + 1) % m];
      if (cross(q[ib] - q[ia], q[ic] - q[ib]) <= 0) continue;  // reflex or flat corner
      bool empty = true;
      for (std::uint32_t j : ring)
        if (j != ia && j != ib && j != ic && inside(q[j], q[ia], q[ib], q[ic])) {
          empty = false;
          break;
        }
      if (!empty) continue;
      out.push_back({ia, ib, ic});
      ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
    }
    if (!clipped) {  // degenerate (collinear or self-intersecting): fall back to a fan
      out.resize(first);
      return fan();
    }
  }
  out.push_back({ring[0], ring[1], ring[2]});
}

}  // namespace meshmorph
