// The editor's API against the real server (in process, on a free port): assets, meshes, features,
// paths, the morph job (progress, 409 while running, cancel), results (.glb, metamesh PLY that
// certifies, frames tar, base domains), every bad-request class, and concurrent requests.
#include <gtest/gtest.h>
#include <httplib.h>

#include <signal.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh_io.h"
#include "remeshed.h"
#include "run_cli.h"
#include "server.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Whether a base domain's "positions" (x y z per vertex, as GET /api/result/base gives them) hold p exactly.
bool has_vertex_at(const json& base, Vec3 p) {
  const json& x = base["positions"];
  for (std::size_t i = 0; 3 * i + 2 < x.size(); ++i)
    if (x[3 * i] == p.x && x[3 * i + 1] == p.y && x[3 * i + 2] == p.z) return true;
  return false;
}

std::string example_features() { return (fs::path(MESHMORPH_SOURCE_DIR) / "examples/sphere-cow.features.json").string(); }

// A server on a free port, listening on its own thread.
class Running {
 public:
  explicit Running(serve::ServerOptions o) {
    o.port = 0;
    o.quiet = true;
    server_ = std::make_unique<serve::Server>(o);
    port_ = server_->bind();
    thread_ = std::thread([this] { server_->listen(); });
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(120, 0);
  }
  ~Running() {
    server_->stop();
    thread_.join();
  }
  httplib::Client& client() { return *client_; }
  int port() const { return port_; }

  json get(const std::string& path, int expect = 200) {
    auto r = client_->Get(path.c_str());
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << path << ": " << r->body;
    return json::parse(r->body);
  }
  json send(const std::string& method, const std::string& path, const std::string& body, int expect) {
    httplib::Result r = method == "PUT" ? client_->Put(path.c_str(), body, "application/json") : client_->Post(path.c_str(), body, "application/json");
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << method << " " << path << ": " << r->body;
    return json::parse(r->body);
  }
  json wait_for_job(double seconds = 120) {
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      json j = get("/api/job");
      if (j["job"]["state"] != "running") return j;
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds) {
        ADD_FAILURE() << "the job did not finish in " << seconds << " s";
        return j;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

 private:
  std::unique_ptr<serve::Server> server_;
  int port_ = 0;
  std::thread thread_;
  std::unique_ptr<httplib::Client> client_;
};

serve::ServerOptions sphere_cow() {
  serve::ServerOptions o;
  o.source = test::data_mesh("sphere.off").string();
  o.target = test::data_mesh("cow.off").string();
  o.features = example_features();
  return o;
}

TEST(Serve, PageAndThreeJsAreEmbedded) {
  Running s({});
  auto page = s.client().Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(page->body.find("importmap"), std::string::npos);
  EXPECT_EQ(page->body, slurp(fs::path(MESHMORPH_SOURCE_DIR) / "web/index.html"));
  auto three = s.client().Get("/three/build/three.module.js");
  ASSERT_TRUE(three);
  EXPECT_EQ(three->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  EXPECT_GT(three->body.size(), 100000u);
  for (const char* p : {"/app.js", "/style.css", "/three/build/three.core.js", "/three/examples/jsm/controls/OrbitControls.js",
                        "/three/examples/jsm/loaders/GLTFLoader.js", "/three/LICENSE"}) {
    auto r = s.client().Get(p);
    ASSERT_TRUE(r) << p;
    EXPECT_EQ(r->status, 200) << p;
  }
  // Nothing else is served: no file system behind the page.
  for (const char* p : {"/../../etc/passwd", "/etc/passwd", "/three/package.json", "/web/index.html", "/api/nothing"}) {
    auto r = s.client().Get(p);
    ASSERT_TRUE(r) << p;
    EXPECT_EQ(r->status, 404) << p;
    EXPECT_TRUE(json::parse(r->body).contains("error")) << p;
  }
}

TEST(Serve, StateGeometryAndDiagnosisOfCommandLineMeshes) {
  Running s(sphere_cow());
  const json st = s.get("/api/state");
  EXPECT_EQ(st["source"]["name"], "sphere.off");
  EXPECT_EQ(st["target"]["name"], "cow.off");
  EXPECT_EQ(st["morphable"]["ok"], true);
  EXPECT_EQ(st["features"]["points"].size(), 2u);
  EXPECT_EQ(st["job"]["state"], "idle");
  EXPECT_TRUE(st["result"].is_null());
  const LoadedMesh cow = load_mesh(test::data_mesh("cow.off"));
  EXPECT_EQ(st["target"]["faces"], cow.mesh.topology.n_faces());
  EXPECT_EQ(st["target"]["diagnosis"]["genus"], 0);

  auto g = s.client().Get("/api/mesh/target/geometry");
  ASSERT_TRUE(g);
  const std::size_t nv = cow.mesh.positions.size(), nf = cow.mesh.topology.n_faces();
  ASSERT_EQ(g->body.size(), 12 + 12 * nv + 12 * nf + 4 * nv);
  EXPECT_EQ(g->body.substr(0, 4), "MMG1");
  std::uint32_t header[2];
  std::memcpy(header, g->body.data() + 4, 8);
  EXPECT_EQ(header[0], nv);
  EXPECT_EQ(header[1], nf);
  // Every triangle index is a vertex; positions are the mesh's (as float).
  const auto* tri = reinterpret_cast<const std::uint32_t*>(g->body.data() + 12 + 12 * nv);
  for (std::size_t i = 0; i < 3 * nf; ++i) ASSERT_LT(tri[i], nv);
  const auto* pos = reinterpret_cast<const float*>(g->body.data() + 12);
  EXPECT_FLOAT_EQ(pos[3 * 7 + 1], float(cow.mesh.positions[7].y));
}

TEST(Serve, UploadsAndEveryBadUpload) {
  serve::ServerOptions o;
  o.max_upload_bytes = 200'000;
  o.max_faces = 1000;
  Running s(o);
  const std::string sphere = slurp(test::data_mesh("sphere.off")), cow = slurp(test::data_mesh("cow.off"));
  auto put = [&](const std::string& path, const std::string& body) { return s.client().Put(path.c_str(), body, "application/octet-stream"); };

  auto r = put("/api/mesh/source?name=..%2F..%2Fsphere.off", sphere);  // a path is cut to its file name
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(json::parse(r->body)["source"]["name"], "sphere.off");

  struct Bad {
    std::string path, body;
    int status;
    std::string says;
  };
  const std::vector<Bad> bad = {
      {"/api/mesh/source", sphere, 400, "file name"},
      {"/api/mesh/source?name=sphere.xyz", sphere, 400, "sphere.xyz"},
      {"/api/mesh/source?name=empty.off", "", 400, "empty"},
      {"/api/mesh/source?name=broken.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n", 400, "broken.off"},
      {"/api/mesh/middle?name=sphere.off", sphere, 404, "unknown side"},
      {"/api/mesh/target?name=big.off", std::string(300'000, ' '), 413, "too large"},
      {"/api/mesh/target?name=cow.off", cow, 400, "faces"},
  };
  for (const Bad& b : bad) {
    auto x = put(b.path, b.body);
    ASSERT_TRUE(x) << b.path;
    EXPECT_EQ(x->status, b.status) << b.path << ": " << x->body;
    const std::string msg = json::parse(x->body)["error"];
    EXPECT_NE(msg.find(b.says), std::string::npos) << b.path << ": " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  }
  // The refusals changed nothing.
  const json st = s.get("/api/state");
  EXPECT_EQ(st["source"]["name"], "sphere.off");
  EXPECT_TRUE(st["target"].is_null());
  EXPECT_EQ(st["morphable"]["ok"], false);
}

TEST(Serve, FeaturesAreValidatedAndARefusalChangesNothing) {
  Running s(sphere_cow());
  const json before = s.get("/api/features");
  json three = before["features"];
  three["points"].push_back({{"name", "eye"}, {"source", 70}, {"target", 1662}});
  EXPECT_EQ(s.send("PUT", "/api/features", three.dump(), 200)["features"]["points"].size(), 3u);

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"{\"points\": [", "malformed JSON"},
      {R"({"points": [{"source": 99999, "target": 1}]})", "out of range"},
      {R"({"points": [{"source": 1, "target": 1}], "curves": []})", "unknown key"},
      {R"({"points": [{"name": "a", "source": 1, "target": 1}, {"name": "b", "source": 1, "target": 2}]})", "b"},
      {R"({"lines": [{"name": "cut", "source": [0, 100], "target": [0, 1]}]})", "cut"},
      {R"([1, 2])", "JSON object"},
  };
  for (const auto& [body, says] : bad) {
    const json e = s.send("PUT", "/api/features", body, 400);
    EXPECT_NE(e["error"].get<std::string>().find(says), std::string::npos) << body << ": " << e["error"];
  }
  EXPECT_EQ(s.get("/api/features")["features"], three);
}

// "Join points": the server joins the feature points by lines (a path through them all, on both
// sides, as file ids), adds them to the features and answers with them; with lines already, or one
// point, it refuses (400) and nothing changes. Cow -> dino with its six points: five lines, and the
// map computed from them starts from one disk.
TEST(Serve, FeaturePointsAreJoinedByLines) {
  serve::ServerOptions o;
  o.source = test::data_mesh("cow.off").string();
  o.target = test::data_mesh("dino.off").string();
  o.features = std::string(MESHMORPH_SOURCE_DIR) + "/examples/cow-dino.features.json";
  Running s(o);
  const json joined = s.send("POST", "/api/features/join", "", 200)["features"];
  ASSERT_EQ(joined["lines"].size(), 5u);
  EXPECT_EQ(joined["points"].size(), 6u);
  EXPECT_EQ(s.get("/api/features")["features"], joined);
  const LoadedMesh cow = load_mesh(test::data_mesh("cow.off"));
  const auto ids = mesh_vertex_ids(cow.mesh);
  for (const json& l : joined["lines"]) {
    const json& p = l["source"];
    ASSERT_GE(p.size(), 2u);
    for (std::size_t i = 0; i + 1 < p.size(); ++i) {
      const Vertex a(std::uint32_t(ids[p[i].get<std::size_t>()])), b(std::uint32_t(ids[p[i + 1].get<std::size_t>()]));
      bool edge = false;
      cow.mesh.topology.for_each_outgoing(a, [&](Halfedge h) { edge = edge || cow.mesh.topology.to_vertex(h) == b; });
      EXPECT_TRUE(edge) << p[i] << " - " << p[i + 1];
    }
  }
  EXPECT_NE(s.send("POST", "/api/features/join", "", 400)["error"].get<std::string>().find("no feature lines"), std::string::npos);
  EXPECT_EQ(s.get("/api/features")["features"], joined);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  const json job = s.wait_for_job();
  EXPECT_EQ(job["job"]["state"], "done") << job;
  EXPECT_EQ(s.get("/api/result/report.json")["correspondence"]["initial"], "disk");
}

// Every joined line's ends are feature points, on both sides.
void expect_line_ends_among_points(const json& joined) {
  for (const char* side : {"source", "target"}) {
    std::set<std::int64_t> points;
    for (const json& p : joined["points"]) points.insert(p[side].get<std::int64_t>());
    for (const json& l : joined["lines"]) {
      EXPECT_TRUE(points.count(l[side].front().get<std::int64_t>())) << l["name"];
      EXPECT_TRUE(points.count(l[side].back().get<std::int64_t>())) << l["name"];
    }
  }
}

// A morph job on the server's features: done, its map from one disk, certified.
void expect_morph_from_one_disk(Running& s) {
  s.send("POST", "/api/morph", R"({"kind": "morph"})", 202);
  const json job = s.wait_for_job();
  EXPECT_EQ(job["job"]["state"], "done") << job;
  const json report = s.get("/api/result/report.json");
  EXPECT_EQ(report["correspondence"]["initial"], "disk");
  EXPECT_TRUE(report["certificate"]["holds"].get<bool>()) << report["certificate"];
}

// Of genus 3 with one point each (elephant -> helmet): eight lines, two loops per handle, and the
// handles' two points added to the features, every line's ends among them; the map then starts
// from one disk and is certified.
TEST(Serve, OnePointOnShapesOfGenus3IsJoinedHandleByHandle) {
  serve::ServerOptions o;
  o.source = test::data_mesh("elephant.off").string();
  o.target = test::data_mesh("helmet.off").string();
  o.features = std::string(MESHMORPH_SOURCE_DIR) + "/examples/elephant-helmet.features.json";
  Running s(o);
  const json joined = s.send("POST", "/api/features/join", "", 200)["features"];
  ASSERT_EQ(joined["lines"].size(), 8u);
  ASSERT_EQ(joined["points"].size(), 3u);
  EXPECT_EQ(joined["points"][1]["name"], "joined: handle 2");
  expect_line_ends_among_points(joined);
  expect_morph_from_one_disk(s);
}

// Of genus 0 with seven boundary loops each (holes -> pig), no features: Join points joins the
// loops by six lines, each end on a loop a feature point named for its loops; the map starts from
// one disk and is certified.
TEST(Serve, BoundaryLoopsAreJoinedWithoutFeatures) {
  serve::ServerOptions o;
  o.source = test::data_mesh("holes.off").string();
  o.target = test::data_mesh("pig.off").string();
  Running s(o);
  const json joined = s.send("POST", "/api/features/join", "", 200)["features"];
  ASSERT_EQ(joined["lines"].size(), 6u);
  ASSERT_EQ(joined["points"].size(), 12u);
  for (const json& p : joined["points"]) EXPECT_EQ(p["name"].get<std::string>().rfind("joined: loop ", 0), 0u) << p;
  expect_line_ends_among_points(joined);
  expect_morph_from_one_disk(s);
}

TEST(Serve, PathsFollowMeshEdges) {
  Running s(sphere_cow());
  const LoadedMesh cow = load_mesh(test::data_mesh("cow.off"));
  const json p = s.send("POST", "/api/path", R"({"side": "target", "from": 1156, "to": 2334})", 200)["path"];
  ASSERT_GE(p.size(), 3u);
  EXPECT_EQ(p.front(), 1156);
  EXPECT_EQ(p.back(), 2334);
  const auto ids = mesh_vertex_ids(cow.mesh);
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const Vertex a(std::uint32_t(ids[p[i].get<std::size_t>()])), b(std::uint32_t(ids[p[i + 1].get<std::size_t>()]));
    bool edge = false;
    cow.mesh.topology.for_each_outgoing(a, [&](Halfedge h) { edge = edge || cow.mesh.topology.to_vertex(h) == b; });
    EXPECT_TRUE(edge) << p[i] << " - " << p[i + 1];
  }
  // The path feeds a feature line the server accepts.
  json f = s.get("/api/features")["features"];
  f["lines"] = json::array({{{"name", "back"}, {"source", {0, 1}}, {"target", p}}});
  f["lines"][0]["source"] = s.send("POST", "/api/path", R"({"side": "source", "from": 0, "to": 20})", 200)["path"];
  s.send("PUT", "/api/features", f.dump(), 200);

  EXPECT_NE(s.send("POST", "/api/path", R"({"side": "target", "from": 1, "to": 999999})", 400)["error"].get<std::string>().find("999999"),
            std::string::npos);
  s.send("POST", "/api/path", R"({"side": "left", "from": 1, "to": 2})", 404);
  s.send("POST", "/api/path", R"({"side": "target", "from": "a", "to": 2})", 400);
  s.send("POST", "/api/path", "not json", 400);
}

TEST(Serve, MorphJobResultsCertifyAndDownload) {
  Running s(sphere_cow());
  EXPECT_EQ(s.get("/api/result/morph.glb", 404).count("error"), 1u);
  const json started = s.send("POST", "/api/morph", R"({"schedule": "cosine", "duration": 3})", 202);
  EXPECT_EQ(started["job"]["state"], "running");
  const json done = s.wait_for_job();
  ASSERT_EQ(done["job"]["state"], "done") << done.dump();
  EXPECT_EQ(done["job"]["fraction"], 1.0);
  const json& report = done["result"]["report"];
  EXPECT_EQ(report["certificate"]["holds"], true);
  EXPECT_EQ(report["schedule"], "cosine");
  EXPECT_GT(report["metamesh"]["faces"].get<std::size_t>(), 5804u);

  auto glb = s.client().Get("/api/result/morph.glb");
  ASSERT_TRUE(glb);
  EXPECT_EQ(glb->get_header_value("Content-Type"), "model/gltf-binary");
  EXPECT_EQ(glb->body.substr(0, 4), "glTF");
  auto ply = s.client().Get("/api/result/metamesh.ply");
  ASSERT_TRUE(ply);
  const fs::path dir = test::temp_dir();
  write_atomically(dir / "serve-metamesh.ply", [&](std::ostream& out) { out << ply->body; });
  const LoadedMesh sphere = load_mesh(test::data_mesh("sphere.off")), cow = load_mesh(test::data_mesh("cow.off"));
  const Metamesh m = read_metamesh_ply(dir / "serve-metamesh.ply", sphere.mesh, cow.mesh);
  EXPECT_EQ(m.faces.size(), report["metamesh"]["faces"].get<std::size_t>());
  EXPECT_TRUE(certify(sphere.mesh, cow.mesh, m).holds());

  // Frames: a tar of n OBJ files.
  auto tar = s.client().Get("/api/result/frames.tar?n=3&format=obj");
  ASSERT_TRUE(tar);
  ASSERT_EQ(tar->status, 200);
  std::vector<std::string> names;
  for (std::size_t at = 0; at + 512 <= tar->body.size();) {
    const std::string name = tar->body.substr(at, 100).c_str();
    if (name.empty()) break;
    names.push_back(name);
    const std::size_t size = std::stoull(tar->body.substr(at + 124, 11), nullptr, 8);
    const std::string obj = tar->body.substr(at + 512, size);
    std::size_t vertices = 0;
    for (std::size_t i = 0; (i = obj.find("\nv ", i)) != std::string::npos; ++i) ++vertices;
    EXPECT_EQ(vertices, m.source_position.size()) << name;
    at += 512 + (size + 511) / 512 * 512;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"frame_0000.obj", "frame_0001.obj", "frame_0002.obj"}));
  s.get("/api/result/frames.tar?n=1", 400);
  s.get("/api/result/frames.tar?n=3&format=stl", 400);

  const json base = s.get("/api/result/base");
  EXPECT_EQ(base["flipped"], 0);
  EXPECT_EQ(base["source_base"]["faces"].size() % 3, 0u);
  EXPECT_EQ(base["target_paths"].size(), base["source_base"]["faces"].size() / 2);  // E = 3F/2 on a closed surface
  // The same paths on the target's own base domain (Fig. 9, right), point for point; no fold.
  ASSERT_EQ(base["target_paths_on_base"].size(), base["target_paths"].size());
  ASSERT_EQ(base["target_images_on_base"].size(), base["target_images"].size());
  for (std::size_t e = 0; e < base["target_paths"].size(); ++e) ASSERT_EQ(base["target_paths_on_base"][e].size(), base["target_paths"][e].size());
  {
    // Each point lies on a triangle of the target's base domain (in its plane, inside it).
    const json& tbp = base["target_base"]["positions"];
    const json& tbf = base["target_base"]["faces"];
    auto corner = [&](std::size_t f, int k) {
      const std::size_t v = tbf[3 * f + std::size_t(k)];
      return Vec3{tbp[3 * v], tbp[3 * v + 1], tbp[3 * v + 2]};
    };
    std::size_t off = 0, checked = 0;
    for (std::size_t e = 0; e < base["target_paths_on_base"].size(); e += 7) {
      const json& line = base["target_paths_on_base"][e];
      for (std::size_t i = 0; i < line.size(); i += 3) {
        const Vec3 p{line[i], line[i + 1], line[i + 2]};
        bool on = false;
        for (std::size_t f = 0; f < tbf.size() / 3 && !on; ++f) {
          const Vec3 a = corner(f, 0), b = corner(f, 1), c = corner(f, 2);
          const Vec3 n = cross(b - a, c - a);
          if (std::abs(dot(p - a, n)) > 1e-9 * norm(n) * norm(b - a)) continue;
          on = dot(cross(b - a, p - a), n) >= -1e-12 * dot(n, n) && dot(cross(c - b, p - b), n) >= -1e-12 * dot(n, n) &&
               dot(cross(a - c, p - c), n) >= -1e-12 * dot(n, n);
        }
        off += !on;
        ++checked;
      }
    }
    EXPECT_GT(checked, 100u);
    EXPECT_EQ(off, 0u) << "points of the source base edges drawn off the target's base domain";
  }
  EXPECT_TRUE(base["flipped_regions"].empty());
  EXPECT_TRUE(base["flipped_paths"].empty());
  EXPECT_TRUE(base["flipped_triangles"].empty());
  // The target's own coarsest level: a genus-0 base domain (F = 2V - 4) that keeps the feature points.
  const json& tb = base["target_base"];
  const std::size_t tv = tb["positions"].size() / 3, tf = tb["faces"].size() / 3;
  EXPECT_GE(tv, 4u);
  EXPECT_LT(tv, 5804u / 2);
  EXPECT_EQ(tf, 2 * tv - 4);
  const LoadedMesh cow_mesh = load_mesh(test::data_mesh("cow.off"));
  for (const int fid : {1156, 2334}) {
    const Vec3 p = cow_mesh.mesh.positions[std::size_t(mesh_vertex_ids(cow_mesh.mesh)[std::size_t(fid)])];
    EXPECT_TRUE(has_vertex_at(tb, p)) << "target feature " << fid << " is a target base vertex";
  }
  EXPECT_EQ(s.get("/api/result/report.json")["certificate"]["holds"], true);
}

TEST(Serve, PinsMoveABaseVertexAndAreValidated) {
  Running s(sphere_cow());
  // Pins need a computed map of the current inputs.
  s.send("PUT", "/api/pins", R"({"pins": [{"base_vertex": 0, "face": 0, "bary": [1, 0, 0]}]})", 409);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  json j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["kind"], "map");
  EXPECT_EQ(j["result"]["report"]["correspondence"]["reused_maps_and_alignment"], false);
  EXPECT_FALSE(j["result"].contains("glb"));
  s.get("/api/result/morph.glb", 404);  // the map only: no morph to download
  const json base = s.get("/api/result/base");
  const std::size_t nb = base["source_base"]["vertex_ids"].size();
  ASSERT_GT(nb, 4u);
  // A base vertex that is not a feature point (117 and 138 are), pinned half way from its image to
  // the centre of the target face it lies in (a small move: the map stays close to the last one).
  std::size_t b = 0;
  while (base["source_base"]["vertex_ids"][b] == 117 || base["source_base"]["vertex_ids"][b] == 138) ++b;
  const json& image = base["target_image_points"][b];
  const std::uint32_t face = image["face"];
  Vec3 w{image["bary"][0], image["bary"][1], image["bary"][2]};
  w = 0.5 * w + Vec3{1.0 / 6, 1.0 / 6, 1.0 / 6};
  const json pin = {{"pins", {{{"base_vertex", b}, {"face", face}, {"bary", {w.x, w.y, w.z}}}}}};
  s.send("PUT", "/api/pins", pin.dump(), 200);
  EXPECT_EQ(s.get("/api/state")["pins"].size(), 1u);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["pins"], 1);
  EXPECT_EQ(j["result"]["report"]["correspondence"]["reused_maps_and_alignment"], true) << "a re-solve reuses MAPS and the alignment";
  EXPECT_EQ(j["result"]["report"]["correspondence"]["resolve"], "local") << "a small move re-solves the pinned vertex's star only";
  const LoadedMesh cow = load_mesh(test::data_mesh("cow.off"));
  const Vec3 want = surface_position(cow.mesh, SurfacePoint{face, w});
  const json img = s.get("/api/result/base")["target_images"];
  const Vec3 got{img[3 * b], img[3 * b + 1], img[3 * b + 2]};
  EXPECT_LT(norm(got - want), 1e-9 * cow.diagnosis.bounding_box.diagonal()) << "M0(b) is the pinned point";
  // The morph with the pin still certifies.
  s.send("POST", "/api/morph", "{}", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["certificate"]["holds"], true);
  EXPECT_EQ(j["result"]["report"]["correspondence"]["resolve"], "unchanged") << "the morph uses the map just shown";

  for (const std::string bad : {R"({"pins": [{"base_vertex": 100000, "face": 1, "bary": [1, 0, 0]}]})",
                                R"({"pins": [{"base_vertex": 1, "face": 99999, "bary": [1, 0, 0]}]})",
                                R"({"pins": [{"base_vertex": 1, "face": 1, "bary": [1, -1, 0]}]})",
                                R"({"pins": [{"base_vertex": 1, "face": 1, "bary": [1, 0]}]})",
                                R"({"pins": [{"base_vertex": 1, "face": 1, "bary": [1, 0, 0]}, {"base_vertex": 1, "face": 2, "bary": [1, 0, 0]}]})",
                                R"({"pin": []})"})
    s.send("PUT", "/api/pins", bad, 400);
  EXPECT_EQ(s.get("/api/pins")["pins"], pin["pins"]) << "a refusal changes nothing";
  // A feature point's target dragged one edge over: the base domain stays, so do the pins, and
  // the map re-solves the feature's star from the last one.
  json f = s.get("/api/features")["features"];
  ASSERT_EQ(f["points"][0]["source"], 117);
  const std::uint32_t nose = f["points"][0]["target"];
  const std::uint32_t next = cow.mesh.topology.to_vertex(cow.mesh.topology.halfedge(Vertex(nose))).idx;
  f["points"][0]["target"] = next;
  s.send("PUT", "/api/features", f.dump(), 200);
  EXPECT_EQ(s.get("/api/pins")["pins"], pin["pins"]) << "pins belong to the base domain, which a target move keeps";
  EXPECT_EQ(s.get("/api/job")["result"]["current"], false);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["correspondence"]["resolve"], "local") << "a feature target moved a little re-solves its star only";
  {
    const json moved = s.get("/api/result/base");
    std::size_t fb = 0;
    while (moved["source_base"]["vertex_ids"][fb] != 117) ++fb;
    const json& im = moved["target_images"];
    EXPECT_LT(norm(Vec3{im[3 * fb], im[3 * fb + 1], im[3 * fb + 2]} - cow.mesh.positions[next]), 1e-9 * cow.diagnosis.bounding_box.diagonal())
        << "the feature lands on its new target";
    // The target's own base domain (display) is made again for the moved target: it keeps it.
    const json& tb = moved["target_base"];
    EXPECT_TRUE(has_vertex_at(tb, cow.mesh.positions[next])) << "the moved target is a vertex of the target's base domain";
  }
  // A feature point removed: the last map's base domain still has its vertex, so it is kept, and
  // so are the pins (sphere mode here: solved in full on that base domain, the pin exact).
  const json base_before = s.get("/api/result/base")["source_base"]["vertex_ids"];
  f["points"].erase(1);
  s.send("PUT", "/api/features", f.dump(), 200);
  EXPECT_EQ(s.get("/api/pins")["pins"], pin["pins"]) << "a removed feature point keeps the base domain";
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["correspondence"]["reused_maps_and_alignment"], true);
  EXPECT_EQ(j["result"]["report"]["features"]["points"], 1);
  {
    const json after = s.get("/api/result/base");
    EXPECT_EQ(after["source_base"]["vertex_ids"], base_before);
    const json& im = after["target_images"];
    EXPECT_LT(norm(Vec3{im[3 * b], im[3 * b + 1], im[3 * b + 2]} - want), 1e-9 * cow.diagnosis.bounding_box.diagonal()) << "the pin holds";
  }
  // A feature point added at a vertex that is no base vertex: the next map inserts it into the
  // last one's base domain, which keeps every base vertex's id (or, where the split is refused,
  // makes it anew with the pinned vertex kept and the pin renumbered), so the pin stays and holds.
  std::uint32_t fresh = 0;
  while (std::find(base_before.begin(), base_before.end(), json(fresh)) != base_before.end()) ++fresh;
  f["points"].push_back({{"source", fresh}, {"target", 500}, {"name", "new"}});
  s.send("PUT", "/api/features", f.dump(), 200);
  EXPECT_EQ(s.get("/api/pins")["pins"], pin["pins"]) << "pins stay across an added feature point";
  EXPECT_EQ(s.get("/api/job")["result"]["current"], false);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["pins"], 1);
  {
    const json after = s.get("/api/result/base");
    const json pins_now = s.get("/api/pins")["pins"];
    ASSERT_EQ(pins_now.size(), 1u);
    const std::size_t pb = pins_now[0]["base_vertex"];
    EXPECT_EQ(after["source_base"]["vertex_ids"][pb], base_before[b]) << "the pin holds the same source vertex";
    const json& im = after["target_images"];
    EXPECT_LT(norm(Vec3{im[3 * pb], im[3 * pb + 1], im[3 * pb + 2]} - want), 1e-9 * cow.diagnosis.bounding_box.diagonal()) << "on its target";
    const json& fi = after["source_base"]["vertex_ids"];
    std::size_t nb_fresh = 0;
    while (nb_fresh < fi.size() && fi[nb_fresh] != fresh) ++nb_fresh;
    ASSERT_LT(nb_fresh, fi.size()) << "the new feature point is a base vertex";
    EXPECT_LT(norm(Vec3{im[3 * nb_fresh], im[3 * nb_fresh + 1], im[3 * nb_fresh + 2]} - cow.mesh.positions[500]), 1e-9 * cow.diagnosis.bounding_box.diagonal());
  }
  // The morph from it certifies.
  s.send("POST", "/api/morph", "{}", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["certificate"]["holds"], true);
}

// The editor adding a feature point at a vertex that is no base vertex (cow against its remesh:
// closest-point images): the pins go, and the next map inserts the point into the last one's base
// domain — local, one base vertex more, the others kept.
TEST(Serve, AnAddedFeaturePointIsInsertedIntoTheLastMap) {
  const Mesh cow = load_mesh(test::data_mesh("cow.off")).mesh;
  const Mesh remesh = load_mesh(test::remeshed("cow.off")).mesh;
  auto nearest = [&](Vec3 x) { return nearest_vertex(remesh, x); };
  const fs::path features = test::temp_dir() / "cow-insert.features.json";
  {
    std::ofstream out(features);
    out << json{{"points", {{{"source", 700}, {"target", nearest(cow.positions[700])}, {"name", "a"}}}}}.dump();
  }
  serve::ServerOptions o;
  o.source = test::data_mesh("cow.off").string();
  o.target = test::remeshed("cow.off").string();
  o.features = features.string();
  Running s(o);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  json j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  const json base = s.get("/api/result/base");
  const json ids = base["source_base"]["vertex_ids"];
  // The same MAPS here (it is deterministic), to pick a vertex whose split is valid, well inside its
  // base face (so that its target lies in that face's region), with a target off the traced paths.
  Features f;
  f.points = {700};
  const Parameterization p = build_maps(cow, f);
  ASSERT_EQ(p.base.vertex.size(), ids.size());
  std::set<std::array<double, 3>> on_paths;
  for (const json& path : base.at("target_paths"))
    for (std::size_t k = 0; k + 2 < path.size(); k += 3) on_paths.insert({path[k].get<double>(), path[k + 1].get<double>(), path[k + 2].get<double>()});
  std::uint32_t v = 0;
  for (;; ++v) {
    const Vec3 w = p.point[v].bary;
    if (p.base_vertex_of[v] >= 0 || cow.topology.is_boundary(Vertex(v)) || std::min({w.x, w.y, w.z}) < 0.2) continue;
    const Vec3 q = remesh.positions[nearest(cow.positions[v])];
    if (on_paths.count({q.x, q.y, q.z})) continue;
    Parameterization copy = p;
    if (insert_base_vertex(cow, copy, v)) break;
  }
  json file = s.get("/api/features")["features"];
  file["points"].push_back({{"source", v}, {"target", nearest(cow.positions[v])}, {"name", "added"}});
  s.send("PUT", "/api/features", file.dump(), 200);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["correspondence"]["resolve"], "local") << "inserted into the last map";
  const json grown = s.get("/api/result/base")["source_base"]["vertex_ids"];
  ASSERT_EQ(grown.size(), ids.size() + 1);
  for (std::size_t b = 0; b < ids.size(); ++b) EXPECT_EQ(grown[b], ids[b]);
  EXPECT_EQ(grown.back(), v);
  // The morph from it certifies.
  s.send("POST", "/api/morph", "{}", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["certificate"]["holds"], true);
}

// The editor redrawing a feature line on the target side (cow against its remesh, one line drawn
// with the path tool on both sides): the base domain stays, and so do the pins; the next map
// re-solves the stars of the line's base vertices from the last one, and its morph certifies.
// Redrawn on the source side, the base domain is made anew and the pin, renumbered, still holds;
// a feature point put at the pinned vertex replaces the pin.
TEST(Serve, ALineRedrawnOnTheTargetIsReSolvedLocally) {
  const Mesh cow = load_mesh(test::data_mesh("cow.off")).mesh;
  const Mesh remesh = load_mesh(test::remeshed("cow.off")).mesh;
  serve::ServerOptions o;
  o.source = test::data_mesh("cow.off").string();
  o.target = test::remeshed("cow.off").string();
  Running s(o);
  const std::uint32_t a = nearest_vertex(remesh, cow.positions[700]), b = nearest_vertex(remesh, cow.positions[1300]);
  json f = s.get("/api/features")["features"];
  f["lines"] = json::array({{{"name", "back"},
                             {"source", s.send("POST", "/api/path", R"({"side": "source", "from": 700, "to": 1300})", 200)["path"]},
                             {"target", s.send("POST", "/api/path", json{{"side", "target"}, {"from", a}, {"to", b}}.dump(), 200)["path"]}}});
  s.send("PUT", "/api/features", f.dump(), 200);
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  json j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  const json base = s.get("/api/result/base");
  const json ids = base["source_base"]["vertex_ids"];
  // A pin at the image of a base vertex off the line.
  std::size_t pinned = 0;
  const json& line = f["lines"][0]["source"];
  while (std::find(line.begin(), line.end(), ids[pinned]) != line.end()) ++pinned;
  const json& image = base["target_image_points"][pinned];
  const json pin = {{"pins", {{{"base_vertex", pinned}, {"face", image["face"]}, {"bary", image["bary"]}}}}};
  s.send("PUT", "/api/pins", pin.dump(), 200);
  // The line's target end one vertex back along it.
  ASSERT_GE(f["lines"][0]["target"].size(), 3u);
  f["lines"][0]["target"].erase(f["lines"][0]["target"].size() - 1);
  s.send("PUT", "/api/features", f.dump(), 200);
  EXPECT_EQ(s.get("/api/pins")["pins"], pin["pins"]) << "pins belong to the base domain, which a target-side line change keeps";
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["correspondence"]["resolve"], "local") << "the line's stars re-solved";
  EXPECT_EQ(s.get("/api/result/base")["source_base"]["vertex_ids"], ids) << "the base domain stays";
  s.send("POST", "/api/morph", "{}", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["certificate"]["holds"], true);
  // Redrawn on the source side (its end moved to a neighbour of 1300 off the line): a new base
  // domain, made with the pinned vertex kept as a base vertex; the pin stays, renumbered into it,
  // and holds.
  std::uint32_t end = 0;
  cow.topology.for_each_outgoing(Vertex(1300), [&](Halfedge h) {
    const std::uint32_t w = cow.topology.to_vertex(h).idx;
    if (end == 0 && std::find(line.begin(), line.end(), json(w)) == line.end()) end = w;
  });
  ASSERT_NE(end, 0u);
  f["lines"][0]["source"] = s.send("POST", "/api/path", json{{"side", "source"}, {"from", 700}, {"to", end}}.dump(), 200)["path"];
  s.send("PUT", "/api/features", f.dump(), 200);
  EXPECT_EQ(s.get("/api/pins")["pins"], pin["pins"]) << "pins stay across a line redrawn on the source";
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  {
    const json after = s.get("/api/result/base");
    const json pins_now = s.get("/api/pins")["pins"];
    ASSERT_EQ(pins_now.size(), 1u);
    const std::size_t pb = pins_now[0]["base_vertex"];
    EXPECT_EQ(after["source_base"]["vertex_ids"][pb], ids[pinned]) << "the pin holds the same source vertex";
    const Vec3 want = surface_position(remesh, SurfacePoint{image["face"].get<std::uint32_t>(), Vec3{image["bary"][0], image["bary"][1], image["bary"][2]}});
    const json& im = after["target_images"];
    EXPECT_LT(norm(Vec3{im[3 * pb], im[3 * pb + 1], im[3 * pb + 2]} - want), 1e-9 * remesh.bounding_box().diagonal()) << "on its target";
  }
  s.send("POST", "/api/morph", "{}", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["report"]["certificate"]["holds"], true);
  // A feature point at the pinned vertex: the feature holds it now, the pin goes.
  const std::uint32_t pinned_vertex = ids[pinned];
  f["points"] = json::array({{{"source", pinned_vertex}, {"target", nearest_vertex(remesh, cow.positions[pinned_vertex])}, {"name", "was pinned"}}});
  s.send("PUT", "/api/features", f.dump(), 200);
  EXPECT_TRUE(s.get("/api/pins")["pins"].empty()) << "a feature at the pinned vertex replaces the pin";
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "done") << j.dump();
}

// A job that fails (a morph of camel -> cow without features: the base-domain map is too
// distorted, the map folds, and no metamesh is built on it) ends "failed" with one clear line; the
// server keeps its state and runs the next job (sphere -> cow, uploaded after).
TEST(Serve, AFailedJobSaysWhyAndTheServerGoesOn) {
  serve::ServerOptions o;
  o.source = test::data_mesh("camel.off").string();
  o.target = test::data_mesh("cow.off").string();
  Running s(o);
  s.send("POST", "/api/morph", R"({"kind": "morph"})", 202);
  json j = s.wait_for_job();
  ASSERT_EQ(j["job"]["state"], "failed") << j.dump();
  const std::string error = j["job"]["error"];
  EXPECT_NE(error.find("feature points"), std::string::npos) << error;
  EXPECT_NE(error.find("swap source and target"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
  EXPECT_TRUE(j["result"].is_null()) << "a failed job leaves no result";
  EXPECT_EQ(s.get("/api/state")["source"]["name"], "camel.off");
  const std::string sphere = slurp(test::data_mesh("sphere.off"));
  auto r = s.client().Put("/api/mesh/source?name=sphere.off", sphere, "application/octet-stream");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  s.send("POST", "/api/morph", R"({"kind": "map"})", 202);
  j = s.wait_for_job();
  EXPECT_EQ(j["job"]["state"], "done") << j.dump();
  EXPECT_EQ(j["result"]["kind"], "map");
}

TEST(Serve, BadMorphRequests) {
  Running s(sphere_cow());
  for (const char* body : {R"({"schedule": "bouncy"})", R"({"duration": -1})", R"({"base_size": -4})", R"({"spatial": {"vertices": [1, 2], "weights": [1]}})",
                           R"({"spatial": {"vertices": [99999], "weights": [1]}})", R"({"spatial": {"vertices": [1], "weights": [2]}})",
                           R"({"spatial": {"vertices": [1], "weights": [1], "lead": 1.5}})", R"({"schedule": 3})", R"({"kind": "everything"})", "[1"}) {
    const json e = s.send("POST", "/api/morph", body, 400);
    EXPECT_FALSE(e["error"].get<std::string>().empty()) << body;
  }
  EXPECT_EQ(s.get("/api/job")["job"]["state"], "idle");
  Running empty({});
  EXPECT_NE(empty.send("POST", "/api/morph", "{}", 400)["error"].get<std::string>().find("load a source"), std::string::npos);
  // Meshes that cannot be morphed: a torus and a sphere.
  serve::ServerOptions o;
  o.source = test::data_mesh("knot1.off").string();
  o.target = test::data_mesh("sphere.off").string();
  Running mismatch(o);
  EXPECT_EQ(mismatch.get("/api/state")["morphable"]["ok"], false);
  EXPECT_NE(mismatch.send("POST", "/api/morph", "{}", 400)["error"].get<std::string>().find("genus"), std::string::npos);
}

TEST(Serve, CancelAConflictAndConcurrentRequestsLeaveAWorkingServer) {
  serve::ServerOptions o;
  o.source = test::data_mesh("bunny00.off").string();
  o.target = test::remeshed("bunny00.off", 60000).string();
  Running s(o);
  s.send("POST", "/api/morph", "{}", 202);
  s.send("POST", "/api/morph", "{}", 409);  // one at a time

  // Meanwhile, state, geometry and feature requests from several threads.
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      httplib::Client c("127.0.0.1", s.port());
      for (int i = 0; i < 20; ++i) {
        auto r = (t % 2) ? c.Get("/api/state") : c.Put("/api/features", R"({"points": [{"source": 5, "target": 5}]})", "application/json");
        if (!r || r->status != 200) ++failures;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures, 0);

  const auto t0 = std::chrono::steady_clock::now();
  s.send("POST", "/api/job/cancel", "", 200);
  const json j = s.wait_for_job(30);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(j["job"]["state"], "cancelled");
  EXPECT_LT(seconds, 10.0) << "a cancel takes effect within a stage (a few tenths of a second here; sanitizer builds are slower)";
  EXPECT_TRUE(j["result"].is_null());
  EXPECT_EQ(s.get("/api/features")["features"]["points"].size(), 1u);
  // The server still works: a new job can start (and be cancelled again). An upload while it runs
  // replaces the target for the next job (the running one keeps its own copy of the inputs).
  s.send("POST", "/api/morph", "{}", 202);
  const std::string cow = slurp(test::data_mesh("cow.off"));
  std::thread uploader([&] {
    httplib::Client c("127.0.0.1", s.port());
    const auto r = c.Put("/api/mesh/target?name=cow.off", cow, "application/octet-stream");
    if (!r || r->status != 200) ++failures;
  });
  for (int i = 0; i < 10; ++i) s.get("/api/state");
  uploader.join();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(s.get("/api/state")["target"]["name"], "cow.off");
  s.send("POST", "/api/job/cancel", "", 200);
  const json last = s.wait_for_job(30);
  EXPECT_EQ(last["job"]["state"], "cancelled");
  EXPECT_TRUE(last["result"].is_null());
}

TEST(Serve, BadCommandLineInputIsAnInputError) {
  serve::ServerOptions o;
  o.source = test::data_mesh("sphere.off").string();
  o.target = test::data_mesh("cow.off").string();
  o.features = (test::temp_dir() / "serve-bad.features.json").string();
  write_atomically(o.features, [](std::ostream& out) { out << "{\"points\": [{\"source\": 1,\n \"target\": 99999}]}\n"; });
  EXPECT_THROW(serve::Server server(o), InputError);
  o.features.clear();
  o.source = "/nonexistent/mesh.off";
  EXPECT_THROW(serve::Server server(o), InputError);
}

TEST(ServeCli, BadArgumentsAreOneLineAndExitCode2) {
  const std::string sphere = test::data_mesh("sphere.off").string();
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"serve", "/nonexistent/mesh.off"},
           {"serve", sphere, test::data_mesh("cow.off").string(), "--features", "/nonexistent/f.json"},
           {"serve", "--host", "not a host"},
           {"serve", "--port", "70000"}}) {
    const auto r = test::run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << args.back() << ": " << r.err;
    EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
  }
}

// The CLI as a user starts it: a host name (resolved), any free port; it prints the URL, serves the
// page there and stops cleanly on Ctrl-C (SIGINT).
TEST(ServeCli, StartsOnAHostNamePrintsTheUrlAndStopsOnSigint) {
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out[1], 1);
  posix_spawn_file_actions_addclose(&fa, out[0]);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  std::vector<std::string> args = {MESHMORPH_CLI, "serve", "--host", "localhost", "--port", "0"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  ::close(out[1]);
  std::string line;
  for (char c; ::read(out[0], &c, 1) == 1 && c != '\n';) line += c;
  ::close(out[0]);
  // "meshmorph serve: open http://localhost:PORT/ in a browser (Ctrl-C stops)"
  const auto at = line.find("http://localhost:");
  ASSERT_NE(at, std::string::npos) << line;
  const int port = std::stoi(line.substr(at + 17));
  httplib::Client c("localhost", port);
  const auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("<canvas"), std::string::npos);
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

}  // namespace
}  // namespace meshmorph
