// Meshes for benchmarks: real libcgal-demo meshes and denser versions of them.
#pragma once

#include <algorithm>
#include <map>
#include <string>

#include "meshmorph/io/mesh_io.h"

namespace meshmorph::bench {

inline std::string data_mesh(const std::string& name) { return std::string(MESHMORPH_TEST_DATA) + "/" + name; }

/// Splits every triangle into four at its edge midpoints (same surface, 4x the faces).
inline PolygonSoup subdivide_midpoint(const PolygonSoup& s) {
  PolygonSoup out;
  out.path = s.path + " (subdivided)";
  out.format = s.format;
  out.positions = s.positions;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const auto key = std::minmax(a, b);
    auto [it, fresh] = mid.try_emplace({key.first, key.second}, static_cast<std::uint32_t>(out.positions.size()));
    if (fresh) out.positions.push_back(0.5 * (s.positions[a] + s.positions[b]));
    return it->second;
  };
  for (const auto& t : s.triangles) {
    const std::uint32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
    out.triangles.push_back({t[0], ab, ca});
    out.triangles.push_back({ab, t[1], bc});
    out.triangles.push_back({ca, bc, t[2]});
    out.triangles.push_back({ab, bc, ca});
  }
  out.face_line.assign(out.triangles.size(), 0);
  return out;
}

}  // namespace meshmorph::bench
