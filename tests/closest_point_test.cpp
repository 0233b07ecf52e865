// Closest points on a mesh (src/correspond/closest_point.h: the bounding volume hierarchy behind
// the alignment's ICP, the closest-point guesses and the projection goals) against a scan of every
// triangle, on real meshes: the same face (ties to the lower id) and the same distance, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "align.h"
#include "closest_point.h"
#include "meshmorph/io/mesh_io.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

struct Nearest {
  std::uint32_t face = ~0u;
  double distance2 = std::numeric_limits<double>::infinity();
};

// Every face, in id order; `keep` filters them.
template <class Keep>
Nearest scan(const Mesh& m, Vec3 q, Keep keep) {
  Nearest best;
  for (Face f : m.topology.faces()) {
    if (!keep(f.idx)) continue;
    const auto c = m.topology.face_vertices(f);
    const Vec3 a = m.positions[c[0].idx], b = m.positions[c[1].idx], d = m.positions[c[2].idx];
    const Vec3 w = detail::closest_weights(q, a, b, d);
    const double d2 = squared_norm(w.x * a + w.y * b + w.z * d - q);
    if (d2 < best.distance2) best = {f.idx, d2};
  }
  return best;
}

// Query points near the surface (a surface point pushed along its normal, either way, by up to 5% of
// the diagonal) and anywhere in the doubled bounding box.
std::vector<Vec3> queries(const Mesh& m, std::size_t count, std::mt19937& rng) {
  const auto box = m.bounding_box();
  const double size = box.diagonal();
  std::uniform_real_distribution<double> u(0, 1), off(-0.05, 0.05);
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < count; ++i) {
    if (i % 4 == 3) {
      const Vec3 lo = box.min - 0.5 * (box.max - box.min), ext = 2.0 * (box.max - box.min);
      out.push_back({lo.x + u(rng) * ext.x, lo.y + u(rng) * ext.y, lo.z + u(rng) * ext.z});
      continue;
    }
    const auto f = Face(static_cast<std::uint32_t>(rng() % m.topology.n_faces()));
    const auto c = m.topology.face_vertices(f);
    const double a = u(rng), b = u(rng) * (1 - a);
    const Vec3 p = a * m.positions[c[0].idx] + b * m.positions[c[1].idx] + (1 - a - b) * m.positions[c[2].idx];
    out.push_back(p + off(rng) * size * normalized(m.face_vector_area(f)));
  }
  // Vertices themselves: the nearest point is shared by all their faces (a tie every time).
  for (std::size_t i = 0; i < count / 8; ++i) out.push_back(m.positions[rng() % m.positions.size()]);
  return out;
}

TEST(ClosestPoint, EqualsAScanOfEveryTriangle) {
  std::mt19937 rng(7);
  for (const char* name : {"cow.off", "elephant.off", "mannequin-devil.off", "knot1.off"}) {
    SCOPED_TRACE(name);
    const Mesh m = load_mesh(test::data_mesh(name)).mesh;
    const detail::ClosestPoint closest(m);
    std::size_t checked = 0;
    for (const Vec3 q : queries(m, 600, rng)) {
      Vec3 x;
      const SurfacePoint p = closest.closest(q, &x);
      const Nearest truth = scan(m, q, [](std::uint32_t) { return true; });
      ASSERT_EQ(p.face, truth.face) << "query " << q.x << " " << q.y << " " << q.z;
      EXPECT_EQ(squared_norm(x - q), truth.distance2);
      EXPECT_NEAR(p.bary.x + p.bary.y + p.bary.z, 1.0, 1e-12);
      EXPECT_GE(std::min({p.bary.x, p.bary.y, p.bary.z}), 0.0);
      // A hint (any face: the answer itself, a random one) changes nothing but the time.
      for (const std::uint32_t hint : {p.face, static_cast<std::uint32_t>(rng() % m.topology.n_faces())}) {
        Vec3 y;
        const SurfacePoint h = closest.closest(q, &y, hint);
        EXPECT_EQ(h.face, p.face);
        EXPECT_EQ(y.x, x.x);
        EXPECT_EQ(y.y, x.y);
        EXPECT_EQ(y.z, x.z);
      }
      ++checked;
    }
    EXPECT_EQ(checked, 600u + 75u);
  }
}

// The nearest face that faces a direction, when one lies within 1% of the diagonal (the search
// grows a box up to 2%); the plain nearest point where it already faces that way.
TEST(ClosestPoint, FacingSearchFindsTheNearestFacingFace) {
  std::mt19937 rng(11);
  for (const char* name : {"cow.off", "elephant.off"}) {
    SCOPED_TRACE(name);
    const Mesh m = load_mesh(test::data_mesh(name)).mesh;
    const detail::ClosestPoint closest(m);
    const double size = m.bounding_box().diagonal();
    std::uniform_real_distribution<double> u(-1, 1);
    std::size_t other_side = 0;
    for (const Vec3 q : queries(m, 400, rng)) {
      const Vec3 normal = normalized(Vec3{u(rng), u(rng), u(rng)});
      auto faces_it = [&](std::uint32_t f) { return dot(m.face_vector_area(Face(f)), normal) > 0; };
      const Nearest truth = scan(m, q, faces_it);
      if (!(truth.distance2 < std::pow(0.01 * size, 2))) continue;
      Vec3 x;
      const SurfacePoint p = closest.closest_facing(q, normal, &x);
      EXPECT_TRUE(faces_it(p.face));
      EXPECT_EQ(p.face, truth.face);
      EXPECT_NEAR(squared_norm(x - q), truth.distance2, 1e-24 + 1e-12 * truth.distance2);
      other_side += closest.closest(q).face != p.face;
    }
    EXPECT_GT(other_side, 20u) << "the facing search is exercised";
  }
}

}  // namespace
}  // namespace meshmorph

namespace meshmorph {
namespace {

// ICP's point-to-plane steps on a flat source (a turbine blade) leave its in-plane motions
// unconstrained: from the meshes as given (a residual of 905, the target's diagonal 169) the solve
// stepped far off (2·10⁹ after ten iterations), where every closest-point query sees the whole
// target (the rigid refinement then took minutes). A step moves the sample at most its size: the
// residual does not run away and every number stays finite.
TEST(Icp, AFlatSourceStaysNearTheTarget) {
  const Mesh s = load_mesh(test::data_mesh("blade.off")).mesh, t = load_mesh(test::data_mesh("ChineseDragon-10kv.off")).mesh;
  const detail::ClosestPoint closest(t);
  for (const bool scale : {true, false}) {
    // One iteration measures the start; ten may not run away from it.
    const double at_start = detail::icp(s, t, closest, Similarity{}, {}, {}, 1, scale).rms;
    const detail::IcpResult r = detail::icp(s, t, closest, Similarity{}, {}, {}, 10, scale);
    std::printf("  fit scale %d: rms %.4g at the start, %.4g after %d iterations\n", scale, at_start, r.rms, r.iterations);
    EXPECT_TRUE(std::isfinite(r.rms));
    EXPECT_LT(r.rms, 2 * at_start);
    EXPECT_TRUE(std::isfinite(r.transform.scale) && r.transform.scale > 0);
  }
}

}  // namespace
}  // namespace meshmorph
