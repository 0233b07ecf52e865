// Checks of MAPS' input and output: feature validation, the fold/overlap count, distortion.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "level_mesh.h"
#include "meshmorph/errors.h"
#include "meshmorph/maps/maps.h"

namespace meshmorph {
namespace {

using detail::LevelMesh;

std::string feature_name(const std::string& name, const char* kind, std::size_t index) {
  return name.empty() ? std::string(kind) + " " + std::to_string(index) : std::string(kind) + " '" + name + "'";
}

}  // namespace

void validate_features(const Mesh& mesh, const Features& features) {
  const std::size_t nv = mesh.positions.size();
  const HalfedgeMesh& t = mesh.topology;
  auto point_name = [&](std::size_t i) { return feature_name(i < features.point_names.size() ? features.point_names[i] : "", "feature point", i); };
  std::vector<std::int64_t> point_of(nv, -1);
  for (std::size_t i = 0; i < features.points.size(); ++i) {
    const std::uint32_t p = features.points[i];
    if (p >= nv) throw InputError(point_name(i) + ": vertex " + std::to_string(p) + " out of range (the mesh has " + std::to_string(nv) + " vertices)");
    if (point_of[p] >= 0) throw InputError(point_name(i) + ": vertex " + std::to_string(p) + " is already " + point_name(static_cast<std::size_t>(point_of[p])));
    point_of[p] = static_cast<std::int64_t>(i);
  }
  // Interior vertices of lines, to find lines that cross.
  std::vector<std::int64_t> interior_of(nv, -1);
  std::vector<char> is_end(nv, 0);
  for (std::size_t li = 0; li < features.lines.size(); ++li) {
    const auto& l = features.lines[li].vertices;
    const std::string name = feature_name(features.lines[li].name, "feature line", li);
    if (l.size() < 2) throw InputError(name + ": a line needs at least two vertices");
    const bool closed = l.size() > 2 && l.front() == l.back();
    for (std::size_t i = 0; i < l.size(); ++i) {
      if (l[i] >= nv) throw InputError(name + ": vertex " + std::to_string(l[i]) + " out of range (the mesh has " + std::to_string(nv) + " vertices)");
      if (i > 0) {
        bool edge = false;
        t.for_each_outgoing(Vertex(l[i - 1]), [&](Halfedge h) { edge = edge || t.to_vertex(h).idx == l[i]; });
        if (!edge) throw InputError(name + ": vertices " + std::to_string(l[i - 1]) + " and " + std::to_string(l[i]) + " are not joined by a mesh edge");
      }
      for (std::size_t j = 0; j < i; ++j)
        if (l[j] == l[i] && !(closed && j == 0 && i + 1 == l.size()))
          throw InputError(name + ": vertex " + std::to_string(l[i]) + " appears twice");
    }
    for (std::size_t i = 0; i < l.size(); ++i) {
      const bool end = closed ? i == 0 || i + 1 == l.size() : i == 0 || i + 1 == l.size();
      if (end) {
        if (interior_of[l[i]] >= 0)
          throw InputError(name + " ends inside " + feature_name(features.lines[interior_of[l[i]]].name, "feature line", static_cast<std::size_t>(interior_of[l[i]])) +
                           " (at vertex " + std::to_string(l[i]) + "): lines may only meet at their ends");
        is_end[l[i]] = 1;
        continue;
      }
      if (interior_of[l[i]] >= 0 || is_end[l[i]])
        throw InputError(name + " crosses " +
                         (interior_of[l[i]] >= 0 ? feature_name(features.lines[interior_of[l[i]]].name, "feature line", static_cast<std::size_t>(interior_of[l[i]]))
                                                 : std::string("another line's end")) +
                         " at vertex " + std::to_string(l[i]) + ": lines may only meet at their ends");
      interior_of[l[i]] = static_cast<std::int64_t>(li);
    }
  }
}

TriangleFrame triangle_frame(Vec3 a, Vec3 b, Vec3 c) {
  TriangleFrame f;
  f.l1 = norm(b - a);
  f.px = dot(b - a, c - a) / f.l1;
  f.py = norm(cross(b - a, c - a)) / f.l1;
  return f;
}

DistortionSample linear_map(const TriangleFrame& from, Vec2 e1, Vec2 e2) {
  // J = [e1 e2] · [[l1 px] [0 py]]^-1
  DistortionSample s{};
  s.weight = 0.5 * from.l1 * from.py;
  s.j00 = e1.x / from.l1, s.j10 = e1.y / from.l1;
  s.j01 = (e2.x - from.px * s.j00) / from.py, s.j11 = (e2.y - from.px * s.j10) / from.py;
  return s;
}

namespace {

// The first value, in ascending order of (value, weight), at which the running sum of the weights
// reaches `target` (the last if none does) — what sorting them all and summing would give, found
// by halving with nth_element: linear, where the sort of a million metamesh faces' values was a
// twentieth of a morph.
double weighted_quantile(std::vector<std::pair<double, double>>& v, double target) {
  std::size_t lo = 0, hi = v.size();
  double below = 0;  // the weight of everything before lo
  while (hi - lo > 64) {
    const std::size_t mid = lo + (hi - lo) / 2;
    std::nth_element(v.begin() + static_cast<std::ptrdiff_t>(lo), v.begin() + static_cast<std::ptrdiff_t>(mid), v.begin() + static_cast<std::ptrdiff_t>(hi));
    double w = 0;
    for (std::size_t i = lo; i < mid; ++i) w += v[i].second;
    if (below + w >= target) hi = mid;
    else below += w, lo = mid;
  }
  std::sort(v.begin() + static_cast<std::ptrdiff_t>(lo), v.begin() + static_cast<std::ptrdiff_t>(hi));
  for (std::size_t i = lo; i < hi; ++i)
    if ((below += v[i].second) >= target) return v[i].first;
  return v[hi - 1].first;  // (rounding kept the sum short of the target: the largest)
}

}  // namespace

Distortion summarize_distortion(const std::vector<DistortionSample>& samples, bool percentiles) {
  struct Value {
    double weight, angle, det;
  };
  std::vector<Value> values;
  values.reserve(samples.size());
  double total = 0, weighted_det = 0;
  for (const DistortionSample& j : samples) {
    const double det = j.j00 * j.j11 - j.j01 * j.j10;
    total += j.weight;
    weighted_det += j.weight * det;
    values.push_back({j.weight, detail::angle_distortion(j), det});
  }
  Distortion d;
  if (values.empty() || !(total > 0)) return d;
  const double scale = weighted_det / total;
  auto summarize = [&](auto value, double& mean, double& p95, double& max) {
    mean = 0;
    for (const auto& v : values) mean += value(v) * v.weight;
    mean /= total;
    if (!percentiles) return;
    std::vector<std::pair<double, double>> vw;
    vw.reserve(values.size());
    max = -std::numeric_limits<double>::infinity();
    for (const auto& v : values) vw.push_back({value(v), v.weight}), max = std::max(max, vw.back().first);
    p95 = weighted_quantile(vw, 0.95 * total);
  };
  summarize([](const Value& v) { return v.angle; }, d.angle_mean, d.angle_p95, d.angle_max);
  summarize([&](const Value& v) { return std::abs(std::log(v.det / scale)); }, d.area_mean, d.area_p95, d.area_max);
  return d;
}

double detail::angle_distortion(const DistortionSample& j) {
  const double det = j.j00 * j.j11 - j.j01 * j.j10;
  const double fro = j.j00 * j.j00 + j.j01 * j.j01 + j.j10 * j.j10 + j.j11 * j.j11;
  const double disc = std::sqrt(std::max(0.0, fro * fro - 4 * det * det));
  const double s1 = std::sqrt((fro + disc) / 2), s2 = std::sqrt(std::max(0.0, (fro - disc) / 2));
  return s2 > 0 ? s1 / s2 : 1e300;
}

DistortionSample detail::chart_distortion(const Mesh& mesh, const std::array<std::uint32_t, 3>& c, const LevelMesh::Chart& chart) {
  // The fine triangle embedded isometrically, mapped onto its chart.
  const TriangleFrame fine = triangle_frame(mesh.positions[c[0]], mesh.positions[c[1]], mesh.positions[c[2]]);
  return linear_map(fine, chart.position[1] - chart.position[0], chart.position[2] - chart.position[0]);
}

Distortion measure_distortion(const Mesh& mesh, const Parameterization& param) {
  LevelMesh level = LevelMesh::from_parameterization(mesh, param);
  const HalfedgeMesh& t = mesh.topology;
  std::vector<DistortionSample> samples;
  samples.reserve(t.n_faces());
  LevelMesh::Chart chart;
  for (Face f : t.faces()) {
    if (level.chart(f, chart, false) <= 0) continue;
    const auto v = t.face_vertices(f);
    samples.push_back(detail::chart_distortion(mesh, {v[0].idx, v[1].idx, v[2].idx}, chart));
  }
  return summarize_distortion(samples);
}

std::size_t count_inverted_triangles(const Mesh& mesh, const Parameterization& param) {
  LevelMesh level = LevelMesh::from_parameterization(mesh, param);
  const HalfedgeMesh& t = mesh.topology;
  std::vector<char> bad(t.n_faces(), 0);
  std::vector<double> angle_sum(mesh.positions.size(), 0.0);
  LevelMesh::Chart chart;
  for (Face f : t.faces()) {
    if (level.chart(f, chart, false) <= 0) {
      bad[f.idx] = 1;
      continue;
    }
    const auto v = t.face_vertices(f);
    for (int k = 0; k < 3; ++k) angle_sum[v[k].idx] += chart.angle[k];
  }
  // A vertex whose triangles do not wind once around it in the base domain (overlap) makes its
  // triangles count too.
  for (Vertex v : t.vertices()) {
    if (std::abs(angle_sum[v.idx] - level.expected_angle(v.idx)) <= 1e-6) continue;
    t.for_each_outgoing(v, [&](Halfedge h) {
      if (!t.is_boundary(h)) bad[t.face(h).idx] = 1;
    });
  }
  return static_cast<std::size_t>(std::count(bad.begin(), bad.end(), 1));
}

bool insert_base_vertex(const Mesh& mesh, Parameterization& param, std::uint32_t v) {
  if (v >= param.point.size() || param.base_vertex_of[v] >= 0) return false;
  const BasePoint at = param.point[v];
  const Vec3 sv = at.bary;
  if (!(std::min({sv.x, sv.y, sv.z}) > 1e-9)) return false;  // on (or all but on) a base edge
  Parameterization out = param;
  auto& base = out.base;
  const std::array<std::uint32_t, 3> corner = base.faces[at.face];
  const auto s = static_cast<std::uint32_t>(base.vertex.size());
  base.vertex.push_back(v);
  out.base_vertex_of[v] = static_cast<std::int32_t>(s);
  // Third k: (corner k, corner k + 1, s); the first keeps the face's index.
  std::array<std::uint32_t, 3> third{at.face, static_cast<std::uint32_t>(base.faces.size()), static_cast<std::uint32_t>(base.faces.size() + 1)};
  base.faces[at.face] = {corner[0], corner[1], s};
  base.faces.push_back({corner[1], corner[2], s});
  base.faces.push_back({corner[2], corner[0], s});
  for (std::uint32_t q = 0; q < out.point.size(); ++q) {
    BasePoint& p = out.point[q];
    if (p.face != at.face) continue;
    if (q == v) {
      p = {third[0], Vec3{0, 0, 1}};
      continue;
    }
    // x = a·corner k + b·corner k+1 + c·s in the weights of the old face: c from the weight of
    // corner k+2 (which only s carries), then a and b.
    int best = 0;
    double best_min = -1e300;
    Vec3 best_w;
    for (int k = 0; k < 3; ++k) {
      const double c = p.bary[(k + 2) % 3] / sv[(k + 2) % 3];
      const Vec3 w{p.bary[k] - c * sv[k], p.bary[(k + 1) % 3] - c * sv[(k + 1) % 3], c};
      const double m = std::min({w.x, w.y, w.z});
      if (m > best_min) best_min = m, best = k, best_w = w;
    }
    best_w = {std::max(best_w.x, 0.0), std::max(best_w.y, 0.0), std::max(best_w.z, 0.0)};
    p = {third[best], best_w / (best_w.x + best_w.y + best_w.z)};
  }
  if (count_inverted_triangles(mesh, out) != 0) return false;
  param = std::move(out);
  return true;
}

bool split_base_edge(const Mesh& mesh, Parameterization& param, std::uint32_t v, std::uint32_t* p_out, std::uint32_t* q_out) {
  if (v >= param.point.size() || param.base_vertex_of[v] >= 0) return false;
  const BasePoint at = param.point[v];
  int zero = -1;  // the corner opposite the edge
  for (int k = 0; k < 3; ++k)
    if (at.bary[k] == 0) {
      if (zero >= 0) return false;  // (a base vertex's own point)
      zero = k;
    }
  if (zero < 0) return false;
  Parameterization out = param;
  auto& base = out.base;
  const std::uint32_t p = base.faces[at.face][(zero + 1) % 3], q = base.faces[at.face][(zero + 2) % 3];
  const double wp = at.bary[(zero + 1) % 3], wq = at.bary[(zero + 2) % 3];  // v = wp p + wq q
  const auto s = static_cast<std::uint32_t>(base.vertex.size());
  base.vertex.push_back(v);
  out.base_vertex_of[v] = static_cast<std::int32_t>(s);
  // Each face (p', q', r) at the edge, with p' q' the edge in the face's order, becomes
  // (p', s, r), keeping its index, and (s, q', r), appended.
  struct Split {
    std::uint32_t face, half;  // the half at the first end keeps `face`, the other is `half`
    int first;                 // the corner of the old face at which the edge starts
  };
  std::vector<Split> splits;
  const std::size_t nf = base.faces.size();
  for (std::uint32_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = base.faces[f][k], b = base.faces[f][(k + 1) % 3];
      if ((a == p && b == q) || (a == q && b == p)) splits.push_back({f, static_cast<std::uint32_t>(nf + splits.size()), k});
    }
  if (splits.empty() || splits.size() > 2) return false;
  std::vector<std::array<std::uint32_t, 3>> old_faces;
  for (const Split& sp : splits) {
    const auto c = base.faces[sp.face];
    old_faces.push_back(c);
    const std::uint32_t a = c[sp.first], b = c[(sp.first + 1) % 3], r = c[(sp.first + 2) % 3];
    base.faces[sp.face] = {a, s, r};
    base.faces.push_back({s, b, r});
  }
  for (std::uint32_t x = 0; x < out.point.size(); ++x) {
    BasePoint& pt = out.point[x];
    for (std::size_t i = 0; i < splits.size(); ++i) {
      const Split& sp = splits[i];
      if (pt.face != sp.face) continue;
      if (x == v) {
        pt = {sp.face, Vec3{0, 1, 0}};
        break;
      }
      const auto& c = old_faces[i];
      const int ka = sp.first, kb = (sp.first + 1) % 3, kr = (sp.first + 2) % 3;
      // s = ua a + ub b in this face's edge (a, b): (wp, wq) in the order the face runs.
      const double ua = c[ka] == p ? wp : wq, ub = c[ka] == p ? wq : wp;
      const double alpha = pt.bary[ka], beta = pt.bary[kb], gamma = pt.bary[kr];
      // In (a, s, r): x = (alpha - m ua) a + m s + gamma r with m ub = beta; in (s, b, r):
      // x = n s + (beta - n ub) b + gamma r with n ua = alpha. The half where the weights hold.
      const double m = beta / ub, n = alpha / ua;
      const Vec3 in_a{alpha - m * ua, m, gamma}, in_b{n, beta - n * ub, gamma};
      const bool first_half = std::min({in_a.x, in_a.y, in_a.z}) >= std::min({in_b.x, in_b.y, in_b.z});
      Vec3 w = first_half ? in_a : in_b;
      w = {std::max(w.x, 0.0), std::max(w.y, 0.0), std::max(w.z, 0.0)};
      pt = {first_half ? sp.face : sp.half, w / (w.x + w.y + w.z)};
      break;
    }
  }
  if (count_inverted_triangles(mesh, out) != 0) return false;
  param = std::move(out);
  if (p_out) *p_out = p;
  if (q_out) *q_out = q;
  return true;
}

}  // namespace meshmorph
