#include "meshmorph/morph/morph.h"

#include "meshmorph/mesh/edge_paths.h"
#include "meshmorph/morph/attributes.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <charconv>
#include <cctype>
#include <map>
#include <cmath>
#include <numbers>
#include <sstream>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"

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

std::vector<double> region_weights(const Mesh& mesh, const std::vector<std::uint32_t>& seeds, double radius, double band) {
  const double reach = radius + band;
  const std::vector<double> dist = edge_paths(mesh, seeds, reach).distance;
  std::vector<double> w(dist.size());
  for (std::size_t v = 0; v < w.size(); ++v) {
    if (dist[v] <= radius) w[v] = 1;
    else if (band <= 0 || dist[v] >= reach) w[v] = 0;
    else {
      const double x = 1 - (dist[v] - radius) / band;
      w[v] = x * x * (3 - 2 * x);
    }
  }
  return w;
}

SpatialControl parse_spatial(std::string_view text, const Mesh& source, const Features& features) {
  const std::string spec(text);
  auto fail = [&](const std::string& why) { return InputError("spatial '" + spec + "': " + why); };
  std::map<std::string, std::string> kv;
  std::size_t at = 0;
  while (at <= spec.size()) {
    const std::size_t comma = std::min(spec.find(',', at), spec.size());
    const std::string item = spec.substr(at, comma - at);
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw fail("'" + item + "' is not key=value");
    const std::string key = item.substr(0, eq);
    if (key != "feature" && key != "vertices" && key != "weights" && key != "radius" && key != "band" && key != "lead")
      throw fail("unknown key '" + key + "' (feature, vertices, weights, radius, band, lead)");
    if (!kv.emplace(key, item.substr(eq + 1)).second) throw fail("'" + key + "' given twice");
    at = comma + 1;
  }
  auto number = [&](const char* key, double fallback) {
    const auto it = kv.find(key);
    if (it == kv.end()) return fallback;
    double x = 0;
    const auto r = std::from_chars(it->second.data(), it->second.data() + it->second.size(), x);
    if (r.ec != std::errc() || r.ptr != it->second.data() + it->second.size() || !std::isfinite(x))
      throw fail(std::string(key) + " '" + it->second + "' is not a number");
    return x;
  };
  const int regions = int(kv.count("feature")) + int(kv.count("vertices")) + int(kv.count("weights"));
  if (regions != 1) throw fail("give exactly one of feature=NAME, vertices=FILE, weights=FILE");
  SpatialControl c;
  c.lead = number("lead", 0.5);
  if (!(c.lead > -1 && c.lead < 1)) throw fail("lead must be in (-1, 1)");
  const auto bb = source.bounding_box();
  const double diag = norm(bb.max - bb.min);
  const double band = number("band", 0.1) * diag;
  if (band < 0) throw fail("band must not be negative");
  const std::size_t nv = source.positions.size();
  const std::vector<std::int64_t> mesh_id = mesh_vertex_ids(source);  // file ids -> Mesh ids
  auto by_file_id = [&](double id, const std::string& file) {
    if (id < 0 || id != std::floor(id) || id >= double(mesh_id.size()) || mesh_id[std::size_t(id)] < 0)
      throw InputError(file, 0, "vertex " + std::to_string(id) + " is not a vertex of the source");
    return static_cast<std::uint32_t>(mesh_id[std::size_t(id)]);
  };
  auto numbers_of = [&](const std::string& file) {
    const MappedFile f(file);
    std::vector<double> v;
    const std::string_view d = f.data();
    std::size_t i = 0, line = 1;
    while (i < d.size()) {
      if (d[i] == '\n') ++line;
      if (std::isspace(static_cast<unsigned char>(d[i]))) { ++i; continue; }
      std::size_t j = i;
      while (j < d.size() && !std::isspace(static_cast<unsigned char>(d[j]))) ++j;
      double x = 0;
      const auto r = std::from_chars(d.data() + i, d.data() + j, x);
      if (r.ec != std::errc() || r.ptr != d.data() + j) throw InputError(file, long(line), "'" + std::string(d.substr(i, j - i)) + "' is not a number");
      v.push_back(x);
      i = j;
    }
    return v;
  };
  if (kv.count("weights")) {
    const std::string file = kv["weights"];
    const std::vector<double> w = numbers_of(file);
    c.weight.assign(nv, 0);
    if (w.size() != mesh_id.size()) throw InputError(file, 0, std::to_string(w.size()) + " weights for " + std::to_string(mesh_id.size()) + " source vertices");
    for (std::uint32_t v = 0; v < nv; ++v) {
      const double x = w[source.input_vertex[v]];
      if (!(x >= 0 && x <= 1)) throw InputError(file, 0, "weight " + std::to_string(x) + " of vertex " + std::to_string(source.input_vertex[v]) + " is outside [0, 1]");
      c.weight[v] = x;
    }
    return c;
  }
  std::vector<std::uint32_t> seeds;
  double radius = 0;
  if (kv.count("feature")) {
    const std::string& name = kv["feature"];
    for (std::size_t i = 0; i < features.points.size(); ++i)
      if (i < features.point_names.size() && features.point_names[i] == name) seeds.push_back(features.points[i]);
    if (seeds.empty()) throw fail("no source feature point is named '" + name + "'");
    radius = number("radius", 0.1) * diag;
  } else {
    const std::string file = kv["vertices"];
    for (double id : numbers_of(file)) seeds.push_back(by_file_id(id, file));
    if (seeds.empty()) throw InputError(file, 0, "no vertex ids");
    radius = number("radius", 0.0) * diag;
  }
  if (radius < 0) throw fail("radius must not be negative");
  c.weight = region_weights(source, seeds, radius, band);
  return c;
}

std::vector<double> vertex_theta(const Metamesh& m, const Mesh& source, const Schedule& schedule, const SpatialControl* spatial, double t) {
  std::vector<double> theta(m.source_position.size(), schedule.theta(t));
  if (!spatial) return theta;
  if (m.source_point.size() != theta.size()) throw InvariantError("vertex_theta: the metamesh has no source points");
  const double lead = std::abs(spatial->lead);
  for (std::size_t v = 0; v < theta.size(); ++v) {
    const SurfacePoint& p = m.source_point[v];
    const auto c = source.topology.face_vertices(Face(p.face));
    const double w = p.bary.x * spatial->weight[c[0].idx] + p.bary.y * spatial->weight[c[1].idx] + p.bary.z * spatial->weight[c[2].idx];
    const double d = spatial->lead > 0 ? lead * (1 - w) : lead * w;
    theta[v] = schedule.theta(std::clamp((t - d) / (1 - lead), 0.0, 1.0));
  }
  return theta;
}

namespace {

// (1 − θ_v)·from_v + θ_v·to_v.
std::vector<Vec3> blend_positions(const std::vector<Vec3>& from, const std::vector<Vec3>& to, const std::vector<double>& theta) {
  std::vector<Vec3> p(from.size());
  for (std::size_t v = 0; v < p.size(); ++v) p[v] = (1 - theta[v]) * from[v] + theta[v] * to[v];
  return p;
}

}  // namespace

std::vector<Vec3> morph_positions(const Metamesh& m, const std::vector<double>& theta) {
  return blend_positions(m.source_position, m.target_position, theta);
}

std::vector<Color> side_colors(const Mesh& mesh, const std::vector<SurfacePoint>& points) {
  std::vector<Color> out;
  if (!mesh.has_colors()) return out;
  out.reserve(points.size());
  for (const SurfacePoint& p : points) {
    const auto c = mesh.topology.face_vertices(Face(p.face));
    const Color a = mesh.colors[c[0].idx], b = mesh.colors[c[1].idx], d = mesh.colors[c[2].idx];
    const float u = float(p.bary.x), v = float(p.bary.y), w = float(p.bary.z);
    auto mix = [&](float x, float y, float z) { return std::clamp(u * x + v * y + w * z, 0.0f, 1.0f); };  // rounding stays in [0, 1]
    out.push_back({mix(a.r, b.r, d.r), mix(a.g, b.g, d.g), mix(a.b, b.b, d.b), mix(a.a, b.a, d.a)});
  }
  return out;
}

std::pair<std::vector<Color>, std::vector<Color>> morph_colors(const Metamesh& m, const Mesh& source, const Mesh& target) {
  std::vector<Color> s = side_colors(source, m.source_point), t = side_colors(target, m.target_point);
  if (s.empty()) s = t;
  if (t.empty()) t = s;
  return {std::move(s), std::move(t)};
}

std::vector<Color> blend_colors(const std::vector<Color>& a, const std::vector<Color>& b, const std::vector<double>& theta) {
  std::vector<Color> out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const float t = float(theta[i]), u = 1 - t;
    auto mix = [&](float x, float y) { return std::clamp(u * x + t * y, 0.0f, 1.0f); };
    out[i] = {mix(a[i].r, b[i].r), mix(a[i].g, b[i].g), mix(a[i].b, b[i].b), mix(a[i].a, b[i].a)};
  }
  return out;
}

namespace {

Eigen::Matrix3d eigen_rotation(const std::array<double, 9>& r) { return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data()); }

}  // namespace

Similarity RigidMorph::at(double theta) const {
  const Eigen::Matrix3d r = eigen_rotation(alignment.rotation);
  const Eigen::Quaterniond q0(Eigen::Matrix3d(r.transpose())), q = q0.slerp(theta, Eigen::Quaterniond::Identity());
  const Eigen::Matrix3d rt = q.toRotationMatrix();
  const double s = alignment.scale;
  // A⁻¹(y) = Rᵀ (y − t) / s; the pivot goes from A⁻¹(pivot) to itself.
  const Eigen::Vector3d c{pivot.x, pivot.y, pivot.z}, t{alignment.translation.x, alignment.translation.y, alignment.translation.z};
  const Eigen::Vector3d from = r.transpose() * (c - t) / s;
  const double scale = (1 - theta) / s + theta;
  const Eigen::Vector3d translation = (1 - theta) * from + theta * c - scale * (rt * c);
  Similarity out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.rotation[3 * i + j] = rt(i, j);
  out.scale = scale;
  out.translation = {translation.x(), translation.y(), translation.z()};
  return out;
}

std::vector<Vec3> rigid_morph_positions(const Metamesh& m, const RigidMorph& r, const std::vector<double>& theta, double pose_theta) {
  const bool start = std::all_of(theta.begin(), theta.end(), [](double x) { return x == 0; }) && pose_theta == 0;
  const bool end = std::all_of(theta.begin(), theta.end(), [](double x) { return x == 1; }) && pose_theta == 1;
  if (start || end) return morph_positions(m, theta);  // the inputs, exactly
  std::vector<Vec3> aligned = m.source_position;
  for (Vec3& x : aligned) x = apply_similarity(r.alignment, x);
  std::vector<Vec3> p = blend_positions(aligned, m.target_position, theta);
  const Similarity pose = r.at(pose_theta);
  for (Vec3& x : p) x = apply_similarity(pose, x);
  return p;
}

MorphGlb morph_glb(const Metamesh& m, const Mesh& source, const Mesh& target, const Schedule& schedule, const SpatialControl* spatial,
                   double duration, std::string name, std::string target_name, const RigidMorph* rigid) {
  MorphGlb g;
  g.name = std::move(name);
  // Corner attributes (UVs, input normals) split the metamesh vertices at the seams of either input.
  const CornerAttributes as = corner_attributes(m, source, Side::source), at = corner_attributes(m, target, Side::target);
  const bool split = !as.uv.empty() || !at.uv.empty() || !as.normal.empty() || !at.normal.empty();
  SplitVertices sv;
  if (split) sv = split_at_seams(m, as, at);
  auto per_vertex = [&](auto values) {  // metamesh vertex values -> render vertex values
    if (!split || values.empty()) return values;
    decltype(values) out(sv.origin.size());
    for (std::size_t r = 0; r < out.size(); ++r) out[r] = values[sv.origin[r]];
    return out;
  };
  auto per_corner = [&](const auto& values) {  // metamesh corner values -> render vertex values
    std::remove_cvref_t<decltype(values)> out(sv.origin.size());
    for (std::size_t r = 0; r < out.size(); ++r) out[r] = values[sv.corner[r]];
    return out;
  };
  auto normals_at = [&](const std::vector<Vec3>& p) { return per_vertex(vertex_normals(p, m.faces)); };
  // Rigid: the base shape is the source aligned into the target's frame (the node's pose carries
  // it back at the start).
  std::vector<Vec3> base = m.source_position;
  if (rigid)
    for (Vec3& p : base) p = apply_similarity(rigid->alignment, p);
  g.positions = per_vertex(base);
  g.triangles = split ? sv.faces : m.faces;
  // Input normals where the input has them (turned with the shape); else recomputed from the shape.
  g.normals = as.normal.empty() ? normals_at(base) : per_corner(as.normal);
  if (rigid && !as.normal.empty()) {
    Similarity turn = rigid->alignment;
    turn.scale = 1, turn.translation = {};
    for (Vec3& n : g.normals) n = normalized(apply_similarity(turn, n));
  }
  // The node's pose at the keys (after they are made, below).
  auto pose_keys = [&] {
    if (!rigid) return;
    for (double time : g.times) {
      const double theta = schedule.theta(duration > 0 ? time / duration : 1.0);
      const Similarity p = rigid->at(theta);
      const Eigen::Quaterniond q(eigen_rotation(p.rotation));
      g.node_translation.push_back(p.translation);
      g.node_rotation.push_back({q.x(), q.y(), q.z(), q.w()});
      g.node_scale.push_back(p.scale);
    }
  };
  std::vector<Vec3> target_normals = at.normal.empty() ? normals_at(m.target_position) : per_corner(at.normal);
  if (!as.uv.empty()) g.uv0 = per_corner(as.uv);
  if (!at.uv.empty()) g.uv1 = per_corner(at.uv);
  auto [cs, ct] = morph_colors(m, source, target);
  g.colors = per_vertex(cs);
  if (!spatial) {
    g.targets.push_back({std::move(target_name), per_vertex(m.target_position), std::move(target_normals), per_vertex(ct)});
    const int samples = schedule.kind == Schedule::Kind::linear && !rigid ? 2 : 61;  // (the pose's pivot moves on a curve)
    for (int k = 0; k < samples; ++k) {
      const double t = double(k) / (samples - 1);
      g.times.push_back(t * duration);
      g.weights.push_back(schedule.theta(t));
    }
    pose_keys();
    return g;
  }
  constexpr int keys = 16;
  const bool input_normals = !as.normal.empty() && !at.normal.empty();
  for (int k = 1; k <= keys; ++k) {
    const double t = double(k) / keys;
    const std::vector<double> theta = vertex_theta(m, source, schedule, spatial, t);
    // (From the base: the source, or with `rigid` the source in the target's frame, which the
    // node's pose turns.)
    const std::vector<Vec3> p = blend_positions(base, m.target_position, theta);
    std::vector<Vec3> n;
    if (input_normals) {  // both inputs have normals: blend them per vertex by its θ
      n.resize(g.positions.size());
      for (std::size_t r = 0; r < n.size(); ++r) {
        const double th = theta[sv.origin[r]];
        const Vec3 x = (1 - th) * g.normals[r] + th * target_normals[r];
        const double l = norm(x);
        n[r] = l > 0 ? x / l : g.normals[r];
      }
    } else {
      n = normals_at(p);
    }
    g.targets.push_back({target_name + " t=" + std::to_string(k) + "/" + std::to_string(keys), per_vertex(p), std::move(n),
                         cs.empty() ? std::vector<Color>{} : per_vertex(blend_colors(cs, ct, theta))});
  }
  for (int k = 0; k <= keys; ++k) {
    g.times.push_back(duration * k / keys);
    for (int j = 1; j <= keys; ++j) g.weights.push_back(j == k ? 1.0 : 0.0);
  }
  pose_keys();
  return g;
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
