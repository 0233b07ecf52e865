// The morph: exact ends, schedules, and the morph / verify commands end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/mesh/diagnosis.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/io/ply.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh_io.h"
#include "meshmorph/morph/morph.h"
#include "meshmorph/morph/pipeline.h"
#include "gltf_validate.h"
#include "remeshed.h"
#include "run_cli.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

namespace fs = std::filesystem;

TEST(Schedule, LinearCosineAndKeyframes) {
  const Schedule lin = parse_schedule("linear"), cos = parse_schedule("cosine");
  EXPECT_EQ(lin.theta(0), 0.0);
  EXPECT_EQ(lin.theta(1), 1.0);
  EXPECT_DOUBLE_EQ(lin.theta(0.3), 0.3);
  EXPECT_EQ(cos.theta(0), 0.0);
  EXPECT_DOUBLE_EQ(cos.theta(1), 1.0);
  EXPECT_DOUBLE_EQ(cos.theta(0.5), 0.5);
  EXPECT_LT(cos.theta(0.1), 0.1);  // eases in
  const Schedule key = parse_schedule("keyframes:0:0,0.5:0.2,0.8:0.9,1:1");
  EXPECT_EQ(key.theta(0), 0.0);
  EXPECT_DOUBLE_EQ(key.theta(0.5), 0.2);
  EXPECT_DOUBLE_EQ(key.theta(1), 1.0);
  double prev = 0;
  for (int i = 1; i <= 1000; ++i) {  // monotone keys give a monotone, bounded curve (no overshoot)
    const double th = key.theta(i / 1000.0);
    EXPECT_GE(th, prev - 1e-15);
    EXPECT_LE(th, 1.0);
    prev = th;
  }
  for (const char* bad : {"", "fast", "keyframes:", "keyframes:0:0", "keyframes:0:0,0:1", "keyframes:0:0,1:2", "keyframes:0:x,1:1",
                          "keyframes:0-0,1:1"})
    EXPECT_THROW(parse_schedule(bad), InputError) << bad;
}

TEST(Morph, EndsAreExactlyTheInputs) {
  Metamesh m;
  m.source_position = {{0.1, 0.2, 0.3}, {1e-17, -3, 7.25}};
  m.target_position = {{0.7, -0.2, 1.3}, {5, 1e300, -1e-300}};
  const auto p0 = morph_positions(m, 0), p1 = morph_positions(m, 1);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(p0[i].x, m.source_position[i].x);
    EXPECT_EQ(p0[i].y, m.source_position[i].y);
    EXPECT_EQ(p0[i].z, m.source_position[i].z);
    EXPECT_EQ(p1[i].x, m.target_position[i].x);
    EXPECT_EQ(p1[i].y, m.target_position[i].y);
    EXPECT_EQ(p1[i].z, m.target_position[i].z);
  }
}

// --rigid: a remesh of the cow turned half round and moved, paired by four feature points given by
// position. The straight-line morph's middle collapses onto the turning axis (its bounding box
// half the source's diagonal); the rigid one keeps the animal whole, turned a quarter. Its ends are
// the inputs exactly, its pose at θ = 0 undoes the alignment, and its .glb (the pose animated on
// the node) passes the Khronos validator.
TEST(Morph, RigidTurnsTheSourceOntoATurnedTarget) {
  const Mesh s = load_mesh(test::data_mesh("cow.off")).mesh;
  PolygonSoup turned = read_soup(test::remeshed("cow.off"));
  for (Vec3& p : turned.positions) p = {-p.x + 0.3, p.y + 0.1, -p.z};
  const Mesh t = build_mesh(turned);
  nlohmann::json features = {{"points", nlohmann::json::array()}};
  const Vec3 at[] = {{0.5, 0.159953, -0.0102772}, {-0.5, -0.150946, 0.0181639}, {0.124742, -0.30126, 0.0878107}, {-0.35418, -0.306243, -0.101419}};
  for (const Vec3& p : at)
    features["points"].push_back({{"source_xyz", {p.x, p.y, p.z}}, {"target_xyz", {-p.x + 0.3, p.y + 0.1, -p.z}}});
  const FeaturePairs f = feature_pairs(parse_feature_file(features.dump(), "features"), s, t);
  const Correspondence c = correspond(s, t, f);
  const Metamesh m = build_metamesh(s, t, c);
  ASSERT_TRUE(certify(s, t, m).holds());
  const BoundingBox tb = t.bounding_box();
  const RigidMorph r{c.alignment, 0.5 * (tb.min + tb.max)};
  // The pose undoes the alignment at θ = 0 and is the identity at θ = 1.
  const double diag = s.bounding_box().diagonal();
  for (std::size_t i = 0; i < s.positions.size(); i += 97) {
    const Vec3 x = s.positions[i];
    EXPECT_LT(norm(apply_similarity(r.at(0), apply_similarity(c.alignment, x)) - x), 1e-12 * diag);
    EXPECT_LT(norm(apply_similarity(r.at(1), x) - x), 1e-12 * diag);
  }
  const std::size_t n = m.source_position.size();
  const auto p0 = rigid_morph_positions(m, r, std::vector<double>(n, 0.0), 0), p1 = rigid_morph_positions(m, r, std::vector<double>(n, 1.0), 1);
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_EQ(p0[i].x, m.source_position[i].x);
    ASSERT_EQ(p0[i].z, m.source_position[i].z);
    ASSERT_EQ(p1[i].y, m.target_position[i].y);
  }
  auto diagonal = [](const std::vector<Vec3>& p) {
    BoundingBox b;
    for (const Vec3& x : p) b.add(x);
    return b.diagonal();
  };
  const double straight = diagonal(morph_positions(m, 0.5)), rigid = diagonal(rigid_morph_positions(m, r, std::vector<double>(n, 0.5), 0.5));
  std::printf("  middle frame's diagonal: straight %.3f, rigid %.3f (source %.3f)\n", straight, rigid, diag);
  EXPECT_LT(straight, 0.6 * diag);
  EXPECT_GT(rigid, 0.95 * diag);
  const fs::path glb = test::temp_dir() / "rigid.glb";
  write_morph_glb(morph_glb(m, s, t, parse_schedule("cosine"), nullptr, 2, "cow-turned", "turned", &r), glb);
  test::expect_valid_glb(glb, 1);
  std::ifstream in(glb, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* path : {"\"translation\"", "\"rotation\"", "\"scale\"", "\"weights\""}) EXPECT_NE(bytes.find(path), std::string::npos) << path;
}

TEST(Spatial, RegionWeightsAndDelays) {
  const Mesh mesh = load_mesh(test::data_mesh("sphere.off")).mesh;
  const auto bb = mesh.bounding_box();
  const double diag = norm(bb.max - bb.min);
  const std::vector<double> w = region_weights(mesh, {0}, 0.1 * diag, 0.2 * diag);
  EXPECT_EQ(w[0], 1.0);
  std::size_t inside = 0, band = 0, outside = 0;
  for (std::size_t v = 0; v < w.size(); ++v) {
    const double d = norm(mesh.positions[v] - mesh.positions[0]);  // a lower bound of the path length
    EXPECT_GE(w[v], 0.0);
    EXPECT_LE(w[v], 1.0);
    if (d > 0.3 * diag) {
      EXPECT_EQ(w[v], 0.0) << v;
    }
    inside += w[v] == 1, outside += w[v] == 0, band += w[v] > 0 && w[v] < 1;
  }
  EXPECT_GT(inside, 1u);
  EXPECT_GT(band, 0u);
  EXPECT_GT(outside, 0u);

  // θ(t, i) on a two-vertex "metamesh" whose vertices are source vertices 0 (w = 1) and far (w = 0).
  std::size_t far = 0;
  while (w[far] != 0) ++far;
  Metamesh m;
  m.source_position = {mesh.positions[0], mesh.positions[far]};
  m.target_position = {Vec3{1, 2, 3}, Vec3{-1, 0.5, 2}};
  auto corner = [&](std::uint32_t v) {
    for (Face f : mesh.topology.faces()) {
      const auto c = mesh.topology.face_vertices(f);
      for (int k = 0; k < 3; ++k)
        if (c[k].idx == v) return SurfacePoint{f.idx, {k == 0 ? 1.0 : 0.0, k == 1 ? 1.0 : 0.0, k == 2 ? 1.0 : 0.0}};
    }
    return SurfacePoint{};
  };
  m.source_point = {corner(0), corner(static_cast<std::uint32_t>(far))};
  SpatialControl early{w, 0.5}, late{w, -0.5};
  const Schedule lin;
  for (const SpatialControl* c : {&early, &late}) {  // every vertex starts at the source and ends at the target
    for (double th : vertex_theta(m, mesh, lin, c, 0.0)) EXPECT_EQ(th, 0.0);
    for (double th : vertex_theta(m, mesh, lin, c, 1.0)) EXPECT_EQ(th, 1.0);
  }
  const auto e = vertex_theta(m, mesh, lin, &early, 0.3), l = vertex_theta(m, mesh, lin, &late, 0.3);
  EXPECT_DOUBLE_EQ(e[0], 0.6);  // the region runs ahead ...
  EXPECT_EQ(e[1], 0.0);         // ... the rest waits for lead = 0.5
  EXPECT_EQ(l[0], 0.0);
  EXPECT_DOUBLE_EQ(l[1], 0.6);
  const auto p = morph_positions(m, vertex_theta(m, mesh, lin, &early, 1.0));
  EXPECT_EQ(p[0].x, 1.0);
  EXPECT_EQ(p[1].y, 0.5);

  Features f;
  f.points = {0};
  f.point_names = {"nose"};
  const SpatialControl parsed = parse_spatial("feature=nose,radius=0.1,band=0.2,lead=-0.25", mesh, f);
  EXPECT_EQ(parsed.lead, -0.25);
  EXPECT_EQ(parsed.weight, w);
  for (const char* bad : {"", "feature=nose,lead=1", "feature=ear", "feature=nose,vertices=x", "radius=0.1", "feature=nose,colour=red",
                          "feature=nose,radius=abc", "feature=nose,radius=-1", "feature=nose,lead=0.2,lead=0.3", "weights=/nonexistent"})
    EXPECT_THROW(parse_spatial(bad, mesh, f), InputError) << bad;
}

// Vertex colours: each side's own at P_s and P_t (exact at the input vertices), the other side's
// where one has none, and a valid .glb with COLOR_0 and its morph-target delta.
TEST(Attributes, VertexColoursFollowBothSides) {
  PolygonSoup a = read_soup(test::data_mesh("sphere.off"));
  PolygonSoup c = read_soup(test::data_mesh("cow.off"));
  for (const Vec3& p : a.positions) a.colors.push_back({float(p.x + 0.5), float(p.y + 0.5), 0.5f, 1});
  for (const Vec3& p : c.positions) c.colors.push_back({0.2f, 0.8f, float(std::clamp(p.z + 0.5, 0.0, 1.0)), 1});
  diagnose(a), diagnose(c);
  const Mesh s = build_mesh(a), t = build_mesh(c);
  const Correspondence corr = correspond(s, t);
  const Metamesh m = build_metamesh(s, t, corr);
  const auto [cs, ct] = morph_colors(m, s, t);
  ASSERT_EQ(cs.size(), m.source_position.size());
  for (std::size_t v = 0; v < cs.size(); ++v) {
    if (m.source_vertex[v] >= 0) {
      EXPECT_EQ(cs[v], s.colors[static_cast<std::size_t>(m.source_vertex[v])]);
    }
    if (m.target_vertex[v] >= 0) {
      EXPECT_EQ(ct[v], t.colors[static_cast<std::size_t>(m.target_vertex[v])]);
    }
  }
  const Mesh plain = build_mesh(read_soup(test::data_mesh("cow.off")));
  const auto [ps, pt] = morph_colors(m, s, plain);  // the target has none: the source's on both sides
  EXPECT_EQ(ps, cs);
  EXPECT_EQ(pt, cs);
  const fs::path dir = test::temp_dir() / "colours";
  fs::create_directories(dir);
  write_soup(a, dir / "a.ply");
  write_soup(c, dir / "c.ply");
  const auto r = test::run_cli({"morph", (dir / "a.ply").string(), (dir / "c.ply").string(), "-o", (dir / "ac.glb").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  test::expect_valid_glb(dir / "ac.glb", 1);
}

TEST(MorphCli, WritesGlbMetameshFramesAndReportThatVerify) {
  const fs::path dir = test::temp_dir() / "morph_cli";
  fs::create_directories(dir / "frames");
  const std::string s = test::data_mesh("knot1.off").string(), t = test::remeshed("knot1.off", 4000).string();
  const fs::path glb = dir / "k.glb", mm = dir / "k.ply", report = dir / "r.json";
  const auto r = test::run_cli({"morph", s, t, "-o", glb.string(), "--metamesh", mm.string(), "--frames", "3", "--frames-dir",
                                (dir / "frames").string(), "--schedule", "cosine", "--report", report.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("certificate: holds"), std::string::npos) << r.out;
  EXPECT_GT(fs::file_size(glb), 1000u);
  test::expect_valid_glb(glb, 1);
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["certificate"]["holds"].get<bool>());
  EXPECT_GT(j["metamesh"]["faces"].get<std::size_t>(), 4000u);
  EXPECT_GT(j["peak_memory_mb"].get<double>(), 0.0);
  // Peak memory by the end of each stage, in order: read first, write last, never falling, the
  // last one the overall peak.
  const auto& by_stage = j["peak_memory_mb_by_stage_end"];
  ASSERT_GE(by_stage.size(), 4u);
  EXPECT_EQ(by_stage.front()["stage"], "read");
  EXPECT_EQ(by_stage.back()["stage"], "write");
  bool has_metamesh = false;
  for (std::size_t i = 1; i < by_stage.size(); ++i) {
    EXPECT_GE(by_stage[i]["mb"].get<double>(), by_stage[i - 1]["mb"].get<double>());
    has_metamesh = has_metamesh || by_stage[i]["stage"] == "metamesh";
  }
  EXPECT_TRUE(has_metamesh);
  EXPECT_NEAR(by_stage.back()["mb"].get<double>(), j["peak_memory_mb"].get<double>(), 1.0);  // (the report itself may add a little)
  // The distortion of M is reported: 1 at best (conformal), ordered mean <= p95 <= max. (Its value
  // here, mean 1.9, is far from the 1 a remesh of the same shape should give: issue 4.)
  EXPECT_GE(j["distortion"]["angle_mean"].get<double>(), 1.0);
  EXPECT_LE(j["distortion"]["angle_mean"].get<double>(), j["distortion"]["angle_p95"].get<double>());
  EXPECT_LE(j["distortion"]["angle_p95"].get<double>(), j["distortion"]["angle_max"].get<double>());
  EXPECT_GE(j["distortion"]["area_mean"].get<double>(), 0.0);
  // Frames replay the schedule: the first is the source, the last the target (same positions).
  const Mesh sm = load_mesh(s).mesh, tmesh = load_mesh(t).mesh;
  const Metamesh m = read_metamesh_ply(mm, sm, tmesh);
  const PolygonSoup f0 = read_soup(dir / "frames" / "frame_0000.obj"), f2 = read_soup(dir / "frames" / "frame_0002.obj");
  ASSERT_EQ(f0.positions.size(), m.source_position.size());
  double e0 = 0, e2 = 0;
  for (std::size_t v = 0; v < m.source_position.size(); ++v)
    e0 = std::max(e0, norm(f0.positions[v] - m.source_position[v])), e2 = std::max(e2, norm(f2.positions[v] - m.target_position[v]));
  EXPECT_LT(e0, 1e-5);  // OBJ text precision
  EXPECT_LT(e2, 1e-5);
  EXPECT_TRUE(fs::exists(dir / "frames" / "frame_0001.obj"));

  // A spatial schedule: the region around a named feature first, exported as keyframe targets.
  const fs::path features = dir / "f.json", sglb = dir / "s.glb";
  {
    std::ofstream f(features);
    f << R"({"points": [{"source": 0, "target": 0, "name": "start"}]})";
  }
  const auto sp = test::run_cli({"morph", s, s, "--features", features.string(), "--spatial", "feature=start,radius=0.2,lead=0.5", "-o",
                                 sglb.string(), "--frames", "3", "--frames-dir", (dir / "frames").string()});
  ASSERT_EQ(sp.exit_code, 0) << sp.err;
  test::expect_valid_glb(sglb, 16);
  // --rigid with a spatial schedule: the pose animated beside the keyframe targets, valid too.
  const fs::path rglb = dir / "r.glb";
  const auto rg = test::run_cli({"morph", s, t, "--features", features.string(), "--spatial", "feature=start,radius=0.2,lead=0.5", "--rigid",
                                 "-o", rglb.string(), "-q"});
  ASSERT_EQ(rg.exit_code, 0) << rg.err;
  test::expect_valid_glb(rglb, 16);

  // verify: holds for the written metamesh (independently of how it was built) ...
  const auto v = test::run_cli({"verify", s, t, mm.string()});
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  // ... and not against another target, nor for a damaged copy.
  const auto other = test::run_cli({"verify", s, test::remeshed("knot1.off", 3000).string(), mm.string()});
  EXPECT_NE(other.exit_code, 0);
  Metamesh bad = m;
  std::swap(bad.faces[0][1], bad.faces[0][2]);
  write_metamesh_ply(bad, sm, tmesh, dir / "bad.ply");
  const auto b = test::run_cli({"verify", s, t, (dir / "bad.ply").string()});
  EXPECT_EQ(b.exit_code, 1);
  EXPECT_NE(b.out.find("does NOT hold"), std::string::npos);
}

// Shapes this different map one way and not the other: cow's base domain traced onto hand refines
// it past the budget, hand's onto cow does not. The morph turns round (M⁻¹ from hand's MAPS, the
// metamesh's sides exchanged), says so, and is certified against source and target as given.
TEST(MorphCli, TurnsRoundWhenTheMapFailsOneWay) {
  const fs::path dir = test::temp_dir() / "turn_round";
  fs::create_directories(dir / "frames");
  const std::string s = test::data_mesh("cow.off").string(), t = test::data_mesh("hand.off").string();
  const fs::path glb = dir / "m.glb", mm = dir / "m.ply", report = dir / "r.json";
  const auto r = test::run_cli({"morph", s, t, "-o", glb.string(), "--metamesh", mm.string(), "--report", report.string(), "--rigid",
                                "--frames", "2", "--frames-dir", (dir / "frames").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("certificate: holds"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("too distorted"), std::string::npos) << r.err;  // why the first way failed
  EXPECT_NE(r.err.find("made from " + t + " to " + s + " instead"), std::string::npos) << r.err;
  test::expect_valid_glb(glb, 1);
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["correspondence"]["direction"], "target to source");
  EXPECT_GT(j["seconds"]["forward_attempt"].get<double>(), 0.0);
  EXPECT_TRUE(j["certificate"]["holds"].get<bool>());
  // The metamesh file is the pair's as given: verify holds for cow -> hand, and not with the sides
  // exchanged.
  EXPECT_EQ(test::run_cli({"verify", s, t, mm.string()}).exit_code, 0);
  EXPECT_NE(test::run_cli({"verify", t, s, mm.string()}).exit_code, 0);
  // The frames start at cow and end at hand, every input vertex where it is.
  const Mesh cow = load_mesh(s).mesh, hand = load_mesh(t).mesh;
  const Metamesh m = read_metamesh_ply(mm, cow, hand);
  const PolygonSoup f0 = read_soup(dir / "frames" / "frame_0000.obj"), f1 = read_soup(dir / "frames" / "frame_0001.obj");
  ASSERT_EQ(f0.positions.size(), m.source_position.size());
  std::size_t cow_vertices = 0, hand_vertices = 0;
  for (std::size_t v = 0; v < m.source_position.size(); ++v) {
    EXPECT_LT(norm(f0.positions[v] - m.source_position[v]), 1e-5);
    EXPECT_LT(norm(f1.positions[v] - m.target_position[v]), 1e-5);
    if (m.source_vertex[v] >= 0) {
      ++cow_vertices;
      EXPECT_EQ(m.source_position[v], cow.positions[m.source_vertex[v]]);
    }
    if (m.target_vertex[v] >= 0) {
      ++hand_vertices;
      EXPECT_EQ(m.target_position[v], hand.positions[m.target_vertex[v]]);
    }
  }
  EXPECT_EQ(cow_vertices, cow.positions.size());
  EXPECT_EQ(hand_vertices, hand.positions.size());

  // A target oriented the other way round (every face turned): the metamesh made from it would be
  // oriented as it, against the source; it is turned to the source's, and certified.
  // (cactus -> sphere966 turns round for distortion, docs/morph.md.)
  PolygonSoup turned = read_soup(test::data_mesh("sphere966.off"));
  for (auto& f : turned.triangles) std::swap(f[1], f[2]);
  const Mesh inward = build_mesh(turned), cactus = load_mesh(test::data_mesh("cactus.off")).mesh;
  const MorphRun in_run = run_morph(cactus, inward, {});
  EXPECT_TRUE(in_run.reversed);
  EXPECT_TRUE(in_run.certificate.holds()) << (in_run.certificate.failures.empty() ? "" : in_run.certificate.failures[0]);
  EXPECT_FALSE(in_run.certificate.source.reversed);
  EXPECT_TRUE(in_run.certificate.target.reversed);

  // A run tied to the source's base domain does not turn round: it fails as the first way did.
  MorphRunOptions tied;
  tied.keep_state = true;
  EXPECT_THROW(run_morph(cow, hand, {}, tied), SolverError);
}

// The map is sensitive to the alignment: bear -> cow's correspondence from ICP's principal-axes
// start (the one its residuals choose) makes a metamesh that is not certified either way round;
// the morph then tries both ways again from the meshes as given, and that one holds. So it does
// for a certified metamesh more than four times the estimate, keeping the smaller. Each start can
// be asked for alone.
TEST(Morph, NotCertifiedEitherWayTriesICPsOtherStart) {
  const Mesh bear = load_mesh(test::data_mesh("bear.off")).mesh, cow = load_mesh(test::data_mesh("cow.off")).mesh;
  const MorphRun run = run_morph(bear, cow, {});
  EXPECT_TRUE(run.second_start);
  EXPECT_EQ(run.correspondence.stats.alignment, "icp");
  EXPECT_NE(run.forward_failure.find("pca+icp"), std::string::npos) << run.forward_failure;
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  // Certified but far larger than the estimate: spool -> sphere966 from the principal axes makes
  // 9.3 times it, from the meshes as given 1.9 times; the smaller is kept.
  const Mesh sphere = load_mesh(test::data_mesh("sphere966.off")).mesh, spool = load_mesh(test::data_mesh("spool.off")).mesh;
  const MorphRun large = run_morph(spool, sphere, {});
  EXPECT_TRUE(large.second_start);
  EXPECT_TRUE(large.certificate.holds());
  EXPECT_LT(large.metamesh.faces.size(), 4 * large.metamesh_stats.estimate_faces);
  EXPECT_NE(large.forward_failure.find("times the estimate"), std::string::npos) << large.forward_failure;
  // (A pair certified at once, within four times the estimate, does not try the other start.)
  const MorphRun once = run_morph(sphere, cow, {});
  EXPECT_FALSE(once.second_start);
  EXPECT_TRUE(once.certificate.holds());
  for (const auto start : {CorrespondOptions::AlignmentStart::as_given, CorrespondOptions::AlignmentStart::principal_axes}) {
    CorrespondOptions o;
    o.alignment_start = start;
    const Correspondence c = correspond(sphere, cow, {}, {}, o);
    EXPECT_EQ(c.stats.alignment, start == CorrespondOptions::AlignmentStart::as_given ? "icp" : "pca+icp");
  }
}

// Feature points on dissimilar shapes (cow -> dino, six: nose, tail tip, hooves against hands and
// feet): the map without lines winds its paths past eight times the inputs' faces, so the morph
// joins the points by five lines and cuts both shapes open along them into one disk — certified,
// within ten times the estimate (without lines: 2.25M faces, 39 times), the report naming the
// lines. With join_points the joined lines come first, to the same morph.
TEST(Morph, FeaturePointsOnDissimilarShapesAreJoinedByLines) {
  const Mesh cow = load_mesh(test::data_mesh("cow.off")).mesh, dino = load_mesh(test::data_mesh("dino.off")).mesh;
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/cow-dino.features.json"), cow, dino);
  const MorphRun run = run_morph(cow, dino, f);
  ASSERT_EQ(run.joined_lines.size(), 5u);
  EXPECT_NE(run.forward_failure.find("without lines"), std::string::npos) << run.forward_failure;
  EXPECT_EQ(run.correspondence.stats.initial, "disk");
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_EQ(run.certificate.feature_mismatches, 0u);
  // (8.3 times the estimate, 481k faces, until the disk start's paths were its segments exactly.)
  EXPECT_LT(run.metamesh.faces.size(), 2 * run.metamesh_stats.estimate_faces);
  nlohmann::json r;
  add_run_to_report(run, r);
  EXPECT_EQ(r["correspondence"]["exact_paths"], run.correspondence.stats.exact_paths);
  ASSERT_TRUE(r["correspondence"].contains("joined_lines"));
  EXPECT_EQ(r["correspondence"]["joined_lines"].size(), 5u);
  MorphRunOptions first;
  first.join_points = true;
  const MorphRun asked = run_morph(cow, dino, f, first);
  EXPECT_EQ(asked.joined_lines.size(), 5u);
  EXPECT_TRUE(asked.certificate.holds());
  EXPECT_EQ(asked.metamesh.faces.size(), run.metamesh.faces.size());
}

// Shapes of genus 3 with one feature point each (examples/helmet-elephant.features.json, their
// highest vertices): without lines the map cannot be traced either way; the morph joins the point
// handle by handle — two loops per handle, a new point for each handle after the first, linked —
// from whichever side finds room for them (helmet's own join does not, elephant's does), and
// the morph is certified from one disk with every feature exact.
TEST(Morph, AGenus3PairWithOnePointIsJoinedHandleByHandle) {
  const Mesh helmet = load_mesh(test::data_mesh("helmet.off")).mesh, elephant = load_mesh(test::data_mesh("elephant.off")).mesh;
  const FeaturePairs f = feature_pairs(read_feature_file(std::string(MESHMORPH_SOURCE_DIR) + "/examples/helmet-elephant.features.json"), helmet, elephant);
  ASSERT_EQ(f.source.points.size(), 1u);
  const MorphRun run = run_morph(helmet, elephant, f);
  ASSERT_EQ(run.joined_lines.size(), 8u);  // (3g - 1)
  EXPECT_NE(run.forward_failure.find("without lines"), std::string::npos) << run.forward_failure;
  EXPECT_EQ(run.correspondence.stats.initial, "disk");
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_EQ(run.certificate.feature_mismatches, 0u);
  EXPECT_EQ(run.certificate.euler_characteristic, -4);
}

// plane, a flat square, once lost its corners into flat base faces (MAPS: test
// Maps.ASquareCornerIsNotRemovedIntoAFlatFace), and its morphs against other disks failed their
// certificate — two crossings of the map on one target point: lion-head -> plane and plane <->
// mushroom not positive at P_t — or came out far too large (plane -> lion-head 9.8M faces, 187
// times the estimate, plane <-> mannequin-devil 930k) until fallbacks (the closest points' start,
// a larger base domain) found a map. Now every one is certified from the disk start near the
// estimate, with the default base domain, either way round.
TEST(Morph, APlaneAgainstOtherDisksIsCertifiedFromTheDiskStart) {
  const Mesh plane = load_mesh(test::data_mesh("plane.off")).mesh;
  for (const char* name : {"lion-head.off", "mushroom.off"}) {
    const Mesh other = load_mesh(test::data_mesh(name)).mesh;
    for (const bool from_plane : {true, false}) {
      SCOPED_TRACE(std::string(from_plane ? "plane -> " : "to plane from ") + name);
      const MorphRun run = from_plane ? run_morph(plane, other, {}) : run_morph(other, plane, {});
      EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
      EXPECT_EQ(run.correspondence.stats.initial, "disk");
      const Mesh& mapped = from_plane != run.reversed ? plane : other;  // (whose MAPS the correspondence has)
      EXPECT_EQ(run.correspondence.source_param.base.vertex.size(), default_base_size(mapped.positions.size()));
      EXPECT_EQ(run.forward_failure.find("base domain"), std::string::npos) << run.forward_failure;
      EXPECT_LT(double(run.metamesh.faces.size()), 1.5 * double(run.metamesh_stats.estimate_faces));
    }
  }
}

// triceratops -> dino (closed genus 0, no features, the spherical start): the first way's metamesh
// is certified at 1.78M faces, 30 times the estimate; made the other way round too (its map
// inserting at most twice the vertices, its overlay stopped past the first's faces) it is 1.29M,
// and that is kept. (Until the disk start's paths were its segments exactly, blob <->
// oblong-shuffled, two disks, showed it: 1.36M faces one way, 580k the other; both 13.7k now.)
TEST(Morph, AMetameshFarLargerThanTheEstimateIsMadeTheOtherWayRoundToo) {
  const Mesh tri = load_mesh(test::data_mesh("triceratops.off")).mesh, dino = load_mesh(test::data_mesh("dino.off")).mesh;
  const MorphRun run = run_morph(tri, dino, {});
  EXPECT_TRUE(run.reversed);
  EXPECT_NE(run.forward_failure.find("the metamesh is "), std::string::npos) << run.forward_failure;
  EXPECT_NE(run.forward_failure.find(" times the estimate"), std::string::npos) << run.forward_failure;
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_LT(run.metamesh.faces.size(), 1'500'000u);
}

// Disks from the disk start, no features. mannequin-devil -> plane: the first map, aligned by the
// principal axes, is certified at 262k faces, 3.8 times the estimate; made the other way round
// from the same start (not the turned-round pair's own choice, the meshes as given: 299k) it is
// 55k, 0.8 times, and kept. nefertiti -> plane is made the other way round for the first way's
// distortion, 27.8k faces, past 3 times the estimate; the first way's map then gives 14.9k, and
// that is kept.
TEST(Morph, DisksPastThreeTimesTheEstimateAreMadeTheOtherWayRoundToo) {
  const Mesh mannequin = load_mesh(test::data_mesh("mannequin-devil.off")).mesh, plane = load_mesh(test::data_mesh("plane.off")).mesh,
             nefertiti = load_mesh(test::data_mesh("nefertiti.off")).mesh;
  const MorphRun a = run_morph(mannequin, plane, {});
  EXPECT_EQ(a.correspondence.stats.initial, "disk");
  EXPECT_TRUE(a.reversed);
  EXPECT_NE(a.forward_failure.find("the metamesh is "), std::string::npos) << a.forward_failure;
  EXPECT_TRUE(a.certificate.holds()) << (a.certificate.failures.empty() ? "" : a.certificate.failures[0]);
  EXPECT_LT(double(a.metamesh.faces.size()), 1.5 * double(a.metamesh_stats.estimate_faces));
  const MorphRun b = run_morph(nefertiti, plane, {});
  EXPECT_FALSE(b.reversed);
  EXPECT_NE(b.forward_failure.find("made from target to source, the metamesh is "), std::string::npos) << b.forward_failure;
  EXPECT_NE(b.forward_failure.find("made from source to target after all"), std::string::npos) << b.forward_failure;
  EXPECT_TRUE(b.certificate.holds()) << (b.certificate.failures.empty() ? "" : b.certificate.failures[0]);
  EXPECT_LT(double(b.metamesh.faces.size()), 3.0 * double(b.metamesh_stats.estimate_faces));
}

// Spheres with seven holes (holes -> pig), no features: without lines the map winds (certified
// at 1.13M faces, 42 times the crossing estimate, when let run); the morph joins the loops by six
// paths, whose ends become feature points, and is certified from one disk at under a tenth of that.
TEST(Morph, ShapesWithSevenHolesAreJoinedLoopToLoop) {
  const Mesh holes = load_mesh(test::data_mesh("holes.off")).mesh, pig = load_mesh(test::data_mesh("pig.off")).mesh;
  const MorphRun run = run_morph(holes, pig, {});
  ASSERT_EQ(run.joined_lines.size(), 6u);
  EXPECT_NE(run.forward_failure.find("without lines"), std::string::npos) << run.forward_failure;
  EXPECT_EQ(run.correspondence.stats.initial, "disk");
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_EQ(run.certificate.feature_mismatches, 0u);
  EXPECT_EQ(run.certificate.euler_characteristic, -5);
  EXPECT_EQ(run.certificate.boundary_loops, 7u);
  EXPECT_LT(double(run.metamesh.faces.size()), 10.0 * double(run.metamesh_stats.estimate_faces));
}

// A coarse shape with handles (3torus: 19 vertices, 46 triangles, genus 3) against helmet, one
// point each: its points cannot be joined (six loops apart do not fit), so the morph refines it
// (the same surface: flat to 2944 faces, 187k metamesh faces, 8 times the estimate; within its
// faces to 3044, 73.8k faces, 4.7 times, and to 5992, 75.7k, 3.3 times: the smallest kept), joins
// the points there and maps the metamesh back: every metamesh point in a face of 3torus as given,
// its input vertices among its 19, and the certificate, against the inputs as given, holds.
TEST(Morph, ACoarseShapeWithHandlesIsRefinedForTheJoinedLines) {
  const Mesh helmet = load_mesh(test::data_mesh("helmet.off")).mesh, torus3 = load_mesh(test::data_mesh("3torus.off")).mesh;
  FeaturePairs f;
  f.source.points = {static_cast<std::uint32_t>(std::max_element(helmet.positions.begin(), helmet.positions.end(), [](Vec3 a, Vec3 b) { return a.z < b.z; }) - helmet.positions.begin())};
  f.target.points = {static_cast<std::uint32_t>(std::max_element(torus3.positions.begin(), torus3.positions.end(), [](Vec3 a, Vec3 b) { return a.z < b.z; }) - torus3.positions.begin())};
  EXPECT_FALSE(join_feature_points(helmet, torus3, f).has_value());
  const MorphRun run = run_morph(helmet, torus3, f);
  EXPECT_EQ(run.refined_inputs, "within their faces: target 46 -> 3044 faces");
  EXPECT_LT(run.metamesh.faces.size(), 100000u);
  EXPECT_EQ(run.joined_lines.size(), 8u);
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_EQ(run.certificate.euler_characteristic, -4);
  std::vector<char> seen(torus3.positions.size(), 0);
  for (std::size_t v = 0; v < run.metamesh.target_point.size(); ++v) {
    ASSERT_LT(run.metamesh.target_point[v].face, torus3.topology.n_faces());
    ASSERT_LT(run.metamesh.target_vertex[v], std::int32_t(torus3.positions.size()));
    if (run.metamesh.target_vertex[v] >= 0) seen[std::size_t(run.metamesh.target_vertex[v])] = 1;
    EXPECT_LT(norm(surface_position(torus3, run.metamesh.target_point[v]) - run.metamesh.target_position[v]), 1e-12);
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), std::ptrdiff_t(torus3.positions.size()));
  for (std::uint32_t face : run.metamesh.target_face) ASSERT_LT(face, torus3.topology.n_faces());
  nlohmann::json r;
  add_run_to_report(run, r);
  EXPECT_EQ(r["correspondence"]["refined_inputs"], run.refined_inputs);
}

// mpi_triang (a CAD torus of 180 faces, fans of long slivers: one 1 long and 3e-7 high, 14 from
// the origin) and hole (a torus of 40), one point each: not mapped as given, mapped between both
// refined flat (each sliver into four slivers) and certified against the inputs as given, within
// 4 times the estimate. Until the disk start's paths were its segments exactly the paths on the
// flat refinement could not be laid, and refined within their faces the metamesh had 57.7k faces;
// now 47.7k, and the certificate holds on those slivers because a metamesh vertex on an edge that
// borders one is the double nearest the edge's line (rounded per coordinate, the faces tiling a
// sliver missed its area by up to 1.8e-9 of it).
TEST(Morph, CoarseSliversAreMappedOnTheirRefinement) {
  const Mesh mpi = load_mesh(test::data_mesh("mpi_triang.off")).mesh, hole = load_mesh(test::data_mesh("hole.off")).mesh;
  FeaturePairs f;
  f.source.points = {19};
  f.target.points = {13};
  const MorphRun run = run_morph(mpi, hole, f);
  EXPECT_EQ(run.refined_inputs, "flat: source 180 -> 2880 faces, target 40 -> 2560 faces");
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_LE(run.certificate.source.max_area_error, 1e-9);
  EXPECT_EQ(run.certificate.euler_characteristic, 0);
  EXPECT_EQ(run.certificate.feature_mismatches, 0u);
  EXPECT_LT(double(run.metamesh.faces.size()), 4.0 * double(run.metamesh_stats.estimate_faces));
  EXPECT_NE(run.forward_failure.find("on the inputs as given the map failed"), std::string::npos) << run.forward_failure;
  EXPECT_GT(run.correspondence.stats.exact_paths, run.correspondence.stats.paths / 2);
  for (std::size_t v = 0; v < run.metamesh.source_point.size(); ++v) {
    ASSERT_LT(run.metamesh.source_point[v].face, mpi.topology.n_faces());
    ASSERT_LT(run.metamesh.target_point[v].face, hole.topology.n_faces());
  }
}

// elephant-with-holes (genus 3, 106 boundary loops, no partner in libcgal-demo) against itself:
// certified with its Euler characteristic and loops (before the MAPS fix of a boundary vertex's
// closing edge, docs/maps.md: an internal error of Π⁻¹).
TEST(Morph, AShapeWithHandlesAndManyHolesAgainstItself) {
  const Mesh m = load_mesh(test::data_mesh("elephant-with-holes.off")).mesh;
  const MorphRun run = run_morph(m, m, {});
  EXPECT_TRUE(run.certificate.holds()) << (run.certificate.failures.empty() ? "" : run.certificate.failures[0]);
  EXPECT_EQ(run.certificate.euler_characteristic, -110);
  EXPECT_EQ(run.certificate.boundary_loops, 106u);
  EXPECT_LT(double(run.metamesh.faces.size()), 4.0 * double(run.metamesh_stats.estimate_faces));
}

// The inverse of the alignment (the rigid morph of a turned-round run uses it).
TEST(Morph, InverseSimilarityUndoesIt) {
  Similarity a;
  const double c = std::cos(0.7), sn = std::sin(0.7);
  a.rotation = {c, -sn, 0, sn * 0.6, c * 0.6, -0.8, sn * 0.8, c * 0.8, 0.6};  // a turn about z, then about x
  a.scale = 2.5;
  a.translation = {1, -2, 0.5};
  const Similarity b = inverse_similarity(a);
  for (const Vec3 x : {Vec3{0, 0, 0}, Vec3{1, 2, 3}, Vec3{-0.3, 7, 1e-3}}) {
    EXPECT_LT(norm(apply_similarity(b, apply_similarity(a, x)) - x), 1e-12);
    EXPECT_LT(norm(apply_similarity(a, apply_similarity(b, x)) - x), 1e-12);
  }
}

// The metamesh PLY names input vertices by their ids in the files, also when a file has vertices
// no face uses (Mesh ids differ then), and verify reads them back.
TEST(MorphCli, MetameshPlyUsesFileVertexIds) {
  const fs::path dir = test::temp_dir() / "file_ids";
  fs::create_directories(dir);
  PolygonSoup soup = read_soup(test::data_mesh("sphere.off"));
  soup.positions.insert(soup.positions.begin(), Vec3{9, 9, 9});  // file vertex 0: used by no face
  for (auto& t : soup.triangles)
    for (auto& v : t) ++v;
  write_soup(soup, dir / "s.off");
  const std::string s = (dir / "s.off").string(), t = test::data_mesh("cow.off").string(), mm = (dir / "m.ply").string();
  ASSERT_EQ(test::run_cli({"morph", s, t, "--metamesh", mm}).exit_code, 0);
  const PlyData ply = read_ply(MappedFile(mm).data(), mm);
  const auto& ids = ply.find("vertex")->find("source_vertex")->values;
  EXPECT_EQ(*std::max_element(ids.begin(), ids.end()), double(soup.positions.size() - 1));
  EXPECT_EQ(std::count(ids.begin(), ids.end(), 0.0), 0);
  const auto v = test::run_cli({"verify", s, t, mm});
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
}

TEST(MorphCli, BadInputIsOneLineAndExitCode2) {
  const fs::path dir = test::temp_dir() / "morph_bad";
  fs::create_directories(dir);
  const std::string s = test::data_mesh("knot1.off").string(), cow = test::data_mesh("cow.off").string();
  const std::string out = (dir / "o.glb").string();
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"morph", s, cow, "-o", out}, "genus"},
      // (Four faces of no area: the metamesh faces over them could not be positive.)
      {{"morph", test::data_mesh("degtri_sliding.off").string(), test::data_mesh("nefertiti.off").string(), "-o", out},
       "degtri_sliding.off, line 13) has 4 degenerate faces (no area: face 2, 3, 4, 5)"},
      {{"morph", s, (dir / "missing.off").string(), "-o", out}, "missing.off"},
      {{"morph", s, s}, "nothing to write"},
      {{"morph", s, s, "-o", out, "--schedule", "fast"}, "schedule"},
      {{"morph", s, s, "-o", (dir / "o.obj").string()}, ".glb"},
      {{"morph", s, s, "-o", out, "--spatial", "feature=nose"}, "no source feature point is named 'nose'"},
      {{"morph", s, s, "-o", out, "--spatial", "vertices=" + (dir / "none.txt").string()}, "none.txt"},
      {{"morph", s, s, "--metamesh", s}, "input"},
      {{"morph", s, s, "--frames", "3", "--frames-dir", (dir / "nodir").string()}, "does not exist"},
      {{"morph", s, s, "--frames", "3"}, "go together"},
      {{"verify", s, s, s}, "not a PLY"},
  };
  for (const auto& c : cases) {
    const auto r = test::run_cli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args[0] << " " << c.says << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace meshmorph
