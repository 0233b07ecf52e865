#include "meshmorph/metamesh/certificate.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "meshmorph/errors.h"
#include "meshmorph/geometry/barycentric.h"
#include "meshmorph/geometry/predicates.h"

namespace meshmorph {
namespace {

std::string str(double x) {
  std::ostringstream s;
  s.precision(3);
  s << x;
  return s.str();
}

// One side: every metamesh face at `pos` inside its input face `face_of`, positive, and the input
// faces tiled (areas add up).
void check_side(const Mesh& in, const std::vector<Vec3>& pos, const std::vector<std::array<std::uint32_t, 3>>& faces,
                const std::vector<std::uint32_t>& face_of, const std::vector<std::int32_t>& vertex_of, CertificateSide& out) {
  const std::size_t nf = in.topology.n_faces();
  struct Frame {
    Vec3 corner[3], e1, e2, n;  // corner[0] is the frame's origin
    Vec2 c[3];
    double area = 0, scale = 0;
  };
  std::vector<Frame> frame(nf);
  for (Face f : in.topology.faces()) {
    const auto v = in.topology.face_vertices(f);
    const Vec3 a = in.positions[v[0].idx], b = in.positions[v[1].idx], c = in.positions[v[2].idx];
    Frame& fr = frame[f.idx];
    fr.corner[0] = a, fr.corner[1] = b, fr.corner[2] = c;
    const double lab = norm(b - a);
    fr.area = norm(cross(b - a, c - a)) / 2;
    fr.scale = std::max({lab, norm(c - a), norm(c - b)});
    const InputFaceFrame in_plane = input_face_frame(a, b, c);
    if (in_plane.degenerate) continue;
    fr.e1 = in_plane.e1, fr.n = in_plane.n, fr.e2 = in_plane.e2;
    fr.c[0] = {0, 0}, fr.c[1] = {lab, 0}, fr.c[2] = in_plane.project(c);
  }
  std::vector<long double> sum(nf, 0);
  std::vector<int> sign(faces.size(), 0);
  long double total = 0;
  // Per vertex, its coordinates and distance in the input face it was last seen in (most of its
  // faces lie in one).
  struct Seen {
    std::uint32_t face = 0xffffffffu;
    Vec2 p;
    double off = 0;
  };
  std::vector<Seen> seen(pos.size());
  constexpr std::size_t kAhead = 16;  // the input faces come in no useful order: fetch their frames early
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (i + kAhead < faces.size()) {
      const char* ahead = reinterpret_cast<const char*>(&frame[face_of[i + kAhead]]);
      for (std::size_t b = 0; b < sizeof(Frame); b += 64) __builtin_prefetch(ahead + b);
      for (const std::uint32_t v : faces[i + kAhead]) __builtin_prefetch(&seen[v]), __builtin_prefetch(&pos[v]);
    }
    const Frame& fr = frame[face_of[i]];
    Vec2 p[3];
    bool outside = fr.area == 0;
    for (int k = 0; k < 3; ++k) {
      Seen& sv = seen[faces[i][k]];
      if (sv.face == face_of[i]) {
        p[k] = sv.p;
        if (sv.off > kCertificateTolerance) outside = true;
        continue;
      }
      const Vec3 d = pos[faces[i][k]] - fr.corner[0];
      p[k] = {dot(d, fr.e1), dot(d, fr.e2)};
      // Outside: the distance to the input triangle relative to its longest edge: to its plane
      // where the point projects inside it, else to its nearest edge. The edges decide wherever
      // they are near: they are well conditioned on a sliver, whose heights, normal and inside test
      // are not (a barycentric weight there magnifies rounding by the aspect ratio).
      const Vec3 x = pos[faces[i][k]];
      auto to_edge = [&](Vec3 a, Vec3 b) {
        const Vec3 ab = b - a;
        const double l = squared_norm(ab), t = l > 0 ? std::clamp(dot(x - a, ab) / l, 0.0, 1.0) : 0.0;
        return norm(x - (a + t * ab));
      };
      double dist = std::min({to_edge(fr.corner[0], fr.corner[1]), to_edge(fr.corner[1], fr.corner[2]), to_edge(fr.corner[2], fr.corner[0])});
      if (fr.area > 0 && min_weight(barycentric_weights(p[k], fr.c[0], fr.c[1], fr.c[2])) >= 0) dist = std::min(dist, std::abs(dot(d, fr.n)));
      const double off = dist / std::max(fr.scale, 1e-300);
      out.max_outside = std::max(out.max_outside, off);
      if (off > kCertificateTolerance) outside = true;
      sv = {face_of[i], p[k], off};
    }
    if (outside) ++out.faces_outside;
    sign[i] = orient2d(p[0], p[1], p[2]);
    const long double a = 0.5L * ((long double)(p[1].x - p[0].x) * (p[2].y - p[0].y) - (long double)(p[1].y - p[0].y) * (p[2].x - p[0].x));
    sum[face_of[i]] += a;
    total += a;
  }
  out.reversed = total < 0;
  const int want = out.reversed ? -1 : 1;
  for (std::size_t i = 0; i < faces.size(); ++i)
    if (sign[i] != want) ++out.faces_not_positive;
  for (std::size_t f = 0; f < nf; ++f) {
    const double err = frame[f].area > 0 ? std::abs(double(std::abs(sum[f])) - frame[f].area) / frame[f].area : (sum[f] == 0 ? 0 : 1);
    out.max_area_error = std::max(out.max_area_error, err);
    if (err > kCertificateTolerance || (sum[f] != 0 && (sum[f] < 0) != out.reversed)) ++out.faces_bad_area;
  }
  // Input vertices: exactly one metamesh vertex each, at their own position.
  std::vector<std::uint32_t> count(in.positions.size(), 0);
  for (std::size_t v = 0; v < vertex_of.size(); ++v) {
    if (vertex_of[v] < 0) continue;
    const auto i = static_cast<std::size_t>(vertex_of[v]);
    ++count[i];
    const Vec3 d = pos[v] - in.positions[i];
    if (d.x != 0 || d.y != 0 || d.z != 0) ++out.vertices_moved;
  }
  for (std::uint32_t c : count)
    if (c != 1) ++out.vertices_missing;
}

// The topology of a triangle mesh given as vertex triples, oriented as given: whether it is a
// manifold surface oriented consistently (every directed edge in one face at most, every vertex's
// faces one fan), its Euler characteristic, boundary loops, components and unused vertices.
struct Topology {
  bool manifold = true;
  long euler_characteristic = 0;
  std::size_t boundary_loops = 0, components = 0, unreferenced = 0;
};

Topology topology(const std::vector<std::array<std::uint32_t, 3>>& faces, std::size_t nv) {
  constexpr std::uint32_t none = 0xffffffffu;
  Topology t;
  // Per vertex v, its faces' corners (v, a, b) as the pairs (a, b): the directed edge v -> a and
  // the link edge a -> b.
  std::vector<std::uint32_t> first(nv + 1, 0);
  for (const auto& f : faces)
    for (std::uint32_t v : f) ++first[v + 1];
  for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
  std::vector<std::array<std::uint32_t, 2>> link(3 * faces.size());
  {
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (const auto& f : faces)
      for (int k = 0; k < 3; ++k) link[fill[f[k]]++] = {f[(k + 1) % 3], f[(k + 2) % 3]};
  }
  // The directed edge w -> v: a face (w, v, x), which at v is the corner (v, x, w) — found in v's
  // own entries, as a link edge ending at w.
  auto has_edge_into = [&](std::uint32_t v, std::uint32_t w) {
    for (std::uint32_t i = first[v]; i < first[v + 1]; ++i)
      if (link[i][1] == w) return true;
    return false;
  };
  std::vector<std::uint32_t> next_boundary(nv, none);  // the hole beside edge v -> w is walked w -> v
  std::size_t edges = 0, used = 0;
  std::vector<char> seen;
  for (std::uint32_t v = 0; v < nv; ++v) {
    const std::uint32_t b = first[v], e = first[v + 1];
    if (b == e) {
      ++t.unreferenced;
      continue;
    }
    ++used;
    for (std::uint32_t i = b; i < e; ++i) {
      const std::uint32_t w = link[i][0];
      for (std::uint32_t j = i + 1; j < e; ++j)
        if (link[j][0] == w) t.manifold = false;  // v -> w twice: a third face or a flipped one
      if (!has_edge_into(v, w)) {
        ++edges;
        if (next_boundary[w] != none) t.manifold = false;  // two boundary edges into w
        next_boundary[w] = v;
      } else if (v < w) {
        ++edges;
      }
    }
    // One fan: the link edges a -> b chain into one path or one cycle.
    std::uint32_t start = b;  // a link edge no other ends at, if there is one
    for (std::uint32_t i = b; i < e; ++i) {
      bool ends_here = false;
      for (std::uint32_t j = b; j < e && !ends_here; ++j) ends_here = link[j][1] == link[i][0];
      if (!ends_here) {
        start = i;
        break;
      }
    }
    std::size_t walked = 0;
    for (std::uint32_t i = start; i != none && walked <= e - b;) {
      ++walked;
      std::uint32_t next = none;
      for (std::uint32_t j = b; j < e && next == none; ++j)
        if (link[j][0] == link[i][1]) next = j;
      if (next == start) break;  // a cycle, closed
      i = next;
    }
    if (walked != e - b) t.manifold = false;  // more than one fan
  }
  t.euler_characteristic = static_cast<long>(used) - static_cast<long>(edges) + static_cast<long>(faces.size());
  if (t.manifold) {
    seen.assign(nv, 0);
    for (std::uint32_t v = 0; v < nv; ++v) {
      if (next_boundary[v] == none || seen[v]) continue;
      for (std::uint32_t w = v; w != none && !seen[w]; w = next_boundary[w]) seen[w] = 1;
      ++t.boundary_loops;
    }
  }
  std::vector<std::uint32_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& f : faces)
    for (int k = 1; k < 3; ++k) {
      const std::uint32_t a = find(f[0]), c = find(f[k]);
      if (a != c) parent[std::max(a, c)] = std::min(a, c);
    }
  for (std::uint32_t v = 0; v < nv; ++v)
    if (first[v] != first[v + 1] && find(v) == v) ++t.components;
  return t;
}

void report_side(const char* name, const CertificateSide& s, std::vector<std::string>& failures) {
  const std::string n = name;
  if (s.faces_outside)
    failures.push_back(std::to_string(s.faces_outside) + " metamesh faces leave their " + n + " face at P_" + n[0] + " (by up to " +
                       str(s.max_outside) + ")");
  if (s.faces_not_positive)
    failures.push_back(std::to_string(s.faces_not_positive) + " metamesh faces are not positively oriented in their " + n + " face");
  if (s.faces_bad_area)
    failures.push_back(std::to_string(s.faces_bad_area) + " " + n + " faces are not tiled by their metamesh faces (area error up to " +
                       str(s.max_area_error) + ")");
  if (s.vertices_missing) failures.push_back(std::to_string(s.vertices_missing) + " " + n + " vertices are not exactly one metamesh vertex");
  if (s.vertices_moved) failures.push_back(std::to_string(s.vertices_moved) + " " + n + " vertices are not at their own position");
}

}  // namespace

InputFaceFrame input_face_frame(Vec3 a, Vec3 b, Vec3 c) {
  InputFaceFrame f;
  const double lab = norm(b - a);
  const Vec3 n = cross(b - a, c - a);
  const double nn = norm(n);
  f.origin = a;
  if (lab == 0 || nn == 0) return f;
  f.e1 = (b - a) / lab, f.n = n / nn, f.e2 = cross(f.n, f.e1), f.degenerate = false;
  return f;
}

Certificate certify(const Mesh& source, const Mesh& target, const Metamesh& m, const FeaturePairs* features) {
  const std::size_t nv = m.source_position.size(), nf = m.faces.size();
  if (m.target_position.size() != nv || m.source_vertex.size() != nv || m.target_vertex.size() != nv ||
      m.source_face.size() != nf || m.target_face.size() != nf)
    throw InputError("metamesh: its vertex or face properties have different lengths");
  for (std::size_t i = 0; i < nf; ++i) {
    for (std::uint32_t v : m.faces[i])
      if (v >= nv) throw InputError("metamesh: face " + std::to_string(i) + " uses vertex " + std::to_string(v) + " of " + std::to_string(nv));
    if (m.source_face[i] >= source.topology.n_faces())
      throw InputError("metamesh: face " + std::to_string(i) + " names source face " + std::to_string(m.source_face[i]) + " of " +
                       std::to_string(source.topology.n_faces()));
    if (m.target_face[i] >= target.topology.n_faces())
      throw InputError("metamesh: face " + std::to_string(i) + " names target face " + std::to_string(m.target_face[i]) + " of " +
                       std::to_string(target.topology.n_faces()));
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (m.source_vertex[v] >= static_cast<std::int64_t>(source.positions.size()))
      throw InputError("metamesh: vertex " + std::to_string(v) + " names source vertex " + std::to_string(m.source_vertex[v]) + " of " +
                       std::to_string(source.positions.size()));
    if (m.target_vertex[v] >= static_cast<std::int64_t>(target.positions.size()))
      throw InputError("metamesh: vertex " + std::to_string(v) + " names target vertex " + std::to_string(m.target_vertex[v]) + " of " +
                       std::to_string(target.positions.size()));
  }
  Certificate c;
  check_side(source, m.source_position, m.faces, m.source_face, m.source_vertex, c.source);
  check_side(target, m.target_position, m.faces, m.target_face, m.target_vertex, c.target);

  // Topology of the metamesh against the source's.
  std::vector<std::array<std::uint32_t, 3>> source_faces;
  source_faces.reserve(source.topology.n_faces());
  for (Face f : source.topology.faces()) {
    const auto v = source.topology.face_vertices(f);
    source_faces.push_back({v[0].idx, v[1].idx, v[2].idx});
  }
  const Topology d = topology(m.faces, nv), ds = topology(source_faces, source.positions.size());
  c.manifold = d.manifold;
  c.euler_characteristic = d.euler_characteristic;
  c.expected_euler_characteristic = ds.euler_characteristic;
  c.boundary_loops = d.boundary_loops;
  c.expected_boundary_loops = ds.boundary_loops;
  c.components = d.components;
  c.unreferenced_vertices = d.unreferenced;

  if (features) {
    std::vector<std::int32_t> target_of_source(source.positions.size(), -1);
    for (std::size_t v = 0; v < nv; ++v)
      if (m.source_vertex[v] >= 0) target_of_source[static_cast<std::size_t>(m.source_vertex[v])] = m.target_vertex[v];
    const auto& sp = features->source.points;
    const auto& tp = features->target.points;
    for (std::size_t i = 0; i < sp.size() && i < tp.size(); ++i)
      if (target_of_source[sp[i]] != static_cast<std::int32_t>(tp[i])) ++c.feature_mismatches;
  }

  report_side("source", c.source, c.failures);
  report_side("target", c.target, c.failures);
  if (c.source.reversed) c.failures.push_back("the metamesh is oriented opposite to the source");
  if (!c.manifold) c.failures.push_back("the metamesh is not a manifold, consistently oriented surface");
  if (c.euler_characteristic != c.expected_euler_characteristic)
    c.failures.push_back("the metamesh has Euler characteristic " + std::to_string(c.euler_characteristic) + ", the source " +
                         std::to_string(c.expected_euler_characteristic));
  if (c.boundary_loops != c.expected_boundary_loops)
    c.failures.push_back("the metamesh has " + std::to_string(c.boundary_loops) + " boundary loops, the source " +
                         std::to_string(c.expected_boundary_loops));
  if (c.components != 1) c.failures.push_back("the metamesh has " + std::to_string(c.components) + " components");
  if (c.unreferenced_vertices) c.failures.push_back(std::to_string(c.unreferenced_vertices) + " metamesh vertices are in no face");
  if (c.feature_mismatches) c.failures.push_back(std::to_string(c.feature_mismatches) + " feature point pairs are not one metamesh vertex");
  return c;
}

}  // namespace meshmorph
