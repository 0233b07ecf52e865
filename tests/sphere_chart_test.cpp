// The spherical charts of genus-0 base domains (src/correspond/sphere.h) on real MAPS base domains:
// a chart is a bijection between the base domain and the unit sphere — every direction is located
// in the domain and maps back to itself, every point of every face (pole faces included) maps to a
// direction that is located at that point — and anything but a closed genus-0 domain is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "meshmorph/io/mesh_io.h"
#include "meshmorph/maps/maps.h"
#include "sphere.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using detail::SphereChart;

BaseDomain base_domain(const std::string& name) { return build_maps(load_mesh(test::data_mesh(name)).mesh).base; }

Vec3 random_direction(std::mt19937& rng) {
  std::normal_distribution<double> g;
  return normalized(Vec3{g(rng), g(rng), g(rng)});
}

void expect_bijective_chart(const std::string& name) {
  SCOPED_TRACE(name);
  const BaseDomain base = base_domain(name);
  const auto chart = SphereChart::build(base.vertex.size(), base.faces);
  ASSERT_TRUE(chart.has_value());
  // Vertices: distinct unit directions, and a vertex as a face corner is the same direction.
  for (std::uint32_t f = 0; f < base.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      Vec3 w;
      w[k] = 1;
      EXPECT_LT(norm(chart->direction({f, w}) - chart->vertex(base.faces[f][k])), 1e-9);
    }
  std::mt19937 rng(7);
  // Sphere -> domain -> sphere.
  for (int i = 0; i < 3000; ++i) {
    const Vec3 y = random_direction(rng);
    const BasePoint p = chart->locate(y);
    ASSERT_LT(p.face, base.faces.size());
    EXPECT_GE(std::min({p.bary.x, p.bary.y, p.bary.z}), 0.0);
    EXPECT_NEAR(p.bary.x + p.bary.y + p.bary.z, 1.0, 1e-12);
    EXPECT_LT(norm(chart->direction(p) - y), 1e-8) << "direction " << i;
  }
  // Domain -> sphere -> domain, a point inside every face (so the pole's faces too). Tutte crowds
  // deep vertices into tiny planar triangles that the centring blows up again: there the weights
  // come back to within about 3e-4 on the cow (the directions, above, to 1e-8).
  std::uniform_real_distribution<double> u(0.02, 1.0);
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) {
    Vec3 w{u(rng), u(rng), u(rng)};
    w = w / (w.x + w.y + w.z);
    const BasePoint back = chart->locate(chart->direction({f, w}));
    EXPECT_EQ(back.face, f);
    EXPECT_LT(norm(back.bary - w), 1e-3) << "face " << f;
  }
}

TEST(SphereChart, CowBaseDomainIsABijection) { expect_bijective_chart("cow.off"); }
TEST(SphereChart, SphereBaseDomainIsABijection) { expect_bijective_chart("sphere966.off"); }
TEST(SphereChart, BunnyBaseDomainIsABijection) { expect_bijective_chart("bunny00.off"); }

TEST(SphereChart, RefusesOtherTopologies) {
  const BaseDomain knot = base_domain("knot1.off");  // genus 1
  EXPECT_FALSE(SphereChart::build(knot.vertex.size(), knot.faces).has_value());
  const BaseDomain disk = base_domain("mannequin-devil.off");  // a boundary
  EXPECT_FALSE(SphereChart::build(disk.vertex.size(), disk.faces).has_value());
}

TEST(SphereChart, BestRotationRecoversARotation) {
  std::mt19937 rng(3);
  const double c = std::cos(0.7), s = std::sin(0.7);
  const std::array<double, 9> r{c, -s, 0, s, c, 0, 0, 0, 1};
  std::vector<Vec3> a, b;
  std::vector<double> w;
  for (int i = 0; i < 20; ++i) a.push_back(random_direction(rng)), b.push_back(detail::rotate(r, a.back())), w.push_back(1);
  const auto found = detail::best_rotation(a, b, w);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(found[i], r[i], 1e-12);
}

// A Möbius map of the sphere is fixed by three points: their images under a known one give it back,
// and so do ten (the least-squares fit is then exact too).
TEST(SphereChart, FitMobiusRecoversAMobiusMap) {
  std::mt19937 rng(11);
  detail::SphereMobius t;
  t.a = {0.3, -0.2, 0.25};
  const double c = std::cos(1.1), s = std::sin(1.1);
  t.r = {1, 0, 0, 0, c, -s, 0, s, c};
  for (const int n : {3, 10}) {
    std::vector<Vec3> a, b;
    std::vector<double> w;
    for (int i = 0; i < n; ++i) a.push_back(random_direction(rng)), b.push_back(t(a.back())), w.push_back(1);
    const detail::SphereMobius found = detail::fit_mobius(a, b, w);
    for (int i = 0; i < n; ++i) EXPECT_LT(norm(found(a[i]) - b[i]), 1e-7) << n << " points, point " << i;
    // A homeomorphism: other directions go where t takes them when n pins it down.
    if (n == 10)
      for (int i = 0; i < 20; ++i) {
        const Vec3 y = random_direction(rng);
        EXPECT_LT(norm(found(y) - t(y)), 1e-6);
      }
  }
}

}  // namespace
}  // namespace meshmorph
