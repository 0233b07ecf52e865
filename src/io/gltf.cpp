#include "meshmorph/io/gltf.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <sstream>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"

namespace meshmorph {
namespace {

// Appends `bytes` to the single buffer as a new buffer view (4-byte aligned) and returns its index.
int add_view(tinygltf::Model& m, const void* bytes, std::size_t size, int target) {
  auto& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = data.size();
  v.byteLength = size;
  v.target = target;
  data.insert(data.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
  m.bufferViews.push_back(v);
  return static_cast<int>(m.bufferViews.size() - 1);
}

// A float accessor of `count` elements of `type` (VEC3, ...) over a new view of `f`.
int add_floats(tinygltf::Model& m, const std::vector<float>& f, std::size_t count, int type, int target) {
  tinygltf::Accessor a;
  a.bufferView = add_view(m, f.data(), f.size() * sizeof(float), target);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = count;
  a.type = type;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

// A float VEC3 accessor of `v` (with min and max when `bounds`).
int add_vec3(tinygltf::Model& m, const std::vector<Vec3>& v, bool bounds) {
  std::vector<float> f;
  f.reserve(3 * v.size());
  std::vector<double> lo(3, HUGE_VAL), hi(3, -HUGE_VAL);
  for (const Vec3& p : v)
    for (int k = 0; k < 3; ++k) {
      const float x = static_cast<float>(p[k]);
      f.push_back(x);
      lo[k] = std::min(lo[k], static_cast<double>(x));
      hi[k] = std::max(hi[k], static_cast<double>(x));
    }
  const int a = add_floats(m, f, v.size(), TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  if (bounds && !v.empty()) m.accessors[a].minValues = lo, m.accessors[a].maxValues = hi;
  return a;
}

// A float VEC2 texture coordinate accessor; OBJ's v points up, glTF's down: v' = 1 - v.
int add_texcoords(tinygltf::Model& m, const std::vector<Vec2>& uv) {
  std::vector<float> f;
  f.reserve(2 * uv.size());
  for (const Vec2& t : uv) f.insert(f.end(), {static_cast<float>(t.x), static_cast<float>(1 - t.y)});
  return add_floats(m, f, uv.size(), TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER);
}

int add_scalars(tinygltf::Model& m, const std::vector<double>& v, bool bounds) {
  const std::vector<float> f(v.begin(), v.end());
  const int a = add_floats(m, f, v.size(), TINYGLTF_TYPE_SCALAR, -1);
  if (bounds && !f.empty()) {
    m.accessors[a].minValues = {*std::min_element(f.begin(), f.end())};
    m.accessors[a].maxValues = {*std::max_element(f.begin(), f.end())};
  }
  return a;
}

// A float VEC4 colour accessor; with `base`, the deltas colors - base (a morph target's).
int add_colors(tinygltf::Model& m, const std::vector<Color>& colors, const std::vector<Color>* base) {
  std::vector<float> col;
  col.reserve(4 * colors.size());
  for (std::size_t i = 0; i < colors.size(); ++i) {
    const Color c = colors[i], b = base ? (*base)[i] : Color{0, 0, 0, 0};
    col.insert(col.end(), {c.r - b.r, c.g - b.g, c.b - b.b, c.a - b.a});
  }
  return add_floats(m, col, colors.size(), TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
}

int add_indices(tinygltf::Model& m, const std::vector<std::array<std::uint32_t, 3>>& triangles) {
  std::vector<std::uint32_t> idx;
  idx.reserve(3 * triangles.size());
  for (const auto& t : triangles) idx.insert(idx.end(), t.begin(), t.end());
  tinygltf::Accessor a;
  a.bufferView = add_view(m, idx.data(), idx.size() * sizeof(std::uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  a.count = idx.size();
  a.type = TINYGLTF_TYPE_SCALAR;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

void node_pose_at_rest(tinygltf::Node& node, const MorphGlb& g) {
  node.translation = {g.node_translation[0].x, g.node_translation[0].y, g.node_translation[0].z};
  node.rotation = {g.node_rotation[0][0], g.node_rotation[0][1], g.node_rotation[0][2], g.node_rotation[0][3]};
  node.scale = {g.node_scale[0], g.node_scale[0], g.node_scale[0]};
}

void write_model(tinygltf::Model& m, const std::filesystem::path& path) {
  write_atomically(path, [&](std::ostream& out) {
    tinygltf::TinyGLTF gltf;
    if (!gltf.WriteGltfSceneToStream(&m, out, false, true)) throw IoError("cannot write " + path.string());
  });
}

}  // namespace

void write_morph_glb(const MorphGlb& g, const std::filesystem::path& path) {
  bool sizes = g.normals.size() == g.positions.size() && g.weights.size() == g.times.size() * g.targets.size() && !g.targets.empty();
  sizes = sizes && (g.colors.empty() || g.colors.size() == g.positions.size());
  sizes = sizes && (g.uv0.empty() || g.uv0.size() == g.positions.size()) && (g.uv1.empty() || g.uv1.size() == g.positions.size());
  for (const auto& t : g.targets)
    sizes = sizes && t.positions.size() == g.positions.size() && (t.normals.empty() || t.normals.size() == g.positions.size()) &&
            (t.colors.empty() || t.colors.size() == g.positions.size());
  sizes = sizes && g.node_rotation.size() == g.node_translation.size() && g.node_scale.size() == g.node_translation.size() &&
          (g.node_translation.empty() || g.node_translation.size() == g.times.size());
  if (!sizes) throw InvariantError("write_morph_glb: the targets, normals, weights and poses must match the vertices and keyframes");
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "meshmorph";
  m.buffers.emplace_back();
  {  // The whole buffer at once (growing it copied and faulted in up to twice its size).
    const std::size_t nv = g.positions.size();
    std::size_t bytes = 4 * 3 * g.triangles.size() + 12 * 2 * nv + (g.colors.empty() ? 0 : 16 * nv) + (g.uv0.empty() ? 0 : 8 * nv) +
                        (g.uv1.empty() ? 0 : 8 * nv) + 4 * (g.times.size() + g.weights.size());
    for (const auto& t : g.targets) bytes += 12 * nv + (t.normals.empty() ? 0 : 12 * nv) + (t.colors.empty() ? 0 : 16 * nv);
    bytes += 40 * g.node_translation.size();
    m.buffers[0].data.reserve(bytes + 4 * (8 + 3 * g.targets.size()));  // (and each view's alignment to 4 bytes)
  }
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;  // tinygltf defaults to -1, which the validator rejects
  prim.attributes["POSITION"] = add_vec3(m, g.positions, true);
  prim.attributes["NORMAL"] = add_vec3(m, g.normals, false);
  if (!g.colors.empty()) prim.attributes["COLOR_0"] = add_colors(m, g.colors, nullptr);
  if (!g.uv0.empty()) prim.attributes["TEXCOORD_0"] = add_texcoords(m, g.uv0);
  if (!g.uv1.empty()) prim.attributes[g.uv0.empty() ? "TEXCOORD_0" : "TEXCOORD_1"] = add_texcoords(m, g.uv1);
  std::vector<Vec3> d(g.positions.size());
  tinygltf::Value::Array names;
  for (const auto& t : g.targets) {
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = t.positions[i] - g.positions[i];
    std::map<std::string, int> target{{"POSITION", add_vec3(m, d, true)}};
    if (!t.normals.empty()) {
      for (std::size_t i = 0; i < d.size(); ++i) d[i] = t.normals[i] - g.normals[i];
      target["NORMAL"] = add_vec3(m, d, false);
    }
    if (!t.colors.empty() && !g.colors.empty()) target["COLOR_0"] = add_colors(m, t.colors, &g.colors);
    prim.targets.push_back(target);
    names.emplace_back(t.name);
  }
  prim.indices = add_indices(m, g.triangles);
  tinygltf::Mesh mesh;
  mesh.name = g.name;
  mesh.primitives.push_back(prim);
  mesh.weights.assign(g.targets.size(), 0.0);
  tinygltf::Value::Object extras{{"targetNames", tinygltf::Value(names)}};
  mesh.extras = tinygltf::Value(extras);
  m.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = g.name;
  m.nodes.push_back(node);
  if (!g.times.empty()) {
    tinygltf::Animation anim;
    anim.name = g.name;
    tinygltf::AnimationSampler sampler;
    sampler.input = add_scalars(m, g.times, true);  // times need min and max
    sampler.output = add_scalars(m, g.weights, false);
    sampler.interpolation = "LINEAR";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = 0;
    channel.target_node = 0;
    channel.target_path = "weights";
    anim.channels.push_back(channel);
    if (!g.node_translation.empty()) {  // the node's pose over the same keys
      std::vector<float> tr, rot, sc;
      for (std::size_t k = 0; k < g.times.size(); ++k) {
        for (int i = 0; i < 3; ++i) tr.push_back(static_cast<float>(g.node_translation[k][i]));
        for (int i = 0; i < 4; ++i) rot.push_back(static_cast<float>(g.node_rotation[k][i]));
        for (int i = 0; i < 3; ++i) sc.push_back(static_cast<float>(g.node_scale[k]));
      }
      const std::pair<const char*, int> paths[] = {{"translation", add_floats(m, tr, g.times.size(), TINYGLTF_TYPE_VEC3, -1)},
                                                   {"rotation", add_floats(m, rot, g.times.size(), TINYGLTF_TYPE_VEC4, -1)},
                                                   {"scale", add_floats(m, sc, g.times.size(), TINYGLTF_TYPE_VEC3, -1)}};
      for (const auto& [path, output] : paths) {
        tinygltf::AnimationSampler pose;
        pose.input = sampler.input;
        pose.output = output;
        pose.interpolation = "LINEAR";  // (slerp for the rotation)
        anim.samplers.push_back(pose);
        tinygltf::AnimationChannel c;
        c.sampler = static_cast<int>(anim.samplers.size() - 1);
        c.target_node = 0;
        c.target_path = path;
        anim.channels.push_back(c);
      }
      // The pose at rest is the first key's (a viewer that does not play shows the source).
      node_pose_at_rest(m.nodes[0], g);
    }
    m.animations.push_back(anim);
  }
  tinygltf::Scene scene;
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  write_model(m, path);
}

void write_glb(const PolygonSoup& soup, const std::filesystem::path& path) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "meshmorph";
  m.buffers.emplace_back();
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;  // tinygltf defaults to -1, which the validator rejects
  prim.attributes["POSITION"] = add_vec3(m, soup.positions, true);
  if (soup.has_colors()) prim.attributes["COLOR_0"] = add_colors(m, soup.colors, nullptr);
  prim.indices = add_indices(m, soup.triangles);
  tinygltf::Mesh mesh;
  mesh.name = soup.path.empty() ? "mesh" : soup.path;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  write_model(m, path);
}

}  // namespace meshmorph
