#include "meshmorph/io/ply.h"

#include <bit>
#include <cstring>
#include <ostream>
#include <string>

#include "meshmorph/errors.h"
#include "number_format.h"
#include "text_scanner.h"

namespace meshmorph {
namespace {

bool parse_type(std::string_view t, PlyType& out) {
  static const std::pair<std::string_view, PlyType> names[] = {
      {"char", PlyType::int8},     {"int8", PlyType::int8},       {"uchar", PlyType::uint8},   {"uint8", PlyType::uint8},
      {"short", PlyType::int16},   {"int16", PlyType::int16},     {"ushort", PlyType::uint16}, {"uint16", PlyType::uint16},
      {"int", PlyType::int32},     {"int32", PlyType::int32},     {"uint", PlyType::uint32},   {"uint32", PlyType::uint32},
      {"float", PlyType::float32}, {"float32", PlyType::float32}, {"double", PlyType::float64}, {"float64", PlyType::float64}};
  for (const auto& [name, type] : names)
    if (t == name) return out = type, true;
  return false;
}

const char* type_name(PlyType t) {
  switch (t) {
    case PlyType::int8: return "char";
    case PlyType::uint8: return "uchar";
    case PlyType::int16: return "short";
    case PlyType::uint16: return "ushort";
    case PlyType::int32: return "int";
    case PlyType::uint32: return "uint";
    case PlyType::float32: return "float";
    case PlyType::float64: return "double";
  }
  return "?";
}

std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::int8: case PlyType::uint8: return 1;
    case PlyType::int16: case PlyType::uint16: return 2;
    case PlyType::int32: case PlyType::uint32: case PlyType::float32: return 4;
    case PlyType::float64: return 8;
  }
  return 0;
}

bool is_integer_type(PlyType t) { return t != PlyType::float32 && t != PlyType::float64; }

template <class T>
T load(const char* p, bool swap) {
  T v;
  std::memcpy(&v, p, sizeof v);
  if (swap) {
    char b[sizeof v];
    std::memcpy(b, &v, sizeof v);
    for (std::size_t i = 0; i < sizeof v / 2; ++i) std::swap(b[i], b[sizeof v - 1 - i]);
    std::memcpy(&v, b, sizeof v);
  }
  return v;
}

double load_value(const char* p, PlyType t, bool swap) {
  switch (t) {
    case PlyType::int8: return load<std::int8_t>(p, false);
    case PlyType::uint8: return load<std::uint8_t>(p, false);
    case PlyType::int16: return load<std::int16_t>(p, swap);
    case PlyType::uint16: return load<std::uint16_t>(p, swap);
    case PlyType::int32: return load<std::int32_t>(p, swap);
    case PlyType::uint32: return load<std::uint32_t>(p, swap);
    case PlyType::float32: return load<float>(p, swap);
    case PlyType::float64: return load<double>(p, swap);
  }
  return 0;
}

template <class T>
void store(std::ostream& out, double v, bool swap) {
  T x = static_cast<T>(v);
  char b[sizeof x];
  std::memcpy(b, &x, sizeof x);
  if (swap)
    for (std::size_t i = 0; i < sizeof x / 2; ++i) std::swap(b[i], b[sizeof x - 1 - i]);
  out.write(b, sizeof x);
}

void store_value(std::ostream& out, double v, PlyType t, bool swap) {
  switch (t) {
    case PlyType::int8: return store<std::int8_t>(out, v, false);
    case PlyType::uint8: return store<std::uint8_t>(out, v, false);
    case PlyType::int16: return store<std::int16_t>(out, v, swap);
    case PlyType::uint16: return store<std::uint16_t>(out, v, swap);
    case PlyType::int32: return store<std::int32_t>(out, v, swap);
    case PlyType::uint32: return store<std::uint32_t>(out, v, swap);
    case PlyType::float32: return store<float>(out, v, swap);
    case PlyType::float64: return store<double>(out, v, swap);
  }
}

// Whether a value read from the file fits its declared type (ascii files can claim anything).
bool fits(double v, PlyType t) {
  switch (t) {
    case PlyType::int8: return v >= -128 && v <= 127;
    case PlyType::uint8: return v >= 0 && v <= 255;
    case PlyType::int16: return v >= -32768 && v <= 32767;
    case PlyType::uint16: return v >= 0 && v <= 65535;
    case PlyType::int32: return v >= -2147483648.0 && v <= 2147483647.0;
    case PlyType::uint32: return v >= 0 && v <= 4294967295.0;
    default: return true;
  }
}

}  // namespace

const PlyProperty* PlyElement::find(std::string_view property) const {
  for (const auto& p : properties)
    if (p.name == property) return &p;
  return nullptr;
}

PlyProperty& PlyElement::add(std::string name, PlyType type, std::vector<double> values) {
  MM_ASSERT(values.size() == count, "PLY property size differs from the element count");
  PlyProperty p;
  p.name = std::move(name);
  p.type = type;
  p.values = std::move(values);
  return properties.emplace_back(std::move(p));
}

PlyProperty& PlyElement::add_triangles(std::span<const std::array<std::uint32_t, 3>> triangles) {
  std::vector<std::uint32_t> begin(triangles.size() + 1);
  std::vector<double> idx;
  idx.reserve(3 * triangles.size());
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    begin[f] = static_cast<std::uint32_t>(3 * f);
    for (std::uint32_t v : triangles[f]) idx.push_back(v);
  }
  begin[triangles.size()] = static_cast<std::uint32_t>(3 * triangles.size());
  return add_list("vertex_indices", PlyType::uint8, PlyType::int32, std::move(begin), std::move(idx));
}

PlyProperty& PlyElement::add_list(std::string name, PlyType count_type, PlyType type, std::vector<std::uint32_t> list_begin,
                                  std::vector<double> values) {
  MM_ASSERT(list_begin.size() == count + 1 && list_begin.back() == values.size(), "PLY list offsets do not match");
  PlyProperty p;
  p.name = std::move(name);
  p.type = type;
  p.is_list = true;
  p.count_type = count_type;
  p.list_begin = std::move(list_begin);
  p.values = std::move(values);
  return properties.emplace_back(std::move(p));
}

const PlyElement* PlyData::find(std::string_view element) const {
  for (const auto& e : elements)
    if (e.name == element) return &e;
  return nullptr;
}

PlyData read_ply(std::string_view data, const std::string& path) {
  PlyData ply;
  // Header: lines up to end_header, within the first MiB.
  const std::size_t header_limit = std::min<std::size_t>(data.size(), 1u << 20);
  const std::size_t end = data.substr(0, header_limit).find("end_header");
  if (!data.starts_with("ply")) throw InputError(path, 1, "not a PLY file (it does not start with 'ply')");
  if (end == std::string_view::npos) throw InputError(path, 0, "no 'end_header' in the first MiB (truncated or not a PLY file)");
  std::size_t body = data.find('\n', end);
  if (body == std::string_view::npos) throw InputError(path, 0, "truncated after end_header");
  ++body;
  detail::TextScanner h(data.substr(0, body), path);
  h.next_line();
  if (h.token() != "ply") h.fail("not a PLY file (it does not start with 'ply')");
  bool have_format = false;
  long header_lines = 0;
  while (h.next_line()) {
    header_lines = h.line_number();
    const std::string_view key = h.token();
    if (key == "format") {
      const std::string_view f = h.token();
      if (f == "ascii") ply.format = PlyFormat::ascii;
      else if (f == "binary_little_endian") ply.format = PlyFormat::binary_little_endian;
      else if (f == "binary_big_endian") ply.format = PlyFormat::binary_big_endian;
      else h.fail("unknown PLY format '" + detail::TextScanner::printable(f) + "'");
      if (h.token() != "1.0") h.fail("unsupported PLY version (only 1.0)");
      have_format = true;
    } else if (key == "comment" || key == "obj_info") {
      ply.comments.emplace_back(h.rest());
    } else if (key == "element") {
      PlyElement e;
      e.name = std::string(h.token());
      if (e.name.empty()) h.fail("element without a name");
      const std::int64_t n = h.integer("element count");
      if (n < 0) h.fail("negative element count");
      e.count = static_cast<std::size_t>(n);
      ply.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (ply.elements.empty()) h.fail("property before any element");
      PlyProperty p;
      std::string_view t = h.token();
      if (t == "list") {
        p.is_list = true;
        const std::string_view ct = h.token();
        if (!parse_type(ct, p.count_type) || !is_integer_type(p.count_type)) h.fail("bad list count type '" + std::string(ct) + "'");
        t = h.token();
      }
      if (!parse_type(t, p.type)) h.fail("unknown property type '" + detail::TextScanner::printable(t) + "'");
      p.name = std::string(h.token());
      if (p.name.empty()) h.fail("property without a name");
      ply.elements.back().properties.push_back(std::move(p));
    } else if (key == "end_header") {
      break;
    } else {
      h.fail("unknown header line '" + detail::TextScanner::printable(key) + "'");
    }
  }
  if (!have_format) throw InputError(path, 0, "PLY header has no format line");

  const std::string_view rest = data.substr(body);
  if (ply.format == PlyFormat::ascii) {
    detail::TextScanner s(rest, path, false, header_lines);  // body lines continue the header's
    auto fail = [&](const std::string& msg) { throw InputError(path, s.line_number(), msg); };
    bool have_line = false;
    auto next_token = [&](const std::string& what) {
      while (!have_line || s.at_line_end()) {
        if (!s.next_line()) fail("truncated: missing " + what);
        have_line = true;
      }
      return s.token();
    };
    for (auto& e : ply.elements) {
      if (e.count > rest.size() / 2 + 1)
        throw InputError(path, 0, "element '" + e.name + "' declares " + std::to_string(e.count) + " entries, more than the file can hold");
      e.line.reserve(e.count);
      for (auto& p : e.properties) {
        p.values.reserve(p.is_list ? 3 * e.count : e.count);
        if (p.is_list) p.list_begin.assign(1, 0);
      }
      for (std::size_t i = 0; i < e.count; ++i) {
        const std::string what = e.name + " " + std::to_string(i) + " of " + std::to_string(e.count);
        for (auto& p : e.properties) {
          std::string_view t = next_token(what);
          if (&p == &e.properties.front()) e.line.push_back(static_cast<std::uint32_t>(s.line_number()));
          std::int64_t n = 1;
          if (p.is_list) {
            n = s.parse_integer(t, "list length");
            if (n < 0 || !fits(static_cast<double>(n), p.count_type)) fail("bad list length " + std::to_string(n));
          }
          for (std::int64_t j = 0; j < n; ++j) {
            if (p.is_list) t = next_token(what);
            const double v = is_integer_type(p.type) ? static_cast<double>(s.parse_integer(t, p.name.c_str()))
                                                     : s.parse_real(t, p.name.c_str());
            if (!fits(v, p.type)) fail("value " + std::string(t) + " of " + p.name + " does not fit type " + type_name(p.type));
            p.values.push_back(v);
          }
          if (p.is_list) p.list_begin.push_back(static_cast<std::uint32_t>(p.values.size()));
        }
      }
    }
    return ply;
  }

  const bool swap = (ply.format == PlyFormat::binary_big_endian) != (std::endian::native == std::endian::big);
  std::size_t pos = 0;
  for (auto& e : ply.elements) {
    std::size_t min_size = 0;
    for (const auto& p : e.properties) min_size += type_size(p.is_list ? p.count_type : p.type);
    if (min_size && e.count > (rest.size() - pos) / min_size)
      throw InputError(path, 0, "truncated: element '" + e.name + "' declares " + std::to_string(e.count) + " entries of at least " +
                                    std::to_string(min_size) + " bytes, but only " + std::to_string(rest.size() - pos) + " bytes remain");
    for (auto& p : e.properties) {
      p.values.reserve(p.is_list ? 3 * e.count : e.count);
      if (p.is_list) p.list_begin.assign(1, 0);
    }
    for (std::size_t i = 0; i < e.count; ++i) {
      for (auto& p : e.properties) {
        auto need = [&](std::size_t bytes) {
          if (pos + bytes > rest.size())
            throw InputError(path, 0, "truncated: " + e.name + " " + std::to_string(i) + " of " + std::to_string(e.count) + " is cut off");
        };
        std::size_t n = 1;
        if (p.is_list) {
          need(type_size(p.count_type));
          const double c = load_value(rest.data() + pos, p.count_type, swap);
          pos += type_size(p.count_type);
          if (c < 0) throw InputError(path, 0, e.name + " " + std::to_string(i) + ": negative list length");
          n = static_cast<std::size_t>(c);
        }
        const std::size_t sz = type_size(p.type);
        need(n * sz);
        for (std::size_t j = 0; j < n; ++j, pos += sz) p.values.push_back(load_value(rest.data() + pos, p.type, swap));
        if (p.is_list) p.list_begin.push_back(static_cast<std::uint32_t>(p.values.size()));
      }
    }
  }
  return ply;
}

void write_ply(const PlyData& ply, std::ostream& out) {
  out << "ply\nformat "
      << (ply.format == PlyFormat::ascii ? "ascii" : ply.format == PlyFormat::binary_little_endian ? "binary_little_endian" : "binary_big_endian")
      << " 1.0\n";
  for (const auto& c : ply.comments) out << "comment " << c << '\n';
  for (const auto& e : ply.elements) {
    out << "element " << e.name << ' ' << e.count << '\n';
    for (const auto& p : e.properties) {
      out << "property ";
      if (p.is_list) out << "list " << type_name(p.count_type) << ' ';
      out << type_name(p.type) << ' ' << p.name << '\n';
    }
  }
  out << "end_header\n";
  const bool swap = (ply.format == PlyFormat::binary_big_endian) != (std::endian::native == std::endian::big);
  for (const auto& e : ply.elements) {
    for (const auto& p : e.properties)
      MM_ASSERT(p.is_list ? p.list_begin.size() == e.count + 1 : p.values.size() == e.count, "PLY property '" + p.name + "' has the wrong size");
    for (std::size_t i = 0; i < e.count; ++i) {
      bool first = true;
      for (const auto& p : e.properties) {
        const std::size_t b = p.is_list ? p.list_begin[i] : i, n = p.is_list ? p.list_size(i) : 1;
        if (ply.format == PlyFormat::ascii) {
          if (p.is_list) out << (first ? "" : " ") << n, first = false;
          for (std::size_t j = 0; j < n; ++j) {
            out << (first ? "" : " ");
            first = false;
            const double v = p.values[b + j];
            if (is_integer_type(p.type)) detail::put(out, static_cast<std::int64_t>(v));
            else if (p.type == PlyType::float32) detail::put(out, static_cast<float>(v));
            else detail::put(out, v);
          }
        } else {
          if (p.is_list) store_value(out, static_cast<double>(n), p.count_type, swap);
          for (std::size_t j = 0; j < n; ++j) store_value(out, p.values[b + j], p.type, swap);
        }
      }
      if (ply.format == PlyFormat::ascii) out << '\n';
    }
  }
}

}  // namespace meshmorph
