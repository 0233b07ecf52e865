// A small software renderer: a mesh (with its vertex colours) to a PNG, for looking at what the
// pipeline makes (parameterizations, base domains, morph frames) without a GPU or a browser.
#pragma once

#include <filesystem>

#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph {

struct RenderOptions {
  int width = 800, height = 800;
  double azimuth = 30;    // degrees around the up (+y) axis, 0 looking down -z
  double elevation = 15;  // degrees above the horizon
  bool edges = false;     // draw triangle edges
  Color background{1, 1, 1, 1};
};

/// Renders `soup` orthographically, framed to its bounding box, lit from the camera, vertex colours
/// interpolated (grey without colours), and writes a PNG atomically. Throws IoError on failure.
void render_png(const PolygonSoup& soup, const std::filesystem::path& path, const RenderOptions& options = {});

}  // namespace meshmorph
