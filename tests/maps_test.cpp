// MAPS building blocks on real meshes: the conformal 1-ring flattening z^a and the constrained
// Delaunay retriangulation of the hole in it.
#include <cmath>
#include <numbers>

#include "meshmorph/geometry/polygon.h"
#include "meshmorph/geometry/predicates.h"
#include "meshmorph/maps/one_ring.h"
#include "meshmorph/maps/priority.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using test::data_mesh;

std::vector<Vertex> one_ring(const HalfedgeMesh& t, Vertex v) {
  std::vector<Vertex> ring;
  t.ring(v, ring);
  return ring;
}

// The angle at a in the triangle (a, b, c).
double angle_at(Vec3 a, Vec3 b, Vec3 c) { return std::atan2(norm(cross(b - a, c - a)), dot(b - a, c - a)); }

TEST(OneRing, FlatRingIsAnIsometry) {
  const int k = 7;
  std::vector<Vec3> ring;
  for (int i = 0; i < k; ++i) {
    const double t = 2 * std::numbers::pi * i / k + 0.3;
    ring.push_back({(1 + 0.1 * i) * std::cos(t), (1 + 0.1 * i) * std::sin(t), 0});
  }
  const FlattenedRing f = flatten_one_ring({0, 0, 0}, ring, false);
  ASSERT_TRUE(f.valid);
  EXPECT_NEAR(f.exponent, 1.0, 1e-12);
  EXPECT_NEAR(f.total_angle, 2 * std::numbers::pi, 1e-12);
  for (int i = 0; i < k; ++i) {
    EXPECT_NEAR(norm(Vec3{f.points[i].x, f.points[i].y, 0}), norm(ring[i]), 1e-12);
    const double expected = std::fmod(2 * std::numbers::pi * i / k, 2 * std::numbers::pi);
    double got = std::atan2(f.points[i].y, f.points[i].x);
    if (got < -1e-12) got += 2 * std::numbers::pi;
    EXPECT_NEAR(got, expected, 1e-12);
  }
}

TEST(OneRing, ConeApexOpensToAFullDisk) {
  // The apex of a regular pyramid: Θ < 2π; the flattening spreads the K angles to 2π/K each.
  const int k = 5;
  std::vector<Vec3> ring;
  for (int i = 0; i < k; ++i) ring.push_back({std::cos(2 * std::numbers::pi * i / k), std::sin(2 * std::numbers::pi * i / k), -1});
  const FlattenedRing f = flatten_one_ring({0, 0, 0}, ring, false);
  ASSERT_TRUE(f.valid);
  EXPECT_LT(f.total_angle, 2 * std::numbers::pi);
  EXPECT_NEAR(f.exponent * f.total_angle, 2 * std::numbers::pi, 1e-12);
  for (int i = 0; i < k; ++i) {
    EXPECT_NEAR(std::atan2(f.points[i].y, f.points[i].x), std::remainder(2 * std::numbers::pi * i / k, 2 * std::numbers::pi), 1e-12);
    EXPECT_NEAR(std::hypot(f.points[i].x, f.points[i].y), std::pow(std::sqrt(2.0), f.exponent), 1e-12);
  }
}

// A boundary spike (a wedge of π/10, a = 10): neighbours at radii 1 and 0.5 are drawn together by
// 0.5^9 = 2e-3, still a chart; at 1 and 0.1 by 1e-9 (boeing's spikes), which is refused — the
// faces at the spike would be slivers no later level undoes. The same radii at a flat boundary
// vertex (a = 1) are kept as they are.
TEST(OneRing, ASharpSpikeWithNeighboursFarApartIsNotFlattened) {
  auto wedge = [](double angle, double near, double far) {
    const int k = 3;
    std::vector<Vec3> ring;
    for (int i = 0; i < k; ++i) {
      const double t = angle * i / (k - 1), r = i == 1 ? near : far;
      ring.push_back({r * std::cos(t), r * std::sin(t), 0});
    }
    return flatten_one_ring({0, 0, 0}, ring, true);
  };
  const double spike = std::numbers::pi / 10;
  const FlattenedRing kept = wedge(spike, 0.5, 1.0);
  EXPECT_TRUE(kept.valid);
  EXPECT_NEAR(kept.exponent, 10.0, 1e-12);
  EXPECT_NEAR(std::hypot(kept.points[1].x, kept.points[1].y), std::pow(0.5, 10.0), 1e-15);
  EXPECT_FALSE(wedge(spike, 0.1, 1.0).valid);
  EXPECT_FALSE(wedge(spike, 1.0, 0.1).valid);  // (the far one in the middle)
  EXPECT_TRUE(wedge(std::numbers::pi, 0.1, 1.0).valid);
}

// On every vertex of real meshes (closed and with boundary): the flattening is star-shaped
// around the origin, its angles add to 2π (π at the boundary), and the hole it leaves has a
// constrained Delaunay triangulation of K − 2 positive triangles, which covers the origin (the
// removed vertex) — inside for an interior vertex, on the closing edge for a boundary vertex.
TEST(OneRing, EveryVertexOfRealMeshesFlattensAndRetriangulates) {
  for (const char* file : {"cow.off", "mannequin-devil.off", "head.off", "elephant.off"}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    const Mesh& m = lm.mesh;
    const HalfedgeMesh& t = m.topology;
    std::size_t invalid = 0, boundary_vertices = 0;
    for (Vertex v : t.vertices()) {
      const bool boundary = t.is_boundary(v);
      const std::vector<Vertex> ring = one_ring(t, v);
      std::vector<Vec3> pos;
      for (Vertex w : ring) pos.push_back(m.position(w));
      const FlattenedRing f = flatten_one_ring(m.position(v), pos, boundary);
      ASSERT_EQ(f.points.size(), ring.size());
      if (!f.valid) {
        ++invalid;
        continue;
      }
      boundary_vertices += boundary;
      const std::size_t k = ring.size();
      double turned = 0;
      for (std::size_t i = 0; i + (boundary ? 1 : 0) < k; ++i) {
        const Vec2 a = f.points[i], b = f.points[(i + 1) % k];
        const double step = std::atan2(cross(a, b), dot(a, b));
        ASSERT_GT(step, 0) << "vertex " << v.idx;
        // Each flattened wedge is a real face of the mesh, its angle scaled by a.
        const Vertex ra = ring[i], rb = ring[(i + 1) % k];
        bool is_face = false;
        t.for_each_outgoing(v, [&](Halfedge h) {
          if (t.to_vertex(h) == ra && !t.is_boundary(h) && t.to_vertex(t.next(h)) == rb) is_face = true;
        });
        ASSERT_TRUE(is_face) << "vertex " << v.idx << ": (v, r" << i << ", r" << i + 1 << ") is not a face";
        EXPECT_NEAR(step, f.exponent * angle_at(m.position(v), m.position(ra), m.position(rb)), 1e-9);
        turned += step;
      }
      EXPECT_NEAR(turned, boundary ? std::numbers::pi : 2 * std::numbers::pi, 1e-9) << "vertex " << v.idx;
      if (boundary) {
        EXPECT_EQ(f.points.front().y, 0.0);
        EXPECT_EQ(f.points.back().y, 0.0);
        if (k < 3) continue;  // a boundary corner of two edges leaves no hole to fill
      }
      std::vector<LocalTriangle> tris;
      ASSERT_TRUE(constrained_delaunay_polygon(f.points, tris)) << "vertex " << v.idx;
      ASSERT_EQ(tris.size(), k - 2);
      bool covered = false;
      for (const auto& tri : tris) {
        const Vec2 a = f.points[tri[0]], b = f.points[tri[1]], c = f.points[tri[2]];
        if (orient2d(a, b, {0, 0}) >= 0 && orient2d(b, c, {0, 0}) >= 0 && orient2d(c, a, {0, 0}) >= 0) covered = true;
      }
      EXPECT_TRUE(covered) << "vertex " << v.idx;
    }
    EXPECT_LT(invalid, t.n_vertices() / 100 + 1) << invalid << " rings have an angle a·θ >= π";
    if (std::string(file) == "head.off") {
      EXPECT_GT(boundary_vertices, 0u);
    }
  }
}


// A ring of k points at distance eps around (0, 0, f(0, 0)) on the surface z = f(x, y).
template <class F>
std::vector<Vec3> ring_on_graph(F f, int k, double eps, double phase = 0.1) {
  std::vector<Vec3> ring;
  for (int i = 0; i < k; ++i) {
    const double t = 2 * std::numbers::pi * i / k + phase, x = eps * std::cos(t), y = eps * std::sin(t);
    ring.push_back({x, y, f(x, y)});
  }
  return ring;
}

TEST(Priority, CurvatureOfPlaneSphereAndSaddle) {
  const auto plane = ring_on_graph([](double x, double y) { return 0.3 * x - 0.2 * y; }, 7, 0.1);
  const RingMeasures p = ring_measures({0, 0, 0}, plane, false);
  EXPECT_NEAR(p.curvature, 0, 1e-9);
  EXPECT_NEAR(p.area, 7 * 0.5 * 0.01 * std::sin(2 * std::numbers::pi / 7) * std::sqrt(1 + 0.09 + 0.04), 1e-12);
  // Sphere of radius 2: |κ1| + |κ2| = 1. The vertex sits on the sphere, so use its lower cap.
  const double r = 2;
  const auto sphere = ring_on_graph([&](double x, double y) { return r - std::sqrt(r * r - x * x - y * y); }, 8, 0.01);
  EXPECT_NEAR(ring_measures({0, 0, 0}, sphere, false).curvature, 1.0, 0.01);
  // Saddle z = x² − y²: κ = ±2, so |κ1| + |κ2| = 4, although the mean curvature is 0.
  const auto saddle = ring_on_graph([](double x, double y) { return x * x - y * y; }, 8, 0.01);
  EXPECT_NEAR(ring_measures({0, 0, 0}, saddle, false).curvature, 4.0, 0.4);
  // A boundary vertex on a flat half disk has no curvature either.
  std::vector<Vec3> half;
  for (int i = 0; i <= 4; ++i) half.push_back({std::cos(std::numbers::pi * i / 4), std::sin(std::numbers::pi * i / 4), 0});
  EXPECT_NEAR(ring_measures({0, 0, 0}, half, true).curvature, 0, 1e-9);
}

TEST(Priority, FlatRegionsComeBeforeSharpOnes) {
  // A grid with a sharp bump in the middle: every vertex of the flat part must rank before every
  // vertex on the bump (same ring area, far less curvature).
  PolygonSoup s = test::grid(20, 20);
  for (auto& p : s.positions) {
    const double d2 = (p.x - 0.5) * (p.x - 0.5) + (p.y - 0.5) * (p.y - 0.5);
    if (d2 < 0.04) p.z = 0.3 * std::exp(-d2 / 0.005);
  }
  diagnose(s);
  const Mesh m = build_mesh(s);
  const HalfedgeMesh& t = m.topology;
  std::vector<RingMeasures> measures(t.n_vertices());
  double max_area = 0, max_curv = 0;
  for (Vertex v : t.vertices()) {
    std::vector<Vec3> pos;
    for (Vertex w : one_ring(t, v)) pos.push_back(m.position(w));
    measures[v.idx] = ring_measures(m.position(v), pos, t.is_boundary(v));
    max_area = std::max(max_area, measures[v.idx].area);
    max_curv = std::max(max_curv, measures[v.idx].curvature);
  }
  double worst_flat = 0, best_bump = 1e300;
  for (Vertex v : t.vertices()) {
    if (t.is_boundary(v)) continue;
    const Vec3 p = m.position(v);
    const double d2 = (p.x - 0.5) * (p.x - 0.5) + (p.y - 0.5) * (p.y - 0.5);
    const double prio = removal_priority(measures[v.idx], max_area, max_curv);
    if (d2 > 0.06) worst_flat = std::max(worst_flat, prio);
    if (d2 < 0.01) best_bump = std::min(best_bump, prio);
  }
  EXPECT_LT(worst_flat, best_bump);
}

}  // namespace
}  // namespace meshmorph
