// The cells of a uniform k x k grid over the unit square that a segment or triangle touches,
// column by column (a long thin element touches O(k) cells, not the k^2 of its bounding box).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

/// Calls fn(i, j) for every cell (column i, row j) that the convex hull of `pts` (a segment or a
/// triangle; coordinates may lie outside [0,1], clamped to the border cells) comes within `margin`
/// of. Conservative: rounding in the slab cuts is covered by the margin.
template <class Fn>
void for_each_covered_cell(std::span<const Vec2> pts, std::uint32_t k, double margin, Fn&& fn) {
  double x0 = pts[0].x, x1 = pts[0].x;
  for (const Vec2& p : pts) x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
  auto cell = [k](double x) {
    return static_cast<std::uint32_t>(std::clamp(std::floor(x * k), 0.0, double(k - 1)));
  };
  const std::uint32_t i0 = cell(x0 - margin), i1 = cell(x1 + margin);
  const std::size_t n = pts.size();
  for (std::uint32_t i = i0; i <= i1; ++i) {
    // The slab of column i (the border columns reach to infinity), widened by the margin.
    const double sa = (i == 0 ? -HUGE_VAL : double(i) / k) - margin, sb = (i + 1 == k ? HUGE_VAL : double(i + 1) / k) + margin;
    double y0 = HUGE_VAL, y1 = -HUGE_VAL;
    for (std::size_t e = 0; e < (n == 2 ? 1 : n); ++e) {
      const Vec2 p = pts[e], q = pts[(e + 1) % n];
      const double lo = std::max(std::min(p.x, q.x), sa), hi = std::min(std::max(p.x, q.x), sb);
      if (lo > hi) continue;
      if (p.x == q.x) {
        y0 = std::min({y0, p.y, q.y}), y1 = std::max({y1, p.y, q.y});
        continue;
      }
      for (double x : {lo, hi}) {
        const double t = std::clamp((x - p.x) / (q.x - p.x), 0.0, 1.0);
        const double y = p.y + t * (q.y - p.y);
        y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
    }
    if (y0 > y1) continue;
    const std::uint32_t j0 = cell(y0 - margin), j1 = cell(y1 + margin);
    for (std::uint32_t j = j0; j <= j1; ++j) fn(i, j);
  }
}

}  // namespace meshmorph
