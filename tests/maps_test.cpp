// MAPS building blocks on real meshes: the conformal 1-ring flattening z^a and the constrained
// Delaunay retriangulation of the hole in it.
#include <cmath>
#include <numbers>

#include "meshmorph/geometry/polygon.h"
#include "meshmorph/geometry/predicates.h"
#include "meshmorph/maps/one_ring.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using test::data_mesh;

// The counter-clockwise 1-ring of v; for a boundary vertex from the neighbour after v along the
// boundary to the one before it.
std::vector<Vertex> one_ring(const HalfedgeMesh& t, Vertex v) {
  std::vector<Vertex> ring;
  t.for_each_outgoing(v, [&](Halfedge h) { ring.push_back(t.to_vertex(h)); });
  return ring;
}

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

}  // namespace
}  // namespace meshmorph
