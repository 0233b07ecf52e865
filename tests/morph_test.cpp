// The morph: exact ends, schedules, and the morph / verify commands end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "meshmorph/errors.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh_io.h"
#include "meshmorph/morph/morph.h"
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
  // The Khronos validator: no errors, no warnings, a morph target and an animation.
  {
    const std::string cmd = std::string("node ") + MESHMORPH_GLTF_VALIDATE + " " + glb.string() + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string text;
    char buf[4096];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) text.append(buf, n);
    const int rc = pclose(p);
    EXPECT_EQ(rc, 0) << text;
    const auto v = nlohmann::json::parse(text);
    EXPECT_EQ(v["errors"].get<int>(), 0) << text;
    EXPECT_EQ(v["warnings"].get<int>(), 0) << text;
    EXPECT_TRUE(v["morphTargets"].get<bool>());
    EXPECT_EQ(v["animations"].get<int>(), 1);
  }
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["certificate"]["holds"].get<bool>());
  EXPECT_GT(j["metamesh"]["faces"].get<std::size_t>(), 4000u);
  EXPECT_GT(j["peak_memory_mb"].get<double>(), 0.0);
  // Frames replay the schedule: the first is the source, the last the target (same positions).
  const Metamesh m = read_metamesh_ply(mm);
  const PolygonSoup f0 = read_soup(dir / "frames" / "frame_0000.obj"), f2 = read_soup(dir / "frames" / "frame_0002.obj");
  ASSERT_EQ(f0.positions.size(), m.source_position.size());
  double e0 = 0, e2 = 0;
  for (std::size_t v = 0; v < m.source_position.size(); ++v)
    e0 = std::max(e0, norm(f0.positions[v] - m.source_position[v])), e2 = std::max(e2, norm(f2.positions[v] - m.target_position[v]));
  EXPECT_LT(e0, 1e-5);  // OBJ text precision
  EXPECT_LT(e2, 1e-5);
  EXPECT_TRUE(fs::exists(dir / "frames" / "frame_0001.obj"));

  // verify: holds for the written metamesh (independently of how it was built) ...
  const auto v = test::run_cli({"verify", s, t, mm.string()});
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  // ... and not against another target, nor for a damaged copy.
  const auto other = test::run_cli({"verify", s, test::remeshed("knot1.off", 3000).string(), mm.string()});
  EXPECT_NE(other.exit_code, 0);
  Metamesh bad = m;
  std::swap(bad.faces[0][1], bad.faces[0][2]);
  write_metamesh_ply(bad, dir / "bad.ply");
  const auto b = test::run_cli({"verify", s, t, (dir / "bad.ply").string()});
  EXPECT_EQ(b.exit_code, 1);
  EXPECT_NE(b.out.find("does NOT hold"), std::string::npos);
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
      {{"morph", s, (dir / "missing.off").string(), "-o", out}, "missing.off"},
      {{"morph", s, s}, "nothing to write"},
      {{"morph", s, s, "-o", out, "--schedule", "fast"}, "schedule"},
      {{"morph", s, s, "-o", (dir / "o.obj").string()}, ".glb"},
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
