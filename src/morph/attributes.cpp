#include "meshmorph/morph/attributes.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <ostream>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"

namespace meshmorph {
namespace {

// The halfedges of a face's corners in face_vertices() order: corner 0 is from_vertex(h).
std::array<Halfedge, 3> corner_halfedges(const HalfedgeMesh& t, Face f) {
  const Halfedge h = t.halfedge(f);
  return {t.prev(h), h, t.next(h)};
}

// Barycentric weights of p in triangle (a, b, c) (p projected onto its plane), clamped to the
// triangle: p lies in it up to rounding (the certificate), so clamping only removes rounding.
Vec3 barycentric(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 v0 = b - a, v1 = c - a, v2 = p - a;
  const double d00 = dot(v0, v0), d01 = dot(v0, v1), d11 = dot(v1, v1), d20 = dot(v2, v0), d21 = dot(v2, v1);
  const double den = d00 * d11 - d01 * d01;
  if (!(den > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den, u = 1 - v - w;
  u = std::max(u, 0.0), v = std::max(v, 0.0), w = std::max(w, 0.0);
  const double s = u + v + w;
  return {u / s, v / s, w / s};
}

}  // namespace

CornerAttributes corner_attributes(const Metamesh& m, const Mesh& mesh, Side side) {
  CornerAttributes out;
  if (!mesh.has_uvs() && !mesh.has_normals()) return out;
  const bool src = side == Side::source;
  const auto& position = src ? m.source_position : m.target_position;
  const auto& face_of = src ? m.source_face : m.target_face;
  const std::size_t nf = m.faces.size();
  if (mesh.has_uvs()) out.uv.resize(3 * nf);
  if (mesh.has_normals()) out.normal.resize(3 * nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const Face F(face_of[f]);
    const auto cv = mesh.topology.face_vertices(F);
    const auto ch = corner_halfedges(mesh.topology, F);
    for (int k = 0; k < 3; ++k) {
      const Vec3 w = barycentric(position[m.faces[f][k]], mesh.positions[cv[0].idx], mesh.positions[cv[1].idx], mesh.positions[cv[2].idx]);
      const double wk[3] = {w.x, w.y, w.z};
      if (mesh.has_uvs()) {
        Vec2 uv{0, 0};
        for (int i = 0; i < 3; ++i) {
          const std::int32_t id = mesh.halfedge_uv[ch[i].idx];
          if (id >= 0) uv = uv + wk[i] * mesh.uvs[std::size_t(id)];
        }
        out.uv[3 * f + k] = uv;
      }
      if (mesh.has_normals()) {
        Vec3 n{0, 0, 0};
        for (int i = 0; i < 3; ++i) {
          const std::int32_t id = mesh.halfedge_normal[ch[i].idx];
          if (id >= 0) n = n + wk[i] * mesh.normals[std::size_t(id)];
        }
        const double l = norm(n);
        out.normal[3 * f + k] = l > 0 ? n / l : Vec3{0, 0, 0};
      }
    }
  }
  return out;
}

SplitVertices split_at_seams(const Metamesh& m, const CornerAttributes& s, const CornerAttributes& t) {
  constexpr double tol = 1e-7;
  auto same = [&](std::size_t a, std::size_t b) {
    auto close2 = [&](const std::vector<Vec2>& x) { return x.empty() || (std::abs(x[a].x - x[b].x) <= tol && std::abs(x[a].y - x[b].y) <= tol); };
    auto close3 = [&](const std::vector<Vec3>& x) { return x.empty() || norm(x[a] - x[b]) <= tol; };
    return close2(s.uv) && close2(t.uv) && close3(s.normal) && close3(t.normal);
  };
  SplitVertices out;
  const std::size_t nv = m.source_position.size();
  constexpr std::uint32_t none = UINT32_MAX;
  std::vector<std::uint32_t> head(nv, none), next;  // render vertices of a metamesh vertex, as a list
  out.faces.resize(m.faces.size());
  out.origin.reserve(nv + nv / 8);
  for (std::size_t f = 0; f < m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = m.faces[f][k];
      const std::size_t c = 3 * f + k;
      std::uint32_t r = head[v];
      while (r != none && !same(out.corner[r], c)) r = next[r];
      if (r == none) {
        r = static_cast<std::uint32_t>(out.origin.size());
        out.origin.push_back(v);
        out.corner.push_back(static_cast<std::uint32_t>(c));
        next.push_back(head[v]);
        head[v] = r;
      }
      out.faces[f][k] = r;
    }
  return out;
}

Image read_image(const std::filesystem::path& path) {
  const MappedFile file(path);
  int w = 0, h = 0, n = 0;
  std::uint8_t* data = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(file.data().data()), static_cast<int>(file.data().size()), &w, &h, &n, 4);
  if (!data) throw InputError(file.path(), 0, std::string("not a readable image: ") + stbi_failure_reason());
  Image img;
  img.width = w;
  img.height = h;
  img.rgba.assign(data, data + std::size_t(4) * w * h);
  stbi_image_free(data);
  return img;
}

void write_png(const Image& img, const std::filesystem::path& path) {
  write_atomically(path, [&](std::ostream& out) {
    auto sink = [](void* ctx, void* data, int size) { static_cast<std::ostream*>(ctx)->write(static_cast<const char*>(data), size); };
    if (!stbi_write_png_to_func(sink, &out, img.width, img.height, 4, img.rgba.data(), img.width * 4)) throw IoError("cannot encode " + path.string());
  });
}

namespace {

// Bilinear sample at UV (u right, v up; texel centres at (i + ½)/W), repeat wrap.
std::array<double, 4> sample(const Image& img, Vec2 uv) {
  const double x = uv.x * img.width - 0.5, y = (1 - uv.y) * img.height - 0.5;
  const double fx = std::floor(x), fy = std::floor(y), ax = x - fx, ay = y - fy;
  auto wrap = [](long i, int n) { return static_cast<int>(((i % n) + n) % n); };
  std::array<double, 4> out{0, 0, 0, 0};
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int px = wrap(long(fx) + dx, img.width), py = wrap(long(fy) + dy, img.height);
      const double w = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
      const std::uint8_t* p = &img.rgba[4 * (std::size_t(py) * img.width + px)];
      for (int c = 0; c < 4; ++c) out[c] += w * p[c];
    }
  return out;
}

}  // namespace

Image bake_texture(const Metamesh& m, const Mesh& source, const Mesh& target, const Image& texture, int width, int height, int padding,
                   BakeStats* stats) {
  if (!source.has_uvs()) throw InputError("texture transfer: the source has no texture coordinates (OBJ vt) to bake onto");
  if (!target.has_uvs()) throw InputError("texture transfer: the target has no texture coordinates to look its texture up with");
  if (texture.width <= 0 || texture.height <= 0) throw InputError("texture transfer: the texture is empty");
  if (width <= 0 || height <= 0 || std::size_t(width) * height > (std::size_t(1) << 28)) throw InputError("texture transfer: bad output size");
  const CornerAttributes cs = corner_attributes(m, source, Side::source), ct = corner_attributes(m, target, Side::target);
  Image out;
  out.width = width;
  out.height = height;
  out.rgba.assign(std::size_t(4) * width * height, 0);
  std::vector<std::uint8_t> covered(std::size_t(width) * height, 0);
  BakeStats st;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    // The face in texel space of the output (x right, y down), with its target UVs.
    Vec2 p[3], q[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = {cs.uv[3 * f + k].x * width, (1 - cs.uv[3 * f + k].y) * height};
      q[k] = ct.uv[3 * f + k];
    }
    const double area = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (p[1].y - p[0].y);
    if (!(std::abs(area) > 0)) continue;
    const double x0 = std::min({p[0].x, p[1].x, p[2].x}), x1 = std::max({p[0].x, p[1].x, p[2].x});
    const double y0 = std::min({p[0].y, p[1].y, p[2].y}), y1 = std::max({p[0].y, p[1].y, p[2].y});
    const int i0 = std::max(0, int(std::ceil(x0 - 0.5))), i1 = std::min(width - 1, int(std::floor(x1 - 0.5)));
    const int j0 = std::max(0, int(std::ceil(y0 - 0.5))), j1 = std::min(height - 1, int(std::floor(y1 - 0.5)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const Vec2 c{i + 0.5, j + 0.5};
        auto edge = [&](Vec2 a, Vec2 b) { return ((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y)) / area; };
        const double w0 = edge(p[1], p[2]), w1 = edge(p[2], p[0]), w2 = edge(p[0], p[1]);
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;  // texel centre outside (shared edges: both faces may write; same value)
        const Vec2 uv = w0 * q[0] + w1 * q[1] + w2 * q[2];
        const auto colour = sample(texture, uv);
        const std::size_t at = std::size_t(j) * width + i;
        for (int ch = 0; ch < 4; ++ch) out.rgba[4 * at + ch] = static_cast<std::uint8_t>(std::clamp(std::lround(colour[ch]), 0L, 255L));
        if (!covered[at]) ++st.texels;
        covered[at] = 1;
      }
  }
  // Padding: breadth-first from the covered texels, `padding` rings deep.
  std::deque<std::size_t> ring;
  for (std::size_t at = 0; at < covered.size(); ++at)
    if (covered[at]) ring.push_back(at);
  for (int r = 0; r < padding; ++r) {
    std::deque<std::size_t> next;
    for (std::size_t at : ring) {
      const int i = int(at % width), j = int(at / width);
      const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
      for (int d = 0; d < 4; ++d) {
        const int ni = i + di[d], nj = j + dj[d];
        if (ni < 0 || nj < 0 || ni >= width || nj >= height) continue;
        const std::size_t n = std::size_t(nj) * width + ni;
        if (covered[n]) continue;
        covered[n] = 2;
        std::copy_n(&out.rgba[4 * at], 4, &out.rgba[4 * n]);
        ++st.padded;
        next.push_back(n);
      }
    }
    ring = std::move(next);
  }
  if (stats) *stats = st;
  return out;
}

}  // namespace meshmorph
