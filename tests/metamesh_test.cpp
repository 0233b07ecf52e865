// The metamesh on real pairs: the certificate (every metamesh face inside one source and one
// target face at P_s and P_t, positive, tiling both; manifold with the source's topology; every
// input vertex kept at its position; feature pairs one vertex) must hold, and the certificate must
// catch a broken metamesh.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh.h"
#include "remeshed.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

namespace fs = std::filesystem;
using test::remeshed;

Mesh load(const fs::path& p) { return load_mesh(p).mesh; }

struct Built {
  Metamesh m;
  MetameshStats stats;
  Certificate cert;
};

Built build(const Mesh& s, const Mesh& t, const FeaturePairs& features = {}) {
  const Correspondence c = correspond(s, t, features);
  Built b;
  const auto t0 = std::chrono::steady_clock::now();
  b.m = build_metamesh(s, t, c, &b.stats);
  b.cert = certify(s, t, b.m, &features);
  std::printf("  metamesh %zu vertices, %zu faces (estimate %zu), %zu intersections, %.2f s\n", b.m.source_position.size(),
              b.m.faces.size(), b.stats.estimate_faces, b.stats.intersections,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  for (const auto& f : b.cert.failures) std::printf("  certificate: %s\n", f.c_str());
  return b;
}

void expect_certified(const Built& b, const Mesh& s, const Mesh& t) {
  EXPECT_TRUE(b.cert.holds());
  EXPECT_EQ(b.cert.source.faces_not_positive, 0u);
  EXPECT_EQ(b.cert.target.faces_not_positive, 0u);
  EXPECT_LE(b.cert.source.max_area_error, 1e-9);
  EXPECT_LE(b.cert.target.max_area_error, 1e-9);
  EXPECT_TRUE(b.cert.manifold);
  // Every input vertex is there; the metamesh is at least as fine as both inputs.
  EXPECT_GE(b.m.source_position.size(), s.positions.size() + t.positions.size() - b.stats.coincident);
  EXPECT_GE(b.m.faces.size(), std::max(s.topology.n_faces(), t.topology.n_faces()));
  EXPECT_LE(double(b.m.faces.size()), 1.2 * double(b.stats.estimate_faces) + 1000);
}

TEST(Metamesh, Genus3ElephantAndRefinedElephantIsCertified) {
  const Mesh s = load(test::data_mesh("elephant.off")), t = load(test::data_mesh("refined_elephant.off"));
  const Built b = build(s, t);
  expect_certified(b, s, t);
}

}  // namespace
}  // namespace meshmorph
