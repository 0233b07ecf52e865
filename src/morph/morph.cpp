#include "meshmorph/morph/morph.h"

#include <charconv>
#include <cmath>
#include <numbers>
#include <sstream>

#include "meshmorph/errors.h"

namespace meshmorph {

double Schedule::theta(double t) const {
  t = std::clamp(t, 0.0, 1.0);
  switch (kind) {
    case Kind::linear: return t;
    case Kind::cosine: return 0.5 - 0.5 * std::cos(std::numbers::pi * t);
    case Kind::keyframes: break;
  }
  if (t <= keys.front()[0]) return keys.front()[1];
  if (t >= keys.back()[0]) return keys.back()[1];
  std::size_t i = 0;
  while (keys[i + 1][0] < t) ++i;
  const double h = keys[i + 1][0] - keys[i][0], s = (t - keys[i][0]) / h;
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * keys[i][1] + (s3 - 2 * s2 + s) * h * slopes[i] + (-2 * s3 + 3 * s2) * keys[i + 1][1] +
         (s3 - s2) * h * slopes[i + 1];
}

std::string Schedule::describe() const {
  if (kind == Kind::linear) return "linear";
  if (kind == Kind::cosine) return "cosine";
  std::ostringstream s;
  s << "keyframes:";
  for (std::size_t i = 0; i < keys.size(); ++i) s << (i ? "," : "") << keys[i][0] << ':' << keys[i][1];
  return s.str();
}

Schedule parse_schedule(std::string_view text) {
  Schedule s;
  if (text == "linear") return s;
  if (text == "cosine") return s.kind = Schedule::Kind::cosine, s;
  constexpr std::string_view prefix = "keyframes:";
  if (text.substr(0, prefix.size()) != prefix)
    throw InputError("schedule '" + std::string(text) + "': expected linear, cosine or keyframes:t:θ,t:θ,...");
  s.kind = Schedule::Kind::keyframes;
  std::string_view rest = text.substr(prefix.size());
  auto number = [&](std::string_view tok) {
    double x = 0;
    const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), x);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(x))
      throw InputError("schedule: '" + std::string(tok) + "' is not a number");
    return x;
  };
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view key = rest.substr(0, comma);
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    const std::size_t colon = key.find(':');
    if (colon == std::string_view::npos) throw InputError("schedule: keyframe '" + std::string(key) + "' is not t:θ");
    const double t = number(key.substr(0, colon)), th = number(key.substr(colon + 1));
    if (t < 0 || t > 1 || th < 0 || th > 1) throw InputError("schedule: keyframe '" + std::string(key) + "' is outside [0, 1]");
    if (!s.keys.empty() && t <= s.keys.back()[0]) throw InputError("schedule: keyframe times must increase (at '" + std::string(key) + "')");
    s.keys.push_back({t, th});
  }
  if (s.keys.size() < 2) throw InputError("schedule: keyframes need at least two keys");
  // Fritsch–Carlson slopes.
  const std::size_t n = s.keys.size();
  std::vector<double> d(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) d[i] = (s.keys[i + 1][1] - s.keys[i][1]) / (s.keys[i + 1][0] - s.keys[i][0]);
  s.slopes.assign(n, 0);
  s.slopes[0] = d[0], s.slopes[n - 1] = d[n - 2];
  for (std::size_t i = 1; i + 1 < n; ++i) s.slopes[i] = d[i - 1] * d[i] <= 0 ? 0 : (d[i - 1] + d[i]) / 2;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    if (d[i] == 0) {
      s.slopes[i] = s.slopes[i + 1] = 0;
      continue;
    }
    const double a = s.slopes[i] / d[i], b = s.slopes[i + 1] / d[i], r = a * a + b * b;
    if (r > 9) s.slopes[i] = 3 / std::sqrt(r) * a * d[i], s.slopes[i + 1] = 3 / std::sqrt(r) * b * d[i];
  }
  return s;
}

std::vector<Vec3> morph_positions(const Metamesh& m, double theta) {
  std::vector<Vec3> p(m.source_position.size());
  for (std::size_t v = 0; v < p.size(); ++v) p[v] = (1 - theta) * m.source_position[v] + theta * m.target_position[v];
  // Exact at the ends: (1 − 0)·P_s + 0·P_t is P_s, (1 − 1)·P_s + 1·P_t is P_t, in doubles too.
  return p;
}

std::vector<Vec3> vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<std::uint32_t, 3>>& faces) {
  std::vector<Vec3> n(positions.size(), Vec3{0, 0, 0});
  for (const auto& f : faces) {
    const Vec3 a = cross(positions[f[1]] - positions[f[0]], positions[f[2]] - positions[f[0]]);
    for (std::uint32_t v : f) n[v] = n[v] + a;
  }
  for (Vec3& x : n) {
    const double l = norm(x);
    x = l > 0 ? x / l : Vec3{0, 0, 0};
  }
  return n;
}

}  // namespace meshmorph
