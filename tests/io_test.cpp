// Readers and writers: every format on real files, the OBJ/OFF/PLY/STL features the formats allow,
// exact round trips of per-corner attributes and of extra PLY properties, atomic writes.
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/io/ply.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

namespace fs = std::filesystem;
using test::data_mesh;

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("meshmorph-io-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  const fs::path& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

void expect_same_soup(const PolygonSoup& a, const PolygonSoup& b) {
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.uvs, b.uvs);
  EXPECT_EQ(a.corner_uv, b.corner_uv);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.corner_normal, b.corner_normal);
  EXPECT_EQ(a.colors, b.colors);
}

// A real mesh with per-corner UVs (a spherical projection with a seam where the longitude wraps,
// so corners of one vertex differ across it) and flat per-face normals (a seam at every edge).
PolygonSoup with_seamed_attributes(PolygonSoup s) {
  BoundingBox box;
  for (const Vec3& p : s.positions) box.add(p);
  const Vec3 c = 0.5 * (box.min + box.max);
  for (std::size_t f = 0; f < s.triangles.size(); ++f) {
    const auto& t = s.triangles[f];
    double lon[3];
    for (int k = 0; k < 3; ++k) {
      const Vec3 d = s.positions[t[k]] - c;
      lon[k] = std::atan2(d.y, d.x) / (2 * std::numbers::pi) + 0.5;
    }
    const bool wraps = std::max({lon[0], lon[1], lon[2]}) - std::min({lon[0], lon[1], lon[2]}) > 0.5;
    for (int k = 0; k < 3; ++k) {
      const Vec3 d = normalized(s.positions[t[k]] - c);
      double u = lon[k];
      if (wraps && u < 0.5) u += 1.0;  // the seam: this corner gets u > 1 in this face only
      s.corner_uv.push_back(static_cast<std::int32_t>(s.uvs.size()));
      s.uvs.push_back({u, std::acos(std::clamp(d.z, -1.0, 1.0)) / std::numbers::pi});
    }
    const Vec3 n = normalized(cross(s.positions[t[1]] - s.positions[t[0]], s.positions[t[2]] - s.positions[t[0]]));
    s.normals.push_back(n);
    for (int k = 0; k < 3; ++k) s.corner_normal.push_back(static_cast<std::int32_t>(f));
  }
  return s;
}

TEST(Format, ChosenByExtensionCaseInsensitive) {
  EXPECT_EQ(format_from_path("a/b.OBJ"), MeshFormat::obj);
  EXPECT_EQ(format_from_path("x.Off"), MeshFormat::off);
  EXPECT_EQ(format_from_path("x.ply"), MeshFormat::ply);
  EXPECT_EQ(format_from_path("x.StL"), MeshFormat::stl);
  try {
    format_from_path("mesh.xyz");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "mesh.xyz: unknown extension '.xyz' (meshmorph reads and writes .obj, .off, .ply and .stl)");
  }
  EXPECT_THROW(format_from_path("noext"), InputError);
}

TEST(Readers, EveryLibcgalDemoMeshFileReads) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(MESHMORPH_TEST_DATA)) {
    SCOPED_TRACE(entry.path().string());
    const PolygonSoup s = read_soup(entry.path());
    EXPECT_FALSE(s.positions.empty());
    for (const auto& t : s.triangles)
      for (auto v : t) ASSERT_LT(v, s.positions.size());
    ++n;
  }
  EXPECT_GT(n, 140u);
}

TEST(Readers, OffColourHeaderVariants) {
  for (const char* f : {"dino.off", "cactus.off"}) {
    SCOPED_TRACE(f);
    const PolygonSoup s = read_soup(data_mesh(f));
    ASSERT_TRUE(s.has_colors());
    EXPECT_FLOAT_EQ(s.colors[0].r, 192.0f / 255.0f);
    EXPECT_FLOAT_EQ(s.colors[0].a, 1.0f);
  }
  const PolygonSoup dino = read_soup(data_mesh("dino.off"));
  EXPECT_EQ(dino.positions.size(), 3916u);
  EXPECT_EQ(dino.triangles.size(), 7828u);
  EXPECT_EQ(dino.positions[0], (Vec3{0.991441, -0.544272, -0.555859}));
}

TEST(Readers, OffHeaders) {
  TempDir dir;
  write_text(dir / "a.off", "# comment first\nOFF 4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n3 0 2 3\n");
  PolygonSoup a = read_soup(dir / "a.off");
  EXPECT_EQ(a.triangles.size(), 3u);  // the quad is split in two
  EXPECT_EQ(a.polygons_triangulated, 1u);
  write_text(dir / "b.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n");
  PolygonSoup b = read_soup(dir / "b.off");
  ASSERT_TRUE(b.has_normals());
  EXPECT_EQ(b.normals[1], (Vec3{0, 0, 1}));
  EXPECT_EQ(b.corner_normal, (std::vector<std::int32_t>{0, 1, 2}));
  write_text(dir / "c.off", "STOFF\n3 1 0\n0 0 0 0.5 0.25\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n");
  PolygonSoup c = read_soup(dir / "c.off");
  ASSERT_TRUE(c.has_uvs());
  EXPECT_EQ(c.uvs[0], (Vec2{0.5, 0.25}));
  write_text(dir / "d.off", "COFF\n3 1 0\n0 0 0 1.0 0.5 0.0\n1 0 0 1 1 1 1\n0 1 0 0 0 255 255\n3 0 1 2\n");
  PolygonSoup d = read_soup(dir / "d.off");
  EXPECT_FLOAT_EQ(d.colors[0].g, 0.5f);
  EXPECT_FLOAT_EQ(d.colors[1].r, 1.0f / 255.0f);
  EXPECT_FLOAT_EQ(d.colors[2].b, 1.0f);
  write_text(dir / "e.off", "4OFF\n3 1 0\n0 0 0 2\n2 0 0 2\n0 4 0 2\n3 0 1 2\n");
  EXPECT_EQ(read_soup(dir / "e.off").positions[2], (Vec3{0, 2, 0}));
}

TEST(Readers, ObjFeatures) {
  TempDir dir;
  // Negative indices, comments, a backslash continuation, v/vt/vn, v//vn, a quad and a
  // non-convex pentagon, vertex colours, statements that are ignored.
  write_text(dir / "a.obj",
             "# a comment\nmtllib x.mtl\no thing\n"
             "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0\nv 0 1 0 # trailing comment\n"
             "v 0.5 0.2 \\\n 0\n"
             "vt 0 0\nvt 1 0\nvt 1 1 0\nvn 0 0 1\n"
             "g group\ns 1\nusemtl m\n"
             "f 1/1/1 2/2/1 3/3/1 4/1/1\n"
             "f -5//-1 -4//-1 -3//-1\n"
             "f 1 2 3 5 4\n"
             "l 1 2\n");
  const PolygonSoup s = read_soup(dir / "a.obj");
  ASSERT_EQ(s.positions.size(), 5u);
  EXPECT_EQ(s.positions[4], (Vec3{0.5, 0.2, 0}));
  EXPECT_EQ(s.triangles.size(), 2u + 1u + 3u);
  EXPECT_EQ(s.polygons_triangulated, 2u);
  EXPECT_EQ(s.triangles[2], (std::array<std::uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(s.uvs.size(), 3u);
  EXPECT_EQ(s.corner_uv[0], 0);
  EXPECT_EQ(s.corner_uv[6], -1);  // the second face has no UVs
  EXPECT_EQ(s.corner_normal[6], 0);
  ASSERT_TRUE(s.has_colors());
  EXPECT_EQ(s.colors[0], (Color{1, 0, 0, 1}));
  EXPECT_EQ(s.colors[2], (Color{}));  // uncoloured vertices are white
  EXPECT_EQ(s.face_line[0], 17u);
  // The pentagon's triangles lie inside it: total area equals the polygon's area (0.6).
  double area = 0;
  for (std::size_t f = 3; f < 6; ++f) {
    const auto& t = s.triangles[f];
    const Vec3 n = 0.5 * cross(s.positions[t[1]] - s.positions[t[0]], s.positions[t[2]] - s.positions[t[0]]);
    EXPECT_GT(n.z, 0);
    area += norm(n);
  }
  EXPECT_NEAR(area, 0.6, 1e-12);
}

TEST(RoundTrip, ObjKeepsPerCornerUvsAndNormalsAcrossSeams) {
  TempDir dir;
  const PolygonSoup original = with_seamed_attributes(read_soup(data_mesh("cow.off")));
  ASSERT_GT(original.uvs.size(), original.positions.size());
  write_soup(original, dir / "cow.obj");
  const PolygonSoup once = read_soup(dir / "cow.obj");
  expect_same_soup(original, once);
  // And through the halfedge mesh, which stores the attributes per halfedge.
  PolygonSoup copy = once;
  const Diagnosis d = diagnose(copy);
  ASSERT_TRUE(d.usable());
  write_mesh(build_mesh(copy), dir / "cow2.obj");
  expect_same_soup(original, read_soup(dir / "cow2.obj"));
}

TEST(RoundTrip, OffAndPlyAndStl) {
  TempDir dir;
  PolygonSoup dino = read_soup(data_mesh("dino.off"));
  write_soup(dino, dir / "dino.off");
  expect_same_soup(dino, read_soup(dir / "dino.off"));
  write_soup(dino, dir / "dino.ply");
  const PolygonSoup p = read_soup(dir / "dino.ply");
  EXPECT_EQ(p.positions, dino.positions);
  EXPECT_EQ(p.triangles, dino.triangles);
  ASSERT_TRUE(p.has_colors());
  EXPECT_FLOAT_EQ(p.colors[5].g, dino.colors[5].g);  // 192/255 survives uchar
  write_soup(dino, dir / "dino.stl");
  const PolygonSoup st = read_soup(dir / "dino.stl");
  EXPECT_EQ(st.triangles.size(), dino.triangles.size());
  EXPECT_EQ(st.positions.size(), dino.positions.size()) << "welding joins the corners of each vertex";
  for (std::size_t f = 0; f < 10; ++f)
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = st.positions[st.triangles[f][k]], b = dino.positions[dino.triangles[f][k]];
      EXPECT_NEAR(norm(a - b), 0, 1e-6);
    }
  const PolygonSoup seamed = with_seamed_attributes(read_soup(data_mesh("cow.off")));
  write_soup(seamed, dir / "cow.ply");
  const PolygonSoup cp = read_soup(dir / "cow.ply");
  ASSERT_TRUE(cp.has_uvs());
  for (std::size_t c = 0; c < 30; ++c) {
    EXPECT_FLOAT_EQ(static_cast<float>(cp.uvs[cp.corner_uv[c]].x), static_cast<float>(seamed.uvs[seamed.corner_uv[c]].x));
  }
}

TEST(Ply, AsciiAndBothBinaryEndiannessesReadTheSame) {
  TempDir dir;
  const PolygonSoup tetra = read_soup(data_mesh("colored_tetra.ply"));
  ASSERT_TRUE(tetra.has_colors());
  PlyData ply;
  const MappedFile f(data_mesh("colored_tetra.ply"));
  ply = read_ply(f.data(), f.path());
  for (PlyFormat fmt : {PlyFormat::ascii, PlyFormat::binary_little_endian, PlyFormat::binary_big_endian}) {
    ply.format = fmt;
    std::ostringstream out;
    write_ply(ply, out);
    const std::string bytes = out.str();
    expect_same_soup(read_ply_mesh(bytes, "mem.ply"), tetra);
  }
}

TEST(Ply, BinaryRoundTripOfExtraProperties) {
  PlyData ply;
  PlyElement& v = ply.elements.emplace_back();
  v.name = "vertex";
  v.count = 3;
  v.add("x", PlyType::float64, {0.1, 1.0 / 3.0, -2.5e300});
  v.add("y", PlyType::float64, {0, 1, 2});
  v.add("z", PlyType::float64, {std::numbers::pi, 0, 0});
  v.add("tx", PlyType::float64, {1e-300, -0.0, 7});
  v.add("source_vertex", PlyType::int32, {-1, 2147483647, -2147483648.0});
  v.add("flag", PlyType::uint8, {0, 255, 7});
  v.add("weight", PlyType::float32, {0.5, 0.25, 1024});
  PlyElement& f = ply.elements.emplace_back();
  f.name = "face";
  f.count = 2;
  f.add_list("vertex_indices", PlyType::uint8, PlyType::int32, {0, 3, 6}, {0, 1, 2, 2, 1, 0});
  f.add("source_face", PlyType::int32, {12, -1});
  f.add("target_face", PlyType::uint32, {4000000000.0, 3});
  for (PlyFormat fmt : {PlyFormat::binary_little_endian, PlyFormat::binary_big_endian, PlyFormat::ascii}) {
    ply.format = fmt;
    std::ostringstream out;
    write_ply(ply, out);
    const PlyData back = read_ply(out.str(), "mem.ply");
    ASSERT_EQ(back.elements.size(), 2u);
    for (std::size_t e = 0; e < 2; ++e) {
      ASSERT_EQ(back.elements[e].properties.size(), ply.elements[e].properties.size());
      for (std::size_t i = 0; i < ply.elements[e].properties.size(); ++i) {
        const auto &a = ply.elements[e].properties[i], &b = back.elements[e].properties[i];
        EXPECT_EQ(a.name, b.name);
        EXPECT_EQ(a.type, b.type);
        EXPECT_EQ(a.values, b.values) << a.name;
        EXPECT_EQ(a.list_begin, b.list_begin);
      }
    }
  }
}

TEST(Stl, AsciiAndBinaryAgree) {
  TempDir dir;
  const PolygonSoup binary = read_soup(data_mesh("sphere.stl"));
  EXPECT_EQ(binary.triangles.size(), 320u);
  EXPECT_EQ(binary.positions.size(), 162u);
  std::ostringstream ascii;
  ascii << "solid sphere\n";
  for (const auto& t : binary.triangles) {
    ascii << "  facet normal 0 0 1\n    outer loop\n";
    for (auto v : t) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "      vertex %.9g %.9g %.9g\n", binary.positions[v].x, binary.positions[v].y, binary.positions[v].z);
      ascii << buf;
    }
    ascii << "    endloop\n  endfacet\n";
  }
  ascii << "endsolid sphere\n";
  write_text(dir / "s.stl", ascii.str());
  const PolygonSoup a = read_soup(dir / "s.stl");
  EXPECT_EQ(a.positions, binary.positions);
  EXPECT_EQ(a.triangles, binary.triangles);
  PolygonSoup copy = a;
  EXPECT_EQ(diagnose(copy).genus, 0);
}

TEST(Files, WritesAreAtomicAndNeverOverAnInput) {
  TempDir dir;
  const PolygonSoup cow = read_soup(data_mesh("cow.off"));
  write_soup(cow, dir / "out.off");
  const auto size = fs::file_size(dir / "out.off");
  // A failing write leaves the old file whole and no temporary behind.
  EXPECT_THROW(write_atomically(dir / "out.off",
                                [](std::ostream& o) {
                                  o << "partial";
                                  throw IoError("disk full");
                                }),
               IoError);
  EXPECT_EQ(fs::file_size(dir / "out.off"), size);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1u);
  const fs::path in = data_mesh("cow.off");
  const std::vector<fs::path> inputs = {in};
  EXPECT_THROW(check_output_path(in, inputs), InputError);
  EXPECT_THROW(check_output_path(dir / "missing-dir" / "x.off", inputs), InputError);
  EXPECT_NO_THROW(check_output_path(dir / "new.off", inputs));
}

}  // namespace
}  // namespace meshmorph

#include <tiny_gltf.h>

#include "meshmorph/io/gltf.h"

namespace meshmorph {
namespace {

TEST(Gltf, GlbReadsBackWithPositionsColoursAndIndices) {
  TempDir dir;
  const PolygonSoup dino = read_soup(data_mesh("dino.off"));
  const fs::path p = dir / "dino.glb";
  write_glb(dino, p);
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, p.string())) << err;
  EXPECT_EQ(err, "");
  ASSERT_EQ(m.meshes.size(), 1u);
  ASSERT_EQ(m.meshes[0].primitives.size(), 1u);
  const auto& prim = m.meshes[0].primitives[0];
  EXPECT_EQ(prim.mode, TINYGLTF_MODE_TRIANGLES);
  const auto& pos = m.accessors[prim.attributes.at("POSITION")];
  EXPECT_EQ(pos.count, dino.positions.size());
  ASSERT_EQ(pos.minValues.size(), 3u);
  const auto& col = m.accessors[prim.attributes.at("COLOR_0")];
  EXPECT_EQ(col.count, dino.positions.size());
  const auto& idx = m.accessors[prim.indices];
  EXPECT_EQ(idx.count, 3 * dino.triangles.size());
  // The data itself: the 10th vertex and the last triangle.
  const auto& pv = m.bufferViews[pos.bufferView];
  const float* xyz = reinterpret_cast<const float*>(m.buffers[0].data.data() + pv.byteOffset + pos.byteOffset);
  for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(xyz[3 * 9 + k], static_cast<float>(dino.positions[9][k]));
  const auto& iv = m.bufferViews[idx.bufferView];
  const std::uint32_t* tri = reinterpret_cast<const std::uint32_t*>(m.buffers[0].data.data() + iv.byteOffset + idx.byteOffset);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(tri[3 * (dino.triangles.size() - 1) + k], dino.triangles.back()[k]);
}

}  // namespace
}  // namespace meshmorph
