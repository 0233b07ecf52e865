// The correspondence stage on real pairs with a known truth: a libcgal-demo mesh against a remeshed
// copy of it (CGAL isotropic remeshing: new connectivity, the same surface), optionally moved by a
// known rigid motion. Properties: the map is a bijection (every refined target triangle positive in
// its base face, every source vertex located), the paths do not cross, features map exactly,
// boundaries map onto boundaries, and M is close to the truth.
#include <gtest/gtest.h>

#include <tuple>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <nlohmann/json.hpp>
#include <map>
#include <set>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/geometry/predicates.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/io/ply.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/mesh/edge_paths.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh.h"
#include "line_edits.h"
#include "remeshed.h"
#include "run_cli.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

namespace fs = std::filesystem;

using test::remeshed;
using test::temp_dir;

Mesh load(const fs::path& p) { return load_mesh(p).mesh; }

struct Accuracy {
  double mean = 0, p95 = 0;
};

// |M(s) - D(s)| over the source vertices, relative to the bounding box diagonal (the source's, or
// `diagonal` when given).
template <class Truth>
Accuracy accuracy(const Mesh& s, const Mesh& t, const Correspondence& c, Truth truth, double diagonal = 0) {
  const auto bb = s.bounding_box();
  const double diag = diagonal > 0 ? diagonal : norm(bb.max - bb.min);
  std::vector<double> e;
  for (std::size_t v = 0; v < s.positions.size(); ++v) e.push_back(norm(surface_position(t, c.map[v]) - truth(s.positions[v])) / diag);
  std::sort(e.begin(), e.end());
  const Accuracy a{std::accumulate(e.begin(), e.end(), 0.0) / double(e.size()), e[e.size() * 95 / 100]};
  std::printf("  |M(s) - D(s)|: mean %.3f%%, p95 %.3f%% of the diagonal\n", 100 * a.mean, 100 * a.p95);
  return a;
}

// The metamesh built on c is certified, its feature pairs coinciding.
void expect_certified(const Mesh& s, const Mesh& t, const Correspondence& c, const FeaturePairs& f) {
  const Certificate cert = certify(s, t, build_metamesh(s, t, c), &f);
  EXPECT_TRUE(cert.holds()) << (cert.failures.empty() ? "" : cert.failures.front());
}

// f and one more feature point: source vertex v paired with `target`.
FeaturePairs with_point(FeaturePairs f, std::uint32_t v, std::uint32_t target) {
  f.source.points.push_back(v);
  f.target.points.push_back(target);
  return f;
}

// Every property of a valid correspondence, checked from the result alone.
void expect_valid(const Mesh& source, const Mesh& target, const Correspondence& c) {
  const auto& te = c.target;
  EXPECT_EQ(c.stats.flipped, 0u);
  EXPECT_EQ(c.stats.unmapped, 0u);
  // Every refined triangle is positive in its base face, and the base faces are tiled: the refined
  // triangles of each region have the area of the (barycentric) base triangle, 1/2.
  std::vector<double> area(c.source_param.base.faces.size(), 0.0);
  std::size_t negative = 0;
  for (std::size_t g = 0; g < te.faces.size(); ++g) {
    const Vec2 a{te.layout[g][0].y, te.layout[g][0].z}, b{te.layout[g][1].y, te.layout[g][1].z}, d{te.layout[g][2].y, te.layout[g][2].z};
    if (orient2d(a, b, d) <= 0) ++negative;
    area[te.region[g]] += cross(b - a, d - a) / 2;
  }
  EXPECT_EQ(negative, 0u);
  for (double x : area) EXPECT_NEAR(x, 0.5, 1e-9);
  // Paths: run between the images of their base vertices and share no interior vertex.
  std::set<std::uint32_t> interior;
  std::size_t shared = 0;
  for (std::size_t e = 0; e < te.paths.size(); ++e) {
    const auto& p = te.paths[e];
    ASSERT_GE(p.size(), 2u);
    EXPECT_EQ(p.front(), te.base_image[te.base_edges[e][0]]);
    EXPECT_EQ(p.back(), te.base_image[te.base_edges[e][1]]);
    for (std::size_t i = 1; i + 1 < p.size(); ++i) shared += !interior.insert(p[i]).second;
  }
  EXPECT_EQ(shared, 0u);
  // Distinct images.
  std::set<std::uint32_t> images(te.base_image.begin(), te.base_image.end());
  EXPECT_EQ(images.size(), te.base_image.size());
  // Every target vertex has an inverse image; the map's points are valid surface points.
  ASSERT_EQ(c.inverse.size(), target.positions.size());
  ASSERT_EQ(c.map.size(), source.positions.size());
  for (const SurfacePoint& p : c.map) {
    ASSERT_LT(p.face, target.topology.n_faces());
    EXPECT_NEAR(p.bary.x + p.bary.y + p.bary.z, 1.0, 1e-9);
    EXPECT_GE(std::min({p.bary.x, p.bary.y, p.bary.z}), 0.0);
  }
}

// A mesh against its remesh, no features: checks validity and returns the error against the identity.
Accuracy against_remesh(const std::string& name) {
  const Mesh s = load(test::data_mesh(name)), t = load(remeshed(name));
  const Correspondence c = correspond(s, t);
  expect_valid(s, t, c);
  return accuracy(s, t, c, [](Vec3 x) { return x; });
}

TEST(Correspond, Genus1KnotAgainstItsRemeshMeetsTheAccuracyTargets) {
  const Accuracy a = against_remesh("knot1.off");
  EXPECT_LE(a.mean, 0.005);
  EXPECT_LE(a.p95, 0.015);
}

// A thin part (the cow's tail): the nearest target point to the source's tail is often on the far
// side of the target's; images and guides that took it wound the paths around the tail and mapped
// the rump 10-28% of the diagonal away (mean 1.65%, p95 9.0%). Facing points: 0.65% / 1.92%; with
// per-vertex untangling and path parameters from the guides, 0.42% / 1.45%: the issue's targets.
TEST(Correspond, ThinPartsMapOntoTheirOwnSideAndTheCowMeetsTheAccuracyTargets) {
  const Accuracy a = against_remesh("cow.off");
  EXPECT_LE(a.mean, 0.005);
  EXPECT_LE(a.p95, 0.015);
}

// §3.2's relaxation must not drag a correct correspondence away from the truth: a similarity is
// (nearly) its fixed point. In 3D and the paper's way along shortest paths (Steiner points and
// Dijkstra on both surfaces, moves along the target's), 30 steps: measured 0.258% / 0.743% and
// 0.262% / 0.744% (0.252% / 0.703% without relaxation; docs/correspond.md has the other pairs).
// Not a clear win, so off by default.
TEST(Correspond, RelaxationKeepsTheTruth) {
  const Mesh s = load(test::data_mesh("knot1.off")), t = load(remeshed("knot1.off"));
  const Correspondence plain = correspond(s, t);
  for (const bool shortest_paths : {false, true}) {
    SCOPED_TRACE(shortest_paths ? "along shortest paths" : "in 3D");
    CorrespondOptions o;
    o.relax_iterations = 30;
    o.relax_along_shortest_paths = shortest_paths;
    const Correspondence c = correspond(s, t, {}, {}, o);
    expect_valid(s, t, c);
    EXPECT_GT(c.stats.relax_iterations, 0);
    const Accuracy a = accuracy(s, t, c, [](Vec3 x) { return x; });
    EXPECT_LE(a.mean, 0.005);
    EXPECT_LE(a.p95, 0.015);
    // It moved the images: the map differs from the unrelaxed one.
    std::size_t moved = 0;
    for (std::uint32_t b : c.source_param.base.vertex) moved += norm(surface_position(t, c.map[b]) - surface_position(t, plain.map[b])) > 1e-9;
    EXPECT_GT(moved, c.source_param.base.vertex.size() / 2);
  }
}

// Measured 0.44% / 1.46% (0.50% / 1.51% with one blend per region instead of per-vertex untangling).
TEST(Correspond, Genus3ElephantAgainstItsRemeshMeetsTheAccuracyTargets) {
  const Accuracy a = against_remesh("elephant.off");
  EXPECT_LE(a.mean, 0.005);
  EXPECT_LE(a.p95, 0.015);
}

// The interior layout per vertex (only the vertices around a fold laid out by Tutte) against one
// blend per region: every region follows its goals, and the map is closer to the truth.
TEST(Correspond, UntanglingPerVertexBeatsOneBlendPerRegion) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(remeshed("cow.off"));
  CorrespondOptions per_region;
  per_region.untangle = false;
  const Correspondence a = correspond(s, t, {}, {}, per_region), b = correspond(s, t);
  expect_valid(s, t, a);
  expect_valid(s, t, b);
  EXPECT_EQ(b.stats.guided_regions, b.source_param.base.faces.size());
  EXPECT_GT(b.stats.guided_regions, a.stats.guided_regions);
  const auto identity = [](Vec3 x) { return x; };
  EXPECT_LT(accuracy(s, t, b, identity).mean, 0.95 * accuracy(s, t, a, identity).mean);
}

TEST(Correspond, RealPairElephantAndRefinedElephant) {
  const Mesh s = load(test::data_mesh("elephant.off")), t = load(test::data_mesh("refined_elephant.off"));
  const Correspondence c = correspond(s, t);
  expect_valid(s, t, c);
  const Accuracy a = accuracy(s, t, c, [](Vec3 x) { return x; });
  EXPECT_LE(a.mean, 0.01);
}

// A sphere onto a cow: ICP leaves 10% of the diagonal, the closest-point guess folds and the
// traced paths spiral. The spherical charts of both base domains give a valid map whose paths need
// far less refinement.
TEST(Correspond, DissimilarGenus0ShapesStartFromTheSphericalCharts) {
  const Mesh s = load(test::data_mesh("sphere966.off")), t = load(test::data_mesh("cow.off"));
  const Correspondence c = correspond(s, t);
  expect_valid(s, t, c);
  EXPECT_EQ(c.stats.initial, "sphere");
  CorrespondOptions closest;
  closest.sphere_when_residual = 1e9;
  const Correspondence d = correspond(s, t, {}, {}, closest);
  expect_valid(s, t, d);
  EXPECT_EQ(d.stats.initial, "closest point");
  std::printf("  refined target: %zu faces from the spherical start, %zu from the closest point\n", c.stats.refined_faces, d.stats.refined_faces);
  EXPECT_LT(c.stats.refined_faces, d.stats.refined_faces);
}

// A map too distorted to trace within the refinement budget stops with a SolverError that says so
// (cow -> bull with these five features refined the target past 4M vertices and 2 GB before the
// budget), here forced by a tiny budget on a pair that works.
TEST(Correspond, ARefinementPastTheBudgetStopsWithAClearError) {
  const Mesh s = load(test::data_mesh("sphere966.off")), t = load(test::data_mesh("cow.off"));
  CorrespondOptions o;
  o.max_refined_vertices = t.positions.size() + 10;
  try {
    correspond(s, t, {}, {}, o);
    FAIL() << "no error";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("too distorted"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("add feature points"), std::string::npos) << e.what();
  }
}

// Cow -> bull, the mission's example, with six feature pairs (examples/cow-bull.features.json:
// nose, tail tip, four hooves): the spherical start's paths wind past the refinement budget (594k
// vertices after 100 of 540 base edges); the second placement from the aligned closest points,
// relaxed, traces within it and gives a bijection with every feature on its target.
// A boundary loop of many base vertices (blade: 2 620 base vertices, two loops of 120 edges)
// placed on a far shorter target loop (ChineseDragon's two holes of 3 edges) puts two base
// vertices on one point: the base edge between them has no length, its guide none, and the path
// search's costs were NaN, which never left its queue (the run grew to 24 GB). A clear error now.
// (With the loops joined by a line the pair is mapped: ShapesWithBoundaryLoopsJoinedLoopToLoop.)
TEST(Correspond, BaseVerticesOnOnePointStopWithAClearError) {
  const Mesh s = load(test::data_mesh("blade.off")), t = load(test::data_mesh("ChineseDragon-10kv.off"));
  try {
    (void)correspond(s, t);
    ADD_FAILURE() << "no error";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("map to one point of the target"), std::string::npos) << e.what();
  }
}

TEST(Correspond, CowToBullWithSixFeaturesTracesOnTheSecondPlacement) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(test::data_mesh("bull.off"));
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/cow-bull.features.json"), s, t);
  ASSERT_EQ(f.source.points.size(), 6u);
  const Correspondence c = correspond(s, t, f);
  expect_valid(s, t, c);
  EXPECT_NE(c.stats.retried.find("spherical start"), std::string::npos) << c.stats.retried;
  EXPECT_EQ(c.stats.initial, "closest point");
  EXPECT_GT(c.stats.relax_iterations, 0u);
  for (std::size_t i = 0; i < f.source.points.size(); ++i) {
    const SurfacePoint m = c.map[f.source.points[i]];
    EXPECT_NEAR(norm(surface_position(t, m) - t.positions[f.target.points[i]]), 0.0, 1e-12) << f.source.point_names[i];
  }
}

// Different body plans: a biped dinosaur against four-legged animals fails both ways without
// features (the refinement budget); six pairs — snout, tail tip, hands to front hooves, feet to
// back hooves (examples/cow-dino.features.json, examples/dino-camel.features.json) — make a
// bijection with every feature exact, both ways round (the morphs are certified: docs/morph.md).
TEST(Correspond, ABipedAndQuadrupedsWithSixFeatures) {
  for (const auto& [a, b, file] : {std::tuple{"cow.off", "dino.off", "cow-dino"}, std::tuple{"dino.off", "camel.off", "dino-camel"}}) {
    SCOPED_TRACE(file);
    const Mesh s = load(test::data_mesh(a)), t = load(test::data_mesh(b));
    const FeaturePairs f =
        feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/" + file + ".features.json"), s, t);
    ASSERT_EQ(f.source.points.size(), 6u);
    const EitherWay c = correspond_either_way(s, t, f);
    expect_valid(c.reversed ? t : s, c.reversed ? s : t, c.correspondence);
    for (std::size_t i = 0; i < f.source.points.size(); ++i) {
      const std::uint32_t from = c.reversed ? f.target.points[i] : f.source.points[i], to = c.reversed ? f.source.points[i] : f.target.points[i];
      const Mesh& onto = c.reversed ? s : t;
      EXPECT_NEAR(norm(surface_position(onto, c.correspondence.map[from]) - onto.positions[to]), 0.0, 1e-12) << f.source.point_names[i];
    }
  }
}

// Genus 1, different forms: a pipe (a thick tube) against a pinion (a gear with a bore) fails both
// ways without features (a base edge cannot be traced, or the budget); six pairs on the top rims,
// outside and in the bore at 0, 120 and 240 degrees about the axis (examples/pipe-pinion.features.json,
// picked from each mesh's principal axes), make a bijection with every feature exact, both ways
// round, and a certified metamesh (`meshmorph morph pipe.off pinion.off --features ... --rigid`).
TEST(Correspond, Genus1ShapesOfDifferentFormWithSixFeatures) {
  for (const auto& [a, b, file] : {std::tuple{"pipe.off", "pinion.off", "pipe-pinion"}, std::tuple{"pinion.off", "pipe.off", "pinion-pipe"}}) {
    SCOPED_TRACE(file);
    const Mesh s = load(test::data_mesh(a)), t = load(test::data_mesh(b));
    EXPECT_THROW(correspond_either_way(s, t, {}), SolverError);
    const FeaturePairs f =
        feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/" + file + ".features.json"), s, t);
    ASSERT_EQ(f.source.points.size(), 6u);
    const EitherWay c = correspond_either_way(s, t, f);
    const Mesh& from_mesh = c.reversed ? t : s;
    const Mesh& onto = c.reversed ? s : t;
    expect_valid(from_mesh, onto, c.correspondence);
    for (std::size_t i = 0; i < f.source.points.size(); ++i) {
      const std::uint32_t from = c.reversed ? f.target.points[i] : f.source.points[i], to = c.reversed ? f.source.points[i] : f.target.points[i];
      EXPECT_NEAR(norm(surface_position(onto, c.correspondence.map[from]) - onto.positions[to]), 0.0, 1e-12) << f.source.point_names[i];
    }
    FeaturePairs g = f;  // (in the direction the map was made)
    if (c.reversed) std::swap(g.source, g.target);
    expect_certified(from_mesh, onto, c.correspondence, g);
  }
}

// The editor's cancel reaches into the long stages: poll() runs per traced base edge and per
// embedded region, so a stop requested in the middle of the trace or the embedding takes effect
// there (in CI, armadillo -> cow spent seconds in the trace, past a cancel, before its budget error).
TEST(Correspond, PollStopsTheSolveWithinTheTraceAndTheEmbedding) {
  const Mesh s = load(test::data_mesh("sphere966.off")), t = load(test::data_mesh("cow.off"));
  struct Stop {};
  for (const std::string_view where : {"trace", "embed"}) {
    std::string stage;
    std::size_t polls_in_stage = 0;
    CorrespondOptions o;
    o.on_stage = [&](std::string_view st) { stage = st; };
    o.poll = [&] {
      if (stage != where) return;
      if (++polls_in_stage == 3) throw Stop{};
    };
    EXPECT_THROW(correspond(s, t, {}, {}, o), Stop) << where;
    EXPECT_EQ(stage, where) << "stopped in the stage it was asked in";
    EXPECT_EQ(polls_in_stage, 3u);
  }
}

// How many source boundary vertices do not land on a target boundary edge (a zero weight opposite
// it) or vertex.
std::size_t off_the_boundary(const Mesh& s, const Mesh& t, const Correspondence& c) {
  std::size_t off = 0, total = 0;
  for (Vertex v : s.topology.vertices()) {
    if (!s.topology.is_boundary(v)) continue;
    ++total;
    const SurfacePoint p = c.map[v.idx];
    const auto fv = t.topology.face_vertices(Face(p.face));
    bool on = false;
    for (int i = 0; i < 3; ++i) {
      const Vertex a = fv[(i + 1) % 3], b = fv[(i + 2) % 3];
      if (p.bary[i] < 1e-9 && t.topology.is_boundary(a) && t.topology.is_boundary(b)) on = true;
    }
    for (int i = 0; i < 3; ++i) on = on || (p.bary[i] > 1 - 1e-9 && t.topology.is_boundary(fv[i]));
    off += !on;
  }
  EXPECT_GT(total, 0u);
  return off;
}

TEST(Correspond, DiskBoundaryMapsOntoTheBoundary) {
  const Mesh s = load(test::data_mesh("mannequin-devil.off")), t = load(remeshed("mannequin-devil.off"));
  const Correspondence c = correspond(s, t);
  expect_valid(s, t, c);
  EXPECT_GT(c.stats.forced_paths, 0u);
  EXPECT_EQ(off_the_boundary(s, t, c), 0u);
  const Accuracy a = accuracy(s, t, c, [](Vec3 x) { return x; });
  EXPECT_LE(a.mean, 0.005);  // measured 0.41% (p95 1.82%)
  EXPECT_LE(a.p95, 0.02);
  // Along the boundary the remesh keeps the curve, so the boundary vertices map close to
  // themselves: the boundary paths take their parameters from Π_s, not from arc length (2.15%
  // mean error before, 0.23% now).
  const auto bb = s.bounding_box();
  double sum = 0;
  std::size_t n = 0;
  for (Vertex v : s.topology.vertices())
    if (s.topology.is_boundary(v)) sum += norm(surface_position(t, c.map[v.idx]) - s.positions[v.idx]) / bb.diagonal(), ++n;
  EXPECT_LE(sum / double(n), 0.005);
}

// Without features mannequin-devil's p95 misses the target (1.82%: the thin, twisted goatee and an
// eye). Two landmarks there — the goatee's tip and an eye, the places where the featureless
// map errs most, each paired with the remesh vertex nearest to it — meet both targets.
TEST(Correspond, DiskWithTwoLandmarksMeetsTheAccuracyTargets) {
  const Mesh s = load(test::data_mesh("mannequin-devil.off")), t = load(remeshed("mannequin-devil.off"));
  FeaturePairs f;
  for (std::uint32_t v : {3938u /* goatee tip */, 7030u /* an eye */}) {
    f.source.points.push_back(v);
    f.target.points.push_back(nearest_vertex(t, s.positions[v]));
  }
  const Correspondence c = correspond(s, t, f);
  expect_valid(s, t, c);
  const Accuracy a = accuracy(s, t, c, [](Vec3 x) { return x; });
  EXPECT_LE(a.mean, 0.005);  // measured 0.343%
  EXPECT_LE(a.p95, 0.015);   // measured 1.367%
}

// The moved cow's truth: rotated 40 degrees about z, scaled 1.5 and moved.
Vec3 cow_motion(Vec3 x) {
  const double c = std::cos(0.7), sn = std::sin(0.7);
  return 1.5 * Vec3{c * x.x - sn * x.y, sn * x.x + c * x.y, x.z} + Vec3{2, -1, 0.5};
}

// A 5k-face remesh of the cow, moved by cow_motion.
Mesh moved_cow_remesh() {
  PolygonSoup soup = read_soup(remeshed("cow.off", 5000));
  for (Vec3& p : soup.positions) p = cow_motion(p);
  diagnose(soup);
  return build_mesh(soup);
}

TEST(Correspond, FeaturePointsMapExactlyAndProcrustesUndoesARigidMotion) {
  // The target: a remesh of the cow, rotated 40 degrees about z, scaled 1.5 and moved.
  const auto motion = cow_motion;
  const Mesh t = moved_cow_remesh();
  const Mesh s = load(test::data_mesh("cow.off"));
  // Four feature pairs: source vertices and the target vertices nearest their moved positions.
  FeaturePairs f;
  for (std::uint32_t v : {10u, 700u, 1500u, 2500u}) {
    f.source.points.push_back(v);
    f.target.points.push_back(nearest_vertex(t, motion(s.positions[v])));
  }
  const Correspondence m = correspond(s, t, f);
  expect_valid(s, t, m);
  EXPECT_EQ(m.stats.alignment, "procrustes+icp");
  // The feature targets are the nearest remesh vertices, not exact: Procrustes' scale from them is
  // a start; ICP fits the scale to the whole surface.
  EXPECT_NEAR(m.alignment.scale, 1.5, 0.01);  // measured 1.4956 (Procrustes alone: 1.4863)
  // Relative to the source's diagonal (the target's is 1.5 times it): measured 0.81% (1.01% with
  // Procrustes' scale kept; 2.8% before facing closest points, untangling and guide parameters);
  // the tail's paths still detour.
  EXPECT_LE(accuracy(s, t, m, motion).mean, 0.01);
  for (std::size_t i = 0; i < f.source.points.size(); ++i)
    EXPECT_LT(norm(surface_position(t, m.map[f.source.points[i]]) - t.positions[f.target.points[i]]), 1e-12);
}

// Without features, a remesh of the cow turned half round about the vertical and moved: the vertex
// averages' principal axes land the ICP 1.9 % of the diagonal off (the two vertex densities
// differ) and the paths would pass the budget; the surfaces' area-weighted axes make the shapes
// lie on one another (0.19 %), and the map is a bijection near the truth (mean 0.75 %, p95 2.1 %
// of the diagonal without a single feature; the accuracy targets are for up to eight).
TEST(Correspond, ATurnedRemeshAlignsByTheSurfacesAxes) {
  auto turn = [](Vec3 p) { return Vec3{-p.x + 0.3, p.y + 0.1, -p.z}; };
  PolygonSoup soup = read_soup(remeshed("cow.off"));
  for (Vec3& p : soup.positions) p = turn(p);
  diagnose(soup);
  const Mesh t = build_mesh(soup), s = load(test::data_mesh("cow.off"));
  const Correspondence c = correspond(s, t);
  expect_valid(s, t, c);
  EXPECT_EQ(c.stats.alignment, "area pca+icp");
  EXPECT_LE(accuracy(s, t, c, turn).mean, 0.01);
  expect_certified(s, t, c, {});
}

// A source 15 times smaller than the target (a cylinder, diagonal 3.7, against mannequin-devil,
// 58): ICP from the meshes as given leaves it at its own size lying on the target, with a smaller
// residual (0.40) than from the principal axes (1.36 at scale 11.3) — compared per unit of the
// aligned source's size the axes win (0.12 against 0.40), and the map through them makes a
// metamesh of 1.5 times the estimate, certified (as given: 9 times, and its certificate failed).
TEST(Correspond, ASourceMuchSmallerThanTheTargetIsAlignedAtTheTargetsSize) {
  const Mesh s = load(test::data_mesh("cylinder.off")), t = load(test::data_mesh("mannequin-devil.off"));
  const Correspondence c = correspond(s, t);
  expect_valid(s, t, c);
  EXPECT_EQ(c.stats.alignment, "pca+icp");
  EXPECT_GT(c.alignment.scale, 5.0);
  MetameshStats st;
  const Metamesh m = build_metamesh(s, t, c, &st);
  EXPECT_LT(m.faces.size(), 3 * st.estimate_faces);
  const Certificate cert = certify(s, t, m);
  EXPECT_TRUE(cert.holds()) << (cert.failures.empty() ? "" : cert.failures.front());
}

// The moved cow with landmarks where a user would put them — the nose, the four hooves and the tail
// tip, each paired with the remesh vertex nearest its moved position — meets both accuracy targets
// (relative to the target's diagonal), which four arbitrary vertices do not (0.54 %, 1.93 %).
TEST(Correspond, MovedCowWithSixLandmarksMeetsTheAccuracyTargets) {
  const auto motion = cow_motion;
  const Mesh t = moved_cow_remesh();
  const Mesh s = load(test::data_mesh("cow.off"));
  // cow.off: the nose (largest x), the lowest vertex of each leg, the tail's lowest vertex.
  const std::uint32_t nose = 1156, hooves[] = {2125, 771, 2255, 901}, tail = 850;
  EXPECT_EQ(nearest_vertex(s, {0.5, 0.16, -0.01}), nose);
  for (std::uint32_t h : hooves) EXPECT_LT(s.positions[h].y, -0.3);
  EXPECT_LT(s.positions[tail].x, -0.4);
  FeaturePairs f;
  for (std::uint32_t v : {nose, hooves[0], hooves[1], hooves[2], hooves[3], tail}) {
    f.source.points.push_back(v);
    f.target.points.push_back(nearest_vertex(t, motion(s.positions[v])));
  }
  const Correspondence m = correspond(s, t, f);
  expect_valid(s, t, m);
  const auto bb = t.bounding_box();
  const Accuracy a = accuracy(s, t, m, motion, norm(bb.max - bb.min));
  EXPECT_LE(a.mean, 0.005);  // measured 0.44 %
  EXPECT_LE(a.p95, 0.015);   // measured 1.44 %
}

// Every source vertex of each feature line maps onto its target polyline, in order along it, the
// ends exactly (a closed line's end is its start).
void expect_on_target_lines(const Mesh& t, const Correspondence& c, const FeaturePairs& f) {
  const double diag = t.bounding_box().diagonal();
  for (std::size_t l = 0; l < f.source.lines.size(); ++l) {
    SCOPED_TRACE(f.source.lines[l].name);
    std::vector<Vec3> line;
    for (std::uint32_t w : f.target.lines[l].vertices) line.push_back(t.positions[w]);
    double last = -1;
    const auto& sl = f.source.lines[l].vertices;
    for (std::size_t i = 0; i < sl.size(); ++i) {
      const std::uint32_t v = sl[i];
      if (i + 1 == sl.size() && sl.size() > 1 && v == sl.front()) break;  // (a closed line's end: its start, checked below)
      const Vec3 x = surface_position(t, c.map[v]);
      double best = 1e300, at = 0;
      for (std::size_t k = 0; k + 1 < line.size(); ++k) {
        const Vec3 d = line[k + 1] - line[k];
        const double u = std::clamp(dot(x - line[k], d) / dot(d, d), 0.0, 1.0);
        if (const double e = norm(line[k] + u * d - x); e < best) best = e, at = double(k) + u;
      }
      EXPECT_LT(best / diag, 1e-9) << "vertex " << v << " is off its target line";
      EXPECT_GE(at, last) << "vertex " << v << " is out of order along its target line";
      last = at;
    }
    EXPECT_LT(norm(surface_position(t, c.map[f.source.lines[l].vertices.front()]) - line.front()) / diag, 1e-12);
    EXPECT_LT(norm(surface_position(t, c.map[f.source.lines[l].vertices.back()]) - line.back()) / diag, 1e-12);
  }
}

// Joined feature points (join_feature_points) on one side: a path of lines from point to point
// through every point, each line a path of mesh edges, no vertex on two lines but the ends they
// share, no point inside a line.
void expect_joined(const Mesh& m, const Features& f) {
  ASSERT_EQ(f.lines.size() + 1, f.points.size());
  std::vector<int> on(m.positions.size(), 0);
  std::vector<Vertex> ring;
  for (std::size_t i = 0; i < f.lines.size(); ++i) {
    const auto& l = f.lines[i].vertices;
    ASSERT_GE(l.size(), 2u);
    if (i > 0) {
      EXPECT_EQ(l.front(), f.lines[i - 1].vertices.back());
    }
    EXPECT_NE(std::find(f.points.begin(), f.points.end(), l.front()), f.points.end());
    EXPECT_NE(std::find(f.points.begin(), f.points.end(), l.back()), f.points.end());
    for (std::size_t k = 0; k + 1 < l.size(); ++k) {
      m.topology.ring(Vertex(l[k]), ring);
      EXPECT_NE(std::find(ring.begin(), ring.end(), Vertex(l[k + 1])), ring.end()) << "not an edge";
    }
    for (std::size_t k = 1; k + 1 < l.size(); ++k) {
      EXPECT_EQ(std::find(f.points.begin(), f.points.end(), l[k]), f.points.end()) << "a point inside a line";
      EXPECT_EQ(on[l[k]]++, 0) << "a vertex on two lines";
    }
  }
}

// The disk start (docs/correspond.md): cow -> dino, their six feature points (nose, tail tip, the
// four hooves or hands and feet) joined by five lines. Without the disk these features wind the
// traced paths past the refinement budget (from the spherical start and from the closest points);
// cut open along the lines into one disk, the map is a bijection, every feature exact, every target
// line a chain of it, the target refined to under 20 times its faces, and certified.
TEST(Correspond, DissimilarShapesWithJoinedPointsStartFromOneDisk) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(test::data_mesh("dino.off"));
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/cow-dino.features.json"), s, t);
  const std::optional<FeaturePairs> joined = join_feature_points(s, t, f);
  ASSERT_TRUE(joined.has_value());
  expect_joined(s, joined->source);
  expect_joined(t, joined->target);
  EXPECT_FALSE(join_feature_points(s, t, *joined).has_value());  // (lines already)
  CorrespondOptions no_disk;
  no_disk.disk_start = false;
  EXPECT_THROW(correspond(s, t, *joined, {}, no_disk), SolverError);
  // (Points alone past a budget: the error says to join them.)
  CorrespondOptions small;
  small.max_refined_vertices = 20000;
  try {
    correspond(s, t, f, {}, small);
    ADD_FAILURE() << "no budget error";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("join the feature points by feature lines"), std::string::npos) << e.what();
  }
  const Correspondence c = correspond(s, t, *joined);
  EXPECT_EQ(c.stats.initial, "disk");
  EXPECT_EQ(c.stats.retried, "");
  expect_valid(s, t, c);
  for (std::size_t i = 0; i < f.source.points.size(); ++i)
    EXPECT_NEAR(norm(surface_position(t, c.map[f.source.points[i]]) - t.positions[f.target.points[i]]), 0.0, 1e-12) << f.source.point_names[i];
  expect_on_target_lines(t, c, *joined);
  EXPECT_LT(c.stats.refined_faces, 20 * t.topology.n_faces());
  expect_certified(s, t, c, *joined);
  // The other way round: the dinosaur's lines are finer than the cow's, so a chain's base vertex
  // near a line's end once took the end vertex that the next line's chain starts at (its base
  // vertices "cannot be placed consistently"); every chain's end is its line's end.
  const FeaturePairs back = turned_round(*joined);
  const Correspondence r = correspond(t, s, back);
  EXPECT_EQ(r.stats.initial, "disk");
  expect_valid(t, s, r);
  expect_on_target_lines(s, r, back);
}

// From the disk start every base edge's path is the straight segment of the disk between its
// ends, inserted into the refined target crossing by crossing, where that segment keeps the base
// domain's cyclic orders (cow -> dino's joined lines: all but the chains' and a few; traced by A*
// before, the paths between 15 images crowded into one triangle of the dino's head wound round
// each other, and that triangle held 253k of the metamesh's 481k faces). Checked from the result:
// the share of exact paths, the refined target's size, and a metamesh certified, small and
// spread over the target's faces.
TEST(Correspond, TheDiskStartsPathsAreItsSegmentsExactly) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(test::data_mesh("dino.off"));
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/cow-dino.features.json"), s, t);
  const std::optional<FeaturePairs> joined = join_feature_points(s, t, f);
  ASSERT_TRUE(joined.has_value());
  const Correspondence c = correspond(s, t, *joined);
  ASSERT_EQ(c.stats.initial, "disk");
  expect_valid(s, t, c);
  const std::size_t free_paths = c.stats.paths - c.stats.forced_paths;
  EXPECT_GE(c.stats.exact_paths, free_paths * 9 / 10) << c.stats.exact_paths << " of " << free_paths;
  EXPECT_LT(c.stats.refined_faces, 8 * t.topology.n_faces());
  const Metamesh m = build_metamesh(s, t, c);
  const Certificate cert = certify(s, t, m, &*joined);
  EXPECT_TRUE(cert.holds()) << (cert.failures.empty() ? "" : cert.failures.front());
  std::vector<std::size_t> per_target(t.topology.n_faces(), 0);
  for (std::uint32_t g : m.target_face) ++per_target[g];
  EXPECT_LT(*std::max_element(per_target.begin(), per_target.end()), m.faces.size() / 5);  // (9.8k of 95.7k; 253k of 481k before)
  EXPECT_LT(m.faces.size(), 150'000u);
}

// Whether edge paths `lines` leave the surface in one piece (its faces joined across the edges
// off them and off the boundary).
bool leaves_one_piece(const Mesh& m, const std::vector<std::vector<std::uint32_t>>& lines) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> cut;
  for (const auto& loop : lines)
    for (std::size_t i = 0; i + 1 < loop.size(); ++i) cut.insert(std::minmax(loop[i], loop[i + 1]));
  std::vector<char> seen(m.topology.n_faces(), 0);
  std::vector<Face> stack{Face(0)};
  seen[0] = 1;
  std::size_t reached = 1;
  while (!stack.empty()) {
    const Face f = stack.back();
    stack.pop_back();
    Halfedge h = m.topology.halfedge(f);
    for (int c = 0; c < 3; ++c, h = m.topology.next(h)) {
      const Face g = m.topology.face(HalfedgeMesh::opposite(h));
      if (g.valid() && !seen[g.idx] && !cut.count(std::minmax(m.topology.from_vertex(h).idx, m.topology.to_vertex(h).idx))) seen[g.idx] = 1, ++reached, stack.push_back(g);
    }
  }
  return reached == m.topology.n_faces();
}

// The ring neighbours of p that the lines leave it by, in p's counter-clockwise ring order (from
// the first line's end there), as (line, 0 for its first step or 1 for its last).
std::vector<std::pair<std::size_t, int>> cyclic_order(const Mesh& m, std::uint32_t p, const Features& f) {
  std::vector<Vertex> ring;
  m.topology.ring(Vertex(p), ring);
  std::vector<std::pair<std::size_t, std::pair<std::size_t, int>>> at;  // (ring index, (line, end))
  for (std::size_t i = 0; i < f.lines.size(); ++i) {
    const auto& l = f.lines[i].vertices;
    for (int end : {0, 1}) {
      if ((end == 0 ? l.front() : l.back()) != p) continue;
      const std::uint32_t w = end == 0 ? l[1] : l[l.size() - 2];
      at.push_back({std::size_t(std::find(ring.begin(), ring.end(), Vertex(w)) - ring.begin()), {i, end}});
    }
  }
  std::sort(at.begin(), at.end());
  std::vector<std::pair<std::size_t, int>> out;
  for (const auto& a : at) out.push_back(a.second);
  std::rotate(out.begin(), std::min_element(out.begin(), out.end()), out.end());
  return out;
}

// The highest vertex.
// The map of s -> t with joined lines (either way round): from the disk start, a bijection, every
// feature point exact, the lines on their target lines, certified.
void expect_joined_map_from_one_disk(const Mesh& s, const Mesh& t, const FeaturePairs& joined) {
  const EitherWay c = correspond_either_way(s, t, joined);
  EXPECT_EQ(c.correspondence.stats.initial, "disk");
  const Mesh& from_mesh = c.reversed ? t : s;
  const Mesh& onto = c.reversed ? s : t;
  FeaturePairs g = joined;  // (in the direction the map was made)
  if (c.reversed) std::swap(g.source, g.target);
  expect_valid(from_mesh, onto, c.correspondence);
  for (std::size_t i = 0; i < g.source.points.size(); ++i)
    EXPECT_NEAR(norm(surface_position(onto, c.correspondence.map[g.source.points[i]]) - onto.positions[g.target.points[i]]), 0.0, 1e-12);
  expect_on_target_lines(onto, c.correspondence, g);
  expect_certified(from_mesh, onto, c.correspondence, g);
}

std::uint32_t top_vertex(const Mesh& m) {
  return static_cast<std::uint32_t>(std::max_element(m.positions.begin(), m.positions.end(), [](Vec3 a, Vec3 b) { return a.z < b.z; }) - m.positions.begin());
}

// Tori of different form (docs/correspond.md, "Joined feature points"): a knotted tube (knot1)
// and a toy elk on wheels, and a CAD rotor of long slivers whose highest vertex has four
// neighbours, each with one feature point, its highest vertex. Without lines the point alone does
// not map them; joined, two closed lines through the point on each side, simple, of mesh edges,
// each leaving the surface in one piece, apart but at the point, where they cross (the same
// cyclic order on both sides), and from the disk they cut both into the map is a bijection, the
// point exact, the loops chains of it, certified. (Before, a closed feature line's last chain
// path ran to its start and back: an internal error.)
TEST(Correspond, ToriOfDifferentFormJoinedByTwoLoopsStartFromOneDisk) {
  for (const auto& [a, b] : {std::pair{"knot1.off", "elk.off"}, std::pair{"rotor.off", "knot1.off"}}) {
    SCOPED_TRACE(std::string(a) + " -> " + b);
    const Mesh s = load(test::data_mesh(a)), t = load(test::data_mesh(b));
    FeaturePairs f;
    f.source.points = {top_vertex(s)};
    f.target.points = {top_vertex(t)};
    if (std::string(a) == "knot1.off") {
      EXPECT_THROW(correspond_either_way(s, t, f), SolverError);
    }
    const std::optional<FeaturePairs> joined = join_feature_points(s, t, f);
    ASSERT_TRUE(joined.has_value());
    for (const auto& [m, side] : {std::pair<const Mesh*, const Features*>{&s, &joined->source}, {&t, &joined->target}}) {
      ASSERT_EQ(side->lines.size(), 2u);
      const std::uint32_t p = side->points[0];
      std::set<std::uint32_t> inside;
      std::vector<Vertex> ring;
      for (const FeatureLine& line : side->lines) {
        const auto& l = line.vertices;
        ASSERT_GE(l.size(), 4u);
        EXPECT_EQ(l.front(), p);
        EXPECT_EQ(l.back(), p);
        for (std::size_t k = 0; k + 1 < l.size(); ++k) {
          m->topology.ring(Vertex(l[k]), ring);
          EXPECT_NE(std::find(ring.begin(), ring.end(), Vertex(l[k + 1])), ring.end()) << "not an edge";
        }
        for (std::size_t k = 1; k + 1 < l.size(); ++k) EXPECT_TRUE(inside.insert(l[k]).second) << "a vertex twice";
        EXPECT_TRUE(leaves_one_piece(*m, {l})) << line.name;
      }
    }
    // Crossing at the point (the loops' ends alternate round it), in the same order on both sides.
    const auto order = cyclic_order(s, joined->source.points[0], joined->source);
    ASSERT_EQ(order.size(), 4u);
    EXPECT_EQ(order[0].first, 0u);
    EXPECT_EQ(order[1].first, 1u);
    EXPECT_EQ(order[2].first, 0u);
    EXPECT_EQ(order[3].first, 1u);
    EXPECT_EQ(cyclic_order(t, joined->target.points[0], joined->target), order);
    expect_joined_map_from_one_disk(s, t, *joined);
  }
}

// Genus 2 and 3 (docs/correspond.md, "Joined feature points"): femur -> eight and elephant ->
// helmet, one feature point each, its highest vertex. Joined handle by handle: per handle two
// closed loops through its point (the first handle's the feature point, each next a new feature
// point on both sides), each next handle's point linked to the one before: 3g - 1 lines, g points,
// of mesh edges, apart but at their ends, together a graph with E - V = 2g - 1 that leaves the
// surface in one piece (so one disk), meeting at each point in the same cyclic order on both
// sides; given a point per handle, the handles go through those; from the disk the lines cut both
// into the map is a bijection, every point exact, certified.
TEST(Correspond, ShapesOfGenus2And3JoinedHandleByHandle) {
  for (const auto& [a, b, genus] : {std::tuple{"femur.off", "eight.off", 2u}, std::tuple{"elephant.off", "helmet.off", 3u}}) {
    SCOPED_TRACE(std::string(a) + " -> " + b);
    const Mesh s = load(test::data_mesh(a)), t = load(test::data_mesh(b));
    FeaturePairs f;
    f.source.points = {top_vertex(s)};
    f.target.points = {top_vertex(t)};
    const std::optional<FeaturePairs> joined = join_feature_points(s, t, f);
    ASSERT_TRUE(joined.has_value());
    for (const auto& [m, side] : {std::pair<const Mesh*, const Features*>{&s, &joined->source}, {&t, &joined->target}}) {
      ASSERT_EQ(side->lines.size(), 3 * genus - 1);
      ASSERT_EQ(side->points.size(), genus);
      std::vector<std::vector<std::uint32_t>> all;
      std::set<std::uint32_t> inside, nodes;
      std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
      std::vector<Vertex> ring;
      for (const FeatureLine& line : side->lines) {
        const auto& l = line.vertices;
        EXPECT_NE(std::find(side->points.begin(), side->points.end(), l.front()), side->points.end()) << line.name;
        EXPECT_NE(std::find(side->points.begin(), side->points.end(), l.back()), side->points.end()) << line.name;
        for (std::size_t k = 0; k + 1 < l.size(); ++k) {
          m->topology.ring(Vertex(l[k]), ring);
          EXPECT_NE(std::find(ring.begin(), ring.end(), Vertex(l[k + 1])), ring.end()) << "not an edge";
          EXPECT_TRUE(edges.insert(std::minmax(l[k], l[k + 1])).second) << "an edge twice";
        }
        for (std::uint32_t v : l) nodes.insert(v);
        for (std::size_t k = 1; k + 1 < l.size(); ++k) EXPECT_TRUE(inside.insert(l[k]).second) << "a vertex twice";
        all.push_back(l);
      }
      EXPECT_EQ(std::int64_t(edges.size()) - std::int64_t(nodes.size()), std::int64_t(2 * genus) - 1);
      EXPECT_TRUE(leaves_one_piece(*m, all));
    }
    for (std::size_t i = 0; i < genus; ++i)
      EXPECT_EQ(cyclic_order(s, joined->source.points[i], joined->source), cyclic_order(t, joined->target.points[i], joined->target)) << "point " << i;
    // A point per handle given: the handles go through them, no point is added.
    FeaturePairs per_handle;
    per_handle.source.points = joined->source.points;
    per_handle.target.points = joined->target.points;
    const std::optional<FeaturePairs> again = join_feature_points(s, t, per_handle);
    ASSERT_TRUE(again.has_value());
    EXPECT_EQ(again->source.points, per_handle.source.points);
    EXPECT_EQ(again->target.points, per_handle.target.points);
    ASSERT_EQ(again->source.lines.size(), 3 * genus - 1);
    for (std::size_t h = 1; h < genus; ++h) {
      EXPECT_EQ(again->source.lines[3 * h - 1].vertices.front(), per_handle.source.points[h]);
      EXPECT_EQ(again->target.lines[3 * h - 1].vertices.front(), per_handle.target.points[h]);
    }
    expect_joined_map_from_one_disk(s, t, *joined);
  }
}

// Genus 0 with boundary loops (docs/correspond.md, "Joined feature points"): the lion with two
// one-triangle holes -> the open tube of blade, and holes -> pig (seven loops each), no features.
// Joined loop to loop: b - 1 lines of mesh edges, each from one loop to another (inside off the
// boundary, no vertex twice), pairing the loops alike on both sides (a bijection), its ends new
// feature points on the loops; the lines and the loops leave one piece. From the disk they cut
// both into, the map is a bijection, each end exact, certified; without them the lion -> blade's
// paths cannot be laid. A feature point pair on two loops pairs those loops.
TEST(Correspond, ShapesWithBoundaryLoopsJoinedLoopToLoop) {
  for (const auto& [a, b] : {std::pair{"ChineseDragon-10kv.off", "blade.off"}, std::pair{"holes.off", "pig.off"}}) {
    SCOPED_TRACE(std::string(a) + " -> " + b);
    const Mesh s = load(test::data_mesh(a)), t = load(test::data_mesh(b));
    const auto ls = boundary_loops(s), lt = boundary_loops(t);
    ASSERT_EQ(ls.size(), lt.size());
    const std::size_t nl = ls.size();
    const std::optional<FeaturePairs> joined = join_feature_points(s, t, {});
    ASSERT_TRUE(joined.has_value());
    ASSERT_EQ(joined->source.lines.size(), nl - 1);
    ASSERT_EQ(joined->source.points.size(), 2 * (nl - 1));
    auto loop_of = [](const std::vector<std::vector<std::uint32_t>>& loops, std::uint32_t v) {
      for (std::size_t i = 0; i < loops.size(); ++i)
        if (std::find(loops[i].begin(), loops[i].end(), v) != loops[i].end()) return i;
      return loops.size();
    };
    std::map<std::size_t, std::size_t> pairing;
    for (std::size_t i = 0; i < joined->source.points.size(); ++i) {
      const std::size_t x = loop_of(ls, joined->source.points[i]), y = loop_of(lt, joined->target.points[i]);
      ASSERT_LT(x, nl);
      ASSERT_LT(y, nl);
      if (pairing.count(x)) {
        EXPECT_EQ(pairing[x], y) << "a loop paired twice";
      }
      pairing[x] = y;
    }
    std::set<std::size_t> images;
    for (const auto& [x, y] : pairing) images.insert(y);
    EXPECT_EQ(pairing.size(), nl);
    EXPECT_EQ(images.size(), nl);
    for (const auto& [m, side, loops] : {std::tuple{&s, &joined->source, &ls}, std::tuple{&t, &joined->target, &lt}}) {
      std::set<std::uint32_t> seen;
      std::vector<std::vector<std::uint32_t>> all;
      std::vector<Vertex> ring;
      for (const FeatureLine& line : side->lines) {
        const auto& l = line.vertices;
        ASSERT_GE(l.size(), 2u);
        EXPECT_NE(loop_of(*loops, l.front()), loop_of(*loops, l.back())) << line.name;
        EXPECT_LT(loop_of(*loops, l.front()), nl);
        EXPECT_LT(loop_of(*loops, l.back()), nl);
        for (std::size_t k = 0; k + 1 < l.size(); ++k) {
          m->topology.ring(Vertex(l[k]), ring);
          EXPECT_NE(std::find(ring.begin(), ring.end(), Vertex(l[k + 1])), ring.end()) << "not an edge";
        }
        for (std::size_t k = 1; k + 1 < l.size(); ++k) EXPECT_FALSE(m->topology.is_boundary(Vertex(l[k])));
        for (std::uint32_t v : l) EXPECT_TRUE(seen.insert(v).second) << "a vertex twice";
        all.push_back(l);
      }
      EXPECT_TRUE(leaves_one_piece(*m, all));
    }
    expect_joined_map_from_one_disk(s, t, *joined);
    if (nl == 2) {
      EXPECT_THROW(correspond(s, t), SolverError);
    }
  }
  // A pair of points on loops pairs them: holes' first loop with pig's last.
  const Mesh s = load(test::data_mesh("holes.off")), t = load(test::data_mesh("pig.off"));
  FeaturePairs f;
  f.source.points = {boundary_loops(s)[0][0]};
  f.target.points = {boundary_loops(t).back()[0]};
  const std::optional<FeaturePairs> joined = join_feature_points(s, t, f);
  ASSERT_TRUE(joined.has_value());
  EXPECT_EQ(joined->source.points[0], f.source.points[0]);
  for (std::size_t i = 1; i < joined->source.points.size(); ++i) {
    const auto& l0 = boundary_loops(s)[0];
    const bool on_first = std::find(l0.begin(), l0.end(), joined->source.points[i]) != l0.end();
    const auto& lt = boundary_loops(t).back();
    EXPECT_EQ(on_first, std::find(lt.begin(), lt.end(), joined->target.points[i]) != lt.end()) << "point " << i;
  }
  // Contradicting pairs (one source loop with two target loops) are refused by the correspondence.
  FeaturePairs bad;
  bad.source.points = {boundary_loops(s)[0][0], boundary_loops(s)[0][3]};
  bad.target.points = {boundary_loops(t)[0][0], boundary_loops(t)[1][0]};
  EXPECT_THROW(correspond(s, t, bad), InputError);
  EXPECT_FALSE(join_feature_points(s, t, bad).has_value());
}

// Disks of different shapes without features (docs/correspond.md, "With boundary loops"): the
// boundary alone cuts each into one disk, so the start lays both out in the unit disk by their
// boundaries (the tours starting at the loop chain's first base vertex and its image); the map
// is a bijection, certified, and stays near the crossing estimate — from the closest points
// patch-21 -> nefertiti came out at 95 times it and cylinder_locally_refined -> nefertiti at 8.5.
TEST(Correspond, DisksOfDifferentShapesStartFromTheirBoundaries) {
  for (const char* a : {"patch-21.off", "cylinder_locally_refined.off"}) {
    SCOPED_TRACE(a);
    const Mesh s0 = load(test::data_mesh(a)), t0 = load(test::data_mesh("nefertiti.off"));
    const EitherWay e = correspond_either_way(s0, t0, {});  // (cylinder_locally_refined's is made from nefertiti)
    const Mesh& s = e.reversed ? t0 : s0;
    const Mesh& t = e.reversed ? s0 : t0;
    const Correspondence& c = e.correspondence;
    EXPECT_EQ(c.stats.initial, "disk");
    expect_valid(s, t, c);
    MetameshStats stats;
    const Metamesh m = build_metamesh(s, t, c, &stats);
    EXPECT_TRUE(certify(s, t, m).holds());
    EXPECT_LT(double(m.faces.size()), 4.0 * double(stats.estimate_faces));
  }
}

// Feature lines (cow against its remesh): two lines along mesh edges on the source, each paired
// with the path of remesh edges through the remesh vertices nearest to its vertices. Every source vertex of a line
// maps onto its target polyline, in order along it, the ends exactly; the map is valid, close to
// the truth, and the metamesh is certified.
TEST(Correspond, FeatureLinesMapOntoTheirTargetLines) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(remeshed("cow.off"));
  const double diag = t.bounding_box().diagonal();
  FeaturePairs f;
  for (const auto& [a, b] : {std::pair<std::uint32_t, std::uint32_t>{700, 1300}, {2500, 2900}}) {
    f.source.lines.push_back({shortest_edge_path(s, a, b), "line " + std::to_string(a)});
    // The target line follows the source line's own curve: through the remesh vertices nearest
    // to its vertices, joined by edge paths.
    std::vector<std::uint32_t> target{nearest_vertex(t, s.positions[a])};
    for (std::uint32_t v : f.source.lines.back().vertices) {
      const std::uint32_t w = nearest_vertex(t, s.positions[v]);
      if (w == target.back() || std::find(target.begin(), target.end(), w) != target.end()) continue;
      const auto step = shortest_edge_path(t, target.back(), w);
      target.insert(target.end(), step.begin() + 1, step.end());
    }
    ASSERT_EQ(std::set<std::uint32_t>(target.begin(), target.end()).size(), target.size()) << "the target line is not simple";
    f.target.lines.push_back({target, "line " + std::to_string(a)});
    ASSERT_GE(f.source.lines.back().vertices.size(), 6u);
  }
  const Correspondence c = correspond(s, t, f);
  expect_valid(s, t, c);
  EXPECT_GT(c.stats.forced_paths, 0u);
  expect_on_target_lines(t, c, f);
  // Close to the truth: the line vertices near their own places (the target line is a zigzag of
  // remesh edges along the same curve), the whole map about as close as without lines
  // (0.65 % mean, 1.9 % p95 on this pair, docs/correspond.md).
  double worst_on_lines = 0;
  for (const auto& line : f.source.lines)
    for (std::uint32_t v : line.vertices) worst_on_lines = std::max(worst_on_lines, norm(surface_position(t, c.map[v]) - s.positions[v]) / diag);
  std::printf("  line vertices: at most %.3f%% of the diagonal off their truth\n", 100 * worst_on_lines);
  EXPECT_LT(worst_on_lines, 0.02);  // measured 1.26 %: arc length along two zigzags (an edge is 1.7 %)
  const Accuracy a = accuracy(s, t, c, [](Vec3 x) { return x; });
  EXPECT_LE(a.mean, 0.0075);
  EXPECT_LE(a.p95, 0.025);
  expect_certified(s, t, c, f);
}

// Pins from the features file: the source vertex becomes a base vertex and lands exactly on its
// target — a vertex, or the closest surface point to a position (not snapped to a vertex). A pin
// on a feature point, on a boundary, pinned twice or out of range is refused naming the pin.
TEST(Correspond, PinsFromTheFeaturesFileLandExactly) {
  const Mesh s = load(test::data_mesh("sphere.off")), t = load(test::data_mesh("cow.off"));
  // The pins move their vertices a little from where the map puts them (the sphere's +x end is
  // the cow's nose): 40 to cow vertex 1570, 80 to the midpoint of an edge at cow vertex 1707.
  const Vec3 off_vertex = 0.5 * (t.positions[1707] + t.positions[t.topology.to_vertex(t.topology.halfedge(Vertex(1707))).idx]);
  const std::string text = R"({"points": [{"source": 117, "target": 1156, "name": "nose"}, {"source": 138, "target": 2334}],
    "pins": [{"source": 40, "target": 1570, "name": "back"},
             {"source": 80, "target_xyz": [)" + std::to_string(off_vertex.x) + "," + std::to_string(off_vertex.y) + "," +
                           std::to_string(off_vertex.z) + "], \"name\": \"flank\"}]}";
  const FeaturePairs f = feature_pairs(parse_feature_file(text, "pins.json"), s, t);
  ASSERT_EQ(f.pins.size(), 2u);
  const Correspondence c = correspond(s, t, f);
  expect_valid(s, t, c);
  const auto bb = t.bounding_box();
  const double diag = norm(bb.max - bb.min);
  EXPECT_GE(c.source_param.base_vertex_of[40], 0);  // sphere.off: file ids are Mesh ids
  EXPECT_LT(norm(surface_position(t, c.map[40]) - t.positions[1570]) / diag, 1e-9);
  // The position is on a target edge's midpoint (rounded by the text): M lands on the surface there.
  EXPECT_LT(norm(surface_position(t, c.map[80]) - off_vertex) / diag, 1e-6);
  for (std::uint32_t w = 0; w < t.positions.size(); ++w) EXPECT_GT(norm(surface_position(t, c.map[80]) - t.positions[w]) / diag, 1e-4);
  // Bad pins.
  auto refused = [&](const std::string& pins, const std::string& why) {
    SCOPED_TRACE(pins);
    try {
      feature_pairs(parse_feature_file(R"({"points": [{"source": 117, "target": 1156, "name": "nose"}], "pins": )" + pins + "}", "pins.json"), s, t);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  refused(R"([{"source": 117, "target": 3, "name": "p"}])", "pin 'p': source vertex 117 is a feature point");
  refused(R"([{"source": 5, "target": 3}, {"source": 5, "target": 9}])", "pin 1: source vertex pinned twice");
  refused(R"([{"source": 5000, "target": 3}])", "pin 0: vertex 5000 out of range");
  refused(R"([{"source": 5, "target": 99999}])", "pin 0: vertex 99999 out of range");
  refused(R"([{"source": 5}])", "pin 0: no \"target\"");
  refused(R"({"source": 5})", "\"pins\" must be an array");
}

// Contradictory pairs are refused before any heavy work, naming them: a point pair with one side on
// a boundary and the other not; lines that meet at a vertex in a cyclic order the target does not
// have (the same order, or all junctions reversed for a target of opposite orientation, is fine).
TEST(Correspond, ContradictoryFeaturePairsAreRefused) {
  const Mesh disk = load(test::data_mesh("mannequin-devil.off"));
  std::uint32_t on_boundary = 0, inside = 0;
  for (Vertex v : disk.topology.vertices()) (disk.topology.is_boundary(v) ? on_boundary : inside) = v.idx;
  auto file_id = [](const Mesh& m, std::uint32_t v) { return std::to_string(m.input_vertex.empty() ? v : m.input_vertex[v]); };
  try {
    feature_pairs(parse_feature_file(R"({"points": [{"source": )" + file_id(disk, on_boundary) + R"(, "target": )" + file_id(disk, inside) +
                                         R"(, "name": "hem"}]})",
                                     "f.json"),
                  disk, disk);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("feature point 'hem': the source vertex is on a boundary and the target vertex is not"), std::string::npos)
        << e.what();
  }
  // Four lines out of one vertex of the sphere, and the target with two of them swapped.
  const Mesh s = load(test::data_mesh("sphere.off"));
  std::vector<Vertex> ring;
  std::uint32_t v = 0;
  for (; v < s.positions.size(); ++v) {
    s.topology.ring(Vertex(v), ring);
    if (ring.size() >= 4) break;
  }
  auto lines = [&](std::array<int, 4> order) {
    std::string out;
    for (int k = 0; k < 4; ++k)
      out += std::string(k ? ", " : "") + "{\"source\": [" + std::to_string(v) + ", " + std::to_string(ring[k].idx) + "], \"target\": [" +
             std::to_string(v) + ", " + std::to_string(ring[order[k]].idx) + "], \"name\": \"l" + std::to_string(k) + "\"}";
    return R"({"lines": [)" + out + "]}";
  };
  EXPECT_EQ(feature_pairs(parse_feature_file(lines({0, 1, 2, 3}), "f.json"), s, s).source.lines.size(), 4u);
  EXPECT_EQ(feature_pairs(parse_feature_file(lines({3, 2, 1, 0}), "f.json"), s, s).source.lines.size(), 4u);  // all reversed
  try {
    feature_pairs(parse_feature_file(lines({0, 2, 1, 3}), "f.json"), s, s);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("meet at source vertex " + std::to_string(v) + " in a cyclic order the target does not have"), std::string::npos)
        << e.what();
  }
}

// The editor's re-solve: a pin with the MAPS and alignment of an earlier run gives exactly the map
// a run from scratch with that pin gives, and the pinned base vertex lands on the pin.
TEST(Correspond, ReusingMapsAndAlignmentGivesTheSameMapAsFromScratch) {
  const Mesh s = load(test::data_mesh("sphere.off")), t = load(test::data_mesh("cow.off"));
  FeaturePairs f;
  f.source.points = {117, 138};
  f.target.points = {1156, 2334};
  const Correspondence first = correspond(s, t, f);
  EXPECT_FALSE(first.stats.reused);
  // Pin a base vertex that is not a feature half way from its image to the centre of that face.
  std::uint32_t b = 0;
  while (first.source_param.base.vertex[b] == 117 || first.source_param.base.vertex[b] == 138) ++b;
  const SurfacePoint image = first.map[first.source_param.base.vertex[b]];
  Pin pin;
  pin.base_vertex = b;
  pin.target = {image.face, 0.5 * image.bary + Vec3{1.0 / 6, 1.0 / 6, 1.0 / 6}};
  CorrespondOptions again;
  again.reuse = &first;
  const Correspondence reused = correspond(s, t, f, {pin}, again);
  const Correspondence scratch = correspond(s, t, f, {pin});
  EXPECT_TRUE(reused.stats.reused);
  expect_valid(s, t, reused);
  ASSERT_EQ(reused.map.size(), scratch.map.size());
  for (std::size_t v = 0; v < reused.map.size(); ++v) {
    ASSERT_EQ(reused.map[v].face, scratch.map[v].face) << v;
    ASSERT_EQ(reused.map[v].bary, scratch.map[v].bary) << v;
  }
  EXPECT_LT(norm(surface_position(t, reused.map[first.source_param.base.vertex[b]]) - surface_position(t, pin.target)), 1e-12);
}

// The base faces around base vertex b (its star).
std::vector<char> star_of(const Correspondence& c, std::uint32_t b) {
  const auto& faces = c.source_param.base.faces;
  std::vector<char> star(faces.size(), 0);
  for (std::size_t f = 0; f < faces.size(); ++f) star[f] = faces[f][0] == b || faces[f][1] == b || faces[f][2] == b;
  return star;
}

// Marks the star of base vertex b in `marks` (one flag per base face of c).
void add_star(const Correspondence& c, std::uint32_t b, std::vector<char>& marks) {
  const auto star = star_of(c, b);
  for (std::size_t g = 0; g < marks.size(); ++g) marks[g] |= star[g];
}

// The stars of the base vertices on a source line: the base faces its chain's re-solve touches.
std::vector<char> chain_stars(const Correspondence& c, const std::vector<std::uint32_t>& line) {
  std::vector<char> stars(c.source_param.base.faces.size(), 0);
  for (std::uint32_t v : line)
    if (const std::int32_t b = c.source_param.base_vertex_of[v]; b >= 0) add_star(c, static_cast<std::uint32_t>(b), stars);
  return stars;
}

// A pin half way from base vertex b's image to the centre of the target face the image lies in.
// sphere.off -> cow.off's two feature points (the demo's nose and tail tip).
FeaturePairs nose_and_tail() {
  FeaturePairs f;
  f.source.points = {117, 138};
  f.target.points = {1156, 2334};
  return f;
}

// Whether a local re-solve can move base vertex b's image onto target vertex w: w inside b's
// star, or on a path of it (b's own or one between its neighbours, which is traced again), but on
// no other path.
bool in_reach_of_star(const Correspondence& c, std::uint32_t b, std::uint32_t w) {
  const auto star = star_of(c, b);
  const auto& te = c.target;
  for (std::size_t e = 0; e < te.paths.size(); ++e) {
    const auto& path = te.paths[e];
    if (path.size() < 3 || std::find(path.begin() + 1, path.end() - 1, w) == path.end() - 1) continue;
    const auto [x, y] = te.base_edges[e];
    bool of_star = false;  // an edge of a face of the star
    for (std::size_t f = 0; f < star.size(); ++f) {
      const auto& g = c.source_param.base.faces[f];
      auto has = [&](std::uint32_t v) { return g[0] == v || g[1] == v || g[2] == v; };
      of_star = of_star || (star[f] && has(x) && has(y));
    }
    return of_star;
  }
  if (std::find(te.base_image.begin(), te.base_image.end(), w) != te.base_image.end()) return false;
  for (std::size_t g = 0; g < te.faces.size(); ++g)
    if (te.faces[g][0] == w || te.faces[g][1] == w || te.faces[g][2] == w) return star[te.region[g]] != 0;
  return false;
}

// Whether target vertex w lies inside region f of the map, on no path.
bool inside_region(const Correspondence& c, std::uint32_t f, std::uint32_t w) {
  const auto& te = c.target;
  for (const auto& path : te.paths)
    if (std::find(path.begin(), path.end(), w) != path.end()) return false;
  for (std::size_t g = 0; g < te.faces.size(); ++g)
    if (te.faces[g][0] == w || te.faces[g][1] == w || te.faces[g][2] == w) return te.region[g] == f;
  return false;
}

// Source vertices outside the base faces marked in `faces` (of `before`'s domain), and how many of
// them `after` maps exactly where `before` did.
struct Kept {
  std::size_t kept = 0, outside = 0;
};
Kept kept_outside(const Correspondence& before, const Correspondence& after, const std::vector<char>& faces) {
  Kept k;
  for (std::size_t v = 0; v < before.map.size(); ++v) {
    if (faces[before.source_param.point[v].face]) continue;
    ++k.outside;
    k.kept += after.map[v].face == before.map[v].face && after.map[v].bary == before.map[v].bary;
  }
  return k;
}

Pin pin_near_image(const Correspondence& c, std::uint32_t b) {
  const SurfacePoint image = c.map[c.source_param.base.vertex[b]];
  return {b, {image.face, 0.5 * image.bary + Vec3{1.0 / 6, 1.0 / 6, 1.0 / 6}}};
}

// The editor's incremental re-solve: a pin moved within the star of its base vertex changes the
// map in that star only, the result is as valid as a full solve (a bijection whose metamesh is
// certified), edits chain, unchanged pins give the same map, and a pin out of its star or removed
// is solved from the start (the same map as from scratch).
TEST(Correspond, IncrementalPinResolvesOnlyItsStar) {
  const Mesh s = load(test::data_mesh("sphere.off")), t = load(test::data_mesh("cow.off"));
  const FeaturePairs f = nose_and_tail();
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  ASSERT_TRUE(first.state);
  EXPECT_EQ(first.stats.resolve, "full");
  auto is_feature = [&](std::uint32_t b) { return first.source_param.base.vertex[b] == 117 || first.source_param.base.vertex[b] == 138; };
  std::uint32_t b = 0;
  while (is_feature(b)) ++b;
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  const Pin p1 = pin_near_image(first, b);
  const Correspondence one = correspond(s, t, f, {p1}, inc);
  EXPECT_EQ(one.stats.resolve, "local");
  const auto star = star_of(first, b);
  EXPECT_GE(one.stats.resolved_regions, std::size_t(std::count(star.begin(), star.end(), 1)));
  EXPECT_LT(one.stats.resolved_regions, first.source_param.base.faces.size() / 4);
  expect_valid(s, t, one);
  EXPECT_LT(norm(surface_position(t, one.map[one.source_param.base.vertex[b]]) - surface_position(t, p1.target)), 1e-12);
  // Outside the re-embedded regions the map is the earlier one, exactly.
  std::size_t kept = 0, changed = 0;
  for (std::size_t v = 0; v < s.positions.size(); ++v) {
    const bool same = one.map[v].face == first.map[v].face && one.map[v].bary == first.map[v].bary;
    if (!star[first.source_param.point[v].face]) kept += same;
    else changed += !same;
  }
  EXPECT_GT(changed, 0u);
  std::size_t outside = 0;
  for (std::size_t v = 0; v < s.positions.size(); ++v) outside += !star[first.source_param.point[v].face];
  EXPECT_GE(kept, outside * 9 / 10);  // (regions beside the star are embedded again only where a path needed room)
  {
    MetameshStats ms;
    const Metamesh m = build_metamesh(s, t, one, &ms);
    const Certificate cert = certify(s, t, m, &f);
    EXPECT_TRUE(cert.holds()) << (cert.failures.empty() ? "" : cert.failures.front());
  }
  // A second pin on a neighbour of b, from that result: local again, and the first pin holds.
  const std::uint32_t b2 = [&] {
    for (const auto& face : first.source_param.base.faces)
      for (int k = 0; k < 3; ++k)
        if (face[k] == b && !is_feature(face[(k + 1) % 3])) return face[(k + 1) % 3];
    return b;
  }();
  ASSERT_NE(b2, b);
  inc.reuse = &one;
  const Pin p2 = pin_near_image(one, b2);
  const Correspondence two = correspond(s, t, f, {p1, p2}, inc);
  EXPECT_EQ(two.stats.resolve, "local");
  expect_valid(s, t, two);
  EXPECT_LT(norm(surface_position(t, two.map[two.source_param.base.vertex[b]]) - surface_position(t, p1.target)), 1e-12);
  EXPECT_LT(norm(surface_position(t, two.map[two.source_param.base.vertex[b2]]) - surface_position(t, p2.target)), 1e-12);
  // The same pins again: the same map.
  inc.reuse = &two;
  const Correspondence same = correspond(s, t, f, {p1, p2}, inc);
  EXPECT_EQ(same.stats.resolve, "unchanged");
  for (std::size_t v = 0; v < s.positions.size(); ++v) ASSERT_TRUE(same.map[v].face == two.map[v].face && same.map[v].bary == two.map[v].bary) << v;
  // A pin removed: local too. This map's images come from the spherical charts, so the released
  // vertex goes to the mean direction of its neighbours' images there; the other pin holds.
  EXPECT_EQ(first.stats.initial, "sphere");
  const Correspondence removed = correspond(s, t, f, {p2}, inc);
  EXPECT_EQ(removed.stats.resolve, "local");
  expect_valid(s, t, removed);
  EXPECT_LT(norm(surface_position(t, removed.map[removed.source_param.base.vertex[b2]]) - surface_position(t, p2.target)), 1e-12);
  EXPECT_GT(norm(surface_position(t, removed.map[removed.source_param.base.vertex[b]]) - surface_position(t, p1.target)), 1e-6);
  // Without incremental, from the start: as from scratch.
  CorrespondOptions reuse_only = keep;
  reuse_only.reuse = &two;
  const Correspondence again = correspond(s, t, f, {p2}, reuse_only);
  EXPECT_EQ(again.stats.resolve, "full");
  const Correspondence scratch = correspond(s, t, f, {p2});
  for (std::size_t v = 0; v < s.positions.size(); ++v)
    ASSERT_TRUE(again.map[v].face == scratch.map[v].face && again.map[v].bary == scratch.map[v].bary) << v;
  // A pin far outside b's star (at the image of a base vertex that is no neighbour): from the start.
  std::uint32_t far = 0;
  const auto& fb = first.source_param.base;
  auto neighbour = [&](std::uint32_t x) {
    for (std::size_t g = 0; g < fb.faces.size(); ++g)
      if (star[g] && (fb.faces[g][0] == x || fb.faces[g][1] == x || fb.faces[g][2] == x)) return true;
    return false;
  };
  while (neighbour(far)) ++far;
  inc.reuse = &first;
  const Correspondence moved_far = correspond(s, t, f, {Pin{b, pin_near_image(first, far).target}}, inc);
  EXPECT_EQ(moved_far.stats.resolve, "full");
  expect_valid(s, t, moved_far);
}

// The editor removing a feature point or a pin (cow against its remesh, closest-point images): the
// kept MAPS still has the vertex as a base vertex, so the re-solve is local — the vertex goes back
// to the closest-point guess, its star is traced and embedded again, the rest of the map is kept,
// valid and certified. Adding the feature back is local too (its vertex is a base vertex), exact;
// so is adding one at a vertex that is no base vertex (its base face split in three) and moving a
// feature's source vertex, and adding two at once. One whose target is out of its star's reach:
// solved in full on the kept MAPS with the split.
TEST(Correspond, FeatureEditsAndPinRemovalResolveLocally) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(remeshed("cow.off"));
  const double diag = t.bounding_box().diagonal();
  auto nearest = [&](Vec3 x) { return nearest_vertex(t, x); };
  // Two features: 700 paired with its own place; 2500 with a remesh vertex 2% of the diagonal off.
  FeaturePairs f;
  f.source.points = {700, 2500};
  std::uint32_t off = nearest(s.positions[2500]);
  for (std::uint32_t w = 0; w < t.positions.size(); ++w)
    if (std::abs(norm(t.positions[w] - s.positions[2500]) - 0.02 * diag) < std::abs(norm(t.positions[off] - s.positions[2500]) - 0.02 * diag)) off = w;
  f.target.points = {nearest(s.positions[700]), off};
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  ASSERT_EQ(first.stats.initial, "closest point");
  const std::uint32_t b = static_cast<std::uint32_t>(first.source_param.base_vertex_of[2500]);
  EXPECT_GT(norm(surface_position(t, first.map[2500]) - s.positions[2500]) / diag, 0.015);
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  FeaturePairs fewer = f;
  fewer.source.points.pop_back();
  fewer.target.points.pop_back();
  const Correspondence less = correspond(s, t, fewer, {}, inc);
  EXPECT_EQ(less.stats.resolve, "local");
  EXPECT_EQ(less.stats.seconds_maps, 0.0);
  EXPECT_EQ(less.source_param.base.faces, first.source_param.base.faces);  // the kept MAPS
  expect_valid(s, t, less);
  // Released: back near its own place (the closest-point guess on the same surface).
  EXPECT_LT(norm(surface_position(t, less.map[2500]) - s.positions[2500]) / diag, 0.005);
  EXPECT_LT(norm(surface_position(t, less.map[700]) - t.positions[f.target.points[0]]) / diag, 1e-12);
  const Kept kept = kept_outside(first, less, star_of(first, b));
  EXPECT_GE(kept.kept, kept.outside * 9 / 10);
  expect_certified(s, t, less, fewer);
  // Added back, from that result: local when its target is in reach of the star's re-solve
  // (inside the star, or on a path of it), exact at its target again either way.
  CorrespondOptions again = inc;
  again.reuse = &less;
  const Correspondence back = correspond(s, t, f, {}, again);
  EXPECT_EQ(back.stats.resolve, in_reach_of_star(less, b, off) ? "local" : "full");
  expect_valid(s, t, back);
  EXPECT_LT(norm(surface_position(t, back.map[2500]) - t.positions[off]) / diag, 1e-12);
  // A feature added at a vertex that is no base vertex: it joins the kept MAPS, splitting the base
  // face that holds it in three; local, exact, valid, certified, the map outside that face kept.
  // (One whose split keeps every chart valid, with its target inside its face's region.)
  auto splits = [&](std::uint32_t v) {  // (as the re-solve inserts a point)
    Parameterization p = first.source_param;
    return make_base_chain(s, p, {v}, f.source);
  };
  auto in_its_region = [&](std::uint32_t v) { return inside_region(first, first.source_param.point[v].face, nearest(s.positions[v])); };
  // The first interior vertex from `from` on that is no base vertex and passes `ok`, or #V.
  auto next_new = [&](std::uint32_t from, auto ok) {
    std::uint32_t v = from;
    while (v < s.positions.size() && (first.source_param.base_vertex_of[v] >= 0 || s.topology.is_boundary(Vertex(v)) || !ok(v))) ++v;
    return v;
  };
  const std::uint32_t fresh = next_new(0, [&](std::uint32_t v) { return in_its_region(v) && splits(v); });
  ASSERT_LT(fresh, s.positions.size());
  const FeaturePairs more = with_point(f, fresh, nearest(s.positions[fresh]));
  const Correspondence grown = correspond(s, t, more, {}, inc);
  EXPECT_EQ(grown.stats.resolve, "local");
  EXPECT_EQ(grown.stats.seconds_maps, 0.0);
  ASSERT_EQ(grown.source_param.base.vertex.size(), first.source_param.base.vertex.size() + 1);
  EXPECT_EQ(grown.source_param.base.faces.size(), first.source_param.base.faces.size() + 2);
  EXPECT_EQ(grown.source_param.base_vertex_of[fresh], std::int32_t(first.source_param.base.vertex.size()));
  EXPECT_EQ(count_inverted_triangles(s, grown.source_param), 0u);
  expect_valid(s, t, grown);
  EXPECT_LT(norm(surface_position(t, grown.map[fresh]) - t.positions[more.target.points[2]]) / diag, 1e-12);
  EXPECT_LT(norm(surface_position(t, grown.map[2500]) - t.positions[off]) / diag, 1e-12);
  {
    std::vector<char> split(first.source_param.base.faces.size(), 0);
    split[first.source_param.point[fresh].face] = 1;
    const Kept same = kept_outside(first, grown, split);
    EXPECT_GE(same.kept, same.outside * 9 / 10);
    expect_certified(s, t, grown, more);
  }
  // Added where the target vertex lies on a path bounding the split face (between two of its
  // corners): that path is traced again around the new image; local, exact, valid, certified.
  {
    auto on_boundary_path = [&](std::uint32_t v) {
      const auto& bf = first.source_param.base.faces[first.source_param.point[v].face];
      const std::uint32_t w = nearest(s.positions[v]);
      for (std::size_t e = 0; e < first.target.paths.size(); ++e) {
        const auto [x, y] = first.target.base_edges[e];
        auto corner = [&](std::uint32_t c) { return bf[0] == c || bf[1] == c || bf[2] == c; };
        const auto& path = first.target.paths[e];
        if (corner(x) && corner(y) && path.size() > 2 && std::find(path.begin() + 1, path.end() - 1, w) != path.end() - 1) return true;
      }
      return false;
    };
    const std::uint32_t u = next_new(0, [&](std::uint32_t v) { return on_boundary_path(v) && splits(v); });
    ASSERT_LT(u, s.positions.size());
    const FeaturePairs with = with_point(f, u, nearest(s.positions[u]));
    const Correspondence rerouted = correspond(s, t, with, {}, inc);
    EXPECT_EQ(rerouted.stats.resolve, "local");
    expect_valid(s, t, rerouted);
    EXPECT_LT(norm(surface_position(t, rerouted.map[u]) - t.positions[with.target.points[2]]) / diag, 1e-12);
    expect_certified(s, t, rerouted, with);
  }
  // A feature point's source moved (2500 to another vertex that is no base vertex): its old vertex
  // is released and the new one inserted, in one local re-solve.
  const std::uint32_t moved_to = next_new(fresh + 1, [&](std::uint32_t v) { return in_its_region(v) && splits(v); });
  ASSERT_LT(moved_to, s.positions.size());
  FeaturePairs source_moved = f;
  source_moved.source.points[1] = moved_to;
  source_moved.target.points[1] = nearest(s.positions[moved_to]);
  const Correspondence shifted = correspond(s, t, source_moved, {}, inc);
  EXPECT_EQ(shifted.stats.resolve, "local");
  expect_valid(s, t, shifted);
  EXPECT_LT(norm(surface_position(t, shifted.map[moved_to]) - t.positions[source_moved.target.points[1]]) / diag, 1e-12);
  EXPECT_LT(norm(surface_position(t, shifted.map[2500]) - s.positions[2500]) / diag, 0.005);  // released
  // Two at once: both inserted into the kept MAPS, one after the other; local, both exact, valid,
  // certified.
  const std::uint32_t fresh2 = next_new(fresh + 1, [&](std::uint32_t v) { return in_its_region(v) && splits(v); });
  ASSERT_LT(fresh2, s.positions.size());
  const FeaturePairs two_more = with_point(more, fresh2, nearest(s.positions[fresh2]));
  const Correspondence both = correspond(s, t, two_more, {}, inc);
  EXPECT_EQ(both.stats.resolve, "local");
  EXPECT_EQ(both.stats.seconds_maps, 0.0);
  EXPECT_EQ(both.source_param.base.vertex.size(), first.source_param.base.vertex.size() + 2);
  EXPECT_EQ(count_inverted_triangles(s, both.source_param), 0u);
  expect_valid(s, t, both);
  for (std::size_t i = 2; i < 4; ++i)
    EXPECT_LT(norm(surface_position(t, both.map[two_more.source.points[i]]) - t.positions[two_more.target.points[i]]) / diag, 1e-12);
  expect_certified(s, t, both, two_more);
  // Targets in another base face's region (2-6 % of the diagonal off the vertex, off the paths).
  // In a neighbouring face's region: the path of the edge they share is traced again around the
  // new image; local, exact, valid, certified. Farther: out of reach, so M0 is solved in full, but
  // on the kept MAPS with the split (no new hierarchy); exact, valid, certified.
  {
    auto region_of = [&](std::uint32_t w) {
      for (std::size_t g = 0; g < first.target.faces.size(); ++g)
        if (first.target.faces[g][0] == w || first.target.faces[g][1] == w || first.target.faces[g][2] == w) return first.target.region[g];
      return std::uint32_t(-1);
    };
    auto neighbours = [&](std::uint32_t f, std::uint32_t g) {
      int shared = 0;
      for (std::uint32_t x : first.source_param.base.faces[f])
        for (std::uint32_t y : first.source_param.base.faces[g]) shared += x == y;
      return shared == 2;
    };
    auto on_a_path = [&](std::uint32_t w) {
      return std::any_of(first.target.paths.begin(), first.target.paths.end(),
                         [&](const auto& path) { return std::find(path.begin(), path.end(), w) != path.end(); });
    };
    // A target for v in a region other than its face's, neighbouring it or not.
    auto target_elsewhere = [&](std::uint32_t v, bool neighbouring) {
      const std::uint32_t face = first.source_param.point[v].face;
      for (std::uint32_t w = 0; w < t.positions.size(); ++w) {
        const double d = norm(t.positions[w] - s.positions[v]) / diag;
        if (d < 0.02 || d > 0.06 || t.topology.is_boundary(Vertex(w)) || on_a_path(w)) continue;
        const std::uint32_t g = region_of(w);
        if (g != face && neighbours(face, g) == neighbouring) return w;
      }
      return std::uint32_t(t.positions.size());
    };
    for (const bool neighbouring : {true, false}) {
      SCOPED_TRACE(neighbouring ? "in a neighbouring region" : "farther");
      const std::uint32_t u = next_new(0, [&](std::uint32_t v) { return splits(v) && target_elsewhere(v, neighbouring) < t.positions.size(); });
      ASSERT_LT(u, s.positions.size());
      const FeaturePairs elsewhere = with_point(f, u, target_elsewhere(u, neighbouring));
      const Correspondence c = correspond(s, t, elsewhere, {}, inc);
      EXPECT_EQ(c.stats.resolve, neighbouring ? "local" : "full");
      EXPECT_TRUE(c.stats.reused);
      ASSERT_EQ(c.source_param.base.vertex.size(), first.source_param.base.vertex.size() + 1);
      EXPECT_EQ(c.source_param.base_vertex_of[u], std::int32_t(first.source_param.base.vertex.size()));
      expect_valid(s, t, c);
      EXPECT_LT(norm(surface_position(t, c.map[u]) - t.positions[elsewhere.target.points[2]]) / diag, 1e-12);
      expect_certified(s, t, c, elsewhere);
    }
  }
  // An editor pin, then removed: both local; released, the vertex is back at the same guess.
  std::uint32_t c = 0;
  while (first.source_param.base.vertex[c] == 700 || first.source_param.base.vertex[c] == 2500) ++c;
  const Pin pin = pin_near_image(less, c);
  again.reuse = &less;
  const Correspondence pinned = correspond(s, t, fewer, {pin}, again);
  EXPECT_EQ(pinned.stats.resolve, "local");
  again.reuse = &pinned;
  const Correspondence unpinned = correspond(s, t, fewer, {}, again);
  EXPECT_EQ(unpinned.stats.resolve, "local");
  expect_valid(s, t, unpinned);
  const std::uint32_t cv = first.source_param.base.vertex[c];
  EXPECT_GT(norm(surface_position(t, pinned.map[cv]) - surface_position(t, unpinned.map[cv])) / diag, 1e-4);
  EXPECT_LT(norm(surface_position(t, unpinned.map[cv]) - s.positions[cv]) / diag, 0.005);
}

// The editor adding a feature point while pins hold other base vertices (cow against its remesh):
// the insertion keeps every base vertex's id, so the pins stay and the re-solve is local — the
// new point exact, every pin on its target, valid, certified. Where the split is refused, MAPS is
// made anew with the pinned vertices kept as base vertices, and the result's pins are the same
// pins renumbered into it: still on their targets.
TEST(Correspond, AFeatureAddedWhilePinnedKeepsThePins) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(remeshed("cow.off"));
  const double diag = t.bounding_box().diagonal();
  auto nearest = [&](Vec3 x) { return nearest_vertex(t, x); };
  FeaturePairs f;
  f.source.points = {700, 2500};
  f.target.points = {nearest(s.positions[700]), nearest(s.positions[2500])};
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence plain = correspond(s, t, f, {}, keep);
  // Two pins, each near its base vertex's image, on base vertices that are no features.
  std::vector<Pin> pins;
  for (std::uint32_t b = 0; b < plain.source_param.base.vertex.size() && pins.size() < 2; b += 17) {
    const std::uint32_t v = plain.source_param.base.vertex[b];
    if (v != 700 && v != 2500) pins.push_back(pin_near_image(plain, b));
  }
  ASSERT_EQ(pins.size(), 2u);
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &plain;
  const Correspondence first = correspond(s, t, f, pins, inc);
  expect_valid(s, t, first);
  auto on_pins = [&](const Correspondence& c, const std::vector<Pin>& expected) {
    ASSERT_EQ(c.pins.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) {
      const std::uint32_t v = c.source_param.base.vertex[c.pins[i].base_vertex];
      EXPECT_EQ(v, first.source_param.base.vertex[expected[i].base_vertex]) << "pin " << i << " holds the same source vertex";
      EXPECT_LT(norm(surface_position(t, c.map[v]) - surface_position(t, expected[i].target)) / diag, 1e-12) << "pin " << i;
    }
  };
  on_pins(first, pins);
  auto splits = [&](std::uint32_t v) {  // (as the re-solve inserts a point)
    Parameterization p = first.source_param;
    return make_base_chain(s, p, {v}, f.source);
  };
  auto fresh_vertex = [&](auto ok) {
    std::uint32_t v = 0;
    while (v < s.positions.size() && (first.source_param.base_vertex_of[v] >= 0 || s.topology.is_boundary(Vertex(v)) || !ok(v))) ++v;
    return v;
  };
  // Inserted: local, the pins kept as they were.
  inc.reuse = &first;
  const std::uint32_t fresh = fresh_vertex([&](std::uint32_t v) {
    return inside_region(first, first.source_param.point[v].face, nearest(s.positions[v])) && splits(v);
  });
  ASSERT_LT(fresh, s.positions.size());
  const FeaturePairs more = with_point(f, fresh, nearest(s.positions[fresh]));
  const Correspondence grown = correspond(s, t, more, pins, inc);
  EXPECT_EQ(grown.stats.resolve, "local");
  EXPECT_EQ(grown.stats.seconds_maps, 0.0);
  EXPECT_EQ(grown.source_param.base.vertex.size(), first.source_param.base.vertex.size() + 1);
  expect_valid(s, t, grown);
  EXPECT_LT(norm(surface_position(t, grown.map[fresh]) - t.positions[more.target.points[2]]) / diag, 1e-12);
  for (std::size_t i = 0; i < pins.size(); ++i) EXPECT_EQ(grown.pins[i].base_vertex, pins[i].base_vertex);
  on_pins(grown, pins);
  expect_certified(s, t, grown, more);
  // A split refused: MAPS anew, the pins renumbered into it and still held.
  const std::uint32_t refused = fresh_vertex([&](std::uint32_t v) { return !splits(v); });
  ASSERT_LT(refused, s.positions.size());
  const FeaturePairs other = with_point(f, refused, nearest(s.positions[refused]));
  const Correspondence anew = correspond(s, t, other, pins, inc);
  EXPECT_EQ(anew.stats.resolve, "full");
  EXPECT_GT(anew.stats.seconds_maps, 0.0);
  expect_valid(s, t, anew);
  EXPECT_LT(norm(surface_position(t, anew.map[refused]) - t.positions[other.target.points[2]]) / diag, 1e-12);
  on_pins(anew, pins);
  expect_certified(s, t, anew, other);
}

// A feature change the editor makes most: a feature point's target moved a little. MAPS stays (the
// source features are the same) and the base vertex's star is re-solved like a pin's: local, the
// feature exact at its new target, valid and certified, the rest of the map kept. A moved source
// vertex is solved in full (on the kept MAPS with it inserted, or MAPS anew).
TEST(Correspond, MovingAFeatureTargetResolvesOnlyItsStar) {
  const Mesh s = load(test::data_mesh("sphere.off")), t = load(test::data_mesh("cow.off"));
  const FeaturePairs f = nose_and_tail();
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  // The nose's target one edge over.
  FeaturePairs moved = f;
  moved.target.points[0] = t.topology.to_vertex(t.topology.halfedge(Vertex(1156))).idx;
  const Correspondence one = correspond(s, t, moved, {}, inc);
  EXPECT_EQ(one.stats.resolve, "local");
  EXPECT_EQ(one.stats.seconds_maps, 0.0);
  EXPECT_EQ(one.source_param.base.faces, first.source_param.base.faces);
  expect_valid(s, t, one);
  const double diag = t.bounding_box().diagonal();
  EXPECT_LT(norm(surface_position(t, one.map[117]) - t.positions[moved.target.points[0]]) / diag, 1e-12);
  EXPECT_LT(norm(surface_position(t, one.map[138]) - t.positions[2334]) / diag, 1e-12);
  const std::uint32_t b = static_cast<std::uint32_t>(first.source_param.base_vertex_of[117]);
  const auto star = star_of(first, b);
  const Kept kept = kept_outside(first, one, star);
  EXPECT_GE(kept.kept, kept.outside * 9 / 10);
  expect_certified(s, t, one, moved);
  // A target moved onto the other feature's target is refused, as from scratch.
  FeaturePairs twice = f;
  twice.target.points[0] = 2334;
  EXPECT_THROW(correspond(s, t, twice, {}, inc), InputError);
  // The editor's re-solve keeps the alignment; without incremental, other feature targets are
  // aligned anew (the features take part in it).
  EXPECT_EQ(one.alignment.translation, first.alignment.translation);
  CorrespondOptions reuse_only = keep;
  reuse_only.reuse = &first;
  const Correspondence aligned = correspond(s, t, moved, {}, reuse_only);
  EXPECT_EQ(aligned.stats.resolve, "full");
  EXPECT_GT(aligned.stats.icp_iterations, 0);
  expect_valid(s, t, aligned);
  // Chained: moved back, from that result: local again, and the map holds the old target.
  CorrespondOptions again = inc;
  again.reuse = &one;
  const Correspondence back = correspond(s, t, f, {}, again);
  EXPECT_EQ(back.stats.resolve, "local");
  expect_valid(s, t, back);
  EXPECT_LT(norm(surface_position(t, back.map[117]) - t.positions[1156]) / diag, 1e-12);
  // Another source vertex, one that is no base vertex: solved in full, on the kept MAPS with the
  // new vertex inserted (make_base_chain; MAPS anew where it is refused). (At a base vertex the
  // kept MAPS would do as it is: see FeatureEditsAndPinRemovalResolveLocally.)
  std::uint32_t other_vertex = 116;
  while (first.source_param.base_vertex_of[other_vertex] >= 0) --other_vertex;
  FeaturePairs other = f;
  other.source.points[0] = other_vertex;
  const Correspondence full = correspond(s, t, other, {}, inc);
  EXPECT_EQ(full.stats.resolve, "full");
  {
    Parameterization p = first.source_param;
    const bool inserted = make_base_chain(s, p, {other_vertex}, {});
    EXPECT_EQ(full.stats.reused, inserted);
    if (inserted) {
      EXPECT_EQ(full.source_param.base.vertex.size(), first.source_param.base.vertex.size() + 1);
    }
  }
  EXPECT_GE(full.source_param.base_vertex_of[other_vertex], 0);
  expect_valid(s, t, full);
  // The target moved far (the vertex nearest to 30% of the diagonal from the nose; on this
  // distorted sphere -> cow map the nose's star still holds it, so the re-solve is local): valid
  // and exact.
  FeaturePairs far = f;
  for (std::uint32_t w = 0; w < t.positions.size(); ++w)
    if (std::abs(norm(t.positions[w] - t.positions[1156]) - 0.3 * diag) < std::abs(norm(t.positions[far.target.points[0]] - t.positions[1156]) - 0.3 * diag))
      far.target.points[0] = w;
  const Correspondence far_map = correspond(s, t, far, {}, inc);
  expect_valid(s, t, far_map);
  EXPECT_LT(norm(surface_position(t, far_map.map[117]) - t.positions[far.target.points[0]]) / diag, 1e-12);
  expect_certified(s, t, far_map, far);
  // The target moved onto a vertex of a path that bounds the star (between two other base
  // vertices): that path is traced again around the new image; local, exact, certified.
  constexpr std::uint32_t kNone = 0xffffffffu;
  std::uint32_t on_path = kNone;
  for (std::size_t e = 0; e < first.target.paths.size() && on_path == kNone; ++e) {
    const auto [x, y] = first.target.base_edges[e];
    if (x == b || y == b) continue;
    bool bounds = false;  // an edge of a face of b's star
    for (const auto& g : first.source_param.base.faces) {
      auto has = [&](std::uint32_t v) { return g[0] == v || g[1] == v || g[2] == v; };
      bounds = bounds || (has(b) && has(x) && has(y));
    }
    if (!bounds) continue;
    const auto& path = first.target.paths[e];
    for (std::size_t i = 1; i + 1 < path.size(); ++i)
      if (path[i] < t.positions.size()) {
        on_path = path[i];
        break;
      }
  }
  ASSERT_NE(on_path, kNone);
  FeaturePairs onto = f;
  onto.target.points[0] = on_path;
  const Correspondence onto_map = correspond(s, t, onto, {}, inc);
  EXPECT_EQ(onto_map.stats.resolve, "local");
  expect_valid(s, t, onto_map);
  EXPECT_LT(norm(surface_position(t, onto_map.map[117]) - t.positions[on_path]) / diag, 1e-12);
  expect_certified(s, t, onto_map, onto);
}

// A line along the cow's back (source vertices 700 to 1300) paired with the target's edge path
// through the target vertices nearest its vertices.
FeaturePairs back_line(const Mesh& s, const Mesh& t) {
  FeaturePairs f;
  f.source.lines.push_back({shortest_edge_path(s, 700, 1300), "back"});
  std::vector<std::uint32_t> target{nearest_vertex(t, s.positions[700])};
  for (std::uint32_t v : f.source.lines[0].vertices) {
    const std::uint32_t w = nearest_vertex(t, s.positions[v]);
    if (std::find(target.begin(), target.end(), w) != target.end()) continue;
    const auto step = shortest_edge_path(t, target.back(), w);
    target.insert(target.end(), step.begin() + 1, step.end());
  }
  f.target.lines.push_back({target, "back"});
  return f;
}

// The cow against its remesh with the back line, solved once with its state kept (for the
// editor's re-solves from it; the meshes stay where the kept state points).
struct BackLineSolved {
  static CorrespondOptions keeping() {
    CorrespondOptions o;
    o.keep_state = true;
    return o;
  }
  const Mesh s = load(test::data_mesh("cow.off")), t = load(remeshed("cow.off"));
  const FeaturePairs f = back_line(s, t);
  const CorrespondOptions keep = keeping();
  const Correspondence first = correspond(s, t, f, {}, keep);
  BackLineSolved() = default;
  BackLineSolved(const BackLineSolved&) = delete;
  BackLineSolved& operator=(const BackLineSolved&) = delete;
  // Options that re-solve incrementally from `first`.
  CorrespondOptions incremental() const {
    CorrespondOptions o = keep;
    o.incremental = true;
    o.reuse = &first;
    return o;
  }
};

// The editor redrawing a feature line's target side (cow against its remesh, one line): the
// source features are the same, so MAPS stays, and the stars of the chain's base vertices are
// solved again: the chain placed on the new target polyline, the other paths from it traced again
// inside those stars. Local, valid, the line on its new target, the map outside the stars kept,
// certified: the line's end moved one vertex back along it, then back again, and the line redrawn
// with a detour round one vertex. A target line elsewhere (out of the stars' reach): solved in
// full.
TEST(Correspond, AChangedTargetLineResolvesOnlyItsChainsStars) {
  const BackLineSolved b;
  const Mesh &s = b.s, &t = b.t;
  const FeaturePairs& f = b.f;
  const Correspondence& first = b.first;
  expect_on_target_lines(t, first, f);
  CorrespondOptions inc = b.incremental();
  const std::vector<char> stars = chain_stars(first, f.source.lines[0].vertices);
  auto expect_local = [&](const Correspondence& from, const FeaturePairs& changed) {
    inc.reuse = &from;
    const Correspondence c = correspond(s, t, changed, {}, inc);
    EXPECT_EQ(c.stats.resolve, "local");
    EXPECT_EQ(c.stats.seconds_maps, 0.0);
    EXPECT_EQ(c.source_param.base.faces, first.source_param.base.faces);
    EXPECT_EQ(c.stats.forced_paths, first.stats.forced_paths);
    expect_valid(s, t, c);
    expect_on_target_lines(t, c, changed);
    const Kept kept = kept_outside(from, c, stars);
    EXPECT_GE(kept.kept, kept.outside * 9 / 10);
    expect_certified(s, t, c, changed);
    return c;
  };
  // Its end one vertex back along it.
  FeaturePairs shorter = f;
  shorter.target.lines[0].vertices.pop_back();
  const Correspondence one = [&] {
    SCOPED_TRACE("shortened");
    return expect_local(first, shorter);
  }();
  // From there, back to the first line; then redrawn with a detour: one vertex in the middle of the
  // line replaced by another neighbour of the vertices before and after it.
  {
    SCOPED_TRACE("back");
    expect_local(one, f);
  }
  FeaturePairs redrawn = f;
  {
    auto neighbours = [&](std::uint32_t v) {
      std::vector<std::uint32_t> n;
      t.topology.for_each_outgoing(Vertex(v), [&](Halfedge h) { n.push_back(t.topology.to_vertex(h).idx); });
      return n;
    };
    auto& line = redrawn.target.lines[0].vertices;
    bool done = false;
    for (std::size_t m = line.size() / 2; m + 1 < line.size() && !done; ++m)
      for (std::uint32_t q : neighbours(line[m - 1])) {
        const auto after = neighbours(line[m + 1]);
        if (q == line[m] || std::find(line.begin(), line.end(), q) != line.end() || std::find(after.begin(), after.end(), q) == after.end()) continue;
        line[m] = q;
        done = true;
        break;
      }
    ASSERT_TRUE(done);
  }
  {
    SCOPED_TRACE("redrawn");
    expect_local(first, redrawn);
  }
  // Elsewhere: the line's target side on the other side of the cow (its mirror in z).
  FeaturePairs far = f;
  {
    auto mirror = [](Vec3 x) { return Vec3{x.x, x.y, -x.z}; };
    std::vector<std::uint32_t> mirrored{nearest_vertex(t, mirror(s.positions[700]))};
    for (std::uint32_t v : f.source.lines[0].vertices) {
      const std::uint32_t w = nearest_vertex(t, mirror(s.positions[v]));
      if (std::find(mirrored.begin(), mirrored.end(), w) != mirrored.end()) continue;
      const auto step = shortest_edge_path(t, mirrored.back(), w);
      mirrored.insert(mirrored.end(), step.begin() + 1, step.end());
    }
    far.target.lines[0].vertices = mirrored;
  }
  inc.reuse = &first;
  const Correspondence full = correspond(s, t, far, {}, inc);
  EXPECT_EQ(full.stats.resolve, "full");
  expect_valid(s, t, full);
  expect_on_target_lines(t, full, far);
}

// A re-solve after a source-side line edit, from `first`: valid, on its target lines, certified,
// and either local — no MAPS, every old base vertex kept with its id — or full with MAPS anew.
// True when local.
bool expect_line_edit_resolved(const Mesh& s, const Mesh& t, const Correspondence& first, const Correspondence& c, const FeaturePairs& changed) {
  expect_valid(s, t, c);
  expect_on_target_lines(t, c, changed);
  expect_certified(s, t, c, changed);
  if (c.stats.resolve != "local") {
    EXPECT_EQ(c.stats.resolve, "full");
    EXPECT_GT(c.stats.seconds_maps, 0.0);  // MAPS anew
    return false;
  }
  EXPECT_EQ(c.stats.seconds_maps, 0.0);
  const auto& old_base = first.source_param.base.vertex;
  const auto& base = c.source_param.base.vertex;
  EXPECT_TRUE(base.size() >= old_base.size() && std::equal(old_base.begin(), old_base.end(), base.begin()));
  return true;
}

// A line shortened on the source side (the editor dropping its last vertices, the target side as
// it was): the kept MAPS still holds it as a chain once the base edge at its new end is split there
// (split_base_edge), so the re-solve is local — the old chain's base vertices keep their ids, the
// new end is base vertex #B, the chain is placed anew on the target line and its stars re-solved,
// the old end (no feature now) goes amid its neighbours' images. Where the split would
// leave a fine triangle without a valid chart, the line is made a chain with flips instead
// (make_base_chain), and failing that MAPS is made anew. Lengthened or redrawn on the source side:
// the next test.
TEST(Correspond, ALineShortenedOnTheSourceSideResolvesLocally) {
  const BackLineSolved b;
  const Mesh &s = b.s, &t = b.t;
  const FeaturePairs& f = b.f;
  const Correspondence& first = b.first;
  const CorrespondOptions inc = b.incremental();
  const std::vector<char> stars = chain_stars(first, f.source.lines[0].vertices);
  std::size_t local = 0, split = 0;
  for (const bool at_front : {false, true})
    for (std::size_t k = 1; k <= 4; ++k) {
      SCOPED_TRACE(std::string(at_front ? "front" : "back") + " shortened by " + std::to_string(k));
      FeaturePairs shorter = f;
      auto& v = shorter.source.lines[0].vertices;
      if (at_front) v.erase(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k));
      else v.resize(v.size() - k);
      const Correspondence c = correspond(s, t, shorter, {}, inc);
      if (!expect_line_edit_resolved(s, t, first, c, shorter)) continue;
      ++local;
      const std::uint32_t end = at_front ? v.front() : v.back();
      const auto& old_base = first.source_param.base.vertex;
      if (first.source_param.base_vertex_of[end] < 0) {
        ++split;
        EXPECT_EQ(c.source_param.base.vertex.size(), old_base.size() + 1);
        EXPECT_EQ(c.source_param.base.vertex.back(), end);
        EXPECT_EQ(c.source_param.base.faces.size(), first.source_param.base.faces.size() + 2);
      }
      const Kept kept = kept_outside(first, c, stars);
      EXPECT_GE(kept.kept, kept.outside * 9 / 10);
    }
  std::printf("  %zu of 8 shortened lines re-solved locally (%zu with a split edge)\n", local, split);
  EXPECT_GE(split, 2u);
}

// The editor lengthening a line on the source side, or drawing it anew there (cow against its
// remesh, the back line): the kept MAPS takes the new vertices as base vertices (make_base_chain),
// and only the stars of the chain, old and new, are solved again. Lengthened by 1 to 4 vertices
// at either end (straight on), and redrawn as the edge path between the vertices next to the old
// ends: each valid, on its target line, certified; local for most (the others MAPS anew), with
// the map outside the stars kept and the old base vertices kept in order.
TEST(Correspond, ALineLengthenedOrRedrawnOnTheSourceSideResolvesLocally) {
  const BackLineSolved b;
  const Mesh &s = b.s, &t = b.t;
  const FeaturePairs& f = b.f;
  const Correspondence& first = b.first;
  const CorrespondOptions inc = b.incremental();
  const auto& line = f.source.lines[0].vertices;
  std::vector<std::vector<std::uint32_t>> edits;  // straight on from either end, then drawn anew beside
  for (const bool at_front : {false, true})
    for (std::size_t k = 1; k <= 4; ++k) edits.push_back(test::extend_straight(s, line, k, at_front));
  edits.push_back(shortest_edge_path(s, test::off_line(s, line, line.front()), test::off_line(s, line, line.back())));
  std::size_t local = 0;
  std::string how;  // per edit: L local, F full
  for (std::size_t i = 0; i < edits.size(); ++i) {
    SCOPED_TRACE("edit " + std::to_string(i));
    FeaturePairs changed = f;
    changed.source.lines[0].vertices = edits[i];
    const Correspondence c = correspond(s, t, changed, {}, inc);
    EXPECT_TRUE(is_base_chain(c.source_param, edits[i]));
    how += c.stats.resolve == "local" ? 'L' : 'F';
    if (!expect_line_edit_resolved(s, t, first, c, changed)) continue;
    ++local;
    // The stars of the chain's base vertices, old and new, in the old base domain: every base face
    // with a corner on either line, or holding a vertex of the new one.
    std::vector<char> near(first.source_param.base.faces.size(), 0);
    for (const std::vector<std::uint32_t>* l : std::array<const std::vector<std::uint32_t>*, 2>{&line, &edits[i]})
      for (std::uint32_t v : *l) {
        if (const std::int32_t bv = first.source_param.base_vertex_of[v]; bv >= 0) add_star(first, static_cast<std::uint32_t>(bv), near);
        else
          for (std::uint32_t corner : first.source_param.base.faces[first.source_param.point[v].face]) add_star(first, corner, near);
      }
    const Kept kept = kept_outside(first, c, near);
    EXPECT_GE(kept.kept, kept.outside * 9 / 10);
  }
  std::printf("  %zu of %zu lengthened or redrawn lines re-solved locally (%s: back 1-4, front 1-4, redrawn)\n", local, edits.size(), how.c_str());
  EXPECT_GE(local, 8u);
}

// The same in sphere mode (sphere966 -> cow: images from the base domains' spherical charts): a
// line whose target side is shortened by one vertex re-solves its chain's stars only, the chain's
// directions on the target's sphere following its new images; local, valid, on the new target
// line, certified.
TEST(Correspond, AChangedTargetLineResolvesLocallyInSphereMode) {
  const Mesh s = load(test::data_mesh("sphere966.off")), t = load(test::data_mesh("cow.off"));
  const std::string mode = "sphere";  // (one line: no disk start, which needs three ends)
  CorrespondOptions keep;
  keep.keep_state = true;
  // The line: an edge path on the sphere, its target the edge path between where a map without
  // features puts its ends.
  const Correspondence plain = correspond(s, t, {}, {}, keep);
  ASSERT_EQ(plain.stats.initial, "sphere");  // (no lines: no disk)
  // (b: of the vertices whose image lies 15-25% of the diagonal from a's, the nearest to a.)
  const std::uint32_t a = 10;
  const double diag = t.bounding_box().diagonal();
  std::uint32_t b = a;
  for (std::uint32_t v = 0; v < s.positions.size(); ++v) {
    const double d = norm(surface_position(t, plain.map[v]) - surface_position(t, plain.map[a])) / diag;
    if (d > 0.15 && d < 0.25 && (b == a || norm(s.positions[v] - s.positions[a]) < norm(s.positions[b] - s.positions[a]))) b = v;
  }
  ASSERT_NE(b, a);
  FeaturePairs f;
  f.source.lines.push_back({shortest_edge_path(s, a, b), "line"});
  f.target.lines.push_back({shortest_edge_path(t, nearest_vertex(t, surface_position(t, plain.map[a])), nearest_vertex(t, surface_position(t, plain.map[b]))), "line"});
  ASSERT_GE(f.target.lines[0].vertices.size(), 4u);
  const Correspondence first = correspond(s, t, f, {}, keep);
  ASSERT_EQ(first.stats.initial, mode);
  expect_valid(s, t, first);
  expect_on_target_lines(t, first, f);
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  FeaturePairs shorter = f;
  shorter.target.lines[0].vertices.pop_back();
  const Correspondence c = correspond(s, t, shorter, {}, inc);
  EXPECT_EQ(c.stats.resolve, "local");
  EXPECT_EQ(c.stats.seconds_maps, 0.0);
  EXPECT_EQ(c.stats.initial, mode);
  expect_valid(s, t, c);
  expect_on_target_lines(t, c, shorter);
  expect_certified(s, t, c, shorter);
}

// After a disk start (cow -> dino, six points joined by five lines): a pin near the image of a
// free base vertex re-solves locally (the re-solve keeps no disk: its paths are guided by chords
// between the images); valid, on the target lines, every feature exact, certified. (A target line
// drawn anew is solved in full: lines that share ends are not moved locally.)
TEST(Correspond, APinResolvesLocallyAfterADiskStart) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(test::data_mesh("dino.off"));
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/cow-dino.features.json"), s, t);
  const std::optional<FeaturePairs> joined = join_feature_points(s, t, f);
  ASSERT_TRUE(joined.has_value());
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, *joined, {}, keep);
  ASSERT_EQ(first.stats.initial, "disk");
  // A base vertex on no line, none of whose neighbours is on one.
  std::vector<char> on_line(s.positions.size(), 0);
  for (const FeatureLine& l : joined->source.lines)
    for (std::uint32_t v : l.vertices) on_line[v] = 1;
  const auto& base = first.source_param.base;
  std::uint32_t b = 0;
  auto near_line = [&](std::uint32_t x) {
    for (const auto& g : base.faces)
      if (g[0] == x || g[1] == x || g[2] == x)
        for (std::uint32_t y : g)
          if (on_line[base.vertex[y]]) return true;
    return false;
  };
  while (near_line(b)) ++b;
  ASSERT_LT(b, base.vertex.size());
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  const Correspondence c = correspond(s, t, *joined, {pin_near_image(first, b)}, inc);
  EXPECT_EQ(c.stats.resolve, "local");
  EXPECT_EQ(c.stats.seconds_maps, 0.0);
  expect_valid(s, t, c);
  expect_on_target_lines(t, c, *joined);
  for (std::size_t i = 0; i < f.source.points.size(); ++i)
    EXPECT_NEAR(norm(surface_position(t, c.map[f.source.points[i]]) - t.positions[f.target.points[i]]), 0.0, 1e-12) << f.source.point_names[i];
  expect_certified(s, t, c, *joined);
}

// The editor moving a feature point along a boundary (mannequin-devil against its remesh, one
// point on its boundary loop): the loop's chain is placed anew, anchored at the new target, and
// the stars of its base vertices solved again. Local, valid, the boundary on the boundary, the
// feature exact, certified; the target moved two boundary vertices along, then back.
TEST(Correspond, AFeatureMovedAlongTheBoundaryResolvesTheLoopsStars) {
  const Mesh s = load(test::data_mesh("mannequin-devil.off")), t = load(remeshed("mannequin-devil.off"));
  const double diag = t.bounding_box().diagonal();
  std::uint32_t v = 0;
  while (!s.topology.is_boundary(Vertex(v))) ++v;
  // The target's loop (it has one), and on it the vertex nearest to v.
  const std::vector<std::uint32_t> loop = boundary_loops(t).front();
  const std::size_t at = nearest_among(t, s.positions[v], loop);
  const std::uint32_t w = loop[at];
  FeaturePairs f;
  f.source.points = {v};
  f.target.points = {w};
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, f, {}, keep);
  expect_valid(s, t, first);
  // The boundary vertex two along the loop.
  FeaturePairs moved = f;
  moved.target.points[0] = loop[(at + loop.size() - 2) % loop.size()];
  ASSERT_TRUE(t.topology.is_boundary(Vertex(moved.target.points[0])));
  ASSERT_NE(moved.target.points[0], w);
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  const Correspondence c = correspond(s, t, moved, {}, inc);
  EXPECT_EQ(c.stats.resolve, "local");
  EXPECT_EQ(c.stats.seconds_maps, 0.0);
  expect_valid(s, t, c);
  EXPECT_EQ(off_the_boundary(s, t, c), 0u);
  EXPECT_LT(norm(surface_position(t, c.map[v]) - t.positions[moved.target.points[0]]) / diag, 1e-12);
  expect_certified(s, t, c, moved);
  // And back.
  inc.reuse = &c;
  const Correspondence back = correspond(s, t, f, {}, inc);
  EXPECT_EQ(back.stats.resolve, "local");
  expect_valid(s, t, back);
  EXPECT_EQ(off_the_boundary(s, t, back), 0u);
  EXPECT_LT(norm(surface_position(t, back.map[v]) - t.positions[w]) / diag, 1e-12);
  expect_certified(s, t, back, f);
}

TEST(Correspond, AFeatureAddedInSphereModeIsInserted) {
  // A feature point added at a vertex that is no base vertex, in sphere mode (sphere966 -> cow,
  // no features first): inserted into the kept MAPS, its direction on the target's sphere from its
  // target; local, exact, certified.
  const Mesh s = load(test::data_mesh("sphere966.off")), t = load(test::data_mesh("cow.off"));
  const double diag = t.bounding_box().diagonal();
  CorrespondOptions keep;
  keep.keep_state = true;
  const Correspondence first = correspond(s, t, {}, {}, keep);
  ASSERT_EQ(first.stats.initial, "sphere");
  CorrespondOptions inc = keep;
  inc.incremental = true;
  inc.reuse = &first;
  const FeaturePairs f;
  {
    auto nearest_to_image = [&](std::uint32_t v) { return nearest_vertex(t, surface_position(t, first.map[v])); };
    std::uint32_t v = 0;
    std::size_t valid_splits = 0, candidates = 0;
    for (; v < s.positions.size(); ++v) {
      const Vec3 w = first.source_param.point[v].bary;
      if (first.source_param.base_vertex_of[v] >= 0 || std::min({w.x, w.y, w.z}) < 0.2) continue;
      ++candidates;
      Parameterization p = first.source_param;
      if (!insert_base_vertex(s, p, v)) continue;
      ++valid_splits;
      if (inside_region(first, first.source_param.point[v].face, nearest_to_image(v))) break;
    }
    std::printf("  %zu of %zu splits valid before one with its target inside its region\n", valid_splits, candidates);
    ASSERT_LT(v, s.positions.size());
    FeaturePairs more = f;
    more.source.points.push_back(v);
    more.target.points.push_back(nearest_to_image(v));
    const Correspondence grown = correspond(s, t, more, {}, inc);
    EXPECT_EQ(grown.stats.resolve, "local");
    EXPECT_EQ(grown.source_param.base.vertex.size(), first.source_param.base.vertex.size() + 1);
    expect_valid(s, t, grown);
    EXPECT_LT(norm(surface_position(t, grown.map[v]) - t.positions[more.target.points[0]]) / diag, 1e-12);
    expect_certified(s, t, grown, more);
  }
}

// The editor's display of a fold: the regions with a non-positive refined triangle (none in a valid
// map; one where a layout is broken on purpose), and the refined vertices as target surface points.
TEST(Correspond, FlippedRegionsNameWhereTheMapFolds) {
  const Mesh s = load(test::data_mesh("sphere.off")), t = load(test::data_mesh("cow.off"));
  const Correspondence c = correspond(s, t);
  EXPECT_TRUE(flipped_regions(c).empty());
  Correspondence bad = c;
  const std::size_t g = bad.target.faces.size() / 2;
  std::swap(bad.target.layout[g][1], bad.target.layout[g][2]);
  EXPECT_EQ(flipped_regions(bad), std::vector<std::uint32_t>{bad.target.region[g]});
  // Nothing may be built on a folded map: require_bijection refuses it in one line that says where
  // and what to do (morph and correspond call it; exit 3).
  EXPECT_NO_THROW(require_bijection(c));
  bad.stats.flipped = 1;
  try {
    require_bijection(bad);
    ADD_FAILURE() << "a folded map passed";
  } catch (const SolverError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("the map is not a bijection (1 target triangles folded in 1 base regions)"), std::string::npos) << what;
    EXPECT_NE(what.find("add feature points"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  Correspondence unmapped = c;
  unmapped.stats.unmapped = 3;
  EXPECT_THROW(require_bijection(unmapped), SolverError);
  const auto points = refined_vertex_points(c.target);
  ASSERT_EQ(points.size(), c.target.position.size());
  double worst = 0;
  for (std::size_t v = 0; v < points.size(); ++v) worst = std::max(worst, norm(surface_position(t, points[v]) - c.target.position[v]));
  EXPECT_LT(worst, 1e-12 * t.bounding_box().diagonal());
}

TEST(Correspond, DifferentTopologyIsRefused) {
  const Mesh s = load(test::data_mesh("cow.off")), t = load(test::data_mesh("knot1.off"));
  EXPECT_THROW(correspond(s, t), TopologyError);
  const Mesh d = load(test::data_mesh("mannequin-devil.off"));
  EXPECT_THROW(correspond(s, d), TopologyError);
}

TEST(CorrespondCli, WritesTheMapAndRefusesBadInput) {
  const fs::path map = temp_dir() / "map.ply", report = temp_dir() / "r.json";
  const auto ok = test::run_cli({"correspond", test::data_mesh("knot1.off").string(), remeshed("knot1.off").string(), "--map", map.string(),
                                 "--report", report.string(), "-q"});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  const PolygonSoup back = read_soup(map);
  const Mesh s = load(test::data_mesh("knot1.off"));
  EXPECT_EQ(back.positions.size(), s.positions.size());
  EXPECT_EQ(back.triangles.size(), s.topology.n_faces());
  EXPECT_TRUE(fs::exists(report));

  const auto bad = test::run_cli({"correspond", test::data_mesh("cow.off").string(), test::data_mesh("knot1.off").string(), "--map",
                                  (temp_dir() / "bad.ply").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("genus 0"), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  EXPECT_FALSE(fs::exists(temp_dir() / "bad.ply"));

  // A pin on a feature point: one line naming the file and the pin, exit 2, nothing written.
  const fs::path pins = temp_dir() / "bad-pin.json";
  {
    std::ofstream(pins) << R"({"points": [{"source": 117, "target": 1156}], "pins": [{"source": 117, "target": 5, "name": "ear"}]})";
  }
  const auto pin = test::run_cli({"correspond", test::data_mesh("sphere.off").string(), test::data_mesh("cow.off").string(), "--features",
                                  pins.string(), "--map", (temp_dir() / "pin.ply").string()});
  EXPECT_EQ(pin.exit_code, 2);
  EXPECT_NE(pin.err.find("bad-pin.json"), std::string::npos) << pin.err;
  EXPECT_NE(pin.err.find("pin 'ear': source vertex 117 is a feature point"), std::string::npos) << pin.err;
  EXPECT_EQ(std::count(pin.err.begin(), pin.err.end(), '\n'), 1) << pin.err;
  EXPECT_FALSE(fs::exists(temp_dir() / "pin.ply"));

  // Two genus-1 shapes with no feature to hold the map (knot1 and elk): a base edge cannot be
  // traced. Exit 3 with one line that says what to add, nothing written.
  const auto untraceable = test::run_cli({"correspond", test::data_mesh("knot1.off").string(), test::data_mesh("elk.off").string(),
                                          "--map", (temp_dir() / "elk.ply").string(), "-q"});
  EXPECT_EQ(untraceable.exit_code, 3) << untraceable.err;
  EXPECT_NE(untraceable.err.find("add feature points"), std::string::npos) << untraceable.err;
  EXPECT_EQ(std::count(untraceable.err.begin(), untraceable.err.end(), '\n'), 1) << untraceable.err;
  EXPECT_FALSE(fs::exists(temp_dir() / "elk.ply"));

  // dino -> cow without features: the base-domain map is too distorted either way (the traced
  // paths pass the refinement budget, or the map folds). Exit 3 with one line that says what to
  // add; no map.
  const fs::path folded = temp_dir() / "folded.ply";
  const auto folds = test::run_cli({"correspond", test::data_mesh("dino.off").string(), test::data_mesh("cow.off").string(), "--map",
                                    folded.string(), "-q"});
  EXPECT_EQ(folds.exit_code, 3) << folds.err;
  EXPECT_NE(folds.err.find("add feature points"), std::string::npos) << folds.err;
  EXPECT_EQ(std::count(folds.err.begin(), folds.err.end(), '\n'), 1) << folds.err;
  EXPECT_FALSE(fs::exists(folded));

  // --join: dino -> cow with its six points joined by lines maps (the disk start); without a
  // features file it is refused with one line, exit 2, no map.
  const std::string features = std::string(MESHMORPH_SOURCE_DIR) + "/examples/dino-cow.features.json";
  const fs::path joined = temp_dir() / "joined.ply", joined_report = temp_dir() / "joined.json";
  const auto join = test::run_cli({"correspond", test::data_mesh("dino.off").string(), test::data_mesh("cow.off").string(), "--features",
                                   features, "--join", "--map", joined.string(), "--report", joined_report.string()});
  EXPECT_EQ(join.exit_code, 0) << join.err;
  EXPECT_NE(join.err.find("the feature points joined by 5 lines"), std::string::npos) << join.err;
  EXPECT_TRUE(fs::exists(joined));
  const auto no_features = test::run_cli({"correspond", test::data_mesh("dino.off").string(), test::data_mesh("cow.off").string(), "--join",
                                          "--map", (temp_dir() / "nothing.ply").string()});
  EXPECT_EQ(no_features.exit_code, 2) << no_features.err;
  EXPECT_NE(no_features.err.find("--join needs --features"), std::string::npos) << no_features.err;
  EXPECT_EQ(std::count(no_features.err.begin(), no_features.err.end(), '\n'), 1) << no_features.err;
  EXPECT_FALSE(fs::exists(temp_dir() / "nothing.ply"));
  // One point on tori (examples/knot1-elk.features.json): joined by two loops; one point on spheres
  // cannot be joined (one line, exit 2, no map).
  const fs::path torus_map = temp_dir() / "knot1-elk.ply";
  const auto torus = test::run_cli({"correspond", test::data_mesh("knot1.off").string(), test::data_mesh("elk.off").string(), "--features",
                                    std::string(MESHMORPH_SOURCE_DIR) + "/examples/knot1-elk.features.json", "--join", "--map", torus_map.string()});
  EXPECT_EQ(torus.exit_code, 0) << torus.err;
  EXPECT_NE(torus.err.find("the feature points joined by 2 lines"), std::string::npos) << torus.err;
  EXPECT_TRUE(fs::exists(torus_map));
  const fs::path one = temp_dir() / "one-point.json";
  {
    std::ofstream(one) << R"({"points": [{"source": 0, "target": 0}]})";
  }
  const auto sphere = test::run_cli({"correspond", test::data_mesh("dino.off").string(), test::data_mesh("cow.off").string(), "--features",
                                     one.string(), "--join", "--map", (temp_dir() / "nothing.ply").string()});
  EXPECT_EQ(sphere.exit_code, 2) << sphere.err;
  EXPECT_NE(sphere.err.find("two feature points or more"), std::string::npos) << sphere.err;
  EXPECT_FALSE(fs::exists(temp_dir() / "nothing.ply"));
  // Of genus 0 with boundary loops no features are needed: holes -> pig, seven loops joined by six.
  const fs::path holes_map = temp_dir() / "holes-pig.ply";
  const auto holes = test::run_cli({"correspond", test::data_mesh("holes.off").string(), test::data_mesh("pig.off").string(), "--join", "--map",
                                    holes_map.string()});
  EXPECT_EQ(holes.exit_code, 0) << holes.err;
  EXPECT_NE(holes.err.find("the boundary loops joined by 6 lines"), std::string::npos) << holes.err;
  EXPECT_TRUE(fs::exists(holes_map));
}

// Whether the target turns the other way round: closed meshes say so by the sign of the volume they
// enclose, not by how their normals happen to meet after aligning shapes this different (bull and
// dino, both outward, came out "reversed" that way: a mirrored map, a morph turning inside out).
TEST(Correspond, ClosedMeshesAreMirroredOnlyWhenTheyTurnOpposite) {
  const Mesh bull = load(test::data_mesh("bull.off")), dino = load(test::data_mesh("dino.off"));
  const Correspondence c = correspond(bull, dino);
  EXPECT_FALSE(c.stats.target_reversed);
  EXPECT_EQ(c.stats.flipped, 0u);
  // sphere966 with every face turned: reversed, and the map still one to one.
  const Mesh sphere = load(test::data_mesh("sphere966.off"));
  PolygonSoup turned = read_soup(test::data_mesh("sphere966.off"));
  for (auto& f : turned.triangles) std::swap(f[1], f[2]);
  const Mesh inward = build_mesh(turned);
  const Correspondence r = correspond(sphere, inward);
  EXPECT_TRUE(r.stats.target_reversed);
  EXPECT_EQ(r.stats.flipped, 0u);
  EXPECT_EQ(r.stats.unmapped, 0u);
  EXPECT_FALSE(correspond(sphere, sphere).stats.target_reversed);
}

// A pair mapped far better one way than the other: cactus's base domain traced onto sphere966
// refines it to 47 faces per input face, sphere966's onto cactus to 3. correspond_either_way takes
// the second and says why; the first way is kept for a pair of similar shapes and the other order.
TEST(Correspond, EitherWayTakesTheLessDistortedWay) {
  const Mesh cactus = load(test::data_mesh("cactus.off")), sphere = load(test::data_mesh("sphere966.off"));
  const std::size_t inputs = cactus.topology.n_faces() + sphere.topology.n_faces();
  const Correspondence first = correspond(cactus, sphere);
  ASSERT_GT(first.stats.refined_faces, kDistortedRefinement * inputs);
  const EitherWay ew = correspond_either_way(cactus, sphere, {});
  ASSERT_TRUE(ew.reversed);
  EXPECT_NE(ew.why.find("far more distorted"), std::string::npos) << ew.why;
  EXPECT_LT(ew.correspondence.stats.refined_faces * 4, first.stats.refined_faces);
  EXPECT_GT(ew.seconds_first, 0.0);
  // M on cactus's vertices is the reverse map's inverse: one point of sphere966 each, one to one.
  const Correspondence& c = ew.correspondence;
  EXPECT_EQ(c.source_param.base_vertex_of.size(), sphere.positions.size());  // the target's MAPS
  ASSERT_EQ(c.inverse.size(), cactus.positions.size());
  std::vector<std::array<double, 3>> images;
  for (const SurfacePoint& p : c.inverse) {
    ASSERT_LT(p.face, sphere.topology.n_faces());
    EXPECT_NEAR(p.bary.x + p.bary.y + p.bary.z, 1.0, 1e-12);
    const Vec3 q = surface_position(sphere, p);
    images.push_back({q.x, q.y, q.z});
  }
  std::sort(images.begin(), images.end());
  EXPECT_EQ(std::adjacent_find(images.begin(), images.end()), images.end());
  // The other order, and a mesh against its remesh: from source to target as asked.
  EXPECT_FALSE(correspond_either_way(sphere, cactus, {}).reversed);
  EXPECT_FALSE(correspond_either_way(load(test::data_mesh("knot1.off")), load(remeshed("knot1.off")), {}).reversed);
  // Pins belong to the source's base domain.
  FeaturePairs pinned;
  pinned.pins.push_back({});
  EXPECT_THROW(correspond_either_way(cactus, sphere, pinned), InvariantError);
}

// cow -> hand fails one way (the traced paths pass the refinement budget) and not the other: the
// map is made from hand to cow and inverted, with a warning. MAP.ply is still cow with M(s) per
// vertex, each on the hand's surface, feature-free ends and all.
TEST(CorrespondCli, TurnsRoundWhenTheMapFailsOneWay) {
  const fs::path map = temp_dir() / "turned.ply", report = temp_dir() / "turned.json";
  const std::string s = test::data_mesh("cow.off").string(), t = test::data_mesh("hand.off").string();
  const auto r = test::run_cli({"correspond", s, t, "--map", map.string(), "--report", report.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("made from " + t + " to " + s + " instead"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("correspondence: from target to source"), std::string::npos) << r.out;
  std::ifstream in(report);
  EXPECT_EQ(nlohmann::json::parse(in)["direction"], "target to source");
  const Mesh cow = load(test::data_mesh("cow.off")), hand = load(test::data_mesh("hand.off"));
  const MappedFile file(map);
  const PlyData ply = read_ply(file.data(), file.path());
  const PlyElement& v = *ply.find("vertex");
  ASSERT_EQ(v.count, cow.positions.size());
  auto column = [&](const char* name) -> const std::vector<double>& { return v.find(name)->values; };
  const auto &face = column("target_face"), &b0 = column("b0"), &b1 = column("b1"), &b2 = column("b2");
  const auto &tx = column("tx"), &ty = column("ty"), &tz = column("tz"), &x = column("x");
  std::vector<std::array<double, 3>> images;
  for (std::size_t i = 0; i < v.count; ++i) {
    EXPECT_EQ(x[i], cow.positions[i].x);
    ASSERT_GE(face[i], 0);
    ASSERT_LT(face[i], double(hand.topology.n_faces()));
    EXPECT_NEAR(b0[i] + b1[i] + b2[i], 1.0, 1e-12);
    EXPECT_GE(std::min({b0[i], b1[i], b2[i]}), -1e-12);
    const Vec3 q = surface_position(hand, {static_cast<std::uint32_t>(face[i]), {b0[i], b1[i], b2[i]}});
    EXPECT_LT(norm(q - Vec3{tx[i], ty[i], tz[i]}), 1e-12);
    images.push_back({tx[i], ty[i], tz[i]});
  }
  // One-to-one: no two vertices of cow map to the same point of hand.
  std::sort(images.begin(), images.end());
  EXPECT_EQ(std::adjacent_find(images.begin(), images.end()), images.end());
}

}  // namespace
}  // namespace meshmorph
