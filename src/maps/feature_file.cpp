#include "meshmorph/maps/feature_file.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"

namespace meshmorph {
namespace {

using nlohmann::json;

std::string label(const std::string& name, const char* kind, std::size_t i) {
  return name.empty() ? std::string(kind) + " " + std::to_string(i) : std::string(kind) + " '" + name + "'";
}

FeatureRef parse_ref(const json& j, const std::string& path, const std::string& what) {
  FeatureRef r;
  if (j.is_number_integer() && j.get<long long>() >= 0 && j.get<long long>() <= 0xffffffffll) {
    r.id = static_cast<std::uint32_t>(j.get<long long>());
  } else if (j.is_array() && j.size() == 3 && std::all_of(j.begin(), j.end(), [](const json& x) { return x.is_number(); })) {
    r.xyz = Vec3{j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
  } else {
    throw InputError(path, 0, what + ": expected a vertex id (a non-negative integer) or [x, y, z]");
  }
  return r;
}

// A side of a feature object: "source"/"target" (ids) or "source_xyz"/"target_xyz" (positions).
const json* side_value(const json& obj, Side s, bool& xyz) {
  const char* key = s == Side::source ? "source" : "target";
  const std::string key_xyz = std::string(key) + "_xyz";
  xyz = false;
  if (obj.contains(key)) return &obj[key];
  if (obj.contains(key_xyz)) {
    xyz = true;
    return &obj[key_xyz];
  }
  return nullptr;
}

}  // namespace

FeatureFile read_feature_file(const std::filesystem::path& path) {
  const MappedFile file(path);
  return parse_feature_file(file.data(), file.path());
}

FeatureFile parse_feature_file(std::string_view text, const std::string& name) {
  FeatureFile out;
  out.path = name;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    // The line of the byte the parser stopped at.
    const std::string_view d = text.substr(0, std::min<std::size_t>(e.byte, text.size()));
    const long line = 1 + static_cast<long>(std::count(d.begin(), d.end(), '\n'));
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    throw InputError(out.path, line, "invalid JSON: " + (pos == std::string::npos ? what : what.substr(pos)));
  }
  if (!j.is_object()) throw InputError(out.path, 0, "a features file is a JSON object with \"points\" and \"lines\"");
  for (const auto& [key, value] : j.items())
    if (key != "points" && key != "lines" && key != "pins")
      throw InputError(out.path, 0, "unknown key \"" + key + "\" (expected \"points\", \"lines\", \"pins\")");
  // A point pair or a pin: a name and one vertex reference per side.
  auto point_like = [&](const json& p, const char* kind, std::size_t i, const char* expected, std::string& name, FeatureRef (&side)[2]) {
    if (p.is_object() && p.contains("name") && p["name"].is_string()) name = p["name"].get<std::string>();
    const std::string what = label(name, kind, i);
    if (!p.is_object()) throw InputError(out.path, 0, what + ": expected an object " + expected);
    for (Side s : {Side::source, Side::target}) {
      bool xyz = false;
      const json* v = side_value(p, s, xyz);
      if (!v) throw InputError(out.path, 0, what + ": no \"" + (s == Side::source ? "source" : "target") + "\"");
      side[static_cast<int>(s)] = parse_ref(*v, out.path, what);
    }
  };
  // Each array element, with its index (a missing key is an empty array).
  auto each = [&](const char* key, auto&& read) {
    if (!j.contains(key)) return;
    if (!j[key].is_array()) throw InputError(out.path, 0, std::string("\"") + key + "\" must be an array");
    for (std::size_t i = 0; i < j[key].size(); ++i) read(j[key][i], i);
  };
  each("points", [&](const json& p, std::size_t i) {
    FeaturePairPoint fp;
    point_like(p, "feature point", i, "{\"source\": id, \"target\": id}", fp.name, fp.side);
    out.points.push_back(std::move(fp));
  });
  each("lines", [&](const json& l, std::size_t i) {
    FeaturePairLine fl;
    if (l.is_object() && l.contains("name") && l["name"].is_string()) fl.name = l["name"].get<std::string>();
    const std::string what = label(fl.name, "feature line", i);
    if (!l.is_object()) throw InputError(out.path, 0, what + ": expected an object {\"source\": [ids], \"target\": [ids]}");
    for (Side s : {Side::source, Side::target}) {
      bool xyz = false;
      const json* v = side_value(l, s, xyz);
      if (!v || !v->is_array() || v->size() < 2)
        throw InputError(out.path, 0, what + ": \"" + (s == Side::source ? "source" : "target") + "\" must be a path of at least two vertices");
      for (const json& x : *v) fl.side[static_cast<int>(s)].push_back(parse_ref(x, out.path, what));
    }
    out.lines.push_back(std::move(fl));
  });
  each("pins", [&](const json& p, std::size_t i) {
    FeaturePairPin fp;
    point_like(p, "pin", i, "{\"source\": id, \"target\": id or \"target_xyz\": [x, y, z]}", fp.name, fp.side);
    out.pins.push_back(std::move(fp));
  });
  return out;
}

namespace {

// File vertex ids to Mesh vertex ids, positions to the nearest vertex.
std::uint32_t resolve_ref(const FeatureFile& file, const Mesh& mesh, const std::vector<std::int64_t>& mesh_of, const FeatureRef& r,
                          const std::string& what) {
  if (r.xyz) return nearest_vertex(mesh, *r.xyz);
  if (*r.id >= mesh_of.size() || mesh_of[*r.id] < 0)
    throw InputError(file.path, 0,
                     what + ": vertex " + std::to_string(*r.id) +
                         (*r.id >= mesh_of.size() ? " out of range (the mesh has " + std::to_string(mesh_of.size()) + " vertices)" : " is used by no face"));
  return static_cast<std::uint32_t>(mesh_of[*r.id]);
}

}  // namespace

Features features_for_side(const FeatureFile& file, Side side, const Mesh& mesh) {
  // File vertex ids to Mesh vertex ids (-1: a vertex no face uses).
  const std::vector<std::int64_t> mesh_of = mesh_vertex_ids(mesh);
  const int k = static_cast<int>(side);
  auto resolve = [&](const FeatureRef& r, const std::string& what) { return resolve_ref(file, mesh, mesh_of, r, what); };
  Features f;
  for (std::size_t i = 0; i < file.points.size(); ++i) {
    const auto& p = file.points[i];
    f.points.push_back(resolve(p.side[k], label(p.name, "feature point", i)));
    f.point_names.push_back(p.name);
  }
  for (std::size_t i = 0; i < file.lines.size(); ++i) {
    const auto& l = file.lines[i];
    FeatureLine line{{}, l.name};
    for (const auto& r : l.side[k]) line.vertices.push_back(resolve(r, label(l.name, "feature line", i)));
    f.lines.push_back(std::move(line));
  }
  try {
    validate_features(mesh, f);
  } catch (const InputError& e) {
    throw InputError(file.path, 0, e.message());
  }
  return f;
}

namespace {

// The lines leaving vertex v, in the counter-clockwise order of their first edges around v.
std::vector<std::size_t> lines_around(const Mesh& mesh, const Features& f, std::uint32_t v) {
  std::vector<Vertex> ring;
  mesh.topology.ring(Vertex(v), ring);
  std::vector<std::pair<std::size_t, std::size_t>> at;  // (ring position, line)
  for (std::size_t li = 0; li < f.lines.size(); ++li) {
    const auto& l = f.lines[li].vertices;
    const bool closed = l.size() > 2 && l.front() == l.back();
    for (std::size_t e : {std::size_t{0}, l.size() - 1}) {
      if (l[e] != v || (closed && e != 0)) continue;
      const std::uint32_t next = e == 0 ? l[1] : l[l.size() - 2];
      for (std::size_t r = 0; r < ring.size(); ++r)
        if (ring[r].idx == next) at.push_back({r, li});
    }
  }
  std::sort(at.begin(), at.end());
  std::vector<std::size_t> out;
  for (const auto& [r, li] : at) out.push_back(li);
  return out;
}

bool same_cycle(std::vector<std::size_t> a, const std::vector<std::size_t>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a == b) return true;
    std::rotate(a.begin(), a.begin() + 1, a.end());
  }
  return a.empty();
}

}  // namespace

FeaturePairs feature_pairs(const FeatureFile& file, const Mesh& source, const Mesh& target) {
  FeaturePairs out{features_for_side(file, Side::source, source), features_for_side(file, Side::target, target), {}};
  // Pairs that contradict each other (exit 2 before any heavy work). A point on a boundary pairs
  // with a point on a boundary: a boundary maps onto a boundary.
  for (std::size_t i = 0; i < out.source.points.size(); ++i) {
    const bool sb = source.topology.is_boundary(Vertex(out.source.points[i])), tb = target.topology.is_boundary(Vertex(out.target.points[i]));
    if (sb != tb)
      throw InputError(file.path, 0, label(file.points[i].name, "feature point", i) + ": the " + (sb ? "source" : "target") +
                                         " vertex is on a boundary and the " + (sb ? "target" : "source") + " vertex is not (boundaries map onto boundaries)");
  }
  // Lines meeting at a vertex leave it in the same cyclic order on both sides (all junctions the
  // same way round, or all reversed: a target of the opposite orientation).
  if (out.source.lines.size() == out.target.lines.size() && out.source.lines.size() >= 3) {
    std::vector<std::uint32_t> junctions;
    for (const auto& l : out.source.lines)
      for (std::uint32_t v : {l.vertices.front(), l.vertices.back()})
        if (std::find(junctions.begin(), junctions.end(), v) == junctions.end()) junctions.push_back(v);
    int sense = 0;  // +1 same order, -1 reversed, 0 not yet known
    for (std::uint32_t v : junctions) {
      const std::vector<std::size_t> a = lines_around(source, out.source, v);
      if (a.size() < 3) continue;  // two lines have one cyclic order
      // The paired target vertex: where the same lines end on the target.
      const auto& first = out.source.lines[a[0]].vertices;
      const auto& tl = out.target.lines[a[0]].vertices;
      const std::uint32_t tv = first.front() == v ? tl.front() : tl.back();
      const std::vector<std::size_t> b = lines_around(target, out.target, tv);
      std::vector<std::size_t> reversed(b.rbegin(), b.rend());
      const int here = same_cycle(a, b) ? 1 : same_cycle(a, reversed) ? -1 : 0;
      std::string names;
      for (std::size_t li : a) names += (names.empty() ? "" : ", ") + label(file.lines[li].name, "feature line", li);
      if (here == 0 || (sense != 0 && here != sense))
        throw InputError(file.path, 0, names + " meet at source vertex " + std::to_string(source.input_vertex.empty() ? v : source.input_vertex[v]) +
                                           " in a cyclic order the target does not have");
      sense = here;
    }
  }
  // Pins: a source vertex whose image is free (not a feature point, not on a line or boundary).
  const std::vector<std::int64_t> source_of = mesh_vertex_ids(source), target_of = mesh_vertex_ids(target);
  std::vector<std::uint8_t> fixed(source.positions.size(), 0), pinned(source.positions.size(), 0);
  for (auto v : out.source.points) fixed[v] = 1;
  for (const auto& l : out.source.lines)
    for (auto v : l.vertices) fixed[v] = 2;
  for (Vertex v : source.topology.vertices())
    if (source.topology.is_boundary(v)) fixed[v.idx] = 3;
  for (std::size_t i = 0; i < file.pins.size(); ++i) {
    const auto& p = file.pins[i];
    const std::string what = label(p.name, "pin", i);
    VertexPin pin;
    pin.name = p.name;
    pin.source_vertex = resolve_ref(file, source, source_of, p.side[0], what);
    static const char* why[] = {"", "is a feature point (its image is its pair)", "is on a feature line (its image lies on the paired line)",
                                "is on a boundary (its image lies on the paired boundary)"};
    const std::uint32_t file_id = source.input_vertex.empty() ? pin.source_vertex : source.input_vertex[pin.source_vertex];
    if (fixed[pin.source_vertex]) throw InputError(file.path, 0, what + ": source vertex " + std::to_string(file_id) + " " + why[fixed[pin.source_vertex]]);
    if (pinned[pin.source_vertex]) throw InputError(file.path, 0, what + ": source vertex pinned twice");
    pinned[pin.source_vertex] = 1;
    if (p.side[1].xyz) pin.target_xyz = p.side[1].xyz;
    else pin.target_vertex = resolve_ref(file, target, target_of, p.side[1], what);
    out.pins.push_back(std::move(pin));
  }
  return out;
}

FeaturePairs turned_round(const FeaturePairs& f) {
  if (!f.pins.empty()) throw InvariantError("turned_round: pins belong to the source's base domain");
  FeaturePairs out;
  out.source = f.target;
  out.target = f.source;
  return out;
}

bool same_feature_vertices(const Features& a, const Features& b) {
  if (a.points != b.points || a.lines.size() != b.lines.size()) return false;
  for (std::size_t i = 0; i < a.lines.size(); ++i)
    if (a.lines[i].vertices != b.lines[i].vertices) return false;
  return true;
}

}  // namespace meshmorph
