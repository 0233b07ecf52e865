// glTF 2.0 binary (.glb) output through tinygltf.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph {

/// Writes `soup` as a .glb: one mesh of one triangle primitive with POSITION (float, with min and
/// max), COLOR_0 when the soup has vertex colours, and 32-bit indices. Atomic; throws IoError.
void write_glb(const PolygonSoup& soup, const std::filesystem::path& path);

/// A mesh with one morph target and an animation of its weight, for write_morph_glb.
struct MorphGlb {
  std::string name = "morph", target_name = "target";
  std::vector<Vec3> positions, normals;                // the base shape (weight 0)
  std::vector<Vec3> target_positions, target_normals;  // the shape at weight 1 (normals may be empty)
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<double> times, weights;  // animation keyframes (seconds, weight), LINEAR; empty: none
};

/// Writes a glTF 2.0 binary: one mesh, one primitive with POSITION and NORMAL (float), one morph
/// target of POSITION and NORMAL deltas named by mesh.extras.targetNames, mesh.weights [0], and an
/// animation of the weight on the node (../shared/NOTES.md, "glTF morph targets"). Atomic; throws IoError.
void write_morph_glb(const MorphGlb& morph, const std::filesystem::path& path);

}  // namespace meshmorph
