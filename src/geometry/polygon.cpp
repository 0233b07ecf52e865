#include "meshmorph/geometry/polygon.h"

#include <numeric>

#include "meshmorph/geometry/predicates.h"

namespace meshmorph {

bool triangulate_simple_polygon(std::span<const Vec2> q, std::vector<LocalTriangle>& out) {
  const auto n = static_cast<std::uint32_t>(q.size());
  if (n < 3) return false;
  thread_local std::vector<std::uint32_t> ring;  // scratch reused across calls
  ring.resize(n);
  std::iota(ring.begin(), ring.end(), 0u);
  const std::size_t first = out.size();
  // Closed triangle test: on an edge counts as inside, so that no ear swallows a ring vertex.
  auto inside = [&](Vec2 x, Vec2 a, Vec2 b, Vec2 c) { return orient2d(a, b, x) >= 0 && orient2d(b, c, x) >= 0 && orient2d(c, a, x) >= 0; };
  // Clip the first ear each time; the Delaunay flips that follow (make_constrained_delaunay) fix
  // the shape of the triangles.
  std::size_t i = 0;
  std::size_t tried = 0;
  while (ring.size() > 3) {
    const std::size_t m = ring.size();
    i %= m;
    const std::uint32_t ia = ring[(i + m - 1) % m], ib = ring[i], ic = ring[(i + 1) % m];
    bool ear = orient2d(q[ia], q[ib], q[ic]) > 0;  // a convex corner
    for (std::size_t j = 0; j < m && ear; ++j) {
      const std::uint32_t x = ring[j];
      if (x != ia && x != ib && x != ic && inside(q[x], q[ia], q[ib], q[ic])) ear = false;
    }
    if (!ear) {
      if (++tried > m) {  // no ear in a whole turn: not simple or not counter-clockwise
        out.resize(first);
        return false;
      }
      ++i;
      continue;
    }
    out.push_back({ia, ib, ic});
    ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
    tried = 0;
  }
  if (orient2d(q[ring[0]], q[ring[1]], q[ring[2]]) <= 0) {
    out.resize(first);
    return false;
  }
  out.push_back({ring[0], ring[1], ring[2]});
  return true;
}

std::size_t make_constrained_delaunay(std::span<const Vec2> p, std::vector<LocalTriangle>& t) {
  // Small polygons (a vertex's 1-ring): quadratic search for the triangle across each edge is fine.
  std::size_t flips = 0;
  bool changed = true;
  while (changed) {
    changed = false;
    for (std::size_t i = 0; i < t.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = t[i][k], b = t[i][(k + 1) % 3], c = t[i][(k + 2) % 3];
        // Each shared edge once, from its lower triangle: the test is symmetric in the two.
        for (std::size_t j = i + 1; j < t.size(); ++j) {
          int l = 0;
          while (l < 3 && !(t[j][l] == b && t[j][(l + 1) % 3] == a)) ++l;
          if (l == 3) continue;
          const std::uint32_t d = t[j][(l + 2) % 3];
          // Edge a-b is shared by (a, b, c) and (b, a, d). Flip to (c, a, d) and (d, b, c) when d is
          // inside the circle of (a, b, c) and the quadrilateral is strictly convex.
          if (incircle(p[a], p[b], p[c], p[d]) > 0 && orient2d(p[c], p[a], p[d]) > 0 && orient2d(p[d], p[b], p[c]) > 0) {
            t[i] = {c, a, d};
            t[j] = {d, b, c};
            ++flips;
            changed = true;
          }
          break;
        }
        if (changed) break;
      }
  }
  return flips;
}

bool constrained_delaunay_polygon(std::span<const Vec2> polygon, std::vector<LocalTriangle>& out) {
  // Triangulate into a scratch list reused across calls (one per removal in MAPS), then flip.
  thread_local std::vector<LocalTriangle> t;
  t.clear();
  if (!triangulate_simple_polygon(polygon, t)) return false;
  make_constrained_delaunay(polygon, t);
  out.insert(out.end(), t.begin(), t.end());
  return true;
}

}  // namespace meshmorph
