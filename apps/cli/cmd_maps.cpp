// meshmorph maps MESH [--features F.json --side source|target] [--base-size N] [--smoothing across|within|none]
//                     -o BASE.obj [--viz VIZ.ply] [--report R.json]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/gltf.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/maps/inverse.h"
#include "meshmorph/maps/maps.h"

namespace meshmorph::cli {
namespace {

// A well-spread colour per base face (golden-ratio hues).
Color face_color(std::uint32_t f) {
  const double h = std::fmod(f * 0.6180339887498949, 1.0) * 6;
  const double s = 0.55, v = 0.95;
  const int i = static_cast<int>(h);
  const double fr = h - i, p = v * (1 - s), q = v * (1 - s * fr), t = v * (1 - s * (1 - fr));
  double r, g, b;
  switch (i % 6) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  return {static_cast<float>(r), static_cast<float>(g), static_cast<float>(b), 1};
}

}  // namespace

Color base_face_color(std::uint32_t f) { return face_color(f); }

/// The fine mesh coloured by base face: each vertex takes the colour of the base face it maps to,
/// darkened next to base edges (a small barycentric weight), so that the base domain shows.
PolygonSoup parameterization_picture(const Mesh& mesh, const Parameterization& p) {
  PolygonSoup s = to_soup(mesh);
  s.uvs.clear(), s.corner_uv.clear(), s.normals.clear(), s.corner_normal.clear();
  s.colors.resize(mesh.positions.size());
  for (std::uint32_t v = 0; v < mesh.positions.size(); ++v) {
    const BasePoint& b = p.point[v];
    Color c = face_color(b.face);
    const double edge = std::min({b.bary.x, b.bary.y, b.bary.z});
    const float shade = static_cast<float>(std::clamp(0.35 + edge * 12, 0.35, 1.0));
    if (p.base_vertex_of[v] >= 0) c = {0.1f, 0.1f, 0.1f, 1};
    else c = {c.r * shade, c.g * shade, c.b * shade, 1};
    s.colors[v] = c;
  }
  return s;
}

Command add_maps(CLI::App& app, const GlobalOptions& global) {
  struct Opts {
    std::string mesh, features, side = "source", output, viz, report, smoothing = "within";
    std::size_t base_size = 0;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("maps", "Parameterize a mesh over a coarse base domain (MAPS), keeping feature points and lines");
  sub->add_option("MESH", o->mesh, "Mesh file (.obj, .off, .ply, .stl)")->required();
  sub->add_option("--features", o->features, "Features file (JSON; see docs/formats.md)");
  sub->add_option("--side", o->side, "Which side of the features file applies to MESH")->check(CLI::IsMember({"source", "target"}));
  sub->add_option("--base-size", o->base_size, "Stop when the base domain has at most N vertices (default: 1/64 of the vertices, 100 to 2000; 1: as coarse as possible)");
  sub->add_option("--smoothing", o->smoothing, "MAPS' smoothing of the parameterization: within base faces (default), across base edges too (lower distortion), or none")
      ->check(CLI::IsMember({"across", "within", "none"}));
  sub->add_option("-o,--output", o->output, "Base domain mesh to write (.obj, .off, .ply, .stl)")->required();
  sub->add_option("--viz", o->viz, "Write the mesh coloured by base face, base vertices black (.glb, or .ply, .obj, .off with vertex colours)");
  sub->add_option("--report", o->report, "Write a JSON report: levels, sizes, validity, distortion, time per stage");
  return {sub, [o, &global] {
            namespace fs = std::filesystem;
            const std::vector<fs::path> inputs = o->features.empty() ? std::vector<fs::path>{o->mesh} : std::vector<fs::path>{o->mesh, o->features};
            format_from_path(o->output);
            check_output_path(o->output, inputs);
            const bool viz_glb = is_glb_path(o->viz);
            if (!o->viz.empty()) {
              if (!viz_glb) format_from_path(o->viz);
              check_output_path(o->viz, inputs);
            }
            if (!o->report.empty()) check_output_path(o->report, inputs);

            auto t0 = std::chrono::steady_clock::now();
            LoadedMesh lm = load_mesh(o->mesh);
            for (const auto& w : lm.warnings) warn(global, w);
            const double t_read = seconds_since(t0);
            Features features;
            if (!o->features.empty())
              features = features_for_side(read_feature_file(o->features), o->side == "source" ? Side::source : Side::target, lm.mesh);

            MapsOptions opts;
            opts.base_size = o->base_size;
            if (o->smoothing == "none") opts.smoothing_iterations = 0;
            opts.smooth_across_base_edges = o->smoothing == "across";
            const bool tty = ::isatty(2);
            if (!global.quiet)
              opts.on_level = [tty](std::size_t level, std::size_t vertices) {
                std::cerr << (tty ? "\r" : "") << "maps: level " << level << ", " << vertices << " vertices" << (tty ? "   " : "\n")
                          << std::flush;
              };
            t0 = std::chrono::steady_clock::now();
            const Parameterization p = build_maps(lm.mesh, features, opts);
            const double t_maps = seconds_since(t0);
            if (!global.quiet && tty) std::cerr << '\n';
            t0 = std::chrono::steady_clock::now();
            const ParameterizationIndex index(lm.mesh, p);
            const double t_index = seconds_since(t0);
            t0 = std::chrono::steady_clock::now();
            const std::size_t inverted = count_inverted_triangles(lm.mesh, p);
            const Distortion d = measure_distortion(lm.mesh, p);
            const double t_check = seconds_since(t0);

            PolygonSoup base;
            base.path = o->output;
            for (auto v : p.base.vertex) base.positions.push_back(lm.mesh.positions[v]);
            base.triangles = p.base.faces;
            base.face_line.assign(base.triangles.size(), 0);
            write_soup(base, o->output);
            if (!o->viz.empty()) {
              const PolygonSoup picture = parameterization_picture(lm.mesh, p);
              if (viz_glb) write_glb(picture, o->viz);
              else write_soup(picture, o->viz);
            }

            std::cout << "base domain: " << p.base.vertex.size() << " vertices, " << p.base.faces.size() << " faces, "
                      << p.stats.level_vertices.size() - 1 << " levels; " << inverted << " fine triangles inverted or overlapping\n"
                      << "distortion: angle mean " << d.angle_mean << " (p95 " << d.angle_p95 << "), area mean " << d.area_mean << " (p95 "
                      << d.area_p95 << ")\n"
                      << "time: read " << t_read << " s, hierarchy " << t_maps << " s, inverse index " << t_index << " s, checks " << t_check
                      << " s\n";
            if (!o->report.empty()) {
              nlohmann::json r = {
                  {"mesh", o->mesh},
                  {"fine", {{"vertices", lm.mesh.positions.size()}, {"faces", lm.mesh.topology.n_faces()}}},
                  {"base", {{"vertices", p.base.vertex.size()}, {"faces", p.base.faces.size()}, {"requested_size", o->base_size},
                            {"default_size", default_base_size(lm.mesh.positions.size())}}},
                  {"levels", p.stats.level_vertices},
                  {"features", {{"points", features.points.size()}, {"lines", features.lines.size()}}},
                  {"inverted_triangles", inverted},
                  {"smoothing", o->smoothing},
                  {"smoothing_moves", p.stats.smoothing_moves},
                  {"refused", {{"valence", p.stats.refused_valence}, {"flatten", p.stats.refused_flatten},
                               {"retriangulation", p.stats.refused_retriangulation}, {"link", p.stats.refused_link},
                               {"fold", p.stats.refused_fold}, {"sliver", p.stats.refused_sliver}}},
                  {"distortion", {{"angle", {{"mean", d.angle_mean}, {"p95", d.angle_p95}, {"max", d.angle_max}}},
                                  {"area", {{"mean", d.area_mean}, {"p95", d.area_p95}, {"max", d.area_max}}}}},
                  {"inverse_index_entries", index.entries()},
                  {"seconds", {{"read", t_read}, {"hierarchy", t_maps}, {"inverse_index", t_index}, {"checks", t_check}}},
              };
              write_atomically(o->report, [&](std::ostream& out) { out << r.dump(2) << '\n'; });
            }
            if (inverted) {
              std::cerr << "meshmorph: internal error: " << inverted << " fine triangles are inverted or overlap in the base domain\n";
              return 1;
            }
            return 0;
          }};
}

}  // namespace meshmorph::cli
