// OBJ reader and writer. Hand-written rather than tinyobjloader because bad input must fail with the
// line and the reason (tinyobjloader reads a non-numeric coordinate as 0 without a word).
#include <array>
#include <charconv>
#include <ostream>
#include <string>
#include <unordered_set>

#include "meshmorph/io/mesh_io.h"
#include "number_format.h"
#include "polygon_builder.h"
#include "text_scanner.h"

namespace meshmorph {
namespace {

// Statements of the OBJ specification that carry nothing meshmorph uses.
bool ignored_statement(std::string_view k) {
  static const std::unordered_set<std::string_view> names = {
      "vp", "l", "p", "o", "g", "s", "mg", "usemtl", "mtllib", "usemap", "maplib", "lod", "bevel",
      "c_interp", "d_interp", "shadow_obj", "trace_obj", "ctech", "stech", "cstype", "deg", "bmat",
      "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp", "end", "con", "call", "csh"};
  return names.contains(k);
}

float parse_float(detail::TextScanner& s, std::string_view t) {
  float v = 0;
  const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || p != t.data() + t.size() || !std::isfinite(v))
    s.fail("non-numeric token '" + detail::TextScanner::printable(t) + "' in vertex colour");
  return v;
}

}  // namespace

PolygonSoup read_obj(std::string_view data, const std::string& path) {
  PolygonSoup soup;
  soup.path = path;
  soup.format = "obj";
  detail::TextScanner s(data, path, /*continuation=*/true);
  detail::PolygonBuilder polygons(soup);
  polygons.set_index_base(1);
  std::vector<Color> colors;
  bool any_color = false;
  std::array<std::string_view, 8> tok{};

  // An OBJ index (1-based, or negative: relative to the elements defined so far) as 0-based.
  auto resolve = [&](std::string_view t, std::size_t defined, const char* what) -> std::int64_t {
    const std::int64_t i = s.parse_integer(t, what);
    if (i == 0) s.fail(std::string(what) + " 0 (OBJ indices start at 1)");
    if (i < 0) {
      if (-i > static_cast<std::int64_t>(defined))
        s.fail(std::string(what) + " " + std::string(t) + " out of range (" + std::to_string(defined) + " defined before it)");
      return static_cast<std::int64_t>(defined) + i;
    }
    return i - 1;
  };

  while (s.next_line()) {
    const std::string_view key = s.token();
    if (key == "v") {
      int n = 0;
      for (std::string_view t = s.token(); !t.empty(); t = s.token()) {
        if (n == 8) s.fail("vertex has more than 7 values (x y z [w] or x y z r g b expected)");
        tok[n++] = t;
      }
      if (n != 3 && n != 4 && n != 6 && n != 7) s.fail("vertex has " + std::to_string(n) + " values (x y z, x y z w or x y z r g b expected)");
      Vec3 p{s.parse_real(tok[0], "vertex coordinates"), s.parse_real(tok[1], "vertex coordinates"),
             s.parse_real(tok[2], "vertex coordinates")};
      if (n == 4) s.parse_real(tok[3], "vertex weight");
      soup.positions.push_back(p);
      if (n >= 6) {
        const int o = n - 3;
        colors.resize(soup.positions.size());
        colors.back() = {parse_float(s, tok[o]), parse_float(s, tok[o + 1]), parse_float(s, tok[o + 2]), 1.0f};
        any_color = true;
      }
    } else if (key == "vt") {
      const double u = s.real("texture coordinates");
      const double v = s.at_line_end() ? 0.0 : s.real("texture coordinates");
      if (!s.at_line_end()) s.real("texture coordinates");
      if (!s.at_line_end()) s.fail("texture coordinate has more than 3 values");
      soup.uvs.push_back({u, v});
    } else if (key == "vn") {
      Vec3 n{s.real("normal"), s.real("normal"), s.real("normal")};
      if (!s.at_line_end()) s.fail("normal has more than 3 values");
      soup.normals.push_back(n);
    } else if (key == "f" || key == "fo") {
      polygons.begin(s.line_number());
      for (std::string_view t = s.token(); !t.empty(); t = s.token()) {
        const std::size_t a = t.find('/');
        std::int64_t vi = resolve(t.substr(0, a), soup.positions.size(), "vertex index"), ti = -1, ni = -1;
        if (a != std::string_view::npos) {
          const std::string_view rest = t.substr(a + 1);
          const std::size_t b = rest.find('/');
          const std::string_view tt = rest.substr(0, b);
          if (!tt.empty()) ti = resolve(tt, soup.uvs.size(), "texture coordinate index");
          if (b != std::string_view::npos) {
            const std::string_view nt = rest.substr(b + 1);
            if (nt.empty() || nt.find('/') != std::string_view::npos) s.fail("malformed face corner '" + std::string(t) + "'");
            ni = resolve(nt, soup.normals.size(), "normal index");
          }
        }
        polygons.corner(vi, ti, ni);
      }
    } else if (!ignored_statement(key)) {
      s.fail("unknown statement '" + detail::TextScanner::printable(key) + "' (not an OBJ file?)");
    }
  }
  if (soup.positions.empty()) throw InputError(path, 0, "no vertices (not an OBJ file?)");
  if (any_color) {
    colors.resize(soup.positions.size());  // vertices after the last coloured one stay white
    soup.colors = std::move(colors);
  }
  polygons.finish();
  return soup;
}

void write_obj(const PolygonSoup& soup, std::ostream& out) {
  using detail::put;
  out << "# written by meshmorph\n";
  for (std::size_t v = 0; v < soup.positions.size(); ++v) {
    const Vec3 p = soup.positions[v];
    out << "v ";
    put(out, p.x), out << ' ', put(out, p.y), out << ' ', put(out, p.z);
    if (soup.has_colors()) {
      const Color c = soup.colors[v];
      out << ' ', put(out, c.r), out << ' ', put(out, c.g), out << ' ', put(out, c.b);
    }
    out << '\n';
  }
  for (const Vec2 t : soup.uvs) out << "vt ", put(out, t.x), out << ' ', put(out, t.y), out << '\n';
  for (const Vec3 n : soup.normals) out << "vn ", put(out, n.x), out << ' ', put(out, n.y), out << ' ', put(out, n.z), out << '\n';
  for (std::size_t f = 0; f < soup.triangles.size(); ++f) {
    out << 'f';
    for (int k = 0; k < 3; ++k) {
      const std::size_t c = 3 * f + k;
      out << ' ', put(out, soup.triangles[f][k] + 1);
      const std::int32_t t = soup.has_uvs() ? soup.corner_uv[c] : -1;
      const std::int32_t n = soup.has_normals() ? soup.corner_normal[c] : -1;
      if (t >= 0 || n >= 0) out << '/';
      if (t >= 0) put(out, t + 1);
      if (n >= 0) out << '/', put(out, n + 1);
    }
    out << '\n';
  }
}

}  // namespace meshmorph
