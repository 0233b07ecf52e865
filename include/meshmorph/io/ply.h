// PLY files as named elements of typed properties: the mesh reader and writer use it, and so do
// the metamesh exchange format and anything else that needs extra vertex or face properties.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

namespace meshmorph {

enum class PlyType : std::uint8_t { int8, uint8, int16, uint16, int32, uint32, float32, float64 };
enum class PlyFormat : std::uint8_t { ascii, binary_little_endian, binary_big_endian };

/// One property of an element. Values are held as doubles, which represent every PLY type exactly.
/// A scalar property has one value per element; a list property has list_begin (#elements + 1)
/// offsets into values.
struct PlyProperty {
  std::string name;
  PlyType type = PlyType::float64;
  bool is_list = false;
  PlyType count_type = PlyType::uint8;  // lists only
  std::vector<double> values;
  std::vector<std::uint32_t> list_begin;

  std::size_t list_size(std::size_t i) const { return list_begin[i + 1] - list_begin[i]; }
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
  std::vector<std::uint32_t> line;  // ascii files: the line each element starts on

  const PlyProperty* find(std::string_view property) const;
  /// Appends a scalar property (values: count of them).
  PlyProperty& add(std::string name, PlyType type, std::vector<double> values);
  /// Appends a list property (list_begin: count + 1 offsets into values).
  PlyProperty& add_list(std::string name, PlyType count_type, PlyType type, std::vector<std::uint32_t> list_begin,
                        std::vector<double> values);
  /// Appends `list uchar int vertex_indices` of triangles (count: triangles.size()).
  PlyProperty& add_triangles(std::span<const std::array<std::uint32_t, 3>> triangles);
};

struct PlyData {
  PlyFormat format = PlyFormat::binary_little_endian;
  std::vector<std::string> comments;
  std::vector<PlyElement> elements;

  const PlyElement* find(std::string_view element) const;
};

/// Parses a PLY file (ascii, binary little or big endian). Throws InputError naming the file and,
/// for the header and ascii bodies, the line.
PlyData read_ply(std::string_view data, const std::string& path);

/// Writes `ply` in ply.format. Values are converted to each property's type.
void write_ply(const PlyData& ply, std::ostream& out);

}  // namespace meshmorph
