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

namespace {

// The fine triangles count_inverted_triangles counts, marked.
std::vector<char> inverted_triangles(const Mesh& mesh, const Parameterization& param) {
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
  return bad;
}

// What count_inverted_triangles finds, kept to be brought up to date after a local change: per
// fine triangle whether it has no positive chart and its angles there, per fine vertex whether
// its triangles fail to wind once around it.
struct ChartState {
  std::vector<char> chart_bad;
  std::vector<std::array<double, 3>> angle;
  std::vector<char> winding_bad;

  // The triangles count_inverted_triangles counts.
  std::size_t count(const Mesh& mesh) const {
    std::size_t n = 0;
    for (Face f : mesh.topology.faces()) n += bad(mesh, f);
    return n;
  }
  bool bad(const Mesh& mesh, Face f) const {
    if (chart_bad[f.idx]) return true;
    for (Vertex v : mesh.topology.face_vertices(f))
      if (winding_bad[v.idx]) return true;
    return false;
  }

  // Charts again the fine triangles with a corner in a base face marked in `faces` (a point in it,
  // or a corner of it), then the windings at their corners. A change that alters only the marked
  // faces and the fans of their corners is then fully accounted for. `near` (optional): fine
  // vertices among which every such corner is (the triangles around them are looked at, not all).
  void update(const Mesh& mesh, const Parameterization& param, const std::vector<char>& faces, const std::vector<std::uint32_t>* near = nullptr) {
    LevelMesh level = LevelMesh::from_parameterization(mesh, param);
    const HalfedgeMesh& t = mesh.topology;
    std::vector<char> corner_of_marked(param.base.vertex.size(), 0);
    for (std::uint32_t g = 0; g < param.base.faces.size(); ++g)
      if (faces[g])
        for (std::uint32_t c : param.base.faces[g]) corner_of_marked[c] = 1;
    auto touched = [&](std::uint32_t x) {
      const std::int32_t b = param.base_vertex_of[x];
      return b >= 0 ? corner_of_marked[static_cast<std::size_t>(b)] != 0 : faces[param.point[x].face] != 0;
    };
    if (stamp.size() != mesh.positions.size()) stamp.assign(mesh.positions.size(), 0), face_stamp.assign(t.n_faces(), 0), round = 0;
    ++round;
    std::vector<std::uint32_t> corners;
    LevelMesh::Chart chart;
    auto visit = [&](Face f) {
      if (face_stamp[f.idx] == round) return;
      face_stamp[f.idx] = round;
      const auto v = t.face_vertices(f);
      if (!touched(v[0].idx) && !touched(v[1].idx) && !touched(v[2].idx)) return;
      chart_bad[f.idx] = level.chart(f, chart, false) <= 0;
      angle[f.idx] = chart_bad[f.idx] ? std::array<double, 3>{0, 0, 0} : std::array<double, 3>{chart.angle[0], chart.angle[1], chart.angle[2]};
      for (Vertex x : v)
        if (stamp[x.idx] != round) stamp[x.idx] = round, corners.push_back(x.idx);
    };
    if (near) {
      for (std::uint32_t x : *near)
        t.for_each_outgoing(Vertex(x), [&](Halfedge h) {
          if (!t.is_boundary(h)) visit(t.face(h));
        });
    } else {
      for (Face f : t.faces()) visit(f);
    }
    for (std::uint32_t x : corners) {
      double sum = 0;
      t.for_each_outgoing(Vertex(x), [&](Halfedge h) {
        if (t.is_boundary(h)) return;
        const Face f = t.face(h);
        const auto v = t.face_vertices(f);
        sum += angle[f.idx][v[0].idx == x ? 0 : v[1].idx == x ? 1 : 2];
      });
      winding_bad[x] = !(std::abs(sum - level.expected_angle(x)) <= 1e-6);
    }
  }

 private:
  std::vector<std::uint32_t> stamp, face_stamp;  // (update's marks, by round)
  std::uint32_t round = 0;
};

ChartState chart_state(const Mesh& mesh, const Parameterization& param) {
  ChartState st;
  st.chart_bad.assign(mesh.topology.n_faces(), 0);
  st.angle.assign(mesh.topology.n_faces(), {0, 0, 0});
  st.winding_bad.assign(mesh.positions.size(), 0);
  st.update(mesh, param, std::vector<char>(param.base.faces.size(), 1));
  return st;
}

}  // namespace

std::size_t count_inverted_triangles(const Mesh& mesh, const Parameterization& param) {
  const std::vector<char> bad = inverted_triangles(mesh, param);
  return static_cast<std::size_t>(std::count(bad.begin(), bad.end(), 1));
}

namespace {

// The position of a base vertex about to be appended (the others' kept, at their fine vertices
// when they had none).
void add_base_position(const Mesh& mesh, BaseDomain& base, Vec3 x) {
  if (base.position.empty())
    for (std::uint32_t v : base.vertex) base.position.push_back(mesh.positions[v]);
  base.position.push_back(x);
}

// insert_base_vertex without the check of the new charts: false (out unchanged) only when v is a
// base vertex or Π(v) lies on (or all but on) a base edge.
bool insert_unchecked(const Mesh& mesh, Parameterization& out, std::uint32_t v) {
  if (v >= out.point.size() || out.base_vertex_of[v] >= 0) return false;
  const BasePoint at = out.point[v];
  const Vec3 sv = at.bary;
  if (!(std::min({sv.x, sv.y, sv.z}) > 1e-9)) return false;  // on (or all but on) a base edge
  auto& base = out.base;
  const std::array<std::uint32_t, 3> corner = base.faces[at.face];
  const auto s = static_cast<std::uint32_t>(base.vertex.size());
  add_base_position(mesh, base, sv.x * base.at(mesh.positions, corner[0]) + sv.y * base.at(mesh.positions, corner[1]) + sv.z * base.at(mesh.positions, corner[2]));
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
  return true;
}

// split_base_edge without the check of the new charts: false (out unchanged) when v is a base
// vertex or Π(v) is not on a base edge.
bool split_unchecked(const Mesh& mesh, Parameterization& out, std::uint32_t v, std::uint32_t* p_out, std::uint32_t* q_out) {
  if (v >= out.point.size() || out.base_vertex_of[v] >= 0) return false;
  const BasePoint at = out.point[v];
  int zero = -1;  // the corner opposite the edge
  for (int k = 0; k < 3; ++k)
    if (at.bary[k] == 0) {
      if (zero >= 0) return false;  // (a base vertex's own point)
      zero = k;
    }
  if (zero < 0) return false;
  auto& base = out.base;
  const std::uint32_t p = base.faces[at.face][(zero + 1) % 3], q = base.faces[at.face][(zero + 2) % 3];
  const double wp = at.bary[(zero + 1) % 3], wq = at.bary[(zero + 2) % 3];  // v = wp p + wq q
  const auto s = static_cast<std::uint32_t>(base.vertex.size());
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
  add_base_position(mesh, base, wp * base.at(mesh.positions, p) + wq * base.at(mesh.positions, q));
  base.vertex.push_back(v);
  out.base_vertex_of[v] = static_cast<std::int32_t>(s);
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
  if (p_out) *p_out = p;
  if (q_out) *q_out = q;
  return true;
}

// The faces holding base edge x-y: the one running x to y and the one running y to x, with the
// corner each holds at x; false unless there are both (a boundary edge has one).
bool faces_at_edge(const BaseDomain& base, std::uint32_t x, std::uint32_t y, std::uint32_t& f1, int& k1, std::uint32_t& f2, int& k2) {
  int found = 0;
  for (std::uint32_t f = 0; f < base.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      if (base.faces[f][k] == x && base.faces[f][(k + 1) % 3] == y) f1 = f, k1 = k, found |= 1;
      if (base.faces[f][k] == y && base.faces[f][(k + 1) % 3] == x) f2 = f, k2 = (k + 1) % 3, found |= 2;
    }
  return found == 3;
}

bool has_base_edge(const BaseDomain& base, std::uint32_t x, std::uint32_t y) {
  for (const auto& f : base.faces)
    for (int k = 0; k < 3; ++k)
      if ((f[k] == x && f[(k + 1) % 3] == y) || (f[k] == y && f[(k + 1) % 3] == x)) return true;
  return false;
}

// Flips base edge c-d of the faces (c, d, a) and (d, c, b) to a-b, in their isometric unfolding
// (the base vertices' positions): the faces become (a, c, b), keeping the first's index, and
// (b, d, a), keeping the second's, and the points in them are re-expressed in the one holding them
// there (on a kept side exactly, with its zero weight). False (out unchanged) when c-d is no
// interior base edge, its opposite corners are not a and b, a-b is an edge already, or the quad
// a c b d is not strictly convex in the unfolding.
bool flip_unchecked(const Mesh& mesh, Parameterization& out, std::uint32_t c, std::uint32_t d, std::uint32_t a, std::uint32_t b) {
  auto& base = out.base;
  std::uint32_t f1 = 0, f2 = 0;
  int k1 = 0, k2 = 0;
  if (!faces_at_edge(base, c, d, f1, k1, f2, k2)) return false;
  if (base.faces[f1][(k1 + 2) % 3] != a || base.faces[f2][(k2 + 1) % 3] != b || has_base_edge(base, a, b)) return false;
  // The unfolding: c at 0, d on the x axis, a above, b below.
  auto at = [&](std::uint32_t x) { return base.at(mesh.positions, x); };
  const TriangleFrame fa = triangle_frame(at(c), at(d), at(a)), fb = triangle_frame(at(c), at(d), at(b));
  const Vec2 pc{0, 0}, pd{fa.l1, 0}, pa{fa.px, fa.py}, pb{fb.px, -fb.py};
  if (!(fa.py > 0 && fb.py > 0)) return false;
  // a-b crosses c-d strictly inside it (the quad convex at c and d; at a and b it is, by the faces).
  const double cross_at = (pa.x * -pb.y + pb.x * pa.y) / (pa.y - pb.y);  // where a-b meets the x axis
  if (!(cross_at > 1e-9 * fa.l1 && cross_at < (1 - 1e-9) * fa.l1)) return false;
  const std::array<std::uint32_t, 3> n1{a, c, b}, n2{b, d, a};
  const std::array<Vec2, 3> q1{pa, pc, pb}, q2{pb, pd, pa};
  auto weights = [](const std::array<Vec2, 3>& q, Vec2 x) {
    const double area = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x);
    auto w = [&](Vec2 p, Vec2 r) { return ((p.x - x.x) * (r.y - x.y) - (p.y - x.y) * (r.x - x.x)) / area; };
    return Vec3{w(q[1], q[2]), w(q[2], q[0]), w(q[0], q[1])};
  };
  const std::array<std::uint32_t, 3> o1 = base.faces[f1], o2 = base.faces[f2];
  auto place = [&](std::uint32_t x) { return x == c ? pc : x == d ? pd : x == a ? pa : pb; };
  for (std::uint32_t x = 0; x < out.point.size(); ++x) {
    BasePoint& pt = out.point[x];
    if (pt.face != f1 && pt.face != f2) continue;
    const auto& o = pt.face == f1 ? o1 : o2;
    double w[4] = {0, 0, 0, 0};  // weights of a, b, c, d
    for (int k = 0; k < 3; ++k) w[o[k] == a ? 0 : o[k] == b ? 1 : o[k] == c ? 2 : 3] = pt.bary[k];
    if (out.base_vertex_of[x] >= 0) {  // a corner: exactly, in a new face holding it
      const std::uint32_t y = static_cast<std::uint32_t>(out.base_vertex_of[x]);
      const bool in1 = y != d;
      const auto& n = in1 ? n1 : n2;
      pt = {in1 ? f1 : f2, Vec3{n[0] == y ? 1.0 : 0.0, n[1] == y ? 1.0 : 0.0, n[2] == y ? 1.0 : 0.0}};
      continue;
    }
    // On a side that stays (the weight of d or of c zero; one of a's and b's is, by its face):
    // exactly on it in the new face of that side.
    if (w[3] == 0) {
      pt = {f1, Vec3{w[0], w[2], w[1]}};  // side a-c or c-b of (a, c, b)
      continue;
    }
    if (w[2] == 0) {
      pt = {f2, Vec3{w[1], w[3], w[0]}};  // side b-d or d-a of (b, d, a)
      continue;
    }
    Vec2 x2{0, 0};
    for (int k = 0; k < 3; ++k) {
      const Vec2 p = place(o[k]);
      x2 = {x2.x + pt.bary[k] * p.x, x2.y + pt.bary[k] * p.y};
    }
    const Vec3 in1 = weights(q1, x2), in2 = weights(q2, x2);
    const bool first = std::min({in1.x, in1.y, in1.z}) >= std::min({in2.x, in2.y, in2.z});
    Vec3 v = first ? in1 : in2;
    v = {std::max(v.x, 0.0), std::max(v.y, 0.0), std::max(v.z, 0.0)};
    pt = {first ? f1 : f2, v / (v.x + v.y + v.z)};
  }
  base.faces[f1] = n1;
  base.faces[f2] = n2;
  return true;
}

}  // namespace

bool insert_base_vertex(const Mesh& mesh, Parameterization& param, std::uint32_t v) {
  Parameterization out = param;
  if (!insert_unchecked(mesh, out, v) || count_inverted_triangles(mesh, out) != 0) return false;
  param = std::move(out);
  return true;
}

bool split_base_edge(const Mesh& mesh, Parameterization& param, std::uint32_t v, std::uint32_t* p, std::uint32_t* q) {
  Parameterization out = param;
  std::uint32_t a = 0, b = 0;
  if (!split_unchecked(mesh, out, v, &a, &b) || count_inverted_triangles(mesh, out) != 0) return false;
  param = std::move(out);
  if (p) *p = a;
  if (q) *q = b;
  return true;
}

}  // namespace meshmorph

namespace meshmorph {

bool on_base_edge(const Parameterization& param, std::uint32_t x, std::uint32_t a, std::uint32_t b) {
  if (param.base_vertex_of[x] >= 0) return false;
  const BasePoint& p = param.point[x];
  const auto& f = param.base.faces[p.face];
  for (int k = 0; k < 3; ++k)
    if (p.bary[k] == 0 && ((f[(k + 1) % 3] == a && f[(k + 2) % 3] == b) || (f[(k + 1) % 3] == b && f[(k + 2) % 3] == a)))
      return p.bary[(k + 1) % 3] > 0 && p.bary[(k + 2) % 3] > 0;
  return false;
}

bool is_base_chain(const Parameterization& param, const std::vector<std::uint32_t>& path) {
  if (path.empty() || param.base_vertex_of[path.front()] < 0 || param.base_vertex_of[path.back()] < 0) return false;
  std::size_t last = 0;  // the last base vertex on the path
  for (std::size_t i = 1; i < path.size(); ++i) {
    if (param.base_vertex_of[path[i]] < 0) continue;
    const auto a = static_cast<std::uint32_t>(param.base_vertex_of[path[last]]), b = static_cast<std::uint32_t>(param.base_vertex_of[path[i]]);
    for (std::size_t j = last + 1; j < i; ++j)
      if (!on_base_edge(param, path[j], a, b)) return false;
    if (i == last + 1 && !has_base_edge(param.base, a, b)) return false;  // two base vertices next to each other on the path
    last = i;
  }
  return true;
}

// The repair's rounds at most, and the moves among them that may leave as many as before.
using detail::kNone;
constexpr int kRounds = 16, kSideways = 6;

bool make_base_chain(const Mesh& mesh, Parameterization& param, const std::vector<std::uint32_t>& path, const Features& keep) {
  if (path.empty()) return false;
  if (is_base_chain(param, path)) return true;
  Parameterization out = param;
  const auto& base_of = out.base_vertex_of;
  // Which vertices become base vertices: every one between two base vertices of the path that
  // the path does not join by a base edge, and every one before the first or after the last.
  std::vector<char> make(path.size(), 1);
  {
    std::size_t last = path.size();
    for (std::size_t i = 0; i < path.size(); ++i) {
      if (base_of[path[i]] < 0) continue;
      if (last < path.size()) {
        const auto a = static_cast<std::uint32_t>(base_of[path[last]]), b = static_cast<std::uint32_t>(base_of[path[i]]);
        bool along = i > last + 1 || has_base_edge(out.base, a, b);
        for (std::size_t j = last + 1; j < i && along; ++j) along = on_base_edge(out, path[j], a, b);
        if (along)
          for (std::size_t j = last + 1; j < i; ++j) make[j] = 0;
      }
      make[i] = 0;
      last = i;
    }
  }
  // The base edges that must stay: the chains of the lines kept.
  std::vector<std::array<std::uint32_t, 2>> fixed;
  for (const FeatureLine& l : keep.lines) {
    std::int32_t prev = -1;
    for (std::uint32_t v : l.vertices)
      if (const std::int32_t b = base_of[v]; b >= 0) {
        if (prev >= 0) fixed.push_back({static_cast<std::uint32_t>(std::min(prev, b)), static_cast<std::uint32_t>(std::max(prev, b))});
        prev = b;
      }
  }
  // Joins base vertices a and b of q, neighbours on the mesh, by a base edge: when their fine edge
  // crosses one base edge of b's star, that edge flipped.
  auto join = [&](Parameterization& q, std::uint32_t a, std::uint32_t b) {
    if (has_base_edge(q.base, a, b)) return true;
    for (std::uint32_t f = 0; f < q.base.faces.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        if (q.base.faces[f][k] != b) continue;
        const std::uint32_t c = q.base.faces[f][(k + 1) % 3], d = q.base.faces[f][(k + 2) % 3];
        const std::array<std::uint32_t, 2> cd{std::min(c, d), std::max(c, d)};
        if (std::find(fixed.begin(), fixed.end(), cd) == fixed.end() && flip_unchecked(mesh, q, c, d, b, a)) return true;
      }
    return false;
  };
  // Makes fine vertex v a base vertex of q (its face split in three, or its edge in two), its fine
  // edges to base vertices joined where one flip does; false when the split cannot be made.
  auto insert_joined = [&](Parameterization& q, std::uint32_t v, bool pull) {
    BasePoint& at = q.point[v];
    // A vertex all but on a base edge (a weight up to 1e-9) is put on it: a face split there would
    // make a face of no area. (Π moves by at most 1e-9 of the face.)
    for (int k = 0; k < 3; ++k)
      if (at.bary[k] > 0 && at.bary[k] <= 1e-9 && q.base_vertex_of[v] < 0) {
        at.bary[k] = 0;
        at.bary = at.bary / (at.bary.x + at.bary.y + at.bary.z);
      }
    const bool on_edge = at.bary.x == 0 || at.bary.y == 0 || at.bary.z == 0;
    if (!(on_edge ? split_unchecked(mesh, q, v, nullptr, nullptr) : insert_unchecked(mesh, q, v))) return false;
    const auto b = static_cast<std::uint32_t>(q.base_vertex_of[v]);
    mesh.topology.for_each_outgoing(Vertex(v), [&](Halfedge h) {
      const std::int32_t a = q.base_vertex_of[mesh.topology.to_vertex(h).idx];
      if (a >= 0) join(q, static_cast<std::uint32_t>(a), b);
    });
    // With `pull`, its fine neighbours' faces into its star: a neighbour in a face across an edge
    // c-d of the star (the face (d, c, e)) gets there by flipping c-d to b-e.
    for (int pass = 0; pass < (pull ? 2 : 0); ++pass)
      mesh.topology.for_each_outgoing(Vertex(v), [&](Halfedge h) {
        const std::uint32_t n = mesh.topology.to_vertex(h).idx;
        if (q.base_vertex_of[n] >= 0) return;
        const auto& g = q.base.faces[q.point[n].face];
        if (g[0] == b || g[1] == b || g[2] == b) return;
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t d = g[k], c = g[(k + 1) % 3], e = g[(k + 2) % 3];  // (d, c, e): edge d-c
          std::uint32_t f1 = 0, f2 = 0;
          int k1 = 0, k2 = 0;
          if (!faces_at_edge(q.base, c, d, f1, k1, f2, k2) || q.base.faces[f1][(k1 + 2) % 3] != b) continue;
          const std::array<std::uint32_t, 2> cd{std::min(c, d), std::max(c, d)};
          if (std::find(fixed.begin(), fixed.end(), cd) == fixed.end() && flip_unchecked(mesh, q, c, d, b, e)) return;
        }
      });
    return true;
  };
  // (Where one flip does not join the path's vertices, the repair below may.) First without
  // pulling the neighbours' faces in (fewer flips: the base domain changes least), then, when that
  // leaves triangles without a valid chart, with.
  const Parameterization start = out;
  for (std::size_t i = 0; i < path.size(); ++i)
    if (make[i] && !insert_joined(out, path[i], false)) return false;
  // The path's own edges once made stay.
  auto unjoined = [&](const Parameterization& q) {
    std::size_t n = 0;
    for (std::size_t i = 1; i < path.size(); ++i) {
      const std::int32_t a = q.base_vertex_of[path[i - 1]], b = q.base_vertex_of[path[i]];
      if (a >= 0 && b >= 0 && !has_base_edge(q.base, static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b))) ++n;
    }
    return n;
  };
  for (std::size_t i = 1; i < path.size(); ++i) {
    const std::int32_t a = base_of[path[i - 1]], b = base_of[path[i]];
    if (a >= 0 && b >= 0 && has_base_edge(out.base, static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)))
      fixed.push_back({static_cast<std::uint32_t>(std::min(a, b)), static_cast<std::uint32_t>(std::max(a, b))});
  }
  // Fine triangles left without a chart (their corners' faces round no common base vertex) or
  // inverted in it: the base edges of the faces holding their corners are flipped where that
  // lowers their number, the best flip first, until none is left (or no flip helps).
  ChartState state = chart_state(mesh, out);
  std::size_t count = state.count(mesh) + unjoined(out);
  bool repaired = false;
  if (count > 0) {
    Parameterization pulled = start;
    bool made = true;
    for (std::size_t i = 0; i < path.size() && made; ++i) made = !make[i] || insert_joined(pulled, path[i], true);
    if (made) {  // (else the first try goes on to the repair)
      state = chart_state(mesh, pulled);
      count = state.count(mesh) + unjoined(pulled);
      out = std::move(pulled);
    }
  }
  // A move that leaves as many is taken a few times when none leaves fewer (out of a local
  // minimum), never undoing a flip just made.
  int sideways = kSideways;
  std::vector<std::array<std::uint32_t, 2>> made_edges;
  for (int round = 0; count > 0 && round < kRounds; ++round) {
    std::vector<std::array<std::uint32_t, 2>> edges;
    constexpr std::size_t kLoose = 8, kEdges = 32;  // candidates a round at most
    std::vector<std::uint32_t> loose;  // corners of failing triangles that are no base vertices
    auto candidate = [&](std::uint32_t x, std::uint32_t y) {
      const std::array<std::uint32_t, 2> e{std::min(x, y), std::max(x, y)};
      if (edges.size() < kEdges && std::find(edges.begin(), edges.end(), e) == edges.end() && std::find(fixed.begin(), fixed.end(), e) == fixed.end())
        edges.push_back(e);
    };
    for (Face f : mesh.topology.faces()) {
      if (!state.bad(mesh, f)) continue;
      for (Vertex x : mesh.topology.face_vertices(f)) {
        if (const std::int32_t b = base_of[x.idx]; b >= 0) {  // the edges of its link
          for (const auto& c : out.base.faces)
            for (int k = 0; k < 3; ++k)
              if (c[k] == static_cast<std::uint32_t>(b)) candidate(c[(k + 1) % 3], c[(k + 2) % 3]);
          continue;
        }
        const auto& c = out.base.faces[out.point[x.idx].face];
        for (int k = 0; k < 3; ++k) candidate(c[k], c[(k + 1) % 3]);
        if (loose.size() < kLoose && std::find(loose.begin(), loose.end(), x.idx) == loose.end()) loose.push_back(x.idx);
      }
    }
    std::vector<std::vector<std::uint32_t>> points_of(out.base.faces.size());  // out's points by face
    for (std::uint32_t x = 0; x < out.point.size(); ++x)
      if (base_of[x] < 0) points_of[out.point[x].face].push_back(x);
    std::size_t best = sideways > 0 ? count + 1 : count;
    Parameterization best_out;
    ChartState best_state;
    std::array<std::uint32_t, 2> best_edge{kNone, kNone};
    // A trial: its count, counted again around what changed (the faces that changed or are new,
    // and the fans at their corners).
    std::array<std::uint32_t, 2> trial_edge{kNone, kNone};  // the diagonal a trial flip makes
    auto judge = [&](Parameterization trial) {
      std::vector<char> corner(trial.base.vertex.size(), 0);
      for (std::uint32_t g = 0; g < trial.base.faces.size(); ++g)
        if (g >= out.base.faces.size() || trial.base.faces[g] != out.base.faces[g])
          for (std::uint32_t c : trial.base.faces[g]) corner[c] = 1;
      std::vector<char> marked(trial.base.faces.size(), 0);
      for (std::uint32_t g = 0; g < trial.base.faces.size(); ++g)
        for (std::uint32_t c : trial.base.faces[g]) marked[g] |= corner[c];
      // The vertices a triangle to chart again has a corner at: the points of the marked faces
      // (those of a split face were its points before) and the marked faces' corners.
      std::vector<std::uint32_t> near;
      for (std::uint32_t g = 0; g < out.base.faces.size(); ++g)
        if (marked[g]) near.insert(near.end(), points_of[g].begin(), points_of[g].end());
      for (std::uint32_t b = 0; b < trial.base.vertex.size(); ++b)
        if (corner[b]) near.push_back(trial.base.vertex[b]);
      ChartState st = state;
      st.update(mesh, trial, marked, &near);
      const std::size_t n = st.count(mesh) + unjoined(trial);
      if (n < best) best = n, best_out = std::move(trial), best_state = std::move(st), best_edge = trial_edge;
    };
    for (const auto& e : edges) {
      std::uint32_t f1 = 0, f2 = 0;
      int k1 = 0, k2 = 0;
      if (!faces_at_edge(out.base, e[0], e[1], f1, k1, f2, k2)) continue;
      const std::uint32_t a = out.base.faces[f1][(k1 + 2) % 3], b = out.base.faces[f2][(k2 + 1) % 3];
      if (std::find(made_edges.begin(), made_edges.end(), e) != made_edges.end()) continue;
      Parameterization trial = out;
      trial_edge = {std::min(a, b), std::max(a, b)};
      if (flip_unchecked(mesh, trial, e[0], e[1], a, b)) judge(std::move(trial));
    }
    trial_edge = {kNone, kNone};
    // Or a corner of a failing triangle made a base vertex too (the base domain finer there).
    for (std::uint32_t x : loose) {
      Parameterization trial = out;
      if (insert_joined(trial, x, true)) judge(std::move(trial));
    }
    if (best >= count + (sideways > 0 ? 1 : 0)) break;
    if (best == count) {  // (sideways: not to be undone)
      --sideways;
      if (best_edge[0] != kNone) made_edges.push_back(best_edge);
    }
    out = std::move(best_out), state = std::move(best_state), count = best;
    repaired = true;
    for (std::size_t i = 1; i < path.size(); ++i) {
      const std::int32_t a = base_of[path[i - 1]], b = base_of[path[i]];
      const std::array<std::uint32_t, 2> e{static_cast<std::uint32_t>(std::min(a, b)), static_cast<std::uint32_t>(std::max(a, b))};
      if (a >= 0 && b >= 0 && has_base_edge(out.base, e[0], e[1]) && std::find(fixed.begin(), fixed.end(), e) == fixed.end()) fixed.push_back(e);
    }
  }
  // (After a repair the kept state is checked once more in full; without one it was.)
  if (count != 0 || (repaired && count_inverted_triangles(mesh, out) != 0) || !is_base_chain(out, path)) return false;
  for (const FeatureLine& l : keep.lines)
    if (is_base_chain(param, l.vertices) && !is_base_chain(out, l.vertices)) return false;
  param = std::move(out);
  return true;
}

}  // namespace meshmorph
