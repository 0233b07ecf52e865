// Corner attributes of the metamesh (paper §5, "attributes"): every metamesh face lies inside one
// source face and one target face (the certificate), so its corners' UVs and normals are that
// face's corner values interpolated at the corner's position. And texture transfer: the target's
// texture baked onto the source's UV layout through the map.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

/// Per corner of the metamesh (corner 3f+k: vertex faces[f][k]), from one input; a member is empty
/// when that input has no such attribute.
struct CornerAttributes {
  std::vector<Vec2> uv;      // 3#F
  std::vector<Vec3> normal;  // 3#F, unit
};

/// Interpolates `mesh`'s corner UVs and normals (side: which input of `m` it is) at every metamesh
/// corner, in the input face that contains the metamesh face.
CornerAttributes corner_attributes(const Metamesh& m, const Mesh& mesh, Side side);

/// Metamesh vertices split where corner attributes differ (seams of either input; tolerance 1e-7).
struct SplitVertices {
  std::vector<std::uint32_t> origin;                  // #RV: the metamesh vertex of each render vertex
  std::vector<std::uint32_t> corner;                  // #RV: a metamesh corner (3f+k) that uses it
  std::vector<std::array<std::uint32_t, 3>> faces;    // #F: the metamesh faces on render vertices
};
SplitVertices split_at_seams(const Metamesh& m, const CornerAttributes& source, const CornerAttributes& target);

/// An RGBA8 image, rows top to bottom.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // 4·width·height
};

/// Reads a PNG (or any format stb_image reads) as RGBA8. Throws InputError naming the file.
Image read_image(const std::filesystem::path& path);
/// Writes a PNG atomically. Throws IoError.
void write_png(const Image& image, const std::filesystem::path& path);

struct BakeStats {
  std::size_t texels = 0;   // texels covered by the source's UV layout
  std::size_t padded = 0;   // uncovered texels filled from a covered neighbour (seam padding)
};

/// Texture transfer: an image over the source's UV layout whose texel at source UV u shows the
/// target's `texture` at the target UV of M(s(u)), with M the piecewise linear map of the metamesh
/// (each metamesh face is rasterized in source UV space with its target UVs interpolated; bilinear
/// sampling, repeat wrap). Texels outside the layout get alpha 0, except `padding` texels around
/// it, filled from their nearest covered neighbour so that mipmaps do not bleed. Throws InputError
/// when either input has no UVs.
Image bake_texture(const Metamesh& m, const Mesh& source, const Mesh& target, const Image& texture, int width, int height,
                   int padding = 2, BakeStats* stats = nullptr);

}  // namespace meshmorph
