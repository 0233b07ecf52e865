// Exact predicates and polygon triangulations (ear clipping, constrained Delaunay).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "meshmorph/geometry/polygon.h"
#include "meshmorph/geometry/predicates.h"

namespace meshmorph {
namespace {

double signed_area(Vec2 a, Vec2 b, Vec2 c) { return 0.5 * cross(b - a, c - a); }

double polygon_area(const std::vector<Vec2>& p) {
  double a = 0;
  for (std::size_t i = 0; i < p.size(); ++i) a += 0.5 * cross(p[i], p[(i + 1) % p.size()]);
  return a;
}

// A random polygon star-shaped around the origin: jittered angles (every gap below π) and random radii.
std::vector<Vec2> random_star(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> r(0.2, 1.0), jitter(0, 0.8);
  std::vector<Vec2> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * (i + jitter(rng)) / n, rad = r(rng);
    p.push_back({rad * std::cos(a), rad * std::sin(a)});
  }
  return p;
}

TEST(Predicates, ExactOnNearlyDegenerateInput) {
  EXPECT_EQ(orient2d({0, 0}, {1, 0}, {0, 1}), 1);
  EXPECT_EQ(orient2d({0, 0}, {0, 1}, {1, 0}), -1);
  // Collinear points whose naive determinant is rounding noise.
  const Vec2 a{0.1, 0.1}, b{0.3, 0.3};
  EXPECT_EQ(orient2d(a, b, {0.7, 0.7}), 0);
  EXPECT_EQ(orient2d({0.5, 0.5}, {12, 12}, {24, 24}), 0);
  const Vec2 c{0.5 + std::ldexp(1.0, -52), 0.5};
  EXPECT_EQ(orient2d({0.5, 0.5}, {12, 12}, c), -1);
  EXPECT_EQ(incircle({1, 0}, {0, 1}, {-1, 0}, {0, -1}), 0);  // cocircular
  EXPECT_EQ(incircle({1, 0}, {0, 1}, {-1, 0}, {0, 0}), 1);
  EXPECT_EQ(incircle({1, 0}, {0, 1}, {-1, 0}, {0, -1.0000001}), -1);
}

TEST(Polygon, ConstrainedDelaunayOfRandomStarPolygons) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 500; ++trial) {
    const int n = 3 + trial % 14;
    const std::vector<Vec2> p = random_star(rng, n);
    std::vector<LocalTriangle> t;
    ASSERT_TRUE(constrained_delaunay_polygon(p, t)) << "trial " << trial;
    ASSERT_EQ(t.size(), static_cast<std::size_t>(n - 2));
    double area = 0;
    for (const auto& tri : t) {
      EXPECT_GT(orient2d(p[tri[0]], p[tri[1]], p[tri[2]]), 0);
      area += signed_area(p[tri[0]], p[tri[1]], p[tri[2]]);
    }
    EXPECT_NEAR(area, polygon_area(p), 1e-12);
    // Delaunay: across every interior edge the opposite vertex is not inside the circumcircle,
    // unless the quadrilateral is not convex (then the edge cannot flip).
    for (std::size_t i = 0; i < t.size(); ++i)
      for (std::size_t j = 0; j < t.size(); ++j)
        for (int k = 0; k < 3; ++k)
          for (int l = 0; l < 3; ++l) {
            const std::uint32_t a = t[i][k], b = t[i][(k + 1) % 3], c = t[i][(k + 2) % 3];
            if (t[j][l] != b || t[j][(l + 1) % 3] != a) continue;
            const std::uint32_t d = t[j][(l + 2) % 3];
            const bool convex = orient2d(p[c], p[a], p[d]) > 0 && orient2d(p[d], p[b], p[c]) > 0;
            EXPECT_FALSE(convex && incircle(p[a], p[b], p[c], p[d]) > 0) << "trial " << trial;
          }
  }
}

TEST(Polygon, RefusesClockwiseAndSelfIntersecting) {
  std::vector<LocalTriangle> t;
  EXPECT_FALSE(triangulate_simple_polygon(std::vector<Vec2>{{0, 0}, {0, 1}, {1, 0}}, t));
  EXPECT_FALSE(triangulate_simple_polygon(std::vector<Vec2>{{0, 0}, {1, 1}, {1, 0}, {0, 1}}, t));  // a bow tie
  EXPECT_TRUE(t.empty());
  // A non-convex polygon whose only valid triangulation avoids the reflex vertex's outside.
  const std::vector<Vec2> arrow = {{0, 0}, {2, 1}, {0, 2}, {0.5, 1}};
  ASSERT_TRUE(constrained_delaunay_polygon(arrow, t));
  ASSERT_EQ(t.size(), 2u);
  for (const auto& tri : t) EXPECT_GT(orient2d(arrow[tri[0]], arrow[tri[1]], arrow[tri[2]]), 0);
}

}  // namespace
}  // namespace meshmorph
