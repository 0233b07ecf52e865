// Meshes in PLY: element vertex (x y z; optional nx ny nz, red green blue [alpha], u v / s t /
// texture_u texture_v), element face (vertex_indices or vertex_index; optional per-corner texcoord).
// Other elements and properties are ignored.
#include <ostream>

#include "meshmorph/errors.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/io/ply.h"
#include "polygon_builder.h"

namespace meshmorph {
namespace {

const PlyProperty* find_any(const PlyElement& e, std::initializer_list<std::string_view> names) {
  for (auto n : names)
    if (const PlyProperty* p = e.find(n)) return p;
  return nullptr;
}

}  // namespace

PolygonSoup read_ply_mesh(std::string_view data, const std::string& path) {
  const PlyData ply = read_ply(data, path);
  PolygonSoup soup;
  soup.path = path;
  soup.format = "ply";
  const PlyElement* ve = ply.find("vertex");
  if (!ve) throw InputError(path, 0, "PLY file has no 'vertex' element");
  const PlyProperty* xyz[3] = {ve->find("x"), ve->find("y"), ve->find("z")};
  for (const auto* p : xyz)
    if (!p || p->is_list) throw InputError(path, 0, "PLY vertex element lacks scalar x, y and z properties");
  auto vertex_line = [&](std::size_t i) -> long { return ve->line.empty() ? 0 : ve->line[i]; };
  soup.positions.resize(ve->count);
  for (std::size_t i = 0; i < ve->count; ++i) {
    const Vec3 p{xyz[0]->values[i], xyz[1]->values[i], xyz[2]->values[i]};
    if (!is_finite(p))
      throw InputError(path, vertex_line(i), "vertex " + std::to_string(i) + " has a coordinate that is not finite");
    soup.positions[i] = p;
  }
  const PlyProperty* n[3] = {ve->find("nx"), ve->find("ny"), ve->find("nz")};
  const bool has_normals = n[0] && n[1] && n[2] && !n[0]->is_list && !n[1]->is_list && !n[2]->is_list;
  if (has_normals)
    for (std::size_t i = 0; i < ve->count; ++i) soup.normals.push_back({n[0]->values[i], n[1]->values[i], n[2]->values[i]});
  const PlyProperty* c[4] = {find_any(*ve, {"red", "diffuse_red", "r"}), find_any(*ve, {"green", "diffuse_green", "g"}),
                             find_any(*ve, {"blue", "diffuse_blue", "b"}), find_any(*ve, {"alpha", "diffuse_alpha", "a"})};
  if (c[0] && c[1] && c[2]) {
    soup.colors.resize(ve->count);
    for (std::size_t i = 0; i < ve->count; ++i) {
      float rgba[4] = {1, 1, 1, 1};
      for (int k = 0; k < 4; ++k) {
        if (!c[k] || c[k]->is_list) continue;
        const double v = c[k]->values[i];
        rgba[k] = static_cast<float>(c[k]->type == PlyType::float32 || c[k]->type == PlyType::float64 ? v : v / 255.0);
      }
      soup.colors[i] = {rgba[0], rgba[1], rgba[2], rgba[3]};
    }
  }
  const PlyProperty* uv[2] = {find_any(*ve, {"u", "s", "texture_u", "texture_s"}), find_any(*ve, {"v", "t", "texture_v", "texture_t"})};
  const bool vertex_uvs = uv[0] && uv[1] && !uv[0]->is_list && !uv[1]->is_list;

  const PlyElement* fe = ply.find("face");
  if (!fe) throw InputError(path, 0, "PLY file has no 'face' element");
  const PlyProperty* idx = find_any(*fe, {"vertex_indices", "vertex_index"});
  if (!idx || !idx->is_list) throw InputError(path, 0, "PLY face element has no vertex_indices list");
  const PlyProperty* tc = fe->find("texcoord");
  const bool corner_uvs = tc && tc->is_list;
  detail::PolygonBuilder polygons(soup);
  if (vertex_uvs && !corner_uvs)
    for (std::size_t i = 0; i < ve->count; ++i) soup.uvs.push_back({uv[0]->values[i], uv[1]->values[i]});
  for (std::size_t f = 0; f < fe->count; ++f) {
    polygons.begin(fe->line.empty() ? 0 : fe->line[f]);
    const std::size_t b = idx->list_begin[f], m = idx->list_size(f);
    if (corner_uvs && tc->list_size(f) != 2 * m)
      throw InputError(path, fe->line.empty() ? 0 : fe->line[f],
                       "face " + std::to_string(f) + ": texcoord has " + std::to_string(tc->list_size(f)) + " values for " +
                           std::to_string(m) + " corners");
    for (std::size_t k = 0; k < m; ++k) {
      const auto v = static_cast<std::int64_t>(idx->values[b + k]);
      std::int64_t t = vertex_uvs ? v : -1;
      if (corner_uvs) {
        t = static_cast<std::int64_t>(soup.uvs.size());
        soup.uvs.push_back({tc->values[tc->list_begin[f] + 2 * k], tc->values[tc->list_begin[f] + 2 * k + 1]});
      }
      polygons.corner(v, t, has_normals ? v : -1);
    }
  }
  polygons.finish();
  return soup;
}

void write_ply_mesh(const PolygonSoup& soup, std::ostream& out) {
  PlyData ply;
  ply.comments.push_back("written by meshmorph");
  PlyElement& ve = ply.elements.emplace_back();
  ve.name = "vertex";
  ve.count = soup.positions.size();
  std::vector<double> col[3];
  for (int k = 0; k < 3; ++k) {
    col[k].reserve(ve.count);
    for (const Vec3& p : soup.positions) col[k].push_back(p[k]);
  }
  ve.add("x", PlyType::float64, std::move(col[0]));
  ve.add("y", PlyType::float64, std::move(col[1]));
  ve.add("z", PlyType::float64, std::move(col[2]));
  if (soup.has_colors()) {
    const char* names[4] = {"red", "green", "blue", "alpha"};
    for (int k = 0; k < 4; ++k) {
      std::vector<double> v;
      v.reserve(ve.count);
      for (const Color& c : soup.colors) {
        const float x = k == 0 ? c.r : k == 1 ? c.g : k == 2 ? c.b : c.a;
        v.push_back(std::round(std::clamp(x, 0.0f, 1.0f) * 255.0));
      }
      ve.add(names[k], PlyType::uint8, std::move(v));
    }
  }
  PlyElement& fe = ply.elements.emplace_back();
  fe.name = "face";
  fe.count = soup.triangles.size();
  fe.add_triangles(soup.triangles);
  if (soup.has_uvs()) {
    std::vector<std::uint32_t> tb(fe.count + 1);
    std::vector<double> tv;
    tv.reserve(6 * fe.count);
    for (std::size_t f = 0; f < fe.count; ++f) {
      tb[f] = static_cast<std::uint32_t>(tv.size());
      for (int k = 0; k < 3; ++k) {
        const std::int32_t t = soup.corner_uv[3 * f + k];
        const Vec2 uv = t >= 0 ? soup.uvs[t] : Vec2{};
        tv.push_back(uv.x);
        tv.push_back(uv.y);
      }
    }
    tb[fe.count] = static_cast<std::uint32_t>(tv.size());
    fe.add_list("texcoord", PlyType::uint8, PlyType::float32, std::move(tb), std::move(tv));
  }
  write_ply(ply, out);
}

}  // namespace meshmorph
