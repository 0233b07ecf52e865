// What a mesh file holds, before any topology is built: positions in file order, triangles
// (polygons are triangulated on reading) and OBJ-style indexed per-corner attributes.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "meshmorph/geometry/vec.h"

namespace meshmorph {

struct PolygonSoup {
  std::string path;    // the file it came from, for messages
  std::string format;  // "obj", "off", "ply", "stl"

  std::vector<Vec3> positions;                         // #V, in file order
  std::vector<std::array<std::uint32_t, 3>> triangles;  // #F, counter-clockwise as given in the file
  std::vector<std::uint32_t> face_line;                // #F: line of the face in a text file, else 0

  // Per-corner attributes: corner 3f+k of triangle f (vertex triangles[f][k]) uses
  // uvs[corner_uv[3f+k]]; -1 means none. Both arrays are empty when the file has no UVs; the same
  // for normals. Seams are kept: one vertex may have several UVs or normals.
  std::vector<Vec2> uvs;
  std::vector<std::int32_t> corner_uv;  // 3#F or empty
  std::vector<Vec3> normals;
  std::vector<std::int32_t> corner_normal;  // 3#F or empty
  std::vector<Color> colors;                // #V or empty: per-vertex colours

  std::size_t polygons_triangulated = 0;  // input polygons with more than 3 corners

  bool has_uvs() const { return !corner_uv.empty(); }
  bool has_normals() const { return !corner_normal.empty(); }
  bool has_colors() const { return !colors.empty(); }
};

/// Triangulates one polygon of 3 or more corners given by its positions (in order): ear clipping in
/// the plane of its Newell normal, falling back to a fan when no ear is found (a degenerate
/// polygon). Appends triples of local corner indices (0..n-1) to `out`, n - 2 of them.
void triangulate_polygon(std::span<const Vec3> corners, std::vector<std::array<std::uint32_t, 3>>& out);

}  // namespace meshmorph
