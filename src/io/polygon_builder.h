// Collects the polygons of a file and turns them into soup triangles: index checks, repeated
// vertices, triangulation, per-corner attributes. Shared by the OBJ, OFF and PLY readers.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "meshmorph/errors.h"
#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph::detail {

class PolygonBuilder {
 public:
  explicit PolygonBuilder(PolygonSoup& soup) : soup_(soup) {}

  /// Starts a polygon read at `line` (0 for binary files; then `face` names it in messages).
  void begin(long line) {
    begin_.push_back(static_cast<std::uint32_t>(pos_.size()));
    line_.push_back(static_cast<std::uint32_t>(line));
  }
  /// Adds a corner: 0-based position, UV and normal indices (-1 for none), not yet range-checked.
  void corner(std::int64_t p, std::int64_t uv = -1, std::int64_t n = -1) {
    pos_.push_back(p);
    uv_.push_back(uv);
    nrm_.push_back(n);
    any_uv_ = any_uv_ || uv >= 0;
    any_normal_ = any_normal_ || n >= 0;
  }
  std::size_t polygons() const { return begin_.size(); }

  /// Checks every polygon and appends its triangles to the soup. Throws InputError naming the line
  /// (or the face number in binary files).
  void finish() {
    begin_.push_back(static_cast<std::uint32_t>(pos_.size()));
    const std::size_t np = line_.size();
    const auto nv = static_cast<std::int64_t>(soup_.positions.size());
    const auto nuv = static_cast<std::int64_t>(soup_.uvs.size());
    const auto nn = static_cast<std::int64_t>(soup_.normals.size());
    soup_.triangles.reserve(soup_.triangles.size() + pos_.size() - 2 * np);
    if (any_uv_) soup_.corner_uv.reserve(3 * soup_.triangles.capacity());
    if (any_normal_) soup_.corner_normal.reserve(3 * soup_.triangles.capacity());
    std::vector<Vec3> corners;
    std::vector<std::array<std::uint32_t, 3>> local;
    for (std::size_t f = 0; f < np; ++f) {
      const std::uint32_t b = begin_[f], e = begin_[f + 1], n = e - b;
      auto fail = [&](const std::string& msg) {
        if (line_[f]) throw InputError(soup_.path, line_[f], msg);
        throw InputError(soup_.path, 0, "face " + std::to_string(f) + ": " + msg);
      };
      if (n < 3) fail("face has " + std::to_string(n) + " vertices (at least 3 are needed)");
      for (std::uint32_t i = b; i < e; ++i) {
        if (pos_[i] < 0 || pos_[i] >= nv)
          fail("vertex index " + std::to_string(pos_[i] + index_base_) + " out of range (the file has " + std::to_string(nv) + " vertices)");
        if (uv_[i] >= nuv)
          fail("texture coordinate index " + std::to_string(uv_[i] + index_base_) + " out of range (" + std::to_string(nuv) + " defined)");
        if (nrm_[i] >= nn)
          fail("normal index " + std::to_string(nrm_[i] + index_base_) + " out of range (" + std::to_string(nn) + " defined)");
        if (uv_[i] < -1 || nrm_[i] < -1) fail("attribute index out of range");
        if (n <= 32)
          for (std::uint32_t j = b; j < i; ++j)
            if (pos_[j] == pos_[i]) fail("face repeats vertex " + std::to_string(pos_[i] + index_base_));
      }
      if (n > 32) {
        std::vector<std::int64_t> sorted(pos_.begin() + b, pos_.begin() + e);
        std::sort(sorted.begin(), sorted.end());
        const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
        if (dup != sorted.end()) fail("face repeats vertex " + std::to_string(*dup + index_base_));
      }
      corners.clear();
      for (std::uint32_t i = b; i < e; ++i) corners.push_back(soup_.positions[pos_[i]]);
      local.clear();
      triangulate_polygon(corners, local);
      if (n > 3) ++soup_.polygons_triangulated;
      for (const auto& t : local) {
        soup_.triangles.push_back({static_cast<std::uint32_t>(pos_[b + t[0]]), static_cast<std::uint32_t>(pos_[b + t[1]]),
                                   static_cast<std::uint32_t>(pos_[b + t[2]])});
        soup_.face_line.push_back(line_[f]);
        for (int k = 0; k < 3; ++k) {
          if (any_uv_) soup_.corner_uv.push_back(static_cast<std::int32_t>(uv_[b + t[k]]));
          if (any_normal_) soup_.corner_normal.push_back(static_cast<std::int32_t>(nrm_[b + t[k]]));
        }
      }
    }
  }

  /// Indices in messages are shown as in the file: OBJ counts from 1, OFF and PLY from 0.
  void set_index_base(int base) { index_base_ = base; }

 private:
  PolygonSoup& soup_;
  std::vector<std::uint32_t> begin_, line_;
  std::vector<std::int64_t> pos_, uv_, nrm_;
  bool any_uv_ = false, any_normal_ = false;
  int index_base_ = 0;
};

}  // namespace meshmorph::detail
