#include "meshmorph/metamesh/metamesh_io.h"

#include <algorithm>
#include <cmath>
#include <ostream>
#include <string>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/ply.h"

namespace meshmorph {


void write_metamesh_ply(const Metamesh& m, const Mesh& source, const Mesh& target, const std::filesystem::path& path) {
  auto file_id = [](const Mesh& mesh, std::int32_t v) { return v < 0 ? -1.0 : double(mesh.input_vertex[static_cast<std::size_t>(v)]); };
  PlyData ply;
  ply.comments.push_back("meshmorph metamesh: x y z = P_s (source), tx ty tz = P_t (target); ids of the input vertices and faces, -1 for none");
  PlyElement v;
  v.name = "vertex";
  v.count = m.source_position.size();
  std::vector<double> col[8];
  for (auto& c : col) c.reserve(v.count);
  for (std::size_t i = 0; i < v.count; ++i) {
    const Vec3 p = m.source_position[i], q = m.target_position[i];
    const double vals[8] = {p.x, p.y, p.z, q.x, q.y, q.z, file_id(source, m.source_vertex[i]), file_id(target, m.target_vertex[i])};
    for (int k = 0; k < 8; ++k) col[k].push_back(vals[k]);
  }
  const char* names[8] = {"x", "y", "z", "tx", "ty", "tz", "source_vertex", "target_vertex"};
  for (int k = 0; k < 8; ++k) v.add(names[k], k >= 6 ? PlyType::int32 : PlyType::float64, std::move(col[k]));
  PlyElement f;
  f.name = "face";
  f.count = m.faces.size();
  f.add_triangles(m.faces);
  f.add("source_face", PlyType::int32, std::vector<double>(m.source_face.begin(), m.source_face.end()));
  f.add("target_face", PlyType::int32, std::vector<double>(m.target_face.begin(), m.target_face.end()));
  ply.elements = {std::move(v), std::move(f)};
  write_atomically(path, [&](std::ostream& out) { write_ply(ply, out); });
}

Metamesh read_metamesh_ply(const std::filesystem::path& path, const Mesh& source, const Mesh& target) {
  const MappedFile file(path);
  const PlyData ply = read_ply(file.data(), file.path());
  const std::string name = path.string();
  auto element = [&](const char* e) -> const PlyElement& {
    const PlyElement* x = ply.find(e);
    if (!x) throw InputError(name + ": not a metamesh PLY: no '" + e + "' element");
    return *x;
  };
  auto property = [&](const PlyElement& e, const char* p) -> const PlyProperty& {
    const PlyProperty* x = e.find(p);
    if (!x) throw InputError(name + ": not a metamesh PLY: " + e.name + " has no property '" + p + "'");
    return *x;
  };
  const PlyElement& v = element("vertex");
  const PlyElement& f = element("face");
  Metamesh m;
  const char* vp[6] = {"x", "y", "z", "tx", "ty", "tz"};
  const PlyProperty* P[6];
  for (int k = 0; k < 6; ++k) P[k] = &property(v, vp[k]);
  const std::vector<std::int64_t> source_ids = mesh_vertex_ids(source), target_ids = mesh_vertex_ids(target);
  const PlyProperty& sv = property(v, "source_vertex");
  const PlyProperty& tv = property(v, "target_vertex");
  m.source_position.resize(v.count), m.target_position.resize(v.count), m.source_vertex.resize(v.count), m.target_vertex.resize(v.count);
  for (std::size_t i = 0; i < v.count; ++i) {
    m.source_position[i] = {P[0]->values[i], P[1]->values[i], P[2]->values[i]};
    m.target_position[i] = {P[3]->values[i], P[4]->values[i], P[5]->values[i]};
    for (int k = 0; k < 6; ++k)
      if (!std::isfinite(P[k]->values[i])) throw InputError(name + ": vertex " + std::to_string(i) + " has a non-finite " + vp[k]);
    const double a = sv.values[i], b = tv.values[i];
    if (a < -1 || b < -1 || a != std::floor(a) || b != std::floor(b))
      throw InputError(name + ": vertex " + std::to_string(i) + " has an invalid source_vertex or target_vertex");
    auto to_mesh = [&](double x, const std::vector<std::int64_t>& ids, const char* side) -> std::int32_t {
      if (x < 0) return -1;
      if (x >= double(ids.size()) || ids[std::size_t(x)] < 0)
        throw InputError(name + ": vertex " + std::to_string(i) + " names " + side + " vertex " + std::to_string(std::int64_t(x)) + ", which the " +
                         side + " does not have");
      return static_cast<std::int32_t>(ids[std::size_t(x)]);
    };
    m.source_vertex[i] = to_mesh(a, source_ids, "source"), m.target_vertex[i] = to_mesh(b, target_ids, "target");
  }
  const PlyProperty& vi = property(f, "vertex_indices");
  const PlyProperty& sf = property(f, "source_face");
  const PlyProperty& tf = property(f, "target_face");
  if (!vi.is_list) throw InputError(name + ": face vertex_indices is not a list");
  m.faces.resize(f.count), m.source_face.resize(f.count), m.target_face.resize(f.count);
  for (std::size_t i = 0; i < f.count; ++i) {
    if (vi.list_size(i) != 3) throw InputError(name + ": face " + std::to_string(i) + " is not a triangle");
    for (int k = 0; k < 3; ++k) {
      const double x = vi.values[vi.list_begin[i] + k];
      if (x < 0 || x >= double(v.count)) throw InputError(name + ": face " + std::to_string(i) + " uses vertex " + std::to_string(x) + " of " + std::to_string(v.count));
      m.faces[i][k] = static_cast<std::uint32_t>(x);
    }
    if (sf.values[i] < 0 || tf.values[i] < 0) throw InputError(name + ": face " + std::to_string(i) + " has a negative source_face or target_face");
    m.source_face[i] = static_cast<std::uint32_t>(sf.values[i]), m.target_face[i] = static_cast<std::uint32_t>(tf.values[i]);
  }
  return m;
}

}  // namespace meshmorph
