// Approximate shortest paths and straightest walks on surfaces (src/correspond/geodesic.h), the
// tools of the relaxation along shortest paths: on a flat grid, where the truth is the straight
// line, and on a sphere, where it is the great circle.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "geodesic.h"
#include "meshmorph/correspond/correspond.h"
#include "meshmorph/io/mesh_io.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

SurfacePoint random_point(const Mesh& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.05, 0.95);
  const auto f = static_cast<std::uint32_t>(rng() % m.topology.n_faces());
  const double a = u(rng), b = u(rng) * (1 - a);
  return {f, {a, b, 1 - a - b}};
}

double angle_between(Vec3 a, Vec3 b) { return std::acos(std::clamp(dot(normalized(a), normalized(b)), -1.0, 1.0)); }

// On a plane the logarithm is the difference vector: with two Steiner points per edge its
// direction is within 15 degrees and its length at most 10% long; a walk is the straight line.
TEST(Geodesic, OnAFlatGridLogarithmsAreDifferencesAndWalksAreStraight) {
  PolygonSoup g = test::grid(30, 30);
  diagnose(g);
  const Mesh m = build_mesh(g);
  detail::SteinerGraph graph(m, 2);
  std::mt19937 rng(1);
  double worst_angle = 0, worst_excess = 0, worst_walk = 0;
  for (int i = 0; i < 200; ++i) {
    const SurfacePoint p = random_point(m, rng);
    const std::vector<SurfacePoint> to = {random_point(m, rng), random_point(m, rng), random_point(m, rng)};
    std::vector<Vec3> log;
    ASSERT_TRUE(graph.log_map(p, to, 10, log));
    const Vec3 x = surface_position(m, p);
    for (std::size_t j = 0; j < to.size(); ++j) {
      const Vec3 d = surface_position(m, to[j]) - x;
      worst_angle = std::max(worst_angle, angle_between(d, log[j]));
      EXPECT_GE(norm(log[j]), norm(d) * (1 - 1e-12)) << "no path is shorter than the straight line";
      worst_excess = std::max(worst_excess, norm(log[j]) / norm(d) - 1);
      worst_walk = std::max(worst_walk, norm(surface_position(m, detail::walk_on_surface(m, p, d)) - (x + d)));
    }
  }
  EXPECT_LT(worst_angle, 15 * std::numbers::pi / 180);
  EXPECT_LT(worst_excess, 0.10);
  EXPECT_LT(worst_walk, 1e-12);
  // A walk off the grid stops on its boundary.
  const SurfacePoint p = random_point(m, rng);
  const Vec3 end = surface_position(m, detail::walk_on_surface(m, p, {5, 0, 0}));
  EXPECT_NEAR(end.x, 1.0, 1e-12);
  EXPECT_NEAR(end.y, surface_position(m, p).y, 1e-12);
  // A target beyond max_length is not reached.
  std::vector<Vec3> log;
  EXPECT_FALSE(graph.log_map({0, {1, 0, 0}}, std::vector<SurfacePoint>{{static_cast<std::uint32_t>(m.topology.n_faces() - 1), {0, 0, 1}}}, 0.5, log));
}

// On a sphere (966 vertices) the shortest paths follow great circles: lengths within a few
// percent of the arc, directions near the great circle's; a walk along the great circle's
// direction ends near the point at that arc length on it.
TEST(Geodesic, OnASphereShortestPathsFollowGreatCircles) {
  const Mesh m = load_mesh(test::data_mesh("sphere966.off")).mesh;
  const auto bb = m.bounding_box();
  const Vec3 centre = 0.5 * (bb.min + bb.max);
  double radius = 0;
  for (const Vec3& p : m.positions) radius += norm(p - centre) / double(m.positions.size());
  detail::SteinerGraph graph(m, 2);
  std::mt19937 rng(7);
  double worst_ratio = 0, worst_angle = 0, worst_walk = 0, mean_ratio = 0;
  int tried = 0;
  for (int i = 0; i < 100; ++i) {
    const SurfacePoint p = random_point(m, rng), q = random_point(m, rng);
    const Vec3 x = surface_position(m, p) - centre, y = surface_position(m, q) - centre;
    const double arc = radius * angle_between(x, y);
    if (arc > 1.5 * radius || arc < 0.2 * radius) continue;  // away from antipodes and from the mesh's scale
    ++tried;
    std::vector<Vec3> log;
    ASSERT_TRUE(graph.log_map(p, std::vector<SurfacePoint>{q}, 10 * radius, log));
    worst_ratio = std::max(worst_ratio, std::abs(norm(log[0]) / arc - 1));
    mean_ratio += norm(log[0]) / arc;
    // The great circle's direction at x toward y.
    const Vec3 n = normalized(x), toward = normalized(y - dot(y, n) * n);
    worst_angle = std::max(worst_angle, angle_between(log[0] - dot(log[0], n) * n, toward));
    // (along the true direction, in the plane of p's face)
    const Vec3 fn = normalized(m.face_vector_area(Face(p.face)));
    const Vec3 along = normalized(toward - dot(toward, fn) * fn);
    const Vec3 end = surface_position(m, detail::walk_on_surface(m, p, arc * along)) - centre;
    worst_walk = std::max(worst_walk, radius * angle_between(end, y) / arc);
  }
  ASSERT_GT(tried, 30);
  mean_ratio /= tried;
  // Measured: lengths 1.00 to 1.06 of the arc (1.12 for the shortest), directions within 14
  // degrees, walks within 2% of the arc.
  EXPECT_NEAR(mean_ratio, 1.0, 0.05);
  EXPECT_LT(worst_ratio, 0.15);
  EXPECT_LT(worst_angle, 20 * std::numbers::pi / 180);
  EXPECT_LT(worst_walk, 0.05);
  std::printf("  sphere: length %.3f, direction %.2f deg, walk %.3f of the arc (worst)\n", worst_ratio, worst_angle * 180 / std::numbers::pi, worst_walk);
}

}  // namespace
}  // namespace meshmorph
