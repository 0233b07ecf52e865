// STL reader (ascii and binary, corners welded by exact position) and binary writer.
#include <bit>
#include <cstring>
#include <ostream>
#include <unordered_map>

#include "meshmorph/errors.h"
#include "meshmorph/io/mesh_io.h"
#include "text_scanner.h"

namespace meshmorph {
namespace {

struct PositionHash {
  std::size_t operator()(const Vec3& p) const {
    auto bits = [](double x) { return std::bit_cast<std::uint64_t>(x + 0.0); };  // -0 == 0
    std::uint64_t h = bits(p.x) * 0x9E3779B97F4A7C15ull;
    h ^= bits(p.y) + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    h ^= bits(p.z) + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

// Welds triangle corners at identical positions into shared vertices.
class Welder {
 public:
  explicit Welder(PolygonSoup& soup, std::size_t triangles) : soup_(soup) { index_.reserve(triangles); }
  std::uint32_t add(Vec3 p) {
    p = {p.x + 0.0, p.y + 0.0, p.z + 0.0};
    const auto [it, fresh] = index_.try_emplace(p, static_cast<std::uint32_t>(soup_.positions.size()));
    if (fresh) soup_.positions.push_back(p);
    return it->second;
  }

 private:
  PolygonSoup& soup_;
  std::unordered_map<Vec3, std::uint32_t, PositionHash> index_;
};

void add_triangle(PolygonSoup& soup, std::array<std::uint32_t, 3> t, const std::string& path, long line, std::size_t index) {
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
    throw InputError(path, line, "triangle " + std::to_string(index) + " repeats a vertex (two corners at the same position)");
  soup.triangles.push_back(t);
  soup.face_line.push_back(static_cast<std::uint32_t>(line));
}

PolygonSoup read_ascii_stl(std::string_view data, const std::string& path) {
  PolygonSoup soup;
  soup.path = path;
  soup.format = "stl";
  detail::TextScanner s(data, path);
  Welder weld(soup, data.size() / 200);
  auto expect = [&](std::string_view word) {
    if (!s.next_line()) throw InputError(path, s.line_number(), "truncated: expected '" + std::string(word) + "'");
    const std::string_view t = s.token();
    if (t != word) s.fail("expected '" + std::string(word) + "', found '" + detail::TextScanner::printable(t) + "'");
  };
  bool in_solid = false;
  while (s.next_line()) {
    const std::string_view key = s.token();
    if (key == "solid") {
      in_solid = true;
    } else if (key == "endsolid") {
      in_solid = false;
    } else if (key == "facet" && in_solid) {
      const long line = s.line_number();
      if (s.token() != "normal") s.fail("expected 'facet normal'");
      expect("outer");
      if (s.token() != "loop") s.fail("expected 'outer loop'");
      std::array<std::uint32_t, 3> t{};
      for (int k = 0; k < 3; ++k) {
        expect("vertex");
        // STL stores single precision: round like a binary file would, so both forms weld alike.
        Vec3 p;
        for (int j = 0; j < 3; ++j) p[j] = static_cast<float>(s.real("vertex coordinates"));
        t[k] = weld.add(p);
      }
      expect("endloop");
      expect("endfacet");
      add_triangle(soup, t, path, line, soup.triangles.size());
    } else {
      s.fail("unexpected '" + detail::TextScanner::printable(key) + "' in an ASCII STL file");
    }
  }
  if (in_solid && soup.triangles.empty()) throw InputError(path, s.line_number(), "truncated: no facets and no 'endsolid'");
  return soup;
}

}  // namespace

PolygonSoup read_stl(std::string_view data, const std::string& path) {
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    if constexpr (std::endian::native == std::endian::big) n = __builtin_bswap32(n);
    if (84 + 50 * static_cast<std::uint64_t>(n) == data.size()) {
      PolygonSoup soup;
      soup.path = path;
      soup.format = "stl";
      Welder weld(soup, n);
      soup.triangles.reserve(n);
      for (std::uint32_t i = 0; i < n; ++i) {
        const char* rec = data.data() + 84 + 50 * static_cast<std::size_t>(i);
        std::array<std::uint32_t, 3> t{};
        for (int k = 0; k < 3; ++k) {
          float c[3];
          std::memcpy(c, rec + 12 + 12 * k, 12);
          const Vec3 p{c[0], c[1], c[2]};
          if (!is_finite(p)) throw InputError(path, 0, "triangle " + std::to_string(i) + " has a coordinate that is not finite");
          t[k] = weld.add(p);
        }
        add_triangle(soup, t, path, 0, i);
      }
      return soup;
    }
  }
  std::size_t i = 0;
  while (i < data.size() && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
  if (data.substr(i).starts_with("solid")) return read_ascii_stl(data, path);
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    const std::uint64_t expected = 84 + 50 * static_cast<std::uint64_t>(n);
    throw InputError(path, 0, std::string(expected > data.size() ? "truncated" : "not an STL file") +
                                  ": binary STL header declares " + std::to_string(n) + " triangles (" + std::to_string(expected) +
                                  " bytes) but the file has " + std::to_string(data.size()) + " bytes, and it does not start with 'solid'");
  }
  throw InputError(path, 0, "not an STL file: too short for binary STL and it does not start with 'solid'");
}

void write_stl(const PolygonSoup& soup, std::ostream& out) {
  char header[80] = "binary STL written by meshmorph";
  out.write(header, 80);
  const auto n = static_cast<std::uint32_t>(soup.triangles.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : soup.triangles) {
    const Vec3 a = soup.positions[t[0]], b = soup.positions[t[1]], c = soup.positions[t[2]];
    const Vec3 nrm = normalized(cross(b - a, c - a));
    float rec[12] = {float(nrm.x), float(nrm.y), float(nrm.z)};
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) rec[3 + 3 * k + j] = static_cast<float>(soup.positions[t[k]][j]);
    out.write(reinterpret_cast<const char*>(rec), sizeof rec);
    const std::uint16_t attr = 0;
    out.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

}  // namespace meshmorph
