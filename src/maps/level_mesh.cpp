#include "level_mesh.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "meshmorph/errors.h"
#include "meshmorph/geometry/angle.h"
#include "meshmorph/geometry/predicates.h"

namespace meshmorph::detail {



LevelMesh::LevelMesh(const Mesh& mesh, const std::vector<std::uint32_t>* rank)
    : mesh_(mesh),
      pos_(mesh.positions.data()),
      rank_(rank),
      vertex_faces_(mesh.positions.size()),
      alive_(mesh.positions.size(), 1),
      alive_count_(mesh.positions.size()),
      point_face_(mesh.positions.size(), kNone),
      point_bary_(mesh.positions.size()),
      version_(mesh.positions.size(), 0),
      cones_(mesh.positions.size()),
      fans_(mesh.positions.size()) {
  cache_fine_faces();
  // Every per-face array once (a removal adds its new faces before it frees the old slots).
  const std::size_t slots = fine_faces_.size() + 64;
  faces_.reserve(slots), face_alive_.reserve(slots), face_points_.reserve(slots);
  frames_.reserve(slots), face_angles_.reserve(slots), face_rotations_.reserve(slots);
  for (const auto& f : fine_faces_) add_face(f);
}

void LevelMesh::cache_fine_faces() {
  const HalfedgeMesh& t = mesh_.topology;
  fine_faces_.resize(t.n_faces());
  for (Face f : t.faces()) {
    const auto v = t.face_vertices(f);
    fine_faces_[f.idx] = {v[0].idx, v[1].idx, v[2].idx};
  }
  boundary_.resize(mesh_.positions.size());
  for (Vertex v : t.vertices()) boundary_[v.idx] = t.is_boundary(v);
}

LevelMesh::LevelMesh(const Mesh& mesh, std::vector<std::array<std::uint32_t, 3>> faces, std::vector<char> alive,
                     std::vector<std::uint32_t> point_face, std::vector<Vec3> point_bary,
                     std::shared_ptr<const std::vector<Vec3>> positions)
    : mesh_(mesh),
      own_positions_(std::move(positions)),
      pos_(own_positions_ ? own_positions_->data() : mesh.positions.data()),
      vertex_faces_(mesh.positions.size()),
      alive_(std::move(alive)),
      point_face_(std::move(point_face)),
      point_bary_(std::move(point_bary)),
      version_(mesh.positions.size(), 0),
      cones_(mesh.positions.size()),
      fans_(mesh.positions.size()) {
  alive_count_ = static_cast<std::size_t>(std::count(alive_.begin(), alive_.end(), 1));
  cache_fine_faces();
  for (const auto& f : faces) add_face(f);
  for (std::uint32_t p = 0; p < point_face_.size(); ++p)
    if (point_face_[p] != kNone) face_points_[point_face_[p]].push_back(p);
}

LevelMesh LevelMesh::from_parameterization(const Mesh& mesh, const Parameterization& param) {
  const std::size_t nv = mesh.positions.size();
  std::vector<std::array<std::uint32_t, 3>> faces;
  faces.reserve(param.base.faces.size());
  for (const auto& f : param.base.faces) faces.push_back({param.base.vertex[f[0]], param.base.vertex[f[1]], param.base.vertex[f[2]]});
  std::vector<char> alive(nv, 0);
  for (auto v : param.base.vertex) alive[v] = 1;
  std::vector<std::uint32_t> face(nv, kNone);
  std::vector<Vec3> bary(nv);
  for (std::uint32_t v = 0; v < nv; ++v)
    if (!alive[v]) face[v] = param.point[v].face, bary[v] = param.point[v].bary;
  std::shared_ptr<std::vector<Vec3>> positions;
  if (!param.base.position.empty()) {
    positions = std::make_shared<std::vector<Vec3>>(mesh.positions);
    for (std::size_t b = 0; b < param.base.vertex.size(); ++b) (*positions)[param.base.vertex[b]] = param.base.position[b];
  }
  return LevelMesh(mesh, std::move(faces), std::move(alive), std::move(face), std::move(bary), std::move(positions));
}

void LevelMesh::link(std::uint32_t f) {
  for (auto v : faces_[f]) {
    vertex_faces_[v].push_back(f);
    touch(v);
  }
}

void LevelMesh::unlink(std::uint32_t f) {
  for (auto v : faces_[f]) {
    vertex_faces_[v].erase(f);
    touch(v);
  }
}

std::uint32_t LevelMesh::add_face(std::array<std::uint32_t, 3> f) {
  std::uint32_t id;
  if (!free_faces_.empty()) {
    id = free_faces_.back();
    free_faces_.pop_back();
    faces_[id] = f;
    face_alive_[id] = 1;
    face_points_[id].clear();
  } else {
    id = static_cast<std::uint32_t>(faces_.size());
    faces_.push_back(f);
    face_alive_.push_back(1);
    face_points_.emplace_back();
    frames_.emplace_back();
    face_angles_.emplace_back();
    face_rotations_.emplace_back();
  }
  frames_[id] = compute_frame(id);
  for (int k = 0; k < 3; ++k) {
    const Vec3 a = pos_[f[k]], b = pos_[f[(k + 1) % 3]], c = pos_[f[(k + 2) % 3]];
    const double sn = norm(cross(b - a, c - a)), cs = dot(b - a, c - a);
    face_angles_[id][k] = angle_of(sn, cs);
    const double len = std::sqrt(sn * sn + cs * cs);
    face_rotations_[id][k] = len > 0 ? Vec2{cs / len, sn / len} : Vec2{1, 0};
  }
  link(id);
  return id;
}

void LevelMesh::kill_face(std::uint32_t f) {
  unlink(f);
  face_alive_[f] = 0;
}

void LevelMesh::revive_face(std::uint32_t f) {
  face_alive_[f] = 1;
  link(f);
}

void LevelMesh::release_face(std::uint32_t f) {
  face_points_[f].clear();
  free_faces_.push_back(f);
}

void LevelMesh::set_alive(std::uint32_t v, bool a) {
  if (static_cast<bool>(alive_[v]) == a) return;
  alive_[v] = a;
  alive_count_ += a ? 1 : static_cast<std::size_t>(-1);
  if (a) point_face_[v] = kNone;
  touch(v);
}

void LevelMesh::set_point(std::uint32_t p, std::uint32_t face, Vec3 bary) {
  point_face_[p] = face;
  point_bary_[p] = bary;
  face_points_[face].push_back(p);
}

bool LevelMesh::ring(std::uint32_t v, std::vector<std::uint32_t>& ring, std::vector<std::uint32_t>& faces, bool& boundary) const {
  const Fan& f = fan_ids(v);
  ring.assign(f.ids.begin(), f.ids.begin() + f.ring_size);
  faces.assign(f.ids.begin() + f.ring_size, f.ids.end());
  boundary = f.boundary;
  return f.ring_size > 0;
}

const LevelMesh::Fan& LevelMesh::fan_ids(std::uint32_t v) const {
  Fan& f = fans_[v];
  if (f.ids_version == version_[v]) return f;
  f.ids_version = version_[v];
  f.ids.clear();
  f.ring_size = 0;
  if (!walk_ring(v, fan_ring_, fan_faces_, f.boundary)) return f;
  // Room once, with some to spare for the valences that grow with the levels.
  if (f.ids.capacity() < fan_ring_.size() + fan_faces_.size()) f.ids.reserve(fan_ring_.size() + fan_faces_.size() + 6);
  f.ring_size = static_cast<std::uint32_t>(fan_ring_.size());
  f.ids.assign(fan_ring_.begin(), fan_ring_.end());
  f.ids.insert(f.ids.end(), fan_faces_.begin(), fan_faces_.end());
  return f;
}

bool LevelMesh::walk_ring(std::uint32_t v, std::vector<std::uint32_t>& ring, std::vector<std::uint32_t>& faces, bool& boundary) const {
  const auto& vf = vertex_faces_[v];
  const std::size_t n = vf.size();
  ring.clear();
  faces.clear();
  if (n == 0 || n > 64) return false;
  // Face i is (v, a[i], b[i]); it continues at the face whose a is its b.
  std::uint32_t a[64], b[64];
  for (std::size_t i = 0; i < n; ++i) {
    const auto& t = faces_[vf[i]];
    const int k = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
    a[i] = t[k == 2 ? 0 : k + 1], b[i] = t[k == 0 ? 2 : k - 1];
  }
  // Walk from face 0, each face to the one whose a is its b (searched from the next slot on: faces
  // are often stored in fan order). A closed fan comes back to face 0 after n steps; a walk that
  // stops early is a boundary fan, walked again from the face whose a is no face's b. The walk
  // fills local arrays, copied out once.
  std::uint32_t walk_ring[65], walk_faces[64];
  auto next_of = [&](std::size_t i) {
    for (std::size_t d = 1; d < n; ++d) {
      const std::size_t j = i + d < n ? i + d : i + d - n;
      if (a[j] == b[i]) return j;
    }
    return n;
  };
  auto walk = [&](std::size_t start, bool closed) {
    std::size_t i = start;
    for (std::size_t step = 0; step < n; ++step) {
      walk_ring[step] = a[i];
      walk_faces[step] = vf[i];
      const std::size_t next = next_of(i);
      if (step + 1 == n) {
        if (closed) return next == start;
        if (next != n) return false;
        walk_ring[n] = b[i];
        return true;
      }
      if (next == n || (closed && next == start)) return false;  // not one cycle through every face
      i = next;
    }
    return false;
  };
  boundary = false;
  if (walk(0, true)) {
    // A closed fan starts at its ring vertex of lowest rank, whatever the order of the faces in
    // memory: fan charts are then the same bit for bit in any copy of this level.
    std::size_t first = 0;
    for (std::size_t i = 1; i < n; ++i)
      if (rank(walk_ring[i]) < rank(walk_ring[first])) first = i;
    ring.assign(walk_ring + first, walk_ring + n);
    ring.insert(ring.end(), walk_ring, walk_ring + first);
    faces.assign(walk_faces + first, walk_faces + n);
    faces.insert(faces.end(), walk_faces, walk_faces + first);
    return true;
  }
  std::size_t start = n;
  for (std::size_t i = 0; i < n && start == n; ++i) {
    bool is_b = false;
    for (std::size_t j = 0; j < n && !is_b; ++j) is_b = b[j] == a[i];
    if (!is_b) start = i;
  }
  if (start == n) return false;  // not one closed fan and no boundary start: not a fan
  boundary = true;
  if (!walk(start, false)) return false;
  ring.assign(walk_ring, walk_ring + n + 1);
  faces.assign(walk_faces, walk_faces + n);
  return true;
}

bool LevelMesh::has_edge(std::uint32_t a, std::uint32_t b) const {
  for (auto f : vertex_faces_[a]) {
    const auto& t = faces_[f];
    if (t[0] == b || t[1] == b || t[2] == b) return true;
  }
  return false;
}

bool LevelMesh::is_boundary_edge(std::uint32_t a, std::uint32_t b) const {
  int n = 0;
  for (auto f : vertex_faces_[a]) {
    const auto& t = faces_[f];
    if (t[0] == b || t[1] == b || t[2] == b) ++n;
  }
  return n == 1;
}

double LevelMesh::expected_angle(std::uint32_t p) {
  if (alive_[p]) {  // the cone angle: the sum of the faces' angles at p (kept while they stay)
    Cone& c = cones_[p];
    if (c.version == version_[p]) return c.angle;
    double sum = 0;
    for (auto f : vertex_faces_[p]) {
      const auto& t = faces_[f];
      sum += face_angles_[f][t[0] == p ? 0 : t[1] == p ? 1 : 2];
    }
    c = {version_[p], sum};
    return sum;
  }
  const Vec3 b = point_bary_[p];
  const auto& t = faces_[point_face_[p]];
  for (int k = 0; k < 3; ++k)
    if (b[k] == 0 && is_boundary_edge(t[(k + 1) % 3], t[(k + 2) % 3])) return std::numbers::pi;
  return 2 * std::numbers::pi;
}

bool LevelMesh::has_face(std::uint32_t a, std::uint32_t b, std::uint32_t c) const {
  for (auto f : vertex_faces_[a]) {
    const auto& t = faces_[f];
    const bool hb = t[0] == b || t[1] == b || t[2] == b, hc = t[0] == c || t[1] == c || t[2] == c;
    if (hb && hc) return true;
  }
  return false;
}

const LevelMesh::Fan& LevelMesh::fan(std::uint32_t w) {
  Fan& f = fans_[w];
  if (f.version == version_[w]) return f;
  f.version = version_[w];
  f.dirs_ready = false;
  fan_ids(w);
  f.ray.clear();
  if (f.ring_size == 0) return f;
  const std::span<const std::uint32_t> ring = f.ring(), faces = f.faces();
  const std::size_t nf = faces.size();
  if (f.ray.capacity() < nf + 1) f.ray.reserve(nf + 4);
  f.ray.resize(nf + 1);
  const Vec3 c = pos_[w];
  double angle = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const std::uint32_t g = faces[i];
    const auto& t = faces_[g];
    f.ray[i].angle = angle;
    angle += face_angles_[g][t[0] == w ? 0 : t[1] == w ? 1 : 2];
  }
  f.ray[nf].angle = angle;
  for (std::size_t i = 0; i < ring.size(); ++i) f.ray[i].radius = norm(pos_[ring[i]] - c);
  return f;
}

const LevelMesh::Fan& LevelMesh::fan_with_directions(std::uint32_t w) {
  Fan& f = const_cast<Fan&>(fan(w));
  if (f.dirs_ready || f.ring_size == 0) return f;
  // Unit directions by complex multiplication with each face's corner rotation (cos and sin from
  // the 3D corner, no trigonometry), then the same turned once more by the total.
  const std::span<const std::uint32_t> faces = f.faces();
  Vec2 d{1, 0};
  f.ray[0].dir = d;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto& t = faces_[faces[i]];
    const Vec2 r = face_rotations_[faces[i]][t[0] == w ? 0 : t[1] == w ? 1 : 2];
    d = {d.x * r.x - d.y * r.y, d.x * r.y + d.y * r.x};
    f.ray[i + 1].dir = d;
  }
  const Vec2 total = d;
  for (FanRay& ray : f.ray) ray.dir_wrapped = {ray.dir.x * total.x - ray.dir.y * total.y, ray.dir.x * total.y + ray.dir.y * total.x};
  f.dirs_ready = true;
  return f;
}

namespace {

// The angle at a in the planar triangle (a, b, c).
double corner_angle(Vec2 a, Vec2 b, Vec2 c) {
  const Vec2 u = b - a, v = c - a;
  return angle_of(std::abs(cross(u, v)), dot(u, v));
}

// The third angle of a planar triangle is π minus the others (one atan2 less).
void set_angles(LevelMesh::Chart& out, const Vec2 (&iso)[3]) {
  out.angle[0] = corner_angle(iso[0], iso[1], iso[2]);
  out.angle[1] = corner_angle(iso[1], iso[2], iso[0]);
  out.angle[2] = std::max(0.0, std::numbers::pi - out.angle[0] - out.angle[1]);
}

}  // namespace

std::array<Vec2, 3> LevelMesh::compute_frame(std::uint32_t f) const {
  const auto& t = faces_[f];
  const Vec3 a = pos_[t[0]], b = pos_[t[1]], c = pos_[t[2]];
  const double l01 = norm(b - a), l02 = norm(c - a);
  const double x = dot(b - a, c - a) / l01;
  return {Vec2{0, 0}, Vec2{l01, 0}, Vec2{x, std::sqrt(std::max(0.0, l02 * l02 - x * x))}};
}

[[gnu::always_inline]] inline bool LevelMesh::fan_coordinates(const Fan& fan, std::uint32_t w, std::uint32_t x, int& ray, double& w0, double& w1) const {
  const std::span<const std::uint32_t> fan_ring = fan.ring(), fan_faces = fan.faces();
  const std::size_t n = fan_ring.size();
  if (alive_[x]) {
    if (x == w) {
      ray = -1, w0 = w1 = 0;
      return true;
    }
    const auto it = std::find(fan_ring.begin(), fan_ring.end(), x);
    if (it == fan_ring.end()) return false;
    ray = static_cast<int>(it - fan_ring.begin());
    w0 = 1, w1 = 0;
    return true;
  }
  const std::uint32_t g = point_face_[x];
  const auto it = std::find(fan_faces.begin(), fan_faces.end(), g);
  if (it == fan_faces.end()) return false;
  const auto i = static_cast<std::size_t>(it - fan_faces.begin());
  const Vec3 b = point_bary_[x];
  const auto& tri = faces_[g];
  auto weight = [&](std::uint32_t v) { return tri[0] == v ? b.x : tri[1] == v ? b.y : b.z; };
  ray = static_cast<int>(i);
  w0 = weight(fan_ring[i]);
  w1 = weight(fan_ring[wrap(i + 1, n)]);
  return true;
}

// The arc: the faces from `start` on, as few as hold every point (a point at ray r with width 1
// lies in face r, with width 0 on ray r; ray -1 is the centre). For a closed fan the start is the
// point ray that makes the arc shortest; a boundary fan has one way only.
[[gnu::always_inline]] inline void LevelMesh::shortest_arc(const int* ray, const std::uint8_t* width, std::size_t count, std::size_t n, bool boundary, std::size_t& start,
                             std::size_t& span) {
  auto span_from = [&](std::size_t st) {
    std::size_t s = 0;
    for (std::size_t k = 0; k < count; ++k) {
      if (ray[k] < 0) continue;
      const std::size_t rel = wrap(static_cast<std::size_t>(ray[k]) + n - st, n);
      s = std::max(s, rel + width[k]);
    }
    return s;
  };
  start = n, span = n + 2;
  for (std::size_t sk = 0; sk < count; ++sk) {
    if (ray[sk] < 0) continue;
    const auto st = static_cast<std::size_t>(ray[sk]);
    if (boundary) {
      if (start == n || st < start) start = st;
      span = span_from(start);
    } else if (span_from(st) < span) {
      span = span_from(st), start = st;
    }
  }
}

[[gnu::always_inline]] inline Vec2 LevelMesh::fan_ray_point(const Fan& fan, std::size_t ray, bool wrapped) {
  const FanRay& r = fan.ray[ray];
  return fan.ray[wrap(ray, fan.ring_size)].radius * (wrapped ? r.dir_wrapped : r.dir);
}

[[gnu::always_inline]] inline Vec2 LevelMesh::fan_point(const Fan& fan, std::size_t start, int ray, double w0, double w1) {
  if (ray < 0) return {0, 0};
  const auto i = static_cast<std::size_t>(ray);
  const bool wrapped = !fan.boundary && i < start;
  Vec2 q = w0 * fan_ray_point(fan, i, wrapped);
  if (w1 != 0) q = q + w1 * fan_ray_point(fan, i + 1, wrapped);
  return q;
}

bool LevelMesh::unfold(std::uint32_t w, const std::vector<std::uint32_t>& points, Unfolding& u, std::vector<Vec2>& xy) {
  if (!alive_[w]) return false;
  const Fan& fan_w = fan_with_directions(w);
  const std::size_t n = fan_w.ring_size;
  if (n == 0) return false;
  rays_.resize(points.size());
  widths_.resize(points.size());
  weights_.resize(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (!fan_coordinates(fan_w, w, points[k], rays_[k], weights_[k].x, weights_[k].y)) return false;
    widths_[k] = alive_[points[k]] ? 0 : 1;
  }
  std::size_t start = n, span = n + 2;
  shortest_arc(rays_.data(), widths_.data(), points.size(), n, fan_w.boundary, start, span);
  if (start == n || span > fan_w.faces().size() || (!fan_w.boundary && span >= n)) return false;
  // The arc must turn less than a full circle, or its faces would overlap in the plane.
  double turn = 0;
  for (std::size_t d = 0; d < span; ++d) {
    const std::size_t i = wrap(start + d, n);
    turn += fan_w.ray[i + 1].angle - fan_w.ray[i].angle;
  }
  if (!(turn < 2 * std::numbers::pi - 1e-6)) return false;
  u = {w, start, span};
  xy.resize(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) xy[k] = fan_point(fan_w, start, rays_[k], weights_[k].x, weights_[k].y);
  return true;
}

bool LevelMesh::locate(const Unfolding& u, Vec2 z, std::uint32_t& face, Vec3& bary) {
  const Fan& fan_w = fan_with_directions(u.center);
  const std::size_t n = fan_w.ring_size;
  const std::span<const std::uint32_t> fan_ring = fan_w.ring(), fan_faces = fan_w.faces();
  double best = -1e300;
  for (std::size_t d = 0; d < u.span; ++d) {
    const std::size_t i = wrap(u.start + d, n);
    const bool wrapped = !fan_w.boundary && i < u.start;
    const std::uint32_t g = fan_faces[i];
    Vec2 c[3];
    for (int s = 0; s < 3; ++s) {
      const std::uint32_t x = faces_[g][s];
      c[s] = x == u.center ? Vec2{0, 0} : x == fan_ring[i] ? fan_ray_point(fan_w, i, wrapped) : fan_ray_point(fan_w, i + 1, wrapped);
    }
    const double area = cross(c[1] - c[0], c[2] - c[0]);
    if (!(area > 0)) continue;
    const Vec3 b{cross(c[1] - z, c[2] - z) / area, cross(c[2] - z, c[0] - z) / area, cross(c[0] - z, c[1] - z) / area};
    const double m = std::min({b.x, b.y, b.z});
    if (m > best) best = m, face = g, bary = b;
  }
  if (!(best > 0)) return false;  // strictly inside a face: a point on a base edge stays off it
  bary = bary / (bary.x + bary.y + bary.z);
  return true;
}

void LevelMesh::move_point(std::uint32_t p, std::uint32_t face, Vec3 bary) {
  if (point_face_[p] != face) {
    auto& old = face_points_[point_face_[p]];
    old.erase(std::find(old.begin(), old.end(), p));
    face_points_[face].push_back(p);
  }
  point_face_[p] = face;
  point_bary_[p] = bary;
}

// The arc's turn: the angle at the centre from ray `start` across `span` faces.
[[gnu::always_inline]] inline double LevelMesh::arc_turn(const Fan& fan, std::size_t start, std::size_t span) {
  const std::size_t nf = fan.faces().size(), end = start + span;
  return end <= nf ? fan.ray[end].angle - fan.ray[start].angle : fan.ray[nf].angle - fan.ray[start].angle + fan.ray[end - nf].angle;
}

int LevelMesh::choose_arc(const Fan& fan, const int (&ray)[3], const std::uint8_t (&width)[3], const double (&w0)[3], const double (&w1)[3],
                          std::size_t& start, std::size_t& span) {
  constexpr double pi = std::numbers::pi;
  const std::size_t n = fan.ring_size, nf = fan.faces().size();
  if (arc_turn(fan, start, span) <= pi) return 0;  // every corner within a half turn of the others
  // Each corner's angle within its face (0 on a ray), once.
  double within[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    if (ray[k] < 0 || w1[k] == 0) continue;
    const auto r = static_cast<std::size_t>(ray[k]);
    const Vec2 q = w0[k] * fan_ray_point(fan, r, false) + w1[k] * fan_ray_point(fan, r + 1, false);
    const Vec2 d = fan.ray[r].dir;
    within[k] = angle_of(std::max(0.0, cross(d, q)), dot(d, q));
  }
  auto spread_from = [&](std::size_t st) {
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < 3; ++k) {
      if (ray[k] < 0) continue;
      const auto r = static_cast<std::size_t>(ray[k]);
      const double u = fan.ray[r].angle - fan.ray[st].angle + (!fan.boundary && r < st ? fan.ray[nf].angle : 0.0) + within[k];
      lo = std::min(lo, u), hi = std::max(hi, u);
    }
    return hi - lo;
  };
  std::size_t best = start;
  double best_spread = spread_from(start);
  if (best_spread < pi) return 0;
  if (!fan.boundary)
    for (int k = 0; k < 3; ++k) {
      if (ray[k] < 0) continue;
      const auto st = static_cast<std::size_t>(ray[k]);
      const double sp = spread_from(st);
      if (sp < best_spread) best_spread = sp, best = st;
    }
  if (!(best_spread < pi)) return -1;
  start = best, span = 0;
  for (int k = 0; k < 3; ++k)
    if (ray[k] >= 0) span = std::max(span, wrap(static_cast<std::size_t>(ray[k]) + n - start, n) + width[k]);
  if (span > nf) return -1;
  // Its faces would overlap in the plane past a full turn; a whole fan that turns exactly once
  // (a flat centre: a base vertex inserted on a face or edge) closes up in it.
  const double turn = arc_turn(fan, start, span);
  return turn < 2 * pi - 1e-9 || (!fan.boundary && span == nf && turn <= 2 * pi + 1e-9) ? 1 : -1;
}

int LevelMesh::chart(Face t, Chart& out, bool with_faces) {
  out.center = kNone;
  out.arc_size = 0;
  out.faces.clear();
  out.face_corners.clear();
  auto unit = [](int s) { return s == 0 ? Vec2{0, 0} : s == 1 ? Vec2{1, 0} : Vec2{0, 1}; };
  const std::array<std::uint32_t, 3>& p = fine_faces_[t.idx];
  auto is_vertex = [&](int k) { return static_cast<bool>(alive_[p[k]]); };
  auto slot = [&](std::uint32_t f, std::uint32_t v) {
    const auto& tri = faces_[f];
    return tri[0] == v ? 0 : tri[1] == v ? 1 : tri[2] == v ? 2 : -1;
  };
  // A single level face f holding every corner, with the corners' barycentric weights: the chart is
  // the face's barycentric frame (exact orientation) and its isometric embedding (angles).
  auto single_face = [&](std::uint32_t f, const Vec3 (&b)[3]) {
    Vec2 iso[3];
    const auto& frame = frames_[f];
    for (int k = 0; k < 3; ++k) {
      out.corner[k] = {b[k].y, b[k].z};
      iso[k] = out.position[k] = b[k].x * frame[0] + b[k].y * frame[1] + b[k].z * frame[2];
    }
    set_angles(out, iso);
    if (with_faces) out.faces.push_back(f), out.face_corners.push_back({unit(0), unit(1), unit(2)});
    return orient_barycentric(b[0], b[1], b[2]);
  };
  auto unit_bary = [](int s) { return Vec3{s == 0 ? 1.0 : 0.0, s == 1 ? 1.0 : 0.0, s == 2 ? 1.0 : 0.0}; };

  std::uint32_t f0 = kNone;
  for (int k = 0; k < 3 && f0 == kNone; ++k)
    if (!is_vertex(k)) f0 = point_face_[p[k]];
  if (f0 == kNone) {  // three level vertices: the level face they span, if any
    for (auto f : vertex_faces_[p[0]]) {
      const int s0 = slot(f, p[0]), s1 = slot(f, p[1]), s2 = slot(f, p[2]);
      if (s1 >= 0 && s2 >= 0) {
        const Vec3 b[3] = {unit_bary(s0), unit_bary(s1), unit_bary(s2)};
        return single_face(f, b);
      }
    }
    return 0;
  }
  {
    Vec3 b[3];
    bool same = true;
    for (int k = 0; k < 3 && same; ++k) {
      if (is_vertex(k)) {
        const int sl = slot(f0, p[k]);
        if (sl < 0) same = false;
        else b[k] = unit_bary(sl);
      } else if (point_face_[p[k]] != f0) {
        same = false;
      } else {
        b[k] = point_bary_[p[k]];
      }
    }
    if (same) return single_face(f0, b);
  }

  // Otherwise the fan around a level vertex w common to every corner's face, unfolded isometrically
  // along the shortest arc that holds the corners. w: the lowest-numbered vertex that qualifies (a
  // corner at a level vertex must be w or one of its neighbours).
  std::array<std::uint32_t, 3> cand = faces_[f0];
  std::sort(cand.begin(), cand.end(), [&](std::uint32_t a, std::uint32_t b) { return rank(a) < rank(b); });
  for (std::uint32_t w : cand) {
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      if (is_vertex(k)) ok = p[k] == w || has_edge(w, p[k]);
      else ok = slot(point_face_[p[k]], w) >= 0;
    }
    if (!ok) continue;
    const Fan& fan_w = fan_with_directions(w);
    const std::size_t n = fan_w.ring_size;
    if (n == 0) return 0;
    const std::span<const std::uint32_t> fan_ring = fan_w.ring(), fan_faces = fan_w.faces();
    const std::size_t nf = fan_faces.size();
    // Each corner as (first ray, weights on rays r and r+1): a face corner in fan face i weighs
    // rays i and i+1; a vertex corner is a ray (or the centre, first ray -1).
    int first_ray[3];
    double w0[3], w1[3];
    std::uint8_t width[3];
    for (int k = 0; k < 3; ++k) {
      if (!fan_coordinates(fan_w, w, p[k], first_ray[k], w0[k], w1[k])) return 0;
      width[k] = is_vertex(k) ? 0 : 1;
    }
    std::size_t start = n, span = n + 2;
    shortest_arc(first_ray, width, 3, n, fan_w.boundary, start, span);
    if (start == n || span > nf) return 0;
    // The arc of fewest faces need not be the one the triangle lies in: where it turns more than
    // a half turn, the straight triangle between corners more than a half turn apart along it goes
    // round the other way, through the plane outside the arc (positive there, covering none of the
    // faces it names, and leaving them bare: rotor_small). A triangle that does not hold the
    // centre is seen from it under less than a half turn, so it lies in the arc, from one of its
    // corners' rays, along which its corners are least far apart, and only if they are less than a
    // half turn apart there. (Rare: angles along the arc are taken only past a half turn.)
    // Such a triangle must be positive both there (the judgement this chart always made) and in
    // the arc it lies in, or it is refused. Its chart stays the fewest faces' for the hierarchy
    // (its angles, in the windings and the distortion, and so the parameterizations made before
    // this check, where no triangle failed it, are bit for bit the same); the Π⁻¹ index, which
    // needs the faces the triangle covers, gets the arc it lies in.
    {
      const std::size_t fewest = start, fewest_span = span;
      if (const int choice = choose_arc(fan_w, first_ray, width, w0, w1, start, span); choice != 0) {
        if (choice < 0) return 0;
        Vec2 q[3];
        for (int k = 0; k < 3; ++k) q[k] = fan_point(fan_w, start, first_ray[k], w0[k], w1[k]);
        if (orient2d(q[0], q[1], q[2]) <= 0) return 0;
        if (!with_faces) start = fewest, span = fewest_span;
      }
    }
    // Rays before the start lie past the cut: a full turn on. Orientation does not mind that the
    // unfolding is not rotated to start at angle 0.
    auto ray_point = [&](std::size_t ray, bool wrapped) { return fan_ray_point(fan_w, ray, wrapped); };
    // The triangle in the arc from ray `st` (span faces): its orientation, or 0 when it is not a
    // valid chart there.
    Vec2 q[3];
    auto evaluate = [&](std::size_t st) __attribute__((always_inline)) {
      for (int k = 0; k < 3; ++k) q[k] = fan_point(fan_w, st, first_ray[k], w0[k], w1[k]);
      // Corners on one ray of the fan (or its centre) are collinear, whatever the rounding says.
      {
        long ray = -2;
        bool one_ray = true;
        for (int k = 0; k < 3 && one_ray; ++k) {
          if (first_ray[k] < 0) continue;
          // A point weighing only ray i, or only ray i + 1, lies on that ray.
          const long on = w1[k] == 0 ? first_ray[k] : w0[k] == 0 ? static_cast<long>(wrap(static_cast<std::size_t>(first_ray[k]) + 1, n)) : -1;
          if (on < 0 || (ray != -2 && ray != on)) one_ray = false;
          ray = on;
        }
        if (one_ray) return 0;
      }
      const int o = orient2d(q[0], q[1], q[2]);
      if (o <= 0) return o;
      // A valid chart holds no level vertex strictly inside the triangle: the centre (unless it
      // is a corner) and the arc's rays are fine vertices with triangles of their own.
      const double lo_x = std::min({q[0].x, q[1].x, q[2].x}), hi_x = std::max({q[0].x, q[1].x, q[2].x});
      const double lo_y = std::min({q[0].y, q[1].y, q[2].y}), hi_y = std::max({q[0].y, q[1].y, q[2].y});
      auto inside = [&](Vec2 x) {
        if (x.x <= lo_x || x.x >= hi_x || x.y <= lo_y || x.y >= hi_y) return false;  // not strictly inside the box
        return orient2d(q[0], q[1], x) > 0 && orient2d(q[1], q[2], x) > 0 && orient2d(q[2], q[0], x) > 0;
      };
      if (inside({0, 0})) return 0;
      for (std::size_t d = 0; d <= span; ++d) {
        const std::size_t i = wrap(st + d, n);
        if (inside(ray_point(i, !fan_w.boundary && i < st))) return 0;
      }
      // In a base domain with inserted vertices the triangle must also stay inside the arc's
      // faces: it may reach past the centre's star into a small face at an inserted vertex, or
      // past the arc's end, which the chart would not name (a hierarchy's triangles stay inside).
      if (own_positions_) {
        // Crossing by more than rounding (a corner on a base edge is on it only up to rounding).
        auto side = [](Vec2 a, Vec2 b, Vec2 x) {
          const Vec2 ab = b - a, ax = x - a;
          const double c = ab.x * ax.y - ab.y * ax.x, tol = 1e-9 * (ab.x * ab.x + ab.y * ab.y + ax.x * ax.x + ax.y * ax.y);
          return c > tol ? 1 : c < -tol ? -1 : 0;
        };
        auto crosses = [&](Vec2 a, Vec2 b) {
          for (int k = 0; k < 3; ++k) {
            const Vec2 c = q[k], d = q[(k + 1) % 3];
            if (side(a, b, c) * side(a, b, d) < 0 && side(c, d, a) * side(c, d, b) < 0) return true;
          }
          return false;
        };
        for (std::size_t d = 0; d < span; ++d) {
          const std::size_t i = wrap(st + d, n);
          const bool wrapped = !fan_w.boundary && i < st;
          if (crosses(ray_point(i, wrapped), ray_point(i + 1, wrapped))) return 0;
        }
        if (fan_w.boundary || span < nf) {
          const std::size_t last = wrap(st + span, n);
          if (crosses({0, 0}, ray_point(st, false)) || crosses({0, 0}, ray_point(last, !fan_w.boundary && last < st))) return 0;
        }
      }
      return o;
    };
    int o = evaluate(start);
    if (o <= 0 && own_positions_ && !fan_w.boundary) {
      // Two arcs of as few faces, round either side of the centre (corners in faces across a fan:
      // a base face split by an inserted vertex): the triangle lies in one of them. When it is
      // not valid in the first, the other, if it is there. Only for a base domain with inserted
      // vertices (a hierarchy's levels keep the first).
      for (int j = 0; j < 3 && o <= 0; ++j) {
        if (first_ray[j] < 0 || static_cast<std::size_t>(first_ray[j]) == start) continue;
        const auto st = static_cast<std::size_t>(first_ray[j]);
        std::size_t sp = 0;
        for (int k = 0; k < 3; ++k)
          if (first_ray[k] >= 0) sp = std::max(sp, wrap(static_cast<std::size_t>(first_ray[k]) + n - st, n) + width[k]);
        if (sp != span) continue;
        if (const int alt = evaluate(st); alt > 0) o = alt, start = st;
      }
      if (o <= 0) o = evaluate(start);  // (the first's judgement)
    }
    if (o == 0) return 0;
    out.center = w;
    out.arc_size = span;
    for (std::size_t d = 0; d < span && d < Chart::kArc; ++d) out.arc[d] = fan_faces[wrap(start + d, n)];
    for (int k = 0; k < 3; ++k) out.corner[k] = out.position[k] = q[k];
    set_angles(out, q);
    if (o < 0) return o;
    if (with_faces)
      for (std::size_t d = 0; d < span; ++d) {
        const std::size_t i = wrap(start + d, n);
        const bool wrapped = !fan_w.boundary && i < start;
        const std::uint32_t g = fan_faces[i];
        std::array<Vec2, 3> c;
        for (int s2 = 0; s2 < 3; ++s2) {
          const std::uint32_t x = faces_[g][s2];
          c[s2] = x == w ? Vec2{0, 0} : x == fan_ring[i] ? ray_point(i, wrapped) : ray_point(i + 1, wrapped);
        }
        out.faces.push_back(g);
        out.face_corners.push_back(c);
      }
    return o;
  }
  return 0;
}

}  // namespace meshmorph::detail
