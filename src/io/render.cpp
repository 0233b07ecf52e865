#include "meshmorph/io/render.h"

#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <ostream>
#include <vector>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"

namespace meshmorph {

void render_png(const PolygonSoup& soup, const std::filesystem::path& path, const RenderOptions& o) {
  const int w = o.width, h = o.height;
  if (w <= 0 || h <= 0 || w > 16384 || h > 16384) throw InputError("image size must be between 1 and 16384 pixels");
  // Camera frame: looking along -forward, up roughly +y.
  const double az = o.azimuth * std::numbers::pi / 180, el = o.elevation * std::numbers::pi / 180;
  const Vec3 forward{std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el)};  // from the mesh to the eye
  const Vec3 right = normalized(cross({0, 1, 0}, forward)), up = cross(forward, right);
  BoundingBox box;
  for (const auto& t : soup.triangles)
    for (auto v : t) box.add(soup.positions[v]);
  const Vec3 center = 0.5 * (box.min + box.max);
  std::vector<Vec3> screen(soup.positions.size());
  const double scale = 0.92 * std::min(w, h) / std::max(box.diagonal(), 1e-300);
  for (std::size_t v = 0; v < soup.positions.size(); ++v) {
    const Vec3 d = soup.positions[v] - center;
    screen[v] = {0.5 * w + scale * dot(d, right), 0.5 * h - scale * dot(d, up), dot(d, forward)};
  }
  std::vector<float> depth(static_cast<std::size_t>(w) * h, -HUGE_VALF);
  std::vector<unsigned char> rgb(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < depth.size(); ++i) {
    rgb[3 * i] = static_cast<unsigned char>(255 * o.background.r);
    rgb[3 * i + 1] = static_cast<unsigned char>(255 * o.background.g);
    rgb[3 * i + 2] = static_cast<unsigned char>(255 * o.background.b);
  }
  for (const auto& t : soup.triangles) {
    const Vec3 a = screen[t[0]], b = screen[t[1]], c = screen[t[2]];
    const Vec3 n = normalized(cross(soup.positions[t[1]] - soup.positions[t[0]], soup.positions[t[2]] - soup.positions[t[0]]));
    const double light = 0.25 + 0.75 * std::abs(dot(n, forward));
    const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (area == 0) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x, b.x, c.x}))));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({a.x, b.x, c.x}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y, b.y, c.y}))));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({a.y, b.y, c.y}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double l0 = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
        const double l1 = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
        const double l2 = 1 - l0 - l1;
        if (l0 < 0 || l1 < 0 || l2 < 0) continue;
        const double z = l0 * a.z + l1 * b.z + l2 * c.z;
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        if (z <= depth[i]) continue;
        depth[i] = static_cast<float>(z);
        Color col{0.78f, 0.78f, 0.8f, 1};
        if (soup.has_colors()) {
          const Color c0 = soup.colors[t[0]], c1 = soup.colors[t[1]], c2 = soup.colors[t[2]];
          col = {static_cast<float>(l0 * c0.r + l1 * c1.r + l2 * c2.r), static_cast<float>(l0 * c0.g + l1 * c1.g + l2 * c2.g),
                 static_cast<float>(l0 * c0.b + l1 * c1.b + l2 * c2.b), 1};
        }
        double shade = light;
        if (o.edges && std::min({l0, l1, l2}) * std::abs(area) / std::max({norm(b - a), norm(c - b), norm(a - c)}) < 0.6) shade *= 0.35;
        rgb[3 * i] = static_cast<unsigned char>(std::clamp(255 * col.r * shade, 0.0, 255.0));
        rgb[3 * i + 1] = static_cast<unsigned char>(std::clamp(255 * col.g * shade, 0.0, 255.0));
        rgb[3 * i + 2] = static_cast<unsigned char>(std::clamp(255 * col.b * shade, 0.0, 255.0));
      }
  }
  write_atomically(path, [&](std::ostream& out) {
    auto sink = [](void* ctx, void* data, int size) { static_cast<std::ostream*>(ctx)->write(static_cast<const char*>(data), size); };
    if (!stbi_write_png_to_func(sink, &out, w, h, 3, rgb.data(), w * 3)) throw IoError("cannot encode " + path.string());
  });
}

}  // namespace meshmorph
