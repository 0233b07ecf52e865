// The metamesh on real pairs: the certificate (every metamesh face inside one source and one
// target face at P_s and P_t, positive, tiling both; manifold with the source's topology; every
// input vertex kept at its position; feature pairs one vertex) must hold, and the certificate must
// catch a broken metamesh.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <random>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/errors.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/mesh/diagnosis.h"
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
  CorrespondStats correspondence;
};

Built build(const Mesh& s, const Mesh& t, const FeaturePairs& features = {}, const CorrespondOptions& options = {}) {
  const Correspondence c = correspond(s, t, features, {}, options);
  Built b;
  b.correspondence = c.stats;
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
}

// Also the size issue 5 asks for: within 1.2 times the crossing estimate for a similar pair (only
// the target faces' edges are walls; 1.06 when every refinement edge was one).
TEST(Metamesh, Genus3ElephantAndRefinedElephantIsCertified) {
  const Mesh s = load(test::data_mesh("elephant.off")), t = load(test::data_mesh("refined_elephant.off"));
  const Built b = build(s, t);
  expect_certified(b, s, t);
  EXPECT_LE(double(b.m.faces.size()), 1.2 * double(b.stats.estimate_faces));
}

TEST(Metamesh, Genus1KnotAgainstItsRemeshIsCertified) {
  const Mesh s = load(test::data_mesh("knot1.off")), t = load(remeshed("knot1.off"));
  const Built b = build(s, t);
  expect_certified(b, s, t);
  EXPECT_EQ(b.cert.euler_characteristic, 0);
}

// The metamesh reuses the correspondence's Π_s⁻¹ only while it indexes an equal parameterization:
// with it, without it, and with a changed parameterization (the copy no longer equal) the metamesh
// is the same as one built over its own index — and the reuse is what the pipeline gets.
TEST(Metamesh, ReusesTheCorrespondencesIndexOnlyWhenItStillFits) {
  const Mesh s = load(test::data_mesh("knot1.off")), t = load(remeshed("knot1.off", 3000));
  const Correspondence c = correspond(s, t);
  ASSERT_TRUE(c.source_index);
  EXPECT_EQ(&c.source_index->mesh(), &s);
  Correspondence without = c;
  without.source_index.reset();
  MetameshStats sa, sb;
  const Metamesh a = build_metamesh(s, t, c, &sa), b = build_metamesh(s, t, without, &sb);
  EXPECT_TRUE(sa.reused_source_index);
  EXPECT_FALSE(sb.reused_source_index);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.source_face, b.source_face);
  EXPECT_EQ(a.target_face, b.target_face);
  ASSERT_EQ(a.source_position.size(), b.source_position.size());
  for (std::size_t i = 0; i < a.source_position.size(); ++i) {
    ASSERT_EQ(a.source_position[i].x, b.source_position[i].x);
    ASSERT_EQ(a.target_position[i].y, b.target_position[i].y);
  }
  // A parameterization that differs from the index's copy: its own index is built (a stale one
  // would put source points in the wrong fine triangles, and the certificate would fail).
  Correspondence changed = c;
  std::uint32_t v = 0;
  while (changed.source_param.base_vertex_of[v] >= 0) ++v;
  changed.source_param.point[v].bary.x += 1e-12, changed.source_param.point[v].bary.y -= 1e-12;
  MetameshStats sc;
  const Metamesh m = build_metamesh(s, t, changed, &sc);
  EXPECT_FALSE(sc.reused_source_index);
  EXPECT_FALSE(m.faces.empty());
}

// An overlay told to stop past a number of faces: knot1 against its remesh makes about 1.1 times
// the crossing estimate; told half the estimate it stops (MetameshTooLarge, a SolverError), told
// twice it is the overlay without a limit.
TEST(Metamesh, StopsPastTheFacesItIsGiven) {
  const Mesh s = load(test::data_mesh("knot1.off")), t = load(remeshed("knot1.off", 3000));
  const Correspondence c = correspond(s, t);
  MetameshStats free_stats;
  const Metamesh free = build_metamesh(s, t, c, &free_stats);
  EXPECT_EQ(free_stats.estimate_faces, crossing_estimate_faces(s.topology.n_faces(), t.topology.n_faces()));
  ASSERT_GT(double(free.faces.size()), 0.5 * double(free_stats.estimate_faces));
  ASSERT_LT(double(free.faces.size()), 2.0 * double(free_stats.estimate_faces));
  MetameshOptions half;
  half.max_faces = free_stats.estimate_faces / 2;
  EXPECT_THROW(build_metamesh(s, t, c, nullptr, half), MetameshTooLarge);
  MetameshOptions twice;
  twice.max_faces = 2 * free_stats.estimate_faces;
  EXPECT_EQ(build_metamesh(s, t, c, nullptr, twice).faces, free.faces);
}

// A mesh morphed into itself: every target vertex lands within rounding of its source twin.
// (sphere: needles thinner than rounding are flipped; knot1: target vertices snapped onto source ones;
// cow: the weld folds a sliver strip into a flap, which is removed)
TEST(Metamesh, MeshToItselfIsCertified) {
  for (const char* name : {"knot1.off", "sphere.off", "cow.off"}) {
    const Mesh s = load(test::data_mesh(name));
    const Built b = build(s, s);
    expect_certified(b, s, s);
  }
}

TEST(Metamesh, DiskWithBoundaryIsCertified) {
  const Mesh s = load(test::data_mesh("mannequin-devil.off")), t = load(remeshed("mannequin-devil.off"));
  const Built b = build(s, t);
  expect_certified(b, s, t);
  EXPECT_EQ(b.cert.boundary_loops, 1u);
}

TEST(Metamesh, DifferentShapesSphereToCowIsCertified) {
  const Mesh s = load(test::data_mesh("sphere966.off")), t = load(test::data_mesh("cow.off"));
  const Built b = build(s, t);
  expect_certified(b, s, t);
}

// Cactus -> camel maps a source edge within 10^-12 of a target vertex: the exact overlay then
// holds faces of crossings 2.5e-14 apart at P_s and 3e-12 at P_t, which their doubles orient the
// wrong way (three faces here), too long on the target side for the weld below rounding and thin
// on both sides, so no needle flip. Their shortest edges are welded (each below a quarter of the
// certificate's tolerance of its input faces on both sides) and the metamesh is certified.
TEST(Metamesh, FacesTheirDoublesCannotOrientAreWelded) {
  const Mesh s = load(test::data_mesh("cactus.off")), t = load(test::data_mesh("camel.off"));
  const Built b = build(s, t);
  expect_certified(b, s, t);
  EXPECT_GE(b.stats.unorientable_welded, 1u);
  EXPECT_LE(b.stats.unorientable_welded, 10u);
  EXPECT_LE(b.stats.unorientable_welded, b.stats.welded);
  EXPECT_LE(b.cert.source.max_outside, 1e-12);
  EXPECT_LE(b.cert.target.max_outside, 1e-12);
}

// The repairs judge a face's orientation at P_t against the target's own: mannequin-devil runs
// opposite to patch-01, and the weld of unorientable faces once took their correctly (negatively)
// oriented slivers for unorientable ones — where a target vertex lies 1e-9 off a source edge — and
// welded that vertex onto a crossing on the edge, which left faces of zero area at P_s: the
// certificate failed (both ways: `meshmorph morph` makes mannequin-devil -> patch-01 from this
// correspondence, turned round). Nothing there needs a weld. (That correspondence starts from the
// closest points: the disk start, since made for disks this different, gives another.)
TEST(Metamesh, ATargetOrientedTheOtherWayIsJudgedByItsOwnOrientation) {
  const Mesh s = load(test::data_mesh("patch-01.off")), t = load(test::data_mesh("mannequin-devil.off"));
  CorrespondOptions closest_points;
  closest_points.disk_start = false;
  const Built b = build(s, t, {}, closest_points);
  EXPECT_TRUE(b.correspondence.target_reversed);
  expect_certified(b, s, t);
  EXPECT_EQ(b.stats.unorientable_welded, 0u);
  EXPECT_EQ(b.stats.welded, 0u);
}

// The default job (scripts/demo: sphere.off -> cow.off with two feature pairs) stays near the size
// the crossing estimate predicts. A small change of the alignment once made its correspondence so
// distorted that the metamesh grew 8-fold (and took 80 s): this catches that. The shapes differ
// (ICP residual 11% of the diagonal), so M0 starts from the spherical charts (the closest-point
// start gave 6.5x the estimate).
TEST(Metamesh, TheDemoPairStaysNearItsEstimate) {
  const Mesh s = load(test::data_mesh("sphere.off")), t = load(test::data_mesh("cow.off"));
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/sphere-cow.features.json"), s, t);
  const Built b = build(s, t, f);
  expect_certified(b, s, t);
  EXPECT_EQ(b.correspondence.initial, "sphere");
  EXPECT_LT(b.m.faces.size(), 2 * b.stats.estimate_faces);  // 1.59 (2.4 before the Möbius fit and the target-edge walls)
}

// The direct overlay (each base face's arrangement traced and ear-clipped) against the constrained
// triangulation's, on one correspondence: both certified, the same vertices (input vertices and
// crossings), and the same pieces of the surface: for every pair (source face, target face) the
// metamesh faces labelled with it cover the same area at P_s (the triangulations of a piece
// differ; where a redone overlay or a refined cell added refinement edges, so do its crossings, and then the vertex
// count may too: checked on pairs where it does not). Every overlay of the remeshes is direct, and
// of cow against itself (its coincident vertices snapped into one each); mannequin-devil against
// itself has edges of both sides on one another (both ends snapped), and those base faces fall
// back to the triangulation inside the direct run, which is certified all the same.
TEST(Metamesh, TheDirectOverlayEqualsTheTriangulatedOne) {
  struct Pair {
    const char* source;
    bool itself, falls_back;
  };
  for (const Pair& p : {Pair{"knot1.off", false, false}, Pair{"mannequin-devil.off", false, false}, Pair{"cow.off", false, false},
                        Pair{"cow.off", true, false}, Pair{"mannequin-devil.off", true, true}}) {
    SCOPED_TRACE(std::string(p.source) + (p.itself ? " against itself" : " against its remesh"));
    const Mesh s = load(test::data_mesh(p.source)), t = p.itself ? s : load(remeshed(p.source));
    const Correspondence c = correspond(s, t);
    MetameshStats ds, ts;
    MetameshOptions reference;
    reference.direct = false;
    const Metamesh d = build_metamesh(s, t, c, &ds), r = build_metamesh(s, t, c, &ts, reference);
    EXPECT_TRUE(certify(s, t, d).holds());
    EXPECT_TRUE(certify(s, t, r).holds());
    EXPECT_EQ(ts.triangulated_overlays, c.source_param.base.faces.size() + ts.redone_faces);
    if (p.falls_back) {
      EXPECT_GT(ds.triangulated_overlays, 0u);
      EXPECT_LT(ds.triangulated_overlays, ts.triangulated_overlays / 10);
    } else {
      EXPECT_EQ(ds.triangulated_overlays, 0u);
    }
    std::printf("  %s: %zu faces direct, %zu triangulated (overlays redone %zu, %zu; %zu cells refined in place; %zu fell back)\n", p.source,
                d.faces.size(), r.faces.size(), ds.redone_faces, ts.redone_faces, ds.refined_cells, ds.triangulated_overlays);
    auto pieces = [](const Metamesh& m) {
      std::map<std::pair<std::uint32_t, std::uint32_t>, double> area;
      for (std::size_t i = 0; i < m.faces.size(); ++i) {
        const auto& f = m.faces[i];
        area[{m.source_face[i], m.target_face[i]}] +=
            norm(cross(m.source_position[f[1]] - m.source_position[f[0]], m.source_position[f[2]] - m.source_position[f[0]])) / 2;
      }
      return area;
    };
    const auto ad = pieces(d), ar = pieces(r);
    EXPECT_EQ(ad.size(), ar.size());
    double total = 0;
    for (const auto& [k, a] : ar) total += a;
    std::size_t differ = 0;
    for (const auto& [k, a] : ar) {
      const auto it = ad.find(k);
      if (it == ad.end() || std::abs(it->second - a) > 1e-12 * total) ++differ;
    }
    EXPECT_EQ(differ, 0u) << "pieces (source face, target face) whose areas differ";
    if (ds.redone_faces == ts.redone_faces && ds.refined_cells == 0) {
      EXPECT_EQ(d.source_position.size(), r.source_position.size());
    }
    // The direct overlay cuts folded cells by their refinement edges in place: on a remesh some
    // fold (the triangulated run redid 166-371 overlays), and almost none is redone whole.
    if (!p.itself) {
      EXPECT_GT(ds.refined_cells, 0u);
      EXPECT_LE(ds.redone_faces * 20, ts.redone_faces);
    }
  }
}

// The distortion of M on a flat square: the identity is an isometry; stretching x by 2 has angle
// distortion 2 everywhere and, up to the global scale, no area distortion.
TEST(MapDistortion, IdentityAndAStretch) {
  Metamesh m;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) m.source_position.push_back({double(i), double(j), 0});
  for (std::uint32_t j = 0; j < 2; ++j)
    for (std::uint32_t i = 0; i < 2; ++i) {
      const std::uint32_t a = 3 * j + i;
      m.faces.push_back({a, a + 1, a + 4});
      m.faces.push_back({a, a + 4, a + 3});
    }
  m.target_position = m.source_position;
  Distortion d = map_distortion(m);
  EXPECT_NEAR(d.angle_mean, 1, 1e-12);
  EXPECT_NEAR(d.angle_max, 1, 1e-12);
  EXPECT_NEAR(d.area_max, 0, 1e-12);
  for (Vec3& p : m.target_position) p.x *= 2;
  d = map_distortion(m);
  EXPECT_NEAR(d.angle_mean, 2, 1e-12);
  EXPECT_NEAR(d.angle_p95, 2, 1e-12);
  EXPECT_NEAR(d.area_max, 0, 1e-12);
  // One cell squeezed: its two faces shrink in area against the rest.
  m.target_position = m.source_position;
  m.target_position[4] = {0.9, 0.9, 0};
  d = map_distortion(m);
  EXPECT_GT(d.angle_max, 1.01);
  EXPECT_GT(d.area_max, 0.01);
}

// The weighted p95 (found by halving with nth_element, not by sorting a million values) is the
// value at which the weights summed in ascending order reach 95 %: checked against that sort on
// 20 000 samples of random stretches and weights, and the mean and max with it.
TEST(MapDistortion, WeightedPercentileIsTheSortedOne) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> stretch(1, 4), weight(0.01, 1);
  std::vector<DistortionSample> samples;
  std::vector<std::pair<double, double>> expected;
  double total = 0, mean = 0;
  for (int i = 0; i < 20000; ++i) {
    DistortionSample j{};
    j.weight = weight(rng);
    const double a = i % 7 == 0 ? 2.5 : stretch(rng);  // ties too
    j.j00 = a, j.j11 = 1;
    samples.push_back(j);
    expected.push_back({a, j.weight});
    total += j.weight, mean += a * j.weight;
  }
  std::sort(expected.begin(), expected.end());
  double acc = 0, p95 = expected.back().first;
  for (const auto& [x, w] : expected)
    if ((acc += w) >= 0.95 * total) {
      p95 = x;
      break;
    }
  const Distortion d = summarize_distortion(samples);
  EXPECT_NEAR(d.angle_p95, p95, 1e-12);
  EXPECT_NEAR(d.angle_max, expected.back().first, 1e-12);
  EXPECT_NEAR(d.angle_mean, mean / total, 1e-12);
}

// "Inside its input face" is a 3D distance, relative to the face's longest edge: on a sliver input
// triangle (height 1e-6 of its length, as triceratops.off has) a point of the shared edge with a fat
// neighbour, rounded in 3D, is inside both within 1e-14 (a barycentric weight or a distance to the
// sliver's ill-conditioned plane magnified such rounding past 1e-9 on triceratops -> cow); a point
// 1e-7 of the edge's length off it is outside.
TEST(Certificate, InsideIsADistanceSoSliversDoNotMagnifyRounding) {
  // A sliver (0, 1, 2) and a fat triangle (1, 0, 3) sharing the edge 0-1, turned off the axes.
  const double c = std::cos(0.3), sn = std::sin(0.3), cx = std::cos(0.2), sx = std::sin(0.2);
  auto turn = [&](Vec3 p) {
    const Vec3 q{c * p.x - sn * p.y, sn * p.x + c * p.y, p.z};
    return Vec3{q.x, cx * q.y - sx * q.z, sx * q.y + cx * q.z};
  };
  PolygonSoup soup;
  soup.positions = {turn({0, 0, 0}), turn({1, 0, 0}), turn({0.5, 1e-6, 0}), turn({0.5, -1, 0})};
  soup.triangles = {{0, 1, 2}, {1, 0, 3}};
  soup.face_line = {1, 2};
  diagnose(soup);
  const Mesh s = build_mesh(soup);
  const auto sliver = s.topology.face_vertices(Face(0));
  ASSERT_TRUE(sliver[0].idx == 2 || sliver[1].idx == 2 || sliver[2].idx == 2) << "face 0 is the sliver";
  // The metamesh: both input faces split at points along the shared edge, the same on both sides.
  for (int i = 1; i < 40; ++i) {
    const double t = i / 40.0 + 1e-3 / 3;
    Metamesh m;
    const Vec3 e = (1 - t) * s.positions[0] + t * s.positions[1];
    m.source_position = {s.positions[0], s.positions[1], s.positions[2], s.positions[3], e};
    m.source_vertex = {0, 1, 2, 3, -1};
    m.faces = {{0, 4, 2}, {4, 1, 2}, {4, 0, 3}, {1, 4, 3}};
    m.source_face = {0, 0, 1, 1};
    m.target_position = m.source_position, m.target_vertex = m.source_vertex, m.target_face = m.source_face;
    const Certificate ok = certify(s, s, m);
    EXPECT_TRUE(ok.holds()) << "t = " << t << ": " << (ok.failures.empty() ? "" : ok.failures[0]);
    EXPECT_LT(ok.source.max_outside, 1e-14);
    EXPECT_LT(ok.source.max_area_error, 1e-9);
    // 1e-7 of the edge's length into the fat triangle: outside the sliver.
    const Vec3 into = normalized(s.positions[3] - e) * 1e-7;
    Metamesh bad = m;
    bad.source_position[4] = bad.target_position[4] = e + into;
    const Certificate no = certify(s, s, bad);
    EXPECT_FALSE(no.holds()) << "t = " << t;
    EXPECT_GT(no.source.faces_outside, 0u);
    EXPECT_GT(no.source.max_outside, 1e-8);
  }
}

// The certificate is not a formality: each kind of damage to a valid metamesh is caught.
TEST(Certificate, CatchesEveryKindOfDamage) {
  const Mesh s = load(test::data_mesh("knot1.off")), t = load(remeshed("knot1.off", 3000));
  const Built b = build(s, t);
  ASSERT_TRUE(b.cert.holds());
  {  // a vertex pushed across its neighbours on the target side
    Metamesh m = b.m;
    const auto& f = m.faces[0];
    m.target_position[f[0]] = m.target_position[f[0]] + 2.0 * (m.target_position[f[1]] - m.target_position[f[0]]);
    const Certificate c = certify(s, t, m);
    EXPECT_FALSE(c.holds());
    EXPECT_GT(c.target.faces_outside + c.target.faces_not_positive, 0u);
  }
  {  // a face missing: a hole, area lost
    Metamesh m = b.m;
    m.faces.pop_back(), m.source_face.pop_back(), m.target_face.pop_back();
    const Certificate c = certify(s, t, m);
    EXPECT_FALSE(c.holds());
    EXPECT_GT(c.source.faces_bad_area, 0u);
    EXPECT_EQ(c.boundary_loops, 1u);
  }
  {  // a face attributed to the wrong source face
    Metamesh m = b.m;
    m.source_face[0] = (m.source_face[0] + 97) % static_cast<std::uint32_t>(s.topology.n_faces());
    const Certificate c = certify(s, t, m);
    EXPECT_FALSE(c.holds());
    EXPECT_GT(c.source.faces_outside, 0u);
  }
  {  // an input vertex relabelled: it is no longer at its position, and another is missing
    Metamesh m = b.m;
    std::size_t a = 0;
    while (m.source_vertex[a] < 0) ++a;
    m.source_vertex[a] = (m.source_vertex[a] + 1) % static_cast<std::int32_t>(s.positions.size());
    const Certificate c = certify(s, t, m);
    EXPECT_FALSE(c.holds());
    EXPECT_GT(c.source.vertices_moved, 0u);
    EXPECT_GT(c.source.vertices_missing, 0u);
  }
  {  // orientation reversed
    Metamesh m = b.m;
    for (auto& f : m.faces) std::swap(f[1], f[2]);
    EXPECT_FALSE(certify(s, t, m).holds());
  }
  // Topology, where the geometry stays right.
  EXPECT_TRUE(b.cert.manifold);
  EXPECT_EQ(b.cert.euler_characteristic, 0);
  EXPECT_EQ(b.cert.expected_euler_characteristic, 0);
  EXPECT_EQ(b.cert.components, 1u);
  {  // one face flipped: its edges run the same way as its neighbours'
    Metamesh m = b.m;
    std::swap(m.faces[7][1], m.faces[7][2]);
    const Certificate c = certify(s, t, m);
    EXPECT_FALSE(c.manifold);
    EXPECT_FALSE(c.holds());
  }
  {  // two copies of the metamesh joined at one vertex: closed fans, two of them there
    Metamesh m = b.m;
    const auto n = static_cast<std::uint32_t>(m.source_position.size());
    const std::uint32_t v = m.faces[0][0];
    m.source_position.insert(m.source_position.end(), b.m.source_position.begin(), b.m.source_position.end());
    m.target_position.insert(m.target_position.end(), b.m.target_position.begin(), b.m.target_position.end());
    m.source_point.insert(m.source_point.end(), b.m.source_point.begin(), b.m.source_point.end());
    m.target_point.insert(m.target_point.end(), b.m.target_point.begin(), b.m.target_point.end());
    m.source_vertex.resize(2 * n, -1), m.target_vertex.resize(2 * n, -1);
    for (std::size_t i = 0; i < b.m.faces.size(); ++i) {
      std::array<std::uint32_t, 3> f = b.m.faces[i];
      for (auto& x : f) x = x == v ? v : x + n;
      m.faces.push_back(f), m.source_face.push_back(b.m.source_face[i]), m.target_face.push_back(b.m.target_face[i]);
    }
    const Certificate c = certify(s, t, m);
    EXPECT_FALSE(c.manifold);
    EXPECT_EQ(c.components, 1u);
    EXPECT_EQ(c.boundary_loops, 0u);
    EXPECT_FALSE(c.holds());
  }
  {  // a second component (a copy of face 0 on new vertices) and a vertex in no face
    Metamesh m = b.m;
    const auto n = static_cast<std::uint32_t>(m.source_position.size());
    for (int k = 0; k < 4; ++k) {
      const std::uint32_t x = m.faces[0][k % 3];
      m.source_position.push_back(m.source_position[x]), m.target_position.push_back(m.target_position[x]);
      m.source_point.push_back(m.source_point[x]), m.target_point.push_back(m.target_point[x]);
      m.source_vertex.push_back(-1), m.target_vertex.push_back(-1);
    }
    m.faces.push_back({n, n + 1, n + 2}), m.source_face.push_back(m.source_face[0]), m.target_face.push_back(m.target_face[0]);
    const Certificate c = certify(s, t, m);
    EXPECT_EQ(c.components, 2u);
    EXPECT_EQ(c.unreferenced_vertices, 1u);
    EXPECT_EQ(c.boundary_loops, 1u);
    EXPECT_FALSE(c.holds());
  }
  {  // a feature pair that does not coincide
    FeaturePairs fp;
    fp.source.points = {0};
    fp.target.points = {1};
    const Certificate c = certify(s, t, b.m, &fp);
    EXPECT_EQ(c.feature_mismatches, 1u);
    EXPECT_FALSE(c.holds());
  }
  EXPECT_THROW(certify(s, t, Metamesh{{}, {Vec3{}}, {}, {}, {}, {}, {}, {}, {}}), InputError);
}

}  // namespace
}  // namespace meshmorph
