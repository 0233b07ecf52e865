// The editor's web assets, embedded at build time (cmake/web_assets.cmake).
#pragma once

#include <span>
#include <string_view>

namespace meshmorph::serve {

struct Asset {
  std::string_view url;           // "/" for the page, "/app.js", "/three/build/three.module.js", ...
  std::string_view content_type;  // "text/html", "text/javascript", "text/css", "text/plain" (all UTF-8)
  std::string_view data;
};

/// Every embedded asset.
std::span<const Asset> web_assets();

}  // namespace meshmorph::serve
