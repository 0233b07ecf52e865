// glTF 2.0 binary (.glb) output through tinygltf.
#pragma once

#include <filesystem>

#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph {

/// Writes `soup` as a .glb: one mesh of one triangle primitive with POSITION (float, with min and
/// max), COLOR_0 when the soup has vertex colours, and 32-bit indices. Atomic; throws IoError.
void write_glb(const PolygonSoup& soup, const std::filesystem::path& path);

}  // namespace meshmorph
