// The meshmorph command as a user runs it: every bad-input class gets exit code 2 and one line on
// stderr naming the file (and the line, in text formats) and what is wrong; conventions of --help,
// --version, --json, --quiet; the morphability verdict of `check`.
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "meshmorph/io/mesh_io.h"
#include "run_cli.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

namespace fs = std::filesystem;
using test::data_mesh;
using test::run_cli;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("meshmorph-cli-test-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name, const std::string& content) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p.string();
  }
  std::string soup_file(const std::string& name, const PolygonSoup& s) {
    const fs::path p = dir_ / name;
    write_soup(s, p);
    return p.string();
  }
  // Exit code 2, nothing on stdout, exactly one line on stderr naming the file, the line (when
  // given) and containing `reason`.
  void expect_bad_input(const std::vector<std::string>& args, const std::string& path, long line, const std::string& reason) {
    const test::CliResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    const auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << r.err;
    const std::string& l = lines[0];
    EXPECT_EQ(l.rfind("meshmorph: error: ", 0), 0u) << l;
    EXPECT_NE(l.find(path), std::string::npos) << l;
    if (line > 0) {
      EXPECT_NE(l.find(path + ":" + std::to_string(line) + ":"), std::string::npos) << l;
    }
    EXPECT_NE(l.find(reason), std::string::npos) << "expected '" << reason << "' in: " << l;
  }
  fs::path dir_;
};

TEST_F(CliTest, MissingFile) { expect_bad_input({"info", (dir_ / "nope.obj").string()}, (dir_ / "nope.obj").string(), 0, "no such file"); }

TEST_F(CliTest, UnreadableFile) {
  const std::string p = file("secret.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ::chmod(p.c_str(), 0);
  ::chmod(dir_.c_str(), 0755);
  // As root every file is readable: drop to the nobody user to see the refusal.
  const auto r = getuid() == 0 ? run_cli({"info", p}, {"setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"}) : run_cli({"info", p});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_EQ(r.err_lines()[0], "meshmorph: error: " + p + ": permission denied");
}

TEST_F(CliTest, Directory) {
  fs::create_directories(dir_ / "d.obj");
  expect_bad_input({"info", (dir_ / "d.obj").string()}, (dir_ / "d.obj").string(), 0, "is a directory");
}

TEST_F(CliTest, EmptyFile) {
  for (const char* name : {"e.obj", "e.off", "e.ply", "e.stl"}) {
    const std::string p = file(name, "");
    expect_bad_input({"info", p}, p, 0, "empty file");
  }
}

TEST_F(CliTest, UnknownExtension) {
  const std::string p = file("m.xyz", "v 0 0 0\n");
  expect_bad_input({"info", p}, p, 0, "unknown extension '.xyz'");
}

TEST_F(CliTest, TruncatedFiles) {
  std::string p = file("t.off", "OFF\n4 2 0\n0.000000000 0.000000000 0.000000000\n1.000000000 0.000000000 0.000000000\n");
  expect_bad_input({"info", p}, p, 0, "truncated: expected 4 vertices, found 2");
  p = file("t2.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_bad_input({"info", p}, p, 0, "truncated: expected 2 faces, found 1");
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  ply += std::string(12 * 10, '\0');
  p = file("t.ply", ply);
  expect_bad_input({"info", p}, p, 0, "truncated: element 'vertex' declares 100 entries");
  std::string stl(80, ' ');
  const std::uint32_t n = 100;
  stl.append(reinterpret_cast<const char*>(&n), 4);
  stl += std::string(50 * 10, '\0');
  p = file("t.stl", stl);
  expect_bad_input({"info", p}, p, 0, "truncated: binary STL header declares 100 triangles");
}

TEST_F(CliTest, WrongElementCounts) {
  std::string p = file("c.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n");
  expect_bad_input({"info", p}, p, 6, "face declares 4 vertices but lists 3");
  p = file("c2.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n");
  expect_bad_input({"info", p}, p, 4, "vertex line has 2 values, expected 3");
  p = file("c3.off", "OFF\n99999999 1 0\n0 0 0\n");
  expect_bad_input({"info", p}, p, 2, "truncated: declares 99999999 vertices and 1 faces, more than a file of 23 bytes can hold");
  p = file("c.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  expect_bad_input({"info", p}, p, 0, "truncated: missing face 0 of 1");
  p = file("c.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
  expect_bad_input({"info", p}, p, 3, "face has 2 vertices");
}

TEST_F(CliTest, NonNumericTokens) {
  std::string p = file("n.obj", "v 0 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3\n");
  expect_bad_input({"info", p}, p, 2, "non-numeric token 'abc' in vertex coordinates");
  p = file("n.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 x 2\n");
  expect_bad_input({"info", p}, p, 6, "non-numeric token 'x' in face vertex index");
  p = file("n.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 1.5.2 0\n");
  expect_bad_input({"info", p}, p, 8, "non-numeric token '1.5.2' in y");
  p = file("n2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3x\n");
  expect_bad_input({"info", p}, p, 4, "non-numeric token '3x' in vertex index");
}

TEST_F(CliTest, NotFiniteCoordinates) {
  std::string p = file("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  expect_bad_input({"info", p}, p, 2, "vertex coordinates 'nan' is not finite");
  p = file("inf.off", "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n");
  expect_bad_input({"info", p}, p, 4, "'inf' is not finite");
  std::string stl(80, ' ');
  const std::uint32_t n = 1;
  stl.append(reinterpret_cast<const char*>(&n), 4);
  float rec[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, std::numeric_limits<float>::quiet_NaN(), 0};
  stl.append(reinterpret_cast<const char*>(rec), 48);
  stl.append(2, '\0');
  p = file("nan.stl", stl);
  expect_bad_input({"info", p}, p, 0, "triangle 0 has a coordinate that is not finite");
}

TEST_F(CliTest, FaceIndexOutOfRange) {
  std::string p = file("r.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  expect_bad_input({"info", p}, p, 4, "vertex index 9 out of range (the file has 3 vertices)");
  p = file("r2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n");
  expect_bad_input({"info", p}, p, 4, "vertex index -4 out of range");
  p = file("r.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  expect_bad_input({"info", p}, p, 6, "vertex index 3 out of range");
  p = file("r0.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  expect_bad_input({"info", p}, p, 4, "OBJ indices start at 1");
}

TEST_F(CliTest, FaceRepeatingAVertex) {
  std::string p = file("d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n");
  expect_bad_input({"info", p}, p, 4, "face repeats vertex 2");
  p = file("d.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2 1\n");
  expect_bad_input({"info", p}, p, 6, "face repeats vertex 1");
}

TEST_F(CliTest, NonManifoldEdgeAndVertex) {
  std::string p = file("nme.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n");
  expect_bad_input({"info", p}, p, 0, "1 non-manifold edge (shared by more than two faces; vertex ids 0-1)");
  p = file("nmv.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv -1 0 0\nv -1 -1 0\nf 1 2 3\nf 1 4 5\n");
  expect_bad_input({"info", p}, p, 0, "1 non-manifold vertex (faces around it form more than one fan; vertex ids 0)");
  // The morph commands refuse them too.
  expect_bad_input({"check", p, data_mesh("cow.off").string()}, p, 0, "non-manifold vertex");
}

TEST_F(CliTest, NonOrientableSurface) {
  const std::string p = soup_file("moebius.obj", test::moebius(12));
  expect_bad_input({"info", p}, p, 0, "the surface is not orientable");
}

TEST_F(CliTest, InconsistentOrientationIsRepairedWithAWarning) {
  PolygonSoup s = read_soup(data_mesh("cow.off"));
  for (std::size_t f = 0; f < s.triangles.size(); f += 7) std::swap(s.triangles[f][1], s.triangles[f][2]);
  const std::string p = soup_file("flipped.obj", s);
  auto r = run_cli({"info", p});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find("meshmorph: warning: " + p + ": orientation was inconsistent; 830 faces would be flipped"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("genus                 0"), std::string::npos) << r.out;
  r = run_cli({"check", p, data_mesh("bull.off").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run_cli({"--quiet", "info", p});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.err, "");
  r = run_cli({"info", p, "-q"});  // global options may follow the subcommand
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.err, "");
}

TEST_F(CliTest, SeveralComponentsCannotBeMorphed) {
  const std::string bones = data_mesh("bones.off").string();
  const auto r = run_cli({"check", bones, data_mesh("cow.off").string()});
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_EQ(r.err_lines()[0],
            "meshmorph: error: not morphable: source has 26 connected components, target has 1 connected component: a morph needs one "
            "component on each side");
  // info reports them and succeeds: several components are a fact, not a defect.
  const auto i = run_cli({"info", bones});
  EXPECT_EQ(i.exit_code, 0);
  EXPECT_NE(i.out.find("components            26"), std::string::npos) << i.out;
}

TEST_F(CliTest, GarbageFilesFailFastWithBoundedMemory) {
  // The bound is on what the input costs: above what reading a small mesh takes (under ASan that
  // alone is about 80 MiB of shadow memory and quarantine).
  const long base_kb = run_cli({"info", data_mesh("sphere.off").string()}).max_rss_kb;
  const long bound_kb = base_kb + 48 * 1024;
  std::printf("  a small mesh: %ld KiB\n", base_kb);
  // 1 GiB files: a few MiB of random bytes, then a hole (sparse, so the test costs no disk).
  std::mt19937 rng(1);
  std::string junk(4 << 20, '\0');
  for (auto& c : junk) c = static_cast<char>(rng());
  for (const char* name : {"g.obj", "g.off", "g.ply", "g.stl"}) {
    const std::string p = file(name, junk);
    fs::resize_file(p, std::uintmax_t{1} << 30);
    const auto r = run_cli({"info", p});
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.err;
    EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
    EXPECT_NE(r.err.find(p), std::string::npos) << r.err;
    EXPECT_LT(r.max_rss_kb, bound_kb) << name << " used " << r.max_rss_kb << " KiB";
  }
  // Text that looks fine but never ends its line.
  const std::string p = file("long.obj", "v 0 0 0 ");
  fs::resize_file(p, std::uintmax_t{1} << 30);
  const auto r = run_cli({"info", p});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_LT(r.max_rss_kb, bound_kb);
}

TEST_F(CliTest, InputsAreNeverModified) {
  const fs::path cow = data_mesh("cow.off");
  const auto before = fs::last_write_time(cow);
  const auto size = fs::file_size(cow);
  PolygonSoup s = read_soup(cow);
  for (std::size_t f = 0; f < s.triangles.size(); f += 3) std::swap(s.triangles[f][1], s.triangles[f][2]);
  const std::string flipped = soup_file("flipped.off", s);
  std::ifstream in(flipped, std::ios::binary);
  const std::string content(std::istreambuf_iterator<char>(in), {});
  EXPECT_EQ(run_cli({"info", cow.string()}).exit_code, 0);
  EXPECT_EQ(run_cli({"check", flipped, cow.string()}).exit_code, 0);
  EXPECT_EQ(fs::last_write_time(cow), before);
  EXPECT_EQ(fs::file_size(cow), size);
  std::ifstream in2(flipped, std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in2), {}), content) << "the repair happens in memory only";
}

TEST_F(CliTest, CheckNamesBothGenera) {
  const auto r = run_cli({"check", data_mesh("cow.off").string(), data_mesh("elk.off").string()});
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_EQ(r.err_lines()[0], "meshmorph: error: not morphable: source has genus 0, target has genus 1: a morph needs the same genus");
  EXPECT_NE(r.out.find("morphable: no: source has genus 0, target has genus 1"), std::string::npos);
  const auto ok = run_cli({"check", data_mesh("cow.off").string(), data_mesh("bull.off").string()});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("morphable: yes"), std::string::npos);
  EXPECT_EQ(ok.err, "");
  const auto loops = run_cli({"check", data_mesh("mannequin-devil.off").string(), data_mesh("head.off").string()});
  EXPECT_EQ(loops.exit_code, 2);
  EXPECT_NE(loops.err.find("source has 1 boundary loops, target has 3"), std::string::npos) << loops.err;
  // Degenerate faces (degtri_sliding: four of no area): usable, but not for a morph.
  const std::string degenerate = data_mesh("degtri_sliding.off").string();
  const auto info = run_cli({"info", degenerate});
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("yes, but not for a morph"), std::string::npos) << info.out;
  const auto flat = run_cli({"check", degenerate, data_mesh("nefertiti.off").string()});
  EXPECT_EQ(flat.exit_code, 2);
  ASSERT_EQ(flat.err_lines().size(), 1u) << flat.err;
  EXPECT_NE(flat.err.find("degtri_sliding.off, line 13) has 4 degenerate faces"), std::string::npos) << flat.err;
}

TEST_F(CliTest, JsonOutput) {
  auto r = run_cli({"info", "--json", data_mesh("mannequin-devil.off").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["genus"], 0);
  EXPECT_EQ(j["boundary_loops"], 1);
  EXPECT_EQ(j["faces"], 25888);
  EXPECT_EQ(j["components"], 1);
  EXPECT_EQ(j["manifold"], true);
  EXPECT_EQ(j["attributes"]["uv"], false);
  r = run_cli({"check", "--json", data_mesh("cow.off").string(), data_mesh("elk.off").string()});
  EXPECT_EQ(r.exit_code, 2);
  const auto c = nlohmann::json::parse(r.out);
  EXPECT_EQ(c["morphable"], false);
  EXPECT_EQ(c["target"]["genus"], 1);
}

TEST_F(CliTest, HelpVersionAndUsageErrors) {
  auto r = run_cli({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("info"), std::string::npos);
  EXPECT_NE(r.out.find("check"), std::string::npos);
  for (const char* sub : {"info", "check"}) {
    r = run_cli({sub, "--help"});
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("--json"), std::string::npos) << r.out;
  }
  r = run_cli({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind("meshmorph ", 0), 0u) << r.out;
  r = run_cli({});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
  r = run_cli({"info", "--bogus", "x.off"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
  r = run_cli({"frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace meshmorph

namespace meshmorph {
namespace {

class MapsCliTest : public CliTest {};

TEST_F(MapsCliTest, WritesBaseDomainPictureAndReport) {
  const std::string base = (dir_ / "base.obj").string(), viz = (dir_ / "viz.ply").string(), report = (dir_ / "r.json").string();
  const auto r = run_cli({"maps", data_mesh("cow.off").string(), "-o", base, "--viz", viz, "--report", report});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("0 fine triangles inverted or overlapping"), std::string::npos) << r.out;
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["inverted_triangles"], 0);
  EXPECT_EQ(j["fine"]["faces"], 5804);
  EXPECT_GT(j["levels"].size(), 3u);
  EXPECT_LT(j["distortion"]["angle"]["mean"].get<double>(), 2.0);
  PolygonSoup b = read_soup(base);
  EXPECT_EQ(b.positions.size(), j["base"]["vertices"].get<std::size_t>());
  EXPECT_EQ(diagnose(b).genus, 0);
  const PolygonSoup v = read_soup(viz);
  EXPECT_TRUE(v.has_colors());
  EXPECT_EQ(v.triangles.size(), 5804u);
  // The picture of it.
  const std::string png = (dir_ / "viz.png").string();
  const auto pr = run_cli({"render", viz, "-o", png, "--size", "64x48"});
  ASSERT_EQ(pr.exit_code, 0) << pr.err;
  std::ifstream pin(png, std::ios::binary);
  std::string header(24, '\0');
  pin.read(header.data(), 24);
  EXPECT_EQ(header.substr(1, 3), "PNG");
  EXPECT_EQ(static_cast<unsigned char>(header[19]), 64u);  // width, big endian
  EXPECT_EQ(static_cast<unsigned char>(header[23]), 48u);
  expect_bad_input({"render", viz, "-o", png, "--size", "big"}, "--size", 0, "--size must be WIDTHxHEIGHT");
  // The smoothing: within base faces by default; across base edges too it moves more points and
  // leaves less distortion; none moves nothing.
  EXPECT_EQ(j["smoothing"], "within");
  auto smoothed = [&](const std::string& mode) {
    const std::string r2 = (dir_ / ("r-" + mode + ".json")).string();
    const auto run = run_cli({"maps", data_mesh("cow.off").string(), "-o", base, "--smoothing", mode, "--report", r2});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    std::ifstream in2(r2);
    return nlohmann::json::parse(in2);
  };
  const auto none = smoothed("none"), across = smoothed("across");
  EXPECT_EQ(none["smoothing_moves"], 0);
  EXPECT_LT(j["smoothing_moves"].get<std::size_t>(), across["smoothing_moves"].get<std::size_t>());
  EXPECT_LT(across["distortion"]["angle"]["mean"].get<double>(), j["distortion"]["angle"]["mean"].get<double>());
  EXPECT_LT(j["distortion"]["angle"]["mean"].get<double>(), none["distortion"]["angle"]["mean"].get<double>());
  const auto bad = run_cli({"maps", data_mesh("cow.off").string(), "-o", base, "--smoothing", "lots"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--smoothing"), std::string::npos) << bad.err;
}

TEST_F(MapsCliTest, KeepsFeaturesFromTheFeaturesFile) {
  // Vertex 0 and its first two neighbours in file order make a line on the target side.
  const LoadedMesh cow = load_mesh(data_mesh("cow.off"));
  std::vector<std::uint32_t> nb;
  cow.mesh.topology.for_each_outgoing(Vertex(0), [&](Halfedge h) { nb.push_back(cow.mesh.topology.to_vertex(h).idx); });
  const std::string features = file("f.json", "{\"points\": [{\"source\": 100, \"target\": 200, \"name\": \"nose\"},\n"
                                               "            {\"source_xyz\": [0.5, 0, 0], \"target\": 300}],\n"
                                               " \"lines\": [{\"source\": [0, " + std::to_string(nb[0]) + "], \"target\": [" +
                                                   std::to_string(nb[0]) + ", 0, " + std::to_string(nb[1]) + "], \"name\": \"mouth\"}]}\n");
  const std::string base = (dir_ / "base.obj").string(), report = (dir_ / "r.json").string();
  for (const char* side : {"source", "target"}) {
    const auto r = run_cli({"maps", data_mesh("cow.off").string(), "--features", features, "--side", side, "-o", base, "--report", report});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(report);
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["features"]["points"], 2);
    EXPECT_EQ(j["features"]["lines"], 1);
    EXPECT_EQ(j["inverted_triangles"], 0);
    const PolygonSoup b = read_soup(base);
    const Vec3 p100 = cow.mesh.positions[side == std::string("source") ? 100 : 200];
    EXPECT_NE(std::find(b.positions.begin(), b.positions.end(), p100), b.positions.end()) << "the feature point is a base vertex";
  }
}

TEST_F(MapsCliTest, BadFeaturesExitTwoNamingTheFeature) {
  const std::string cow = data_mesh("cow.off").string(), base = (dir_ / "base.obj").string();
  std::string f = file("range.json", "{\"points\": [{\"source\": 5, \"target\": 6}, {\"source\": 99999, \"target\": 7, \"name\": \"tail\"}]}");
  expect_bad_input({"maps", cow, "--features", f, "-o", base}, f, 0, "feature point 'tail': vertex 99999 out of range");
  f = file("dup.json", "{\"points\": [{\"source\": 5, \"target\": 6, \"name\": \"a\"}, {\"source\": 5, \"target\": 7, \"name\": \"b\"}]}");
  expect_bad_input({"maps", cow, "--features", f, "-o", base}, f, 0, "feature point 'b': vertex 5 is already feature point 'a'");
  f = file("path.json", "{\"lines\": [{\"source\": [0, 1500], \"target\": [1, 2], \"name\": \"brow\"}]}");
  expect_bad_input({"maps", cow, "--features", f, "-o", base}, f, 0, "feature line 'brow': vertices 0 and 1500 are not joined by a mesh edge");
  f = file("syntax.json", "{\"points\": [\n  {\"source\": 5, \"target\": 6},\n  {\"source\": 7 \"target\": 8}\n]}");
  expect_bad_input({"maps", cow, "--features", f, "-o", base}, f, 3, "invalid JSON");
  f = file("shape.json", "{\"points\": [{\"source\": -4, \"target\": 6}]}");
  expect_bad_input({"maps", cow, "--features", f, "-o", base}, f, 0, "feature point 0: expected a vertex id");
  f = file("key.json", "{\"pointz\": []}");
  expect_bad_input({"maps", cow, "--features", f, "-o", base}, f, 0, "unknown key \"pointz\"");
  // An output over the input is refused before any work.
  expect_bad_input({"maps", cow, "-o", cow}, cow, 0, "refusing to write over the input file");
  expect_bad_input({"maps", cow, "-o", (dir_ / "no" / "base.obj").string()}, (dir_ / "no" / "base.obj").string(), 0, "does not exist");
}

}  // namespace
}  // namespace meshmorph
