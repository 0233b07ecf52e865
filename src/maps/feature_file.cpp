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
  if (j.contains("points")) {
    if (!j["points"].is_array()) throw InputError(out.path, 0, "\"points\" must be an array");
    for (std::size_t i = 0; i < j["points"].size(); ++i) {
      const json& p = j["points"][i];
      FeaturePairPoint fp;
      if (p.is_object() && p.contains("name") && p["name"].is_string()) fp.name = p["name"].get<std::string>();
      const std::string what = label(fp.name, "feature point", i);
      if (!p.is_object()) throw InputError(out.path, 0, what + ": expected an object {\"source\": id, \"target\": id}");
      for (Side s : {Side::source, Side::target}) {
        bool xyz = false;
        const json* v = side_value(p, s, xyz);
        if (!v) throw InputError(out.path, 0, what + ": no \"" + (s == Side::source ? "source" : "target") + "\"");
        fp.side[static_cast<int>(s)] = parse_ref(*v, out.path, what);
      }
      out.points.push_back(std::move(fp));
    }
  }
  if (j.contains("lines")) {
    if (!j["lines"].is_array()) throw InputError(out.path, 0, "\"lines\" must be an array");
    for (std::size_t i = 0; i < j["lines"].size(); ++i) {
      const json& l = j["lines"][i];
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
    }
  }
  if (j.contains("pins")) {
    if (!j["pins"].is_array()) throw InputError(out.path, 0, "\"pins\" must be an array");
    for (std::size_t i = 0; i < j["pins"].size(); ++i) {
      const json& p = j["pins"][i];
      FeaturePairPin fp;
      if (p.is_object() && p.contains("name") && p["name"].is_string()) fp.name = p["name"].get<std::string>();
      const std::string what = label(fp.name, "pin", i);
      if (!p.is_object()) throw InputError(out.path, 0, what + ": expected an object {\"source\": id, \"target\": id or \"target_xyz\": [x, y, z]}");
      for (Side s : {Side::source, Side::target}) {
        bool xyz = false;
        const json* v = side_value(p, s, xyz);
        if (!v) throw InputError(out.path, 0, what + ": no \"" + (s == Side::source ? "source" : "target") + "\"");
        fp.side[static_cast<int>(s)] = parse_ref(*v, out.path, what);
      }
      out.pins.push_back(std::move(fp));
    }
  }
  return out;
}

namespace {

// File vertex ids to Mesh vertex ids, positions to the nearest vertex.
std::uint32_t resolve_ref(const FeatureFile& file, const Mesh& mesh, const std::vector<std::int64_t>& mesh_of, const FeatureRef& r,
                          const std::string& what) {
  if (r.xyz) {
    std::uint32_t best = 0;
    double best_d = HUGE_VAL;
    for (std::uint32_t v = 0; v < mesh.positions.size(); ++v) {
      const double d = squared_norm(mesh.positions[v] - *r.xyz);
      if (d < best_d) best_d = d, best = v;
    }
    return best;
  }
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

FeaturePairs feature_pairs(const FeatureFile& file, const Mesh& source, const Mesh& target) {
  FeaturePairs out{features_for_side(file, Side::source, source), features_for_side(file, Side::target, target), {}};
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

}  // namespace meshmorph
