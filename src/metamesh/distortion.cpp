#include <vector>

#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

Distortion map_distortion(const Metamesh& m) {
  std::vector<DistortionSample> samples;
  samples.reserve(m.faces.size());
  for (const auto& c : m.faces) {
    // Each side's triangle embedded isometrically; J maps the source's onto the target's.
    const TriangleFrame s = triangle_frame(m.source_position[c[0]], m.source_position[c[1]], m.source_position[c[2]]);
    const TriangleFrame t = triangle_frame(m.target_position[c[0]], m.target_position[c[1]], m.target_position[c[2]]);
    if (!(s.l1 > 0 && s.py > 0 && t.l1 > 0 && t.py > 0)) continue;  // degenerate on a side
    samples.push_back(linear_map(s, Vec2{t.l1, 0}, Vec2{t.px, t.py}));
  }
  return summarize_distortion(samples);
}

}  // namespace meshmorph
