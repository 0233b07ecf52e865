#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {
namespace {

// A triangle's edges b - a and c - a in an orthonormal frame of its plane (2x2, columns).
struct Frame2 {
  double m[2][2];
  double area2;  // twice the area
};

Frame2 frame(Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 e1 = b - a, e2 = c - a;
  const double l = norm(e1);
  Frame2 f{};
  if (!(l > 0)) return f;
  const Vec3 u = e1 / l;
  const Vec3 n = cross(e1, e2);
  const double nn = norm(n);
  if (!(nn > 0)) return f;
  const Vec3 v = cross(n / nn, u);
  f.m[0][0] = l, f.m[1][0] = 0;
  f.m[0][1] = dot(e2, u), f.m[1][1] = dot(e2, v);
  f.area2 = nn;
  return f;
}

// Area-weighted mean, 95th percentile and maximum.
void summarize(std::vector<std::pair<double, double>>& vw, double& mean, double& p95, double& max) {
  double total = 0, sum = 0;
  for (const auto& [v, w] : vw) total += w, sum += v * w;
  mean = total > 0 ? sum / total : 0;
  std::sort(vw.begin(), vw.end());
  double acc = 0;
  p95 = max = vw.empty() ? 0 : vw.back().first;
  for (const auto& [v, w] : vw)
    if ((acc += w) >= 0.95 * total) {
      p95 = v;
      break;
    }
}

}  // namespace

Distortion map_distortion(const Metamesh& m) {
  double as = 0, at = 0;
  std::vector<Frame2> fs(m.faces.size()), ft(m.faces.size());
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const auto& c = m.faces[f];
    fs[f] = frame(m.source_position[c[0]], m.source_position[c[1]], m.source_position[c[2]]);
    ft[f] = frame(m.target_position[c[0]], m.target_position[c[1]], m.target_position[c[2]]);
    as += fs[f].area2, at += ft[f].area2;
  }
  Distortion d;
  if (!(as > 0) || !(at > 0)) return d;
  const double scale = at / as;
  std::vector<std::pair<double, double>> angle, area;
  angle.reserve(m.faces.size()), area.reserve(m.faces.size());
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const Frame2 &s = fs[f], &t = ft[f];
    const double det_s = s.m[0][0] * s.m[1][1] - s.m[0][1] * s.m[1][0];
    if (!(std::abs(det_s) > 0) || !(t.area2 > 0)) continue;
    // J = T S^-1
    const double inv[2][2] = {{s.m[1][1] / det_s, -s.m[0][1] / det_s}, {-s.m[1][0] / det_s, s.m[0][0] / det_s}};
    double j[2][2];
    for (int r = 0; r < 2; ++r)
      for (int k = 0; k < 2; ++k) j[r][k] = t.m[r][0] * inv[0][k] + t.m[r][1] * inv[1][k];
    // Singular values of a 2x2 matrix from its Frobenius norm and determinant.
    const double fro2 = j[0][0] * j[0][0] + j[0][1] * j[0][1] + j[1][0] * j[1][0] + j[1][1] * j[1][1];
    const double det = std::abs(j[0][0] * j[1][1] - j[0][1] * j[1][0]);
    const double disc = std::sqrt(std::max(0.0, fro2 * fro2 - 4 * det * det));
    const double s1 = std::sqrt((fro2 + disc) / 2), s2 = std::sqrt(std::max(0.0, (fro2 - disc) / 2));
    if (!(s2 > 0)) continue;
    const double w = s.area2;
    angle.emplace_back(s1 / s2, w);
    area.emplace_back(std::abs(std::log(det / scale)), w);
  }
  summarize(angle, d.angle_mean, d.angle_p95, d.angle_max);
  summarize(area, d.area_mean, d.area_p95, d.area_max);
  return d;
}

}  // namespace meshmorph
