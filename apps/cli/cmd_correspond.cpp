// meshmorph correspond SOURCE TARGET [--features F [--join]] --map MAP.ply [--report R.json] [--viz V.glb]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/gltf.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/io/ply.h"
#include "meshmorph/geometry/predicates.h"

namespace meshmorph::cli {

PolygonSoup parameterization_picture(const Mesh& mesh, const Parameterization& p);
Color base_face_color(std::uint32_t f);

namespace {

// MAP.ply: the source mesh with M(s) per vertex (docs/formats.md); `m` is M on the source's vertices.
PlyData map_ply(const Mesh& source, const Mesh& target, const std::vector<SurfacePoint>& m) {
  PlyData ply;
  ply.comments.push_back("meshmorph correspond: the source mesh; tx ty tz = M(vertex) on the target, in target_face at b0 b1 b2");
  PlyElement v;
  v.name = "vertex";
  v.count = source.positions.size();
  std::vector<double> col[10];
  for (std::size_t i = 0; i < v.count; ++i) {
    const Vec3 p = source.positions[i], q = surface_position(target, m[i]);
    const Vec3 b = m[i].bary;
    const double vals[10] = {p.x, p.y, p.z, q.x, q.y, q.z, double(m[i].face), b.x, b.y, b.z};
    for (int k = 0; k < 10; ++k) col[k].push_back(vals[k]);
  }
  const char* names[10] = {"x", "y", "z", "tx", "ty", "tz", "target_face", "b0", "b1", "b2"};
  for (int k = 0; k < 10; ++k) v.add(names[k], k == 6 ? PlyType::int32 : PlyType::float64, std::move(col[k]));
  PlyElement f;
  f.name = "face";
  f.count = source.topology.n_faces();
  std::vector<std::array<std::uint32_t, 3>> tris;
  tris.reserve(f.count);
  for (Face face : source.topology.faces()) {
    const auto v = source.topology.face_vertices(face);
    tris.push_back({v[0].idx, v[1].idx, v[2].idx});
  }
  f.add_triangles(tris);
  ply.elements = {std::move(v), std::move(f)};
  return ply;
}

// The target cut into the source base faces (paper Fig. 9 right): each region in its base face's
// colour, darker toward the traced source base edges; flipped triangles red.
PolygonSoup regions_picture(const Correspondence& c) {
  const auto& t = c.target;
  PolygonSoup s;
  s.path = "regions";
  s.format = "generated";
  for (std::uint32_t g = 0; g < t.faces.size(); ++g) {
    Vec2 l[3];
    for (int k = 0; k < 3; ++k) l[k] = {t.layout[g][k].y, t.layout[g][k].z};
    const bool flipped = orient2d(l[0], l[1], l[2]) <= 0;
    const Color base = base_face_color(t.region[g]);
    std::array<std::uint32_t, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      const Vec3 w = t.layout[g][k];
      const float shade = static_cast<float>(std::clamp(0.35 + std::min({w.x, w.y, w.z}) * 12, 0.35, 1.0));
      tri[k] = static_cast<std::uint32_t>(s.positions.size());
      s.positions.push_back(t.position[t.faces[g][k]]);
      s.colors.push_back(flipped ? Color{1, 0, 0, 1} : Color{base.r * shade, base.g * shade, base.b * shade, 1});
    }
    s.triangles.push_back(tri);
  }
  s.face_line.assign(s.triangles.size(), 0);
  return s;
}

}  // namespace

std::pair<LoadedMesh, LoadedMesh> load_morphable_pair(const std::string& source, const std::string& target, const GlobalOptions& global) {
  std::pair<LoadedMesh, LoadedMesh> p{load_mesh(source), load_mesh(target)};
  for (const auto& w : p.first.warnings) warn(global, w);
  for (const auto& w : p.second.warnings) warn(global, w);
  if (const std::string why = morph_incompatibility(p.first.diagnosis, p.second.diagnosis); !why.empty()) throw TopologyError(why);
  return p;
}

Command add_correspond(CLI::App& app, const GlobalOptions& global) {
  struct Opts {
    std::string source, target, features, map, report, viz;
    std::size_t base_size = 0;
    bool join = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("correspond", "Compute the dense correspondence M from SOURCE onto TARGET (base-domain map M0 and MAPS)");
  sub->add_option("SOURCE", o->source, "Source mesh (.obj, .off, .ply, .stl)")->required();
  sub->add_option("TARGET", o->target, "Target mesh, same topology")->required();
  sub->add_option("--features", o->features, "Features file with point and line pairs (JSON; see docs/formats.md)");
  sub->add_flag("--join", o->join,
                "Join the feature points by feature lines (a path through them all; of genus g, first two loops per handle, "
                "linked; with boundary loops, through the loops too) before solving: for shapes of different body plans or forms "
                "(docs/correspond.md, \"Joined feature points\")");
  sub->add_option("--base-size", o->base_size, "Source base domain size (as in `meshmorph maps`)");
  sub->add_option("--map", o->map, "Write MAP.ply: the source mesh with M(s) per vertex (binary PLY; docs/formats.md)")->required();
  sub->add_option("--report", o->report, "Write a JSON report: sizes, alignment, paths, validity, accuracy, time per stage");
  sub->add_option("--viz", o->viz, "Write the target cut into the source base faces (.glb, or .ply/.obj/.off with colours)");
  return {sub, [o, &global] {
            namespace fs = std::filesystem;
            std::vector<fs::path> inputs{o->source, o->target};
            if (!o->features.empty()) inputs.push_back(o->features);
            check_output_path(o->map, inputs);
            if (!o->report.empty()) check_output_path(o->report, inputs);
            const bool viz_glb = is_glb_path(o->viz);
            if (!o->viz.empty()) {
              if (!viz_glb) format_from_path(o->viz);
              check_output_path(o->viz, inputs);
            }
            auto t0 = std::chrono::steady_clock::now();
            auto [ls, lt] = load_morphable_pair(o->source, o->target, global);
            const double t_read = seconds_since(t0);
            FeaturePairs features = o->features.empty() ? FeaturePairs{} : feature_pairs(read_feature_file(o->features), ls.mesh, lt.mesh);
            if (o->join) {
              auto joined = join_feature_points(ls.mesh, lt.mesh, features);
              if (!joined)
                throw InputError(o->features, 0,
                                 o->features.empty() ? "--join needs --features with feature points (or, of genus 0, two boundary loops or more)"
                                                     : "--join: needs no feature lines and two feature points or more (one on a closed surface of genus 1 or more, "
                                                       "none of genus 0 with two boundary loops or more), joinable along the edges (of genus g, two loops per handle apart)");
              const bool points = !features.source.points.empty();
              features = std::move(*joined);
              if (!global.quiet)
                std::cerr << "correspond: the " << (points ? "feature points" : "boundary loops") << " joined by " << features.source.lines.size()
                          << (features.source.lines.size() == 1 ? " line\n" : " lines\n");
            }
            CorrespondOptions opts;
            opts.maps.base_size = o->base_size;
            if (!global.quiet) opts.on_stage = [](std::string_view s) { std::cerr << "correspond: " << s << '\n'; };
            t0 = std::chrono::steady_clock::now();
            // From source to target, or from target to source where that maps these shapes (whose
            // inverse is M as well; as `meshmorph morph` does, docs/morph.md).
            Correspondence c;
            bool reversed = false;
            if (features.pins.empty()) {
              EitherWay ew = correspond_either_way(ls.mesh, lt.mesh, features, opts);
              c = std::move(ew.correspondence);
              reversed = ew.reversed;
              if (reversed)
                warn(global, "from " + o->source + " to " + o->target + ": " + ew.why + "; made from " + o->target + " to " + o->source +
                                 " instead (M is its inverse; the base domain is the target's)");
            } else {
              c = correspond(ls.mesh, lt.mesh, features, {}, opts);
            }
            const double t_total = seconds_since(t0);
            const std::vector<SurfacePoint>& m = reversed ? c.inverse : c.map;  // M on the source's vertices

            // A map that folds is not written; the picture and the report show where it folds.
            const bool bijective = !c.stats.flipped && !c.stats.unmapped;
            if (bijective) {
              const PlyData ply = map_ply(ls.mesh, lt.mesh, m);
              write_atomically(o->map, [&](std::ostream& out) { write_ply(ply, out); });
            }
            if (!o->viz.empty()) {  // turned round: the source cut into the target's base faces
              const PolygonSoup picture = regions_picture(c);
              if (viz_glb) write_glb(picture, o->viz);
              else write_soup(picture, o->viz);
            }
            // Feature errors: |M(s_i) - t_i| for every point pair.
            const auto bb = lt.mesh.bounding_box();
            const double diag = norm(bb.max - bb.min);
            double feature_error = 0;
            for (std::size_t i = 0; i < features.source.points.size(); ++i)
              feature_error = std::max(feature_error, norm(surface_position(lt.mesh, m[features.source.points[i]]) -
                                                           lt.mesh.positions[features.target.points[i]]) / diag);
            const auto& st = c.stats;
            std::cout << "correspondence: " << (reversed ? "from target to source, " : "") << c.source_param.base.vertex.size() << " base vertices, " << st.paths << " paths ("
                      << st.forced_paths << " along features and boundaries" << (st.exact_paths ? ", " + std::to_string(st.exact_paths) + " the disk's segments exactly" : std::string()) << "), target refined to " << st.refined_vertices << " vertices\n"
                      << "alignment: " << st.alignment << ", ICP residual " << st.icp_rms / diag << " of the diagonal\n"
                      << "initial M0: " << st.initial << "\n"
                      << "validity: " << st.flipped << " flipped triangles, " << st.unmapped << " unmapped vertices; " << st.guided_regions
                      << " of " << c.source_param.base.faces.size() << " regions follow the closest-point guide\n"
                      << "time: read " << t_read << " s, correspond " << t_total << " s (maps " << st.seconds_maps << ", align "
                      << st.seconds_align << ", trace " << st.seconds_trace << ", embed " << st.seconds_embed << ", dense " << st.seconds_dense
                      << ")\n";
            if (!o->report.empty()) {
              nlohmann::json r = {
                  {"source", {{"path", o->source}, {"vertices", ls.mesh.positions.size()}, {"faces", ls.mesh.topology.n_faces()}}},
                  {"target", {{"path", o->target}, {"vertices", lt.mesh.positions.size()}, {"faces", lt.mesh.topology.n_faces()}}},
                  {"direction", reversed ? "target to source" : "source to target"},
                  {"base", {{"vertices", c.source_param.base.vertex.size()}, {"faces", c.source_param.base.faces.size()}}},
                  {"features", {{"points", features.source.points.size()}, {"lines", features.source.lines.size()},
                                {"max_error", feature_error}}},
                  {"initial", {{"method", st.initial}, {"relax_iterations", st.relax_iterations}, {"retried", st.retried}}},
                  {"alignment", {{"method", st.alignment}, {"icp_iterations", st.icp_iterations}, {"icp_rms", st.icp_rms},
                                 {"target_reversed", st.target_reversed}}},
                  {"paths", {{"traced", st.paths}, {"forced", st.forced_paths}, {"exact", st.exact_paths}, {"retries", st.path_retries}}},
                  {"refined_target", {{"vertices", st.refined_vertices}, {"faces", st.refined_faces}}},
                  {"guided_regions", st.guided_regions},
                  {"flipped_triangles", st.flipped},
                  {"unmapped_vertices", st.unmapped},
                  {"seconds", {{"read", t_read}, {"maps", st.seconds_maps}, {"align", st.seconds_align}, {"trace", st.seconds_trace},
                               {"embed", st.seconds_embed}, {"dense", st.seconds_dense}, {"total", t_total}}},
              };
              write_atomically(o->report, [&](std::ostream& out) { out << r.dump(2) << '\n'; });
            }
            require_bijection(c);
            return 0;
          }};
}

}  // namespace meshmorph::cli
