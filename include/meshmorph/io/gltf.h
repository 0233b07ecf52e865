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

/// A mesh with morph targets and an animation of their weights, for write_morph_glb.
struct MorphGlb {
  struct Target {
    std::string name;
    std::vector<Vec3> positions, normals;  // the shape at weight 1 (normals may be empty)
    std::vector<Color> colors;             // COLOR_0 at weight 1 (empty: none; only with base colours)
  };
  std::string name = "morph";
  std::vector<Vec3> positions, normals;  // the base shape (all weights 0)
  std::vector<Color> colors;             // COLOR_0 of the base shape, or empty
  std::vector<Vec2> uv0, uv1;            // TEXCOORD_0 (the source's UVs) and TEXCOORD_1 (the target's), or empty; v up as in OBJ
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<Target> targets;
  std::vector<double> times;    // animation keyframes (seconds), LINEAR; empty: no animation
  std::vector<double> weights;  // times.size() x targets.size(), key by key
  // The node's pose at each key (translation, rotation as a unit quaternion x y z w, uniform
  // scale), or all empty: a fixed identity pose.
  std::vector<Vec3> node_translation;
  std::vector<std::array<double, 4>> node_rotation;
  std::vector<double> node_scale;
};

/// Writes a glTF 2.0 binary: one mesh, one primitive with POSITION and NORMAL (float), morph
/// target per Target (POSITION and NORMAL deltas) named by mesh.extras.targetNames, mesh.weights all 0,
/// and an animation of the weights on the node (../shared/NOTES.md, "glTF morph targets"). Atomic; throws IoError.
void write_morph_glb(const MorphGlb& morph, const std::filesystem::path& path);

}  // namespace meshmorph
