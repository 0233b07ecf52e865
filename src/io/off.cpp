// OFF reader and writer: headers [ST][C][N][4][n]OFF, counts on the header line or the next,
// comments, colours as integers 0..255 or reals 0..1 with 3 or 4 components (as in libcgal-demo's
// dino.off and cactus.off), face colours ignored.
#include <ostream>
#include <string>

#include "meshmorph/io/mesh_io.h"
#include "number_format.h"
#include "polygon_builder.h"
#include "text_scanner.h"

namespace meshmorph {
namespace {

struct OffHeader {
  bool texcoords = false, colors = false, normals = false, homogeneous = false, dimension = false;
};

// Parses "[ST][C][N][4][n]OFF"; false when the token is not such a header.
bool parse_header(std::string_view t, OffHeader& h) {
  if (t.size() < 3 || t.substr(t.size() - 3) != "OFF") return false;
  t.remove_suffix(3);
  if (t.starts_with("ST")) h.texcoords = true, t.remove_prefix(2);
  if (t.starts_with("C")) h.colors = true, t.remove_prefix(1);
  if (t.starts_with("N")) h.normals = true, t.remove_prefix(1);
  if (t.starts_with("4")) h.homogeneous = true, t.remove_prefix(1);
  if (t.starts_with("n")) h.dimension = true, t.remove_prefix(1);
  return t.empty();
}

bool looks_integer(std::string_view t) { return t.find_first_of(".eE") == std::string_view::npos; }

}  // namespace

PolygonSoup read_off(std::string_view data, const std::string& path) {
  PolygonSoup soup;
  soup.path = path;
  soup.format = "off";
  detail::TextScanner s(data, path);
  detail::PolygonBuilder polygons(soup);
  if (!s.next_line()) throw InputError(path, 0, "no content (only comments or blank lines)");
  OffHeader h;
  std::string_view t = s.token();
  if (parse_header(t, h)) {
    if (s.rest().starts_with("BINARY")) s.fail("binary OFF is not supported; convert it to ASCII OFF, PLY or OBJ");
    if (h.dimension) {
      if (s.at_line_end() && !s.next_line()) s.fail("missing dimension after nOFF");
      const std::int64_t dim = s.integer("dimension");
      if (dim != 3) s.fail("nOFF dimension " + std::to_string(dim) + " is not supported (only 3)");
    }
    if (s.at_line_end() && !s.next_line()) throw InputError(path, s.line_number(), "truncated: missing vertex and face counts");
    t = s.token();
  } else if (t.empty() || (t[0] != '-' && (t[0] < '0' || t[0] > '9'))) {
    s.fail("not an OFF file: expected a header such as OFF, COFF, NOFF or STOFF, found '" +
           detail::TextScanner::printable(t) + "'");
  }
  const std::int64_t nv = s.parse_integer(t, "vertex count");
  const std::int64_t nf = s.integer("face count");
  if (!s.at_line_end()) s.integer("edge count");
  if (!s.at_line_end()) s.fail("unexpected '" + std::string(s.rest()) + "' after the counts");
  if (nv < 0 || nf < 0) s.fail("negative vertex or face count");
  // Every vertex line takes at least 6 bytes and every face line 8: larger counts cannot fit.
  const auto bytes = static_cast<std::int64_t>(data.size());
  if (nv > bytes / 6 || nf > bytes / 8)
    s.fail("truncated: declares " + std::to_string(nv) + " vertices and " + std::to_string(nf) + " faces, more than a file of " +
           std::to_string(bytes) + " bytes can hold");

  const int ncoord = h.homogeneous ? 4 : 3;
  const int fixed = ncoord + (h.normals ? 3 : 0) + (h.texcoords ? 2 : 0);
  soup.positions.reserve(static_cast<std::size_t>(nv));
  std::array<std::string_view, 16> tok{};
  bool any_color = false;
  for (std::int64_t i = 0; i < nv; ++i) {
    if (!s.next_line())
      throw InputError(path, s.line_number(), "truncated: expected " + std::to_string(nv) + " vertices, found " + std::to_string(i));
    int n = 0;
    for (std::string_view x = s.token(); !x.empty(); x = s.token()) {
      if (n == 16) s.fail("vertex line has too many values");
      tok[n++] = x;
    }
    // Colour components: whatever the line has beyond the fixed values, 3 or 4 of them. A plain
    // OFF header with coloured vertex lines is accepted too.
    const int ncolor = n - fixed;
    if (n < fixed || (ncolor != 0 && ncolor != 3 && ncolor != 4) || (h.colors && ncolor == 0))
      s.fail("vertex line has " + std::to_string(n) + " values, expected " + std::to_string(fixed) +
             (h.colors ? " plus 3 or 4 colour components" : ""));
    Vec3 p{s.parse_real(tok[0], "vertex coordinates"), s.parse_real(tok[1], "vertex coordinates"),
           s.parse_real(tok[2], "vertex coordinates")};
    int k = 3;
    if (h.homogeneous) {
      const double w = s.parse_real(tok[k++], "vertex coordinates");
      if (w == 0) s.fail("homogeneous coordinate w is 0");
      p = p / w;
    }
    soup.positions.push_back(p);
    if (h.normals) {
      soup.normals.push_back({s.parse_real(tok[k], "normal"), s.parse_real(tok[k + 1], "normal"), s.parse_real(tok[k + 2], "normal")});
      k += 3;
    }
    if (ncolor) {
      float c[4] = {1, 1, 1, 1};
      for (int j = 0; j < ncolor; ++j) {
        const std::string_view x = tok[k + j];
        const double v = s.parse_real(x, "vertex colour");
        c[j] = static_cast<float>(looks_integer(x) ? v / 255.0 : v);
      }
      k += ncolor;
      soup.colors.resize(soup.positions.size());
      soup.colors.back() = {c[0], c[1], c[2], c[3]};
      any_color = true;
    }
    if (h.texcoords) soup.uvs.push_back({s.parse_real(tok[k], "texture coordinates"), s.parse_real(tok[k + 1], "texture coordinates")});
  }
  if (any_color) soup.colors.resize(soup.positions.size());
  for (std::int64_t i = 0; i < nf; ++i) {
    if (!s.next_line())
      throw InputError(path, s.line_number(), "truncated: expected " + std::to_string(nf) + " faces, found " + std::to_string(i));
    const std::int64_t n = s.integer("face vertex count");
    if (n < 3) s.fail("face has " + std::to_string(n) + " vertices (at least 3 are needed)");
    polygons.begin(s.line_number());
    for (std::int64_t j = 0; j < n; ++j) {
      if (s.at_line_end()) s.fail("face declares " + std::to_string(n) + " vertices but lists " + std::to_string(j));
      const std::int64_t v = s.integer("face vertex index");
      polygons.corner(v, h.texcoords ? v : -1, h.normals ? v : -1);
    }
    // Anything after the indices is a face colour, which meshmorph does not use.
  }
  polygons.finish();
  return soup;
}

void write_off(const PolygonSoup& soup, std::ostream& out) {
  using detail::put;
  out << (soup.has_colors() ? "COFF\n" : "OFF\n");
  out << soup.positions.size() << ' ' << soup.triangles.size() << " 0\n";
  for (std::size_t v = 0; v < soup.positions.size(); ++v) {
    const Vec3 p = soup.positions[v];
    put(out, p.x), out << ' ', put(out, p.y), out << ' ', put(out, p.z);
    if (soup.has_colors()) {
      // Reals, so that colours read back exactly (integers would round to 1/255).
      const Color c = soup.colors[v];
      for (float x : {c.r, c.g, c.b, c.a}) {
        out << ' ', put(out, static_cast<double>(x));
        if (x == static_cast<float>(static_cast<int>(x))) out << ".0";
      }
    }
    out << '\n';
  }
  for (const auto& t : soup.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
}

}  // namespace meshmorph
