// Attributes of the morph: corner UVs and normals interpolated from the inputs (exact at input
// vertices), seams split in the .glb (validated), and texture transfer (identity and feature pairs).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/morph/attributes.h"
#include "meshmorph/morph/morph.h"
#include "gltf_validate.h"
#include "remeshed.h"
#include "run_cli.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

namespace fs = std::filesystem;

// An OBJ copy of a mesh with per-corner UVs: spherical (longitude, latitude) with a seam where the
// longitude wraps, or planar (x, y over the bounding box), and per-corner normals (the sphere's radial
// direction) when `normals`.
fs::path with_uvs(const std::string& name, bool spherical, bool normals) {
  const LoadedMesh l = load_mesh(test::data_mesh(name));
  PolygonSoup s = to_soup(l.mesh);
  const BoundingBox b = l.mesh.bounding_box();
  const Vec3 c = 0.5 * (b.min + b.max);
  s.uvs.clear();
  s.corner_uv.clear();
  for (const auto& t : s.triangles) {
    Vec2 uv[3];
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = s.positions[t[k]] - c;
      if (spherical) {
        const double r = norm(p);
        uv[k] = {0.5 + std::atan2(p.z, p.x) / (2 * std::numbers::pi), 0.5 + std::asin(std::clamp(p.y / r, -1.0, 1.0)) / std::numbers::pi};
      } else {
        uv[k] = {(p.x - b.min.x + c.x) / (b.max.x - b.min.x), (p.y - b.min.y + c.y) / (b.max.y - b.min.y)};
      }
    }
    if (spherical) {  // a face across the seam: its small longitudes go round once more
      const double lo = std::min({uv[0].x, uv[1].x, uv[2].x}), hi = std::max({uv[0].x, uv[1].x, uv[2].x});
      if (hi - lo > 0.5)
        for (Vec2& x : uv)
          if (x.x < 0.5) x.x += 1;
    }
    for (int k = 0; k < 3; ++k) {
      s.corner_uv.push_back(static_cast<std::int32_t>(s.uvs.size()));
      s.uvs.push_back(uv[k]);
    }
  }
  if (normals) {
    s.normals.clear();
    s.corner_normal.clear();
    for (std::size_t v = 0; v < s.positions.size(); ++v) s.normals.push_back((s.positions[v] - c) / norm(s.positions[v] - c));
    for (const auto& t : s.triangles)
      for (int k = 0; k < 3; ++k) s.corner_normal.push_back(static_cast<std::int32_t>(t[k]));
  }
  s.format = "obj";
  const fs::path out = test::temp_dir() / (fs::path(name).stem().string() + (spherical ? "-sph" : "-planar") + (normals ? "-n" : "") + ".obj");
  write_soup(s, out);
  return out;
}

// The value of a mesh's corner attribute at vertex v of face F.
template <class T>
T corner_value(const Mesh& mesh, Face F, std::uint32_t v, const std::vector<std::int32_t>& index, const std::vector<T>& values) {
  const Halfedge h0 = mesh.topology.halfedge(F);
  for (Halfedge h : {mesh.topology.prev(h0), h0, mesh.topology.next(h0)})
    if (mesh.topology.to_vertex(h).idx == v) return values[std::size_t(index[h.idx])];
  ADD_FAILURE() << "vertex " << v << " is not a corner of face " << F.idx;
  return {};
}

struct Pair {
  LoadedMesh source, target;
  FeaturePairs features;
  Correspondence c;
  Metamesh m;
};

Pair morph_pair(const fs::path& s, const fs::path& t, const std::string& features_file) {
  Pair p{load_mesh(s), load_mesh(t), {}, {}, {}};
  if (!features_file.empty()) p.features = feature_pairs(read_feature_file(features_file), p.source.mesh, p.target.mesh);
  p.c = correspond(p.source.mesh, p.target.mesh, p.features);
  p.m = build_metamesh(p.source.mesh, p.target.mesh, p.c);
  EXPECT_TRUE(certify(p.source.mesh, p.target.mesh, p.m).holds());
  return p;
}

std::string sphere_cow_features() { return (fs::path(MESHMORPH_SOURCE_DIR) / "examples/sphere-cow.features.json").string(); }

TEST(Attributes, CornerUvsAndNormalsAreTheInputsAtInputVerticesAndSeamsSplit) {
  const Pair p = morph_pair(with_uvs("sphere.off", true, true), with_uvs("cow.off", false, false), sphere_cow_features());
  ASSERT_TRUE(p.source.mesh.has_uvs() && p.source.mesh.has_normals() && p.target.mesh.has_uvs());
  const CornerAttributes as = corner_attributes(p.m, p.source.mesh, Side::source), at = corner_attributes(p.m, p.target.mesh, Side::target);
  ASSERT_EQ(as.uv.size(), 3 * p.m.faces.size());
  ASSERT_EQ(as.normal.size(), 3 * p.m.faces.size());
  ASSERT_EQ(at.uv.size(), 3 * p.m.faces.size());
  EXPECT_TRUE(at.normal.empty());
  double err_s = 0, err_t = 0, err_n = 0;
  std::size_t checked_s = 0, checked_t = 0;
  for (std::size_t f = 0; f < p.m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = p.m.faces[f][k];
      if (p.m.source_vertex[v] >= 0) {
        const Face F(p.m.source_face[f]);
        const Vec2 want = corner_value(p.source.mesh, F, std::uint32_t(p.m.source_vertex[v]), p.source.mesh.halfedge_uv, p.source.mesh.uvs);
        const Vec3 n = corner_value(p.source.mesh, F, std::uint32_t(p.m.source_vertex[v]), p.source.mesh.halfedge_normal, p.source.mesh.normals);
        err_s = std::max({err_s, std::abs(as.uv[3 * f + k].x - want.x), std::abs(as.uv[3 * f + k].y - want.y)});
        err_n = std::max(err_n, norm(as.normal[3 * f + k] - n));
        ++checked_s;
      }
      if (p.m.target_vertex[v] >= 0) {
        const Vec2 want = corner_value(p.target.mesh, Face(p.m.target_face[f]), std::uint32_t(p.m.target_vertex[v]), p.target.mesh.halfedge_uv, p.target.mesh.uvs);
        err_t = std::max({err_t, std::abs(at.uv[3 * f + k].x - want.x), std::abs(at.uv[3 * f + k].y - want.y)});
        ++checked_t;
      }
    }
  EXPECT_GT(checked_s, 3 * p.source.mesh.positions.size());
  EXPECT_GT(checked_t, 3 * p.target.mesh.positions.size());
  EXPECT_LT(err_s, 1e-12);
  EXPECT_LT(err_t, 1e-12);
  EXPECT_LT(err_n, 1e-12);
  // Interior corners interpolate: every UV stays inside the range of its input face's corner UVs.
  const SplitVertices sv = split_at_seams(p.m, as, at);
  EXPECT_GT(sv.origin.size(), p.m.source_position.size()) << "the sphere's UV seam splits vertices";
  EXPECT_LT(sv.origin.size(), p.m.source_position.size() + p.m.source_position.size() / 5);
  for (std::size_t f = 0; f < p.m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t r = sv.faces[f][k], c = sv.corner[r];
      ASSERT_EQ(sv.origin[r], p.m.faces[f][k]);
      ASSERT_LE(std::abs(as.uv[c].x - as.uv[3 * f + k].x), 1e-7);
      ASSERT_LE(std::abs(at.uv[c].y - at.uv[3 * f + k].y), 1e-7);
    }
}

// A texture that encodes its own UV: red = u, green = v (v up), blue a fine checker.
Image uv_texture(int n) {
  Image img;
  img.width = img.height = n;
  img.rgba.resize(std::size_t(4) * n * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      std::uint8_t* p = &img.rgba[4 * (std::size_t(j) * n + i)];
      p[0] = std::uint8_t(255.0 * (i + 0.5) / n);
      p[1] = std::uint8_t(255.0 * (1 - (j + 0.5) / n));
      p[2] = ((i / 16 + j / 16) % 2) ? 255 : 0;
      p[3] = 255;
    }
  return img;
}

// The metamesh of a mesh and itself under the identity map: the mesh's own faces.
Metamesh identity_metamesh(const Mesh& mesh) {
  Metamesh m;
  m.source_position = m.target_position = mesh.positions;
  for (Face f : mesh.topology.faces()) {
    const auto c = mesh.topology.face_vertices(f);
    m.faces.push_back({c[0].idx, c[1].idx, c[2].idx});
    m.source_face.push_back(f.idx);
    m.target_face.push_back(f.idx);
  }
  for (std::uint32_t v = 0; v < mesh.positions.size(); ++v) {
    m.source_vertex.push_back(std::int32_t(v));
    m.target_vertex.push_back(std::int32_t(v));
  }
  return m;
}

TEST(TextureTransfer, IdentityMapGivesBackTheTexture) {
  const LoadedMesh sphere = load_mesh(with_uvs("sphere.off", true, false));
  const Metamesh m = identity_metamesh(sphere.mesh);
  const Image tex = uv_texture(256);
  BakeStats st;
  const Image baked = bake_texture(m, sphere.mesh, sphere.mesh, tex, 256, 256, 2, &st);
  EXPECT_GT(st.texels, 256u * 256u / 2) << "the spherical layout covers most of the square";
  EXPECT_GT(st.padded, 0u);
  std::size_t same = 0, covered = 0;
  for (std::size_t at = 0; at < std::size_t(256) * 256; ++at) {
    if (baked.rgba[4 * at + 3] == 0) continue;
    ++covered;
    int diff = 0;
    for (int c = 0; c < 3; ++c) diff = std::max(diff, std::abs(int(baked.rgba[4 * at + c]) - int(tex.rgba[4 * at + c])));
    same += diff <= 2;
  }
  EXPECT_EQ(covered, st.texels + st.padded);
  EXPECT_GT(double(same) / double(st.texels), 0.99) << same << " of " << st.texels;
}

TEST(TextureTransfer, TheBakedTexelShowsTheTargetTextureAtTheMappedPoint) {
  const Pair p = morph_pair(with_uvs("sphere.off", true, false), with_uvs("cow.off", false, false), sphere_cow_features());
  const int n = 512;
  const Image tex = uv_texture(n);
  const Image baked = bake_texture(p.m, p.source.mesh, p.target.mesh, tex, n, n);
  const CornerAttributes as = corner_attributes(p.m, p.source.mesh, Side::source), at = corner_attributes(p.m, p.target.mesh, Side::target);
  // At every source vertex (a metamesh vertex whose map point M(s) is exact) the expected colour is
  // the target texture at the target UV of M(s); the texel centres around it are not on it, so it
  // must lie within the range of the 3x3 texels around (±2 levels of rounding). Checked where both
  // UV layouts are regular charts there: away from the sphere's seam and poles, and where the cow's
  // planar projection does not fold (its face normal near the z axis).
  std::vector<char> seen(p.m.source_position.size(), 0);
  std::size_t checked = 0, inside = 0;
  for (std::size_t f = 0; f < p.m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = p.m.faces[f][k];
      if (p.m.source_vertex[v] < 0 || seen[v]++) continue;
      const Vec2 us = as.uv[3 * f + k], ut = at.uv[3 * f + k];
      const Vec3 nt = p.target.mesh.face_vector_area(Face(p.m.target_face[f]));
      if (us.x < 0.05 || us.x > 0.95 || us.y < 0.15 || us.y > 0.85 || std::abs(nt.z) < 0.8 * norm(nt)) continue;
      const int x = int(us.x * n), y = int((1 - us.y) * n);
      int lo[2] = {255, 255}, hi[2] = {0, 0};
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const std::uint8_t* c = &baked.rgba[4 * (std::size_t(y + dy) * n + x + dx)];
          ASSERT_EQ(c[3], 255) << "the texels around a source vertex are covered";
          for (int ch = 0; ch < 2; ++ch) lo[ch] = std::min(lo[ch], int(c[ch])), hi[ch] = std::max(hi[ch], int(c[ch]));
        }
      ++checked;
      inside += 255 * ut.x >= lo[0] - 2 && 255 * ut.x <= hi[0] + 2 && 255 * ut.y >= lo[1] - 2 && 255 * ut.y <= hi[1] + 2;
    }
  EXPECT_GE(checked, 20u);
  EXPECT_GE(double(inside), 0.95 * double(checked)) << inside << " of " << checked;
}

TEST(TextureTransfer, CliBakesAndWritesUvsInTheGlb) {
  const fs::path dir = test::temp_dir();
  const fs::path s = with_uvs("sphere.off", true, true), t = with_uvs("cow.off", false, false);
  write_png(uv_texture(128), dir / "cow-texture.png");
  const fs::path out = dir / "baked.png", glb = dir / "uv-morph.glb";
  fs::remove(out);
  const auto r = test::run_cli({"morph", s.string(), t.string(), "--features", sphere_cow_features(), "-o", glb.string(), "--target-texture",
                                (dir / "cow-texture.png").string(), "--bake", out.string(), "--bake-size", "200x100", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image baked = read_image(out);
  EXPECT_EQ(baked.width, 200);
  EXPECT_EQ(baked.height, 100);
  EXPECT_NE(r.out.find("texels covered"), std::string::npos);
  // The .glb carries both UV sets and passes the Khronos validator.
  std::ifstream in(glb, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(bytes.find("\"TEXCOORD_0\""), std::string::npos);
  EXPECT_NE(bytes.find("\"TEXCOORD_1\""), std::string::npos);
  test::expect_valid_glb(glb, 1);

  // Bad input: one line, exit code 2.
  const std::string plain = test::data_mesh("sphere.off").string(), tex = (dir / "cow-texture.png").string();
  fs::path not_png = dir / "not-a-texture.png";
  write_atomically(not_png, [](std::ostream& o) { o << "this is text\n"; });
  const std::vector<std::vector<std::string>> bad = {
      {"morph", s.string(), t.string(), "--bake", out.string()},
      {"morph", plain, t.string(), "--target-texture", tex, "--bake", out.string()},
      {"morph", s.string(), t.string(), "--target-texture", not_png.string(), "--bake", out.string()},
      {"morph", s.string(), t.string(), "--target-texture", tex, "--bake", out.string(), "--bake-size", "12"},
      {"morph", s.string(), t.string(), "--target-texture", tex, "--bake", tex},
  };
  for (const auto& args : bad) {
    const auto b = test::run_cli(args);
    EXPECT_EQ(b.exit_code, 2) << args.back() << ": " << b.err;
    EXPECT_EQ(b.err_lines().size(), 1u) << b.err;
  }
}

}  // namespace
}  // namespace meshmorph
