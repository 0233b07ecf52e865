// The editor's server: embedded page + JSON API (docs/editor.md). cpp-httplib runs each request on
// a pool thread; all state is behind one mutex; the morph runs on its own thread and reads only
// immutable snapshots (shared_ptr<const ...>) of the meshes, so uploads during a morph are safe.
#include "server.h"

#include <httplib.h>
#include <stdlib.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "assets.h"
#include "meshmorph/errors.h"
#include "meshmorph/geometry/predicates.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/gltf.h"
#include "meshmorph/io/json.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/mesh/edge_paths.h"
#include "meshmorph/metamesh/metamesh_io.h"
#include "meshmorph/morph/morph.h"
#include "meshmorph/morph/pipeline.h"

namespace meshmorph::serve {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// A request the client got wrong: answered with this status and {"error": message}.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& message) : std::runtime_error(message), status(s) {}
};

struct SideMesh {
  std::string name;  // as the user knows it: the file name given or uploaded
  fs::path path;     // where it was read from
  LoadedMesh loaded;
  std::vector<std::int64_t> mesh_id;  // file vertex id -> Mesh vertex (-1: unused)
};

// The target's own MAPS (for display: its coarsest level, and the source base edges drawn on it).
struct TargetBase {
  Parameterization param;
  std::unique_ptr<ParameterizationIndex> index;  // over `param` (built in place: never moved)
  json base;                                     // {"positions", "faces"}: the coarsest level
  Features features;                             // the target features it keeps
};

struct Result {
  std::uint64_t job = 0;
  std::string kind = "morph";     // "morph", or "map": the correspondence only (no metamesh, no downloads)
  std::uint64_t inputs = 0;       // Impl::inputs when the job started
  std::uint64_t base_inputs = 0;  // Impl::base_inputs when the job started
  std::size_t base_vertices = 0;  // of the source base domain
  std::size_t base_size = 0;      // the job's option
  std::shared_ptr<const Correspondence> correspondence;  // reused by the next job of the same inputs
  std::shared_ptr<const SideMesh> source, target;
  std::shared_ptr<const Metamesh> metamesh;
  Schedule schedule;
  std::optional<SpatialControl> spatial;
  fs::path glb, ply;
  json report;
  json base;  // the source base domain and its edges traced on the target (GET /api/result/base)
  std::shared_ptr<const TargetBase> target_base;
};

struct JobState {
  std::uint64_t id = 0;
  std::string state = "idle";  // idle, running, done, failed, cancelled
  std::string stage;
  double fraction = 0;
  std::string error;
  std::chrono::steady_clock::time_point started;
  double seconds = 0;
};

int side_index(const std::string& s) {
  if (s == "source") return 0;
  if (s == "target") return 1;
  throw HttpError(404, "unknown side \"" + s + "\" (expected source or target)");
}

const char* side_name(int s) { return s == 0 ? "source" : "target"; }

std::string message_for(const InputError& e, const std::string& shown_name) {
  std::string m = shown_name;
  if (e.line() > 0) m += ":" + std::to_string(e.line());
  return m + ": " + e.message();
}

json parse_body(const httplib::Request& req) {
  try {
    return json::parse(req.body);
  } catch (const json::parse_error& e) {
    throw HttpError(400, std::string("malformed JSON: ") + e.what());
  }
}

template <class T>
T field(const json& j, const char* key, T fallback) {
  if (!j.is_object() || !j.contains(key) || j[key].is_null()) return fallback;
  try {
    return j[key].get<T>();
  } catch (const json::exception&) {
    throw HttpError(400, std::string("\"") + key + "\" has the wrong type");
  }
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw IoError("cannot read " + p.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void append_le32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(char((v >> (8 * k)) & 0xff));
}

void append_f32(std::string& out, double d) {
  const float f = static_cast<float>(d);
  std::uint32_t v;
  std::memcpy(&v, &f, 4);
  append_le32(out, v);
}

// One ustar header (POSIX tar) for a regular file.
std::string tar_header(const std::string& name, std::size_t size) {
  std::string h(512, '\0');
  auto put = [&](std::size_t at, const std::string& s) { std::memcpy(&h[at], s.data(), s.size()); };
  put(0, name.substr(0, 99));
  put(100, "0000644");
  put(108, "0000000");
  put(116, "0000000");
  char buf[16];
  std::snprintf(buf, sizeof buf, "%011llo", static_cast<unsigned long long>(size));
  put(124, buf);
  std::snprintf(buf, sizeof buf, "%011llo", static_cast<unsigned long long>(std::time(nullptr)));
  put(136, buf);
  put(148, "        ");
  h[156] = '0';
  put(257, "ustar");
  put(263, "00");
  unsigned sum = 0;
  for (char c : h) sum += static_cast<unsigned char>(c);
  std::snprintf(buf, sizeof buf, "%06o", sum);
  put(148, buf);
  h[154] = '\0';
  h[155] = ' ';
  return h;
}

// Shortest path along mesh edges between two Mesh vertices.
std::vector<std::uint32_t> edge_path(const Mesh& mesh, std::uint32_t from, std::uint32_t to) {
  std::vector<std::uint32_t> path = shortest_edge_path(mesh, from, to);
  if (path.empty()) throw HttpError(400, "the two vertices are not connected by mesh edges");
  return path;
}

}  // namespace

struct Server::Impl {
  ServerOptions options;
  httplib::Server http;
  fs::path work_dir;  // uploads and results; removed on exit

  std::mutex mutex;  // guards everything below
  std::shared_ptr<const SideMesh> sides[2];
  json features = json{{"points", json::array()}, {"lines", json::array()}};
  std::uint64_t uploads = 0;
  std::uint64_t inputs = 1;       // changes with the meshes and the features
  std::uint64_t base_inputs = 1;  // changes with the meshes and the features' source side (the base domain); pins belong to one version
  // (from, to): a result of base inputs `from` may be re-solved for `to` (a feature point added).
  std::optional<std::pair<std::uint64_t, std::uint64_t>> reuse_across;
  std::vector<Pin> pins;
  json pins_json = json::array();
  JobState job;
  std::shared_ptr<const Result> result;
  std::thread worker;
  std::atomic<bool> cancel{false};

  explicit Impl(ServerOptions o) : options(std::move(o)) {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = (fs::path(tmp && *tmp ? tmp : "/tmp") / "meshmorph-serve-XXXXXX").string();
    if (!mkdtemp(templ.data())) throw IoError("cannot create a temporary directory under " + fs::path(templ).parent_path().string());
    work_dir = templ;
    try {
      if (!options.source.empty()) sides[0] = load_side(options.source, fs::path(options.source).filename().string());
      if (!options.target.empty()) sides[1] = load_side(options.target, fs::path(options.target).filename().string());
      if (!options.features.empty()) {
        const MappedFile f(options.features);
        const FeatureFile file = parse_feature_file(f.data(), options.features);  // throws InputError naming the line
        set_features(file, json::parse(f.data()));
      }
    } catch (...) {
      std::error_code ec;
      fs::remove_all(work_dir, ec);
      throw;
    }
    routes();
  }

  ~Impl() {
    cancel = true;
    if (worker.joinable()) worker.join();
    std::error_code ec;
    fs::remove_all(work_dir, ec);
  }

  void log(const std::string& s) const {
    if (!options.quiet) std::cerr << ("serve: " + s + '\n');  // one write: lines from several threads do not mix
  }

  std::shared_ptr<const SideMesh> load_side(const fs::path& path, const std::string& shown) const {
    auto side = std::make_shared<SideMesh>();
    side->name = shown;
    side->path = path;
    side->loaded = load_mesh(path);
    if (side->loaded.diagnosis.faces > options.max_faces)
      throw InputError(shown, 0, std::to_string(side->loaded.diagnosis.faces) + " faces, more than this server takes (" +
                                     std::to_string(options.max_faces) + ")");
    side->mesh_id = mesh_vertex_ids(side->loaded.mesh);
    return side;
  }

  // Checks a features file against the loaded meshes (the sides not loaded yet are checked when they are).
  void check_features(const FeatureFile& file) const {
    for (int s = 0; s < 2; ++s)
      if (sides[s]) features_for_side(file, s == 0 ? Side::source : Side::target, sides[s]->loaded.mesh);
  }

  void set_features(const FeatureFile& file, const json& text) {
    check_features(file);
    if (text != features) {
      // Only targets moved (a feature point dragged on the target), or feature points removed or
      // added at base vertices of the last map: the base domain, and so the pins, stay (but for a
      // pin whose vertex a feature point now holds), and the next job re-solves from the last one.
      if (source_side(text) == source_side(features)) {
        ++inputs;
      } else if (keeps_base_domain(file)) {
        drop_pins_held_by(file);
        ++inputs;
      } else {
        // Another source side (a point added at a vertex that is no base vertex, a line redrawn on
        // the source): the next job, given the last map, inserts added points into its base
        // domain, which keeps every base vertex's id, or makes the base domain anew with the
        // pinned vertices kept and renumbers the pins (finish_job). So the pins stay, but for
        // those whose vertex a feature now holds. Without a map of the current inputs they go.
        const bool current = last_map_current();
        const std::uint64_t from = result ? result->base_inputs : 0;
        if (current) drop_pins_held_by(file);
        inputs_changed(/*keep_pins=*/current);
        reuse_across = current ? std::optional<std::pair<std::uint64_t, std::uint64_t>>{{from, base_inputs}} : std::nullopt;
      }
    }
    features = text;
  }

  // Drops the pins whose source vertex (in the last map's base domain) is a feature point, a
  // feature line's vertex or pinned by the file in `file`: the feature holds it.
  void drop_pins_held_by(const FeatureFile& file) {
    const FeaturePairs f = feature_pairs(file, sides[0]->loaded.mesh, sides[1]->loaded.mesh);
    std::vector<char> held(sides[0]->loaded.mesh.positions.size(), 0);
    for (std::uint32_t v : f.source.points) held[v] = 1;
    for (const auto& line : f.source.lines)
      for (std::uint32_t v : line.vertices) held[v] = 1;
    for (const VertexPin& p : f.pins) held[p.source_vertex] = 1;
    const auto& base = result->correspondence->source_param.base;
    std::vector<Pin> kept;
    json kept_json = json::array();
    for (std::size_t i = 0; i < pins.size(); ++i) {
      if (pins[i].base_vertex < base.vertex.size() && held[base.vertex[pins[i].base_vertex]]) continue;
      kept.push_back(pins[i]);
      if (i < pins_json.size()) kept_json.push_back(pins_json[i]);
    }
    pins = std::move(kept);
    pins_json = std::move(kept_json);
  }

  // Whether the last map's base domain serves these features too (keeps_base_domain).
  bool keeps_base_domain(const FeatureFile& file) const {
    if (!last_map_current()) return false;
    return meshmorph::keeps_base_domain(*result->correspondence, feature_pairs(file, sides[0]->loaded.mesh, sides[1]->loaded.mesh));
  }
  bool last_map_current() const {
    return result && result->correspondence && result->base_inputs == base_inputs && sides[0] && sides[1] && result->source == sides[0] &&
           result->target == sides[1];
  }

  // What of a features file decides the source's base domain: the source side of every point,
  // line and pin.
  static json source_side(const json& f) {
    json out = json::object();
    for (const char* kind : {"points", "lines", "pins"}) {
      json list = json::array();
      if (f.contains(kind) && f[kind].is_array())
        for (const json& e : f[kind]) {
          json kept = json::object();
          if (e.is_object())
            for (const auto& [key, value] : e.items())
              if (key.rfind("source", 0) == 0) kept[key] = value;
          list.push_back(kept);
        }
      out[kind] = list;
    }
    return out;
  }

  // New meshes or source features: the base domain (and so every pin) may differ.
  void inputs_changed(bool keep_pins = false) {
    ++inputs;
    ++base_inputs;
    reuse_across.reset();
    if (keep_pins) return;
    pins.clear();
    pins_json = json::array();
  }

  FeaturePairs feature_pairs_now() const {
    const FeatureFile file = parse_feature_file(features.dump(), "features");
    return feature_pairs(file, sides[0]->loaded.mesh, sides[1]->loaded.mesh);
  }

  json side_json(int s) const {
    if (!sides[s]) return nullptr;
    const SideMesh& m = *sides[s];
    return {{"name", m.name},
            {"vertices", m.loaded.mesh.positions.size()},
            {"faces", m.loaded.mesh.topology.n_faces()},
            {"warnings", m.loaded.warnings},
            {"diagnosis", to_json(m.loaded.diagnosis)}};
  }

  json morphable_json() const {
    if (!sides[0] || !sides[1]) return {{"ok", false}, {"reason", "load a source and a target mesh"}};
    const std::string why = morph_incompatibility(sides[0]->loaded.diagnosis, sides[1]->loaded.diagnosis);
    return {{"ok", why.empty()}, {"reason", why}};
  }

  json job_json() const {
    json j = {{"id", job.id}, {"state", job.state}, {"stage", job.stage}, {"fraction", job.fraction}, {"error", job.error}};
    j["seconds"] = job.state == "running" ? std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count() : job.seconds;
    return j;
  }

  json result_json() const {
    if (!result) return nullptr;
    json j = {{"job", result->job}, {"kind", result->kind}, {"current", result->inputs == inputs}, {"report", result->report}};
    if (result->kind == "morph") {
      j["glb"] = "/api/result/morph.glb";
      j["metamesh"] = "/api/result/metamesh.ply";
      j["frames"] = "/api/result/frames.tar";
    }
    return j;
  }

  json state_json() const {
    return {{"source", side_json(0)}, {"target", side_json(1)}, {"morphable", morphable_json()}, {"features", features},
            {"pins", pins_json},      {"job", job_json()},      {"result", result_json()},
            {"limits", {{"max_upload_bytes", options.max_upload_bytes}, {"max_faces", options.max_faces}}}};
  }

  // ---- handlers --------------------------------------------------------------------------------

  void upload(const httplib::Request& req, httplib::Response& res, int s) {
    std::string name = req.has_param("name") ? req.get_param_value("name") : "";
    name = fs::path(name).filename().string();  // never a path: only its last component
    if (name.empty() || name == "." || name == "..") throw HttpError(400, "give the file name: PUT /api/mesh/" + std::string(side_name(s)) + "?name=FILE.obj");
    try {
      format_from_path(name);
    } catch (const InputError& e) {
      throw HttpError(400, message_for(e, name));
    }
    if (req.body.empty()) throw HttpError(400, name + ": empty file");
    fs::path path;
    {
      std::lock_guard lock(mutex);
      path = work_dir / ("upload-" + std::to_string(++uploads) + "-" + name);
    }
    write_atomically(path, [&](std::ostream& out) { out.write(req.body.data(), std::streamsize(req.body.size())); });
    std::shared_ptr<const SideMesh> side;
    try {
      side = load_side(path, name);
    } catch (const InputError& e) {
      throw HttpError(400, message_for(e, name));
    } catch (const TopologyError& e) {
      throw HttpError(400, name + ": " + e.what());
    }
    std::lock_guard lock(mutex);
    sides[s] = side;
    inputs_changed();
    // Features that no longer fit the new mesh are dropped (said in the answer).
    bool cleared = false;
    try {
      check_features(parse_feature_file(features.dump(), "features"));
    } catch (const InputError&) {
      features = json{{"points", json::array()}, {"lines", json::array()}};
      cleared = true;
    }
    log(std::string("loaded ") + side_name(s) + " " + name);
    json j = state_json();
    j["features_cleared"] = cleared;
    res.set_content(j.dump(), "application/json");
  }

  void geometry(httplib::Response& res, int s) {
    std::shared_ptr<const SideMesh> side;
    {
      std::lock_guard lock(mutex);
      side = sides[s];
    }
    if (!side) throw HttpError(404, std::string("no ") + side_name(s) + " mesh loaded");
    const Mesh& m = side->loaded.mesh;
    const std::size_t nv = m.positions.size(), nf = m.topology.n_faces();
    std::string out;
    out.reserve(12 + 12 * nv + 12 * nf + 4 * nv);
    out += "MMG1";
    append_le32(out, std::uint32_t(nv));
    append_le32(out, std::uint32_t(nf));
    for (const Vec3& p : m.positions) {
      append_f32(out, p.x);
      append_f32(out, p.y);
      append_f32(out, p.z);
    }
    for (Face f : m.topology.faces())
      for (Vertex v : m.topology.face_vertices(f)) append_le32(out, v.idx);
    for (std::uint32_t id : m.input_vertex) append_le32(out, id);
    res.set_content(out, "application/octet-stream");
  }

  void put_features(const httplib::Request& req, httplib::Response& res) {
    const json j = parse_body(req);
    std::lock_guard lock(mutex);
    try {
      set_features(parse_feature_file(req.body, "features"), j);
    } catch (const InputError& e) {
      throw HttpError(400, e.what());
    }
    res.set_content(json{{"features", features}}.dump(), "application/json");
  }

  // The feature points joined by lines (join_feature_points; docs/correspond.md): for shapes of
  // different body plans or forms, whose map then starts from one disk. The lines (and, of genus 2
  // and more, the handles' points; with boundary loops, the lines' ends on them) are added to the
  // features.
  void join_points(httplib::Response& res) {
    std::lock_guard lock(mutex);
    if (!sides[0] || !sides[1]) throw HttpError(400, "load a source and a target mesh first");
    FeaturePairs pairs;
    try {
      pairs = feature_pairs_now();
    } catch (const InputError& e) {
      throw HttpError(400, e.what());
    }
    const auto joined = join_feature_points(sides[0]->loaded.mesh, sides[1]->loaded.mesh, pairs);
    if (!joined)
      throw HttpError(400, "joining the points needs no feature lines and two feature points or more (one on a closed surface of genus 1 or more, "
                           "none of genus 0 with two boundary loops or more), joinable along the edges");
    json text = features;
    json lines = json::array();
    for (std::size_t i = 0; i < joined->source.lines.size(); ++i) {
      json source = json::array(), target = json::array();
      for (std::uint32_t v : joined->source.lines[i].vertices) source.push_back(sides[0]->loaded.mesh.input_vertex[v]);
      for (std::uint32_t v : joined->target.lines[i].vertices) target.push_back(sides[1]->loaded.mesh.input_vertex[v]);
      lines.push_back({{"name", joined->source.lines[i].name}, {"source", source}, {"target", target}});
    }
    text["lines"] = std::move(lines);
    // (Of genus 2 and more, each handle after the first has a point of its own, and with boundary
    // loops each line's end on a loop: feature points.)
    if (!text.contains("points")) text["points"] = json::array();
    for (std::size_t i = pairs.source.points.size(); i < joined->source.points.size(); ++i)
      text["points"].push_back({{"name", i < joined->source.point_names.size() ? joined->source.point_names[i] : "joined: point " + std::to_string(i)},
                                {"source", sides[0]->loaded.mesh.input_vertex[joined->source.points[i]]},
                                {"target", sides[1]->loaded.mesh.input_vertex[joined->target.points[i]]}});
    try {
      set_features(parse_feature_file(text.dump(), "features"), text);
    } catch (const InputError& e) {
      throw HttpError(400, e.what());
    }
    res.set_content(json{{"features", features}}.dump(), "application/json");
  }

  void path(const httplib::Request& req, httplib::Response& res) {
    const json j = parse_body(req);
    const int s = side_index(field<std::string>(j, "side", ""));
    const auto from = field<std::int64_t>(j, "from", -1), to = field<std::int64_t>(j, "to", -1);
    std::shared_ptr<const SideMesh> side;
    {
      std::lock_guard lock(mutex);
      side = sides[s];
    }
    if (!side) throw HttpError(400, std::string("no ") + side_name(s) + " mesh loaded");
    auto mesh_vertex = [&](std::int64_t id) {
      if (id < 0 || id >= std::int64_t(side->mesh_id.size()) || side->mesh_id[std::size_t(id)] < 0)
        throw HttpError(400, "vertex " + std::to_string(id) + " is not a vertex of " + side->name);
      return std::uint32_t(side->mesh_id[std::size_t(id)]);
    };
    const auto p = edge_path(side->loaded.mesh, mesh_vertex(from), mesh_vertex(to));
    json ids = json::array();
    for (std::uint32_t v : p) ids.push_back(side->loaded.mesh.input_vertex[v]);
    res.set_content(json{{"path", ids}}.dump(), "application/json");
  }

  void start_morph(const httplib::Request& req, httplib::Response& res) {
    const json j = req.body.empty() ? json::object() : parse_body(req);
    if (!j.is_object()) throw HttpError(400, "the morph request is a JSON object");
    Schedule schedule;
    try {
      schedule = parse_schedule(field<std::string>(j, "schedule", "linear"));
    } catch (const InputError& e) {
      throw HttpError(400, e.what());
    }
    const double duration = field<double>(j, "duration", 2.0);
    if (!(duration > 0 && duration <= 3600)) throw HttpError(400, "\"duration\" must be in (0, 3600] seconds");
    const auto base_size = field<std::int64_t>(j, "base_size", 0);
    if (base_size < 0) throw HttpError(400, "\"base_size\" must be 0 (default) or positive");
    const std::string kind = field<std::string>(j, "kind", "morph");
    if (kind != "morph" && kind != "map") throw HttpError(400, "\"kind\" must be \"morph\" or \"map\" (the correspondence only)");

    std::lock_guard lock(mutex);
    if (job.state == "running") throw HttpError(409, "a morph is running (cancel it first: POST /api/job/cancel)");
    if (!sides[0] || !sides[1]) throw HttpError(400, "load a source and a target mesh first");
    if (const std::string why = morph_incompatibility(sides[0]->loaded.diagnosis, sides[1]->loaded.diagnosis); !why.empty())
      throw HttpError(400, "these meshes cannot be morphed: " + why);
    FeaturePairs features;
    try {
      features = feature_pairs_now();
    } catch (const InputError& e) {
      throw HttpError(400, e.what());
    }
    std::optional<SpatialControl> spatial;
    if (j.contains("spatial") && !j["spatial"].is_null()) spatial = parse_spatial_request(j["spatial"], *sides[0]);

    if (worker.joinable()) worker.join();  // the previous job has finished
    cancel = false;
    job = JobState{};
    job.id = ++job_counter;
    job.state = "running";
    job.stage = "starting";
    job.started = std::chrono::steady_clock::now();
    // Same meshes, source features and base size as the last result: its MAPS is reused, and the
    // correspondence re-solves what changed (pins, feature targets) from it.
    std::shared_ptr<const Result> previous;
    const bool across = reuse_across && result && reuse_across->first == result->base_inputs && reuse_across->second == base_inputs;
    if (result && (result->base_inputs == base_inputs || across) && result->base_size == std::size_t(base_size)) previous = result;
    JobInput in{job.id, kind, inputs, base_inputs, sides[0], sides[1], features, pins, schedule, spatial, duration, std::size_t(base_size), previous};
    worker = std::thread([this, in = std::move(in)] { run_job(in); });
    log(kind + " " + std::to_string(job.id) + " started: " + sides[0]->name + " -> " + sides[1]->name);
    res.status = 202;
    res.set_content(json{{"job", job_json()}}.dump(), "application/json");
  }

  std::uint64_t job_counter = 0;

  static SpatialControl parse_spatial_request(const json& j, const SideMesh& source) {
    if (!j.is_object()) throw HttpError(400, "\"spatial\" is an object {\"vertices\": [ids], \"weights\": [w], \"lead\": l}");
    const auto ids = field<std::vector<std::int64_t>>(j, "vertices", {});
    const auto w = field<std::vector<double>>(j, "weights", {});
    if (ids.size() != w.size()) throw HttpError(400, "spatial: \"vertices\" and \"weights\" differ in length");
    SpatialControl sc;
    sc.lead = field<double>(j, "lead", 0.5);
    if (!(sc.lead > -1 && sc.lead < 1)) throw HttpError(400, "spatial: \"lead\" must be in (-1, 1)");
    sc.weight.assign(source.loaded.mesh.positions.size(), 0.0);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] < 0 || ids[i] >= std::int64_t(source.mesh_id.size()) || source.mesh_id[std::size_t(ids[i])] < 0)
        throw HttpError(400, "spatial: vertex " + std::to_string(ids[i]) + " is not a vertex of " + source.name);
      if (!(w[i] >= 0 && w[i] <= 1)) throw HttpError(400, "spatial: weight " + std::to_string(w[i]) + " is not in [0, 1]");
      sc.weight[std::size_t(source.mesh_id[std::size_t(ids[i])])] = w[i];
    }
    return sc;
  }

  struct JobInput {
    std::uint64_t id;
    std::string kind;
    std::uint64_t inputs, base_inputs;
    std::shared_ptr<const SideMesh> s, t;
    FeaturePairs features;
    std::vector<Pin> pins;
    Schedule schedule;
    std::optional<SpatialControl> spatial;
    double duration;
    std::size_t base_size;
    std::shared_ptr<const Result> previous;  // of the same inputs: its MAPS, alignment and target base domain are reused
  };

  void run_job(const JobInput& in) {
    const std::uint64_t id = in.id;
    const auto& s = in.s;
    const auto& t = in.t;
    const FeaturePairs& features = in.features;
    const Schedule& schedule = in.schedule;
    const auto& spatial = in.spatial;
    std::string state = "done", error;
    std::shared_ptr<Result> r;
    try {
      MorphRunOptions ro;
      ro.base_size = in.base_size;
      ro.pins = in.pins;
      ro.correspondence_only = in.kind == "map";
      ro.reuse = in.previous ? in.previous->correspondence.get() : nullptr;
      ro.keep_state = true;   // the next job of these inputs reuses this one
      ro.incremental = true;  // a pin moved within its star re-solves there only
      ro.cancel = &cancel;
      std::string last;
      ro.on_progress = [&](std::string_view stage, double f) {
        std::lock_guard lock(mutex);
        job.stage = std::string(stage);
        job.fraction = f;
        if (job.stage != last) log(in.kind + " " + std::to_string(id) + ": " + (last = job.stage));
      };
      MorphRun run = run_morph(s->loaded.mesh, t->loaded.mesh, features, ro);
      {
        char line[160];
        std::snprintf(line, sizeof line, ": correspondence in %.3f s (%s M0)", run.seconds_correspond, run.correspondence.stats.resolve.c_str());
        std::lock_guard lock(mutex);
        log(in.kind + " " + std::to_string(id) + line);
      }
      r = std::make_shared<Result>();
      r->job = id;
      r->kind = in.kind;
      r->inputs = in.inputs;
      r->base_inputs = in.base_inputs;
      r->base_vertices = run.correspondence.source_param.base.vertex.size();
      r->base_size = in.base_size;
      // (the last one's when it was made for the same target features)
      r->target_base = in.previous && in.previous->target_base && same_feature_vertices(in.previous->target_base->features, features.target) ? in.previous->target_base
                                                                                                                 : target_base(*t, features);
      r->base = base_json(run.correspondence, *s, *t, *r->target_base);
      r->report = {{"source", {{"name", s->name}, {"vertices", s->loaded.mesh.positions.size()}, {"faces", s->loaded.mesh.topology.n_faces()}}},
                   {"target", {{"name", t->name}, {"vertices", t->loaded.mesh.positions.size()}, {"faces", t->loaded.mesh.topology.n_faces()}}},
                   {"features", {{"points", features.source.points.size()}, {"lines", features.source.lines.size()}}},
                   {"pins", in.pins.size()},
                   {"schedule", schedule.describe()},
                   {"spatial", bool(spatial)}};
      add_run_to_report(run, r->report);
      r->correspondence = std::make_shared<const Correspondence>(std::move(run.correspondence));
      r->source = s;  // (the correspondence's kept state refers to these meshes)
      r->target = t;
      if (in.kind == "map") {
        r->report.erase("metamesh");
        r->report.erase("certificate");
        finish_job(id, in.kind, "done", "", r, &in.pins);
        return;
      }
      {
        std::lock_guard lock(mutex);
        job.stage = "write";
      }
      r->schedule = schedule;
      r->spatial = spatial;
      const fs::path dir = work_dir / ("job-" + std::to_string(id));
      fs::create_directories(dir);
      r->glb = dir / "morph.glb";
      r->ply = dir / "metamesh.ply";
      const std::string sn = fs::path(s->name).stem().string(), tn = fs::path(t->name).stem().string();
      write_morph_glb(morph_glb(run.metamesh, s->loaded.mesh, t->loaded.mesh, schedule, spatial ? &*spatial : nullptr, in.duration, sn + "-" + tn, tn),
                      r->glb);
      write_metamesh_ply(run.metamesh, s->loaded.mesh, t->loaded.mesh, r->ply);
      r->metamesh = std::make_shared<const Metamesh>(std::move(run.metamesh));
      if (!run.certificate.holds()) {
        state = "failed";
        error = "the metamesh certificate does not hold: " +
                (run.certificate.failures.empty() ? std::string("see the report") : run.certificate.failures.front());
      }
    } catch (const Cancelled&) {
      state = "cancelled";
      r.reset();
    } catch (const InputError& e) {
      state = "failed", error = e.what(), r.reset();
    } catch (const TopologyError& e) {
      state = "failed", error = e.what(), r.reset();
    } catch (const SolverError& e) {
      // The editor keeps to the source's base domain (its pins live there); `meshmorph morph` would
      // also try the pair the other way round (docs/morph.md, "Turning round").
      state = "failed", error = std::string("the morph failed: ") + e.what() +
                                "; shapes this different may map the other way round: swap source and target (meshmorph morph does by itself)",
      r.reset();
    } catch (const std::bad_alloc&) {
      state = "failed", error = "out of memory", r.reset();
    } catch (const std::exception& e) {
      state = "failed", error = std::string("internal error: ") + e.what(), r.reset();
    }
    finish_job(id, in.kind, state, error, r, &in.pins);
  }

  void finish_job(std::uint64_t id, const std::string& kind, const std::string& state, const std::string& error, std::shared_ptr<const Result> r,
                  const std::vector<Pin>* sent = nullptr) {
    std::lock_guard lock(mutex);
    // Pins renumbered by a base domain made anew (a feature point whose split was refused, a line
    // redrawn on the source): the editor's pins follow, unless they were changed while the job ran.
    if (r && r->correspondence && sent && r->correspondence->pins.size() == sent->size() && pins.size() == sent->size() &&
        pins_json.size() == pins.size()) {
      bool same = true;
      for (std::size_t i = 0; i < pins.size() && same; ++i)
        same = pins[i].base_vertex == (*sent)[i].base_vertex && pins[i].target.face == (*sent)[i].target.face && pins[i].target.bary == (*sent)[i].target.bary;
      if (same)
        for (std::size_t i = 0; i < pins.size(); ++i) {
          pins[i].base_vertex = r->correspondence->pins[i].base_vertex;
          pins_json[i]["base_vertex"] = pins[i].base_vertex;
        }
    }
    job.state = state;
    job.error = error;
    job.fraction = state == "done" ? 1.0 : job.fraction;
    job.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
    if (r) result = std::move(r);  // a certificate failure still gives its outputs for inspection
    log(kind + " " + std::to_string(id) + " " + state + (error.empty() ? "" : ": " + error));
  }

  // The target's own coarsest level, for display (meshmorph maps the target through the source's
  // base domain; this is the base domain MAPS gives the target on its own, features kept).
  std::shared_ptr<const TargetBase> target_base(const SideMesh& t, const FeaturePairs& features) {
    {
      std::lock_guard lock(mutex);
      job.stage = "target base domain";
    }
    MapsOptions mo;
    mo.on_level = [&](std::size_t, std::size_t) {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
    };
    auto tb = std::make_shared<TargetBase>();
    tb->param = build_maps(t.loaded.mesh, features.target, mo);
    tb->features = features.target;
    tb->index = std::make_unique<ParameterizationIndex>(t.loaded.mesh, tb->param);
    json tpos = json::array(), tfaces = json::array();
    for (std::uint32_t v : tb->param.base.vertex) {
      const Vec3 q = t.loaded.mesh.positions[v];
      tpos.insert(tpos.end(), {q.x, q.y, q.z});
    }
    for (const auto& f : tb->param.base.faces) tfaces.insert(tfaces.end(), {f[0], f[1], f[2]});
    tb->base = {{"positions", tpos}, {"faces", tfaces}};
    return tb;
  }

  // The source base domain (coarsest level: flat triangles on the base vertices) and the source base
  // edges as traced on the target (the paper's Fig. 9, right).
  static json base_json(const Correspondence& c, const SideMesh& s, const SideMesh& t, const TargetBase& tb) {
    json positions = json::array(), faces = json::array(), ids = json::array();
    for (std::uint32_t v : c.source_param.base.vertex) {
      const Vec3 p = s.loaded.mesh.positions[v];
      positions.insert(positions.end(), {p.x, p.y, p.z});
      ids.push_back(s.loaded.mesh.input_vertex[v]);
    }
    for (const auto& f : c.source_param.base.faces) faces.insert(faces.end(), {f[0], f[1], f[2]});
    json images = json::array(), image_points = json::array();  // M0(b) on the target, per base vertex
    for (std::uint32_t r : c.target.base_image) {
      const Vec3 p = c.target.position[r];
      images.insert(images.end(), {p.x, p.y, p.z});
    }
    for (std::uint32_t v : c.source_param.base.vertex) {
      const SurfacePoint& p = c.map[v];
      image_points.push_back({{"face", p.face}, {"bary", {p.bary.x, p.bary.y, p.bary.z}}});
    }
    // The traced paths on the target, and the same paths on the target's own base domain (Π_t of
    // each path vertex on its flat base triangle: the paper's Fig. 9, right).
    const std::vector<SurfacePoint> at = refined_vertex_points(c.target);
    const Mesh& tm = t.loaded.mesh;
    auto on_target_base = [&](std::uint32_t r) {
      const BasePoint bp = tb.index->to_base(at[r]);
      const auto& bf = tb.param.base.faces[bp.face];
      return bp.bary.x * tm.positions[tb.param.base.vertex[bf[0]]] + bp.bary.y * tm.positions[tb.param.base.vertex[bf[1]]] +
             bp.bary.z * tm.positions[tb.param.base.vertex[bf[2]]];
    };
    json paths = json::array(), on_base = json::array(), images_on_base = json::array();
    for (const auto& path : c.target.paths) {
      json line = json::array(), base_line = json::array();
      for (std::uint32_t r : path) {
        const Vec3 p = c.target.position[r];
        line.insert(line.end(), {p.x, p.y, p.z});
        const Vec3 q = on_target_base(r);
        base_line.insert(base_line.end(), {q.x, q.y, q.z});
      }
      paths.push_back(std::move(line));
      on_base.push_back(std::move(base_line));
    }
    for (std::uint32_t r : c.target.base_image) {
      const Vec3 q = on_target_base(r);
      images_on_base.insert(images_on_base.end(), {q.x, q.y, q.z});
    }
    // Where the map folds: the regions with a non-positive refined triangle, the paths around them
    // and those triangles (on the target).
    const std::vector<std::uint32_t> folded = flipped_regions(c);
    std::vector<char> fold(c.source_param.base.faces.size(), 0);
    for (std::uint32_t f : folded) fold[f] = 1;
    json flipped_paths = json::array(), flipped_triangles = json::array();
    if (!folded.empty()) {
      std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> edge_of;
      for (std::size_t e = 0; e < c.target.base_edges.size(); ++e) {
        const auto [a, b] = c.target.base_edges[e];
        edge_of[{std::min(a, b), std::max(a, b)}] = e;
      }
      std::vector<char> marked(c.target.base_edges.size(), 0);
      for (std::uint32_t f : folded)
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t a = c.source_param.base.faces[f][k], b = c.source_param.base.faces[f][(k + 1) % 3];
          const std::size_t e = edge_of.at({std::min(a, b), std::max(a, b)});
          if (!marked[e]) marked[e] = 1, flipped_paths.push_back(e);
        }
      for (std::size_t g = 0; g < c.target.faces.size(); ++g) {
        const auto& l = c.target.layout[g];
        if (!fold[c.target.region[g]] || orient2d(Vec2{l[0].y, l[0].z}, Vec2{l[1].y, l[1].z}, Vec2{l[2].y, l[2].z}) > 0) continue;
        for (std::uint32_t v : c.target.faces[g]) {
          const Vec3 p = c.target.position[v];
          flipped_triangles.insert(flipped_triangles.end(), {p.x, p.y, p.z});
        }
      }
    }
    return {{"source_base", {{"positions", positions}, {"faces", faces}, {"vertex_ids", ids}}},
            {"target_base", tb.base},
            {"target_images", images},
            {"target_image_points", image_points},
            {"target_paths", paths},
            {"target_paths_on_base", on_base},
            {"target_images_on_base", images_on_base},
            {"flipped", c.stats.flipped},
            {"flipped_regions", folded},
            {"flipped_paths", flipped_paths},
            {"flipped_triangles", flipped_triangles}};
  }

  void cancel_job(httplib::Response& res) {
    std::lock_guard lock(mutex);
    if (job.state == "running") {
      cancel = true;
      log("job " + std::to_string(job.id) + ": cancel requested");
    }
    res.set_content(json{{"job", job_json()}}.dump(), "application/json");
  }

  std::shared_ptr<const Result> current_result(bool morph = true) {
    std::lock_guard lock(mutex);
    if (!result) throw HttpError(404, "nothing has been computed yet (POST /api/morph)");
    if (morph && result->kind != "morph") throw HttpError(404, "the last job computed the map only: compute the morph (POST /api/morph)");
    return result;
  }

  // PUT /api/pins {"pins": [{"base_vertex": b, "face": f, "bary": [u, v, w]}]}: source base vertex b
  // goes to the point of target face f with barycentric weights (u, v, w). The base vertex ids are
  // those of the last computed result, which must be of the current meshes and features.
  void put_pins(const httplib::Request& req, httplib::Response& res) {
    const json j = parse_body(req);
    if (!j.is_object() || !j.contains("pins") || !j["pins"].is_array()) throw HttpError(400, "expected {\"pins\": [{\"base_vertex\": b, \"face\": f, \"bary\": [u, v, w]}]}");
    std::lock_guard lock(mutex);
    if (!j["pins"].empty() && (!result || (result->base_inputs != base_inputs && !reuse_across)))
      throw HttpError(409, "pins refer to the base domain of a computed map of the current meshes and source features: compute first");
    std::vector<Pin> out;
    std::vector<char> seen(result ? result->base_vertices : 0, 0);
    for (std::size_t i = 0; i < j["pins"].size(); ++i) {
      const json& p = j["pins"][i];
      const std::string what = "pin " + std::to_string(i);
      const auto b = field<std::int64_t>(p, "base_vertex", -1), f = field<std::int64_t>(p, "face", -1);
      const auto w = field<std::vector<double>>(p, "bary", {});
      if (b < 0 || b >= std::int64_t(result->base_vertices))
        throw HttpError(400, what + ": base vertex " + std::to_string(b) + " out of range (the base domain has " + std::to_string(result->base_vertices) + ")");
      if (seen[std::size_t(b)]++) throw HttpError(400, what + ": base vertex " + std::to_string(b) + " is pinned twice");
      if (f < 0 || f >= std::int64_t(sides[1]->loaded.mesh.topology.n_faces()))
        throw HttpError(400, what + ": face " + std::to_string(f) + " is not a face of " + sides[1]->name);
      if (w.size() != 3 || !(w[0] >= 0 && w[1] >= 0 && w[2] >= 0) || !(w[0] + w[1] + w[2] > 0) || !std::isfinite(w[0] + w[1] + w[2]))
        throw HttpError(400, what + ": \"bary\" must be three non-negative weights");
      const double sum = w[0] + w[1] + w[2];
      Pin pin;
      pin.base_vertex = std::uint32_t(b);
      pin.target = SurfacePoint{std::uint32_t(f), {w[0] / sum, w[1] / sum, w[2] / sum}};
      out.push_back(pin);
    }
    pins = std::move(out);
    pins_json = j["pins"];
    res.set_content(json{{"pins", pins_json}}.dump(), "application/json");
  }

  void serve_file(httplib::Response& res, const fs::path& path, const std::string& type, const std::string& download_name) {
    res.set_content(read_file(path), type);
    res.set_header("Content-Disposition", "attachment; filename=\"" + download_name + "\"");
  }

  void frames(const httplib::Request& req, httplib::Response& res) {
    const auto r = current_result();
    long n = 30;
    std::string format = "obj";
    try {
      if (req.has_param("n")) n = std::stol(req.get_param_value("n"));
    } catch (const std::exception&) {
      throw HttpError(400, "n must be a whole number");
    }
    if (req.has_param("format")) format = req.get_param_value("format");
    if (n < 2 || n > 1000) throw HttpError(400, "n must be in [2, 1000]");
    if (format != "obj" && format != "ply") throw HttpError(400, "format must be obj or ply");
    struct Stream {
      long next = 0;
      std::vector<Color> cs, ct;
    };
    auto st = std::make_shared<Stream>();
    std::tie(st->cs, st->ct) = morph_colors(*r->metamesh, r->source->loaded.mesh, r->target->loaded.mesh);
    const fs::path tmp = work_dir / ("frames-" + std::to_string(reinterpret_cast<std::uintptr_t>(st.get())));
    res.set_header("Content-Disposition", "attachment; filename=\"frames.tar\"");
    res.set_chunked_content_provider("application/x-tar", [this, r, st, n, format, tmp](std::size_t, httplib::DataSink& sink) {
      if (st->next == n) {
        const std::string end(1024, '\0');
        sink.write(end.data(), end.size());
        sink.done();
        return true;
      }
      const long k = st->next++;
      PolygonSoup soup;
      soup.format = format;
      const std::vector<double> theta =
          vertex_theta(*r->metamesh, r->source->loaded.mesh, r->schedule, r->spatial ? &*r->spatial : nullptr, double(k) / double(n - 1));
      soup.positions = morph_positions(*r->metamesh, theta);
      if (!st->cs.empty()) soup.colors = blend_colors(st->cs, st->ct, theta);
      soup.triangles = r->metamesh->faces;
      soup.face_line.assign(soup.triangles.size(), 0);
      char name[40];
      std::snprintf(name, sizeof name, "frame_%04ld.%s", k, format.c_str());
      const fs::path file = tmp.string() + "." + format;
      std::string data;
      try {
        write_soup(soup, file);
        data = read_file(file);
      } catch (const std::exception& e) {
        log(std::string("frames: ") + e.what());
        return false;
      }
      std::error_code ec;
      fs::remove(file, ec);
      const std::string header = tar_header(name, data.size());
      sink.write(header.data(), header.size());
      sink.write(data.data(), data.size());
      const std::string pad((512 - data.size() % 512) % 512, '\0');
      if (!pad.empty()) sink.write(pad.data(), pad.size());
      return true;
    });
  }

  // ---- routing ---------------------------------------------------------------------------------

  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

  // Every API handler answers errors as {"error": message} with the right status; the server keeps running.
  httplib::Server::Handler guarded(Handler h) {
    return [this, h = std::move(h)](const httplib::Request& req, httplib::Response& res) {
      auto fail = [&](int status, const std::string& message) {
        res.status = status;
        res.set_content(json{{"error", message}}.dump(), "application/json");
        if (status >= 500) log(req.method + " " + req.path + ": " + message);
      };
      try {
        h(req, res);
      } catch (const HttpError& e) {
        fail(e.status, e.what());
      } catch (const InputError& e) {
        fail(400, e.what());
      } catch (const TopologyError& e) {
        fail(400, e.what());
      } catch (const std::bad_alloc&) {
        fail(500, "out of memory");
      } catch (const std::exception& e) {
        fail(500, std::string("internal error: ") + e.what());
      }
    };
  }

  void routes() {
    http.set_payload_max_length(options.max_upload_bytes);
    // An idle keep-alive connection holds a worker thread until it times out: a browser keeps up to
    // six, and with cpp-httplib's default of 8 workers and 5 s a request on a new connection (a
    // Cancel) could wait seconds behind idle ones. More workers, shorter idle time.
    http.new_task_queue = [] { return new httplib::ThreadPool(32); };
    http.set_keep_alive_timeout(1);
    http.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
    for (const Asset& a : web_assets()) {
      const std::string type = std::string(a.content_type) + "; charset=utf-8";
      http.Get(std::string(a.url), [a, type](const httplib::Request&, httplib::Response& res) {
        res.set_content(a.data.data(), a.data.size(), type.c_str());
        res.set_header("Cache-Control", "no-cache");
      });
    }
    http.Get("/api/state", guarded([this](const httplib::Request&, httplib::Response& res) {
               std::lock_guard lock(mutex);
               res.set_content(state_json().dump(), "application/json");
             }));
    http.Put(R"(/api/mesh/(\w+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
               upload(req, res, side_index(req.matches[1]));
             }));
    http.Get(R"(/api/mesh/(\w+)/geometry)", guarded([this](const httplib::Request& req, httplib::Response& res) {
               geometry(res, side_index(req.matches[1]));
             }));
    http.Get("/api/features", guarded([this](const httplib::Request&, httplib::Response& res) {
               std::lock_guard lock(mutex);
               res.set_content(json{{"features", features}}.dump(), "application/json");
             }));
    http.Put("/api/features", guarded([this](const httplib::Request& req, httplib::Response& res) { put_features(req, res); }));
    http.Get("/api/pins", guarded([this](const httplib::Request&, httplib::Response& res) {
               std::lock_guard lock(mutex);
               res.set_content(json{{"pins", pins_json}}.dump(), "application/json");
             }));
    http.Put("/api/pins", guarded([this](const httplib::Request& req, httplib::Response& res) { put_pins(req, res); }));
    http.Post("/api/path", guarded([this](const httplib::Request& req, httplib::Response& res) { path(req, res); }));
    http.Post("/api/features/join", guarded([this](const httplib::Request&, httplib::Response& res) { join_points(res); }));
    http.Post("/api/morph", guarded([this](const httplib::Request& req, httplib::Response& res) { start_morph(req, res); }));
    http.Get("/api/job", guarded([this](const httplib::Request&, httplib::Response& res) {
               std::lock_guard lock(mutex);
               res.set_content(json{{"job", job_json()}, {"result", result_json()}}.dump(), "application/json");
             }));
    http.Post("/api/job/cancel", guarded([this](const httplib::Request&, httplib::Response& res) { cancel_job(res); }));
    http.Get("/api/result/morph.glb", guarded([this](const httplib::Request&, httplib::Response& res) {
               const auto r = current_result();
               serve_file(res, r->glb, "model/gltf-binary", fs::path(r->source->name).stem().string() + "-" + fs::path(r->target->name).stem().string() + ".glb");
             }));
    http.Get("/api/result/metamesh.ply", guarded([this](const httplib::Request&, httplib::Response& res) {
               const auto r = current_result();
               serve_file(res, r->ply, "application/octet-stream", "metamesh.ply");
             }));
    http.Get("/api/result/report.json", guarded([this](const httplib::Request&, httplib::Response& res) {
               res.set_content(current_result(false)->report.dump(2), "application/json");
             }));
    http.Get("/api/result/base", guarded([this](const httplib::Request&, httplib::Response& res) {
               res.set_content(current_result(false)->base.dump(), "application/json");
             }));
    http.Get("/api/result/frames.tar", guarded([this](const httplib::Request& req, httplib::Response& res) { frames(req, res); }));
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;  // a handler's own error message
      std::string message = res.status == 404 ? "no such resource: " + req.method + " " + req.path
                            : res.status == 413 ? "the request is too large"
                                                : "request failed (" + std::to_string(res.status) + ")";
      res.set_content(json{{"error", message}}.dump(), "application/json");
    });
    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      if (req.path.rfind("/api/", 0) == 0 && req.path != "/api/job" && req.path != "/api/state")
        log(req.method + " " + req.path + " " + std::to_string(res.status));
    });
  }
};

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

Server::~Server() { stop(); }

int Server::bind() {
  Impl& s = *impl_;
  int port = s.options.port;
  if (port == 0) port = s.http.bind_to_any_port(s.options.host);
  else if (!s.http.bind_to_port(s.options.host, port)) port = -1;
  if (port <= 0) throw IoError("cannot listen on " + s.options.host + ":" + std::to_string(s.options.port) + " (in use? try --port 0 for a free one)");
  return port;
}

void Server::listen() { impl_->http.listen_after_bind(); }

void Server::stop() {
  impl_->cancel = true;
  impl_->http.stop();
}

}  // namespace meshmorph::serve
