// meshmorph morph SOURCE TARGET [--features F] [-o OUT.glb] [--metamesh M.ply]
//                 [--frames N --frames-dir DIR --format obj|ply] [--schedule S] [--rigid] [--join] [--report R.json]
// meshmorph verify SOURCE TARGET METAMESH.ply [--features F]
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/gltf.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh.h"
#include "meshmorph/metamesh/metamesh_io.h"
#include "meshmorph/morph/attributes.h"
#include "meshmorph/morph/morph.h"
#include "meshmorph/morph/pipeline.h"

namespace meshmorph::cli {
namespace {

double peak_megabytes() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

FeaturePairs read_features(const std::string& path, const Mesh& source, const Mesh& target) {
  return path.empty() ? FeaturePairs{} : feature_pairs(read_feature_file(path), source, target);
}

void print_verdict(const Certificate& c, std::ostream& out) {
  if (c.holds()) {
    out << "certificate: holds (every metamesh face inside one source and one target face, positive, tiling both within "
        << "relative area error " << std::max(c.source.max_area_error, c.target.max_area_error) << "; manifold, Euler characteristic "
        << c.euler_characteristic << ", " << c.boundary_loops << " boundary loops; every input vertex at its position)\n";
    return;
  }
  out << "certificate: does NOT hold\n";
  for (const auto& f : c.failures) out << "  " << f << '\n';
}

}  // namespace

Command add_morph(CLI::App& app, const GlobalOptions& global) {
  struct Opts {
    std::string source, target, features, out, metamesh, frames_dir, format = "obj", schedule = "linear", spatial, report;
    std::string target_texture, bake, bake_size;
    std::size_t frames = 0, base_size = 0;
    double duration = 2;
    bool rigid = false, join = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("morph", "Morph SOURCE into TARGET: correspondence, metamesh, certificate, and the animation");
  sub->add_option("SOURCE", o->source, "Source mesh (.obj, .off, .ply, .stl): the morph starts here")->required();
  sub->add_option("TARGET", o->target, "Target mesh, same topology: the morph ends here")->required();
  sub->add_option("--features", o->features, "Features file with point and line pairs (JSON; see docs/formats.md)");
  sub->add_option("-o,--output", o->out, "Write OUT.glb: the metamesh with one morph target and its animation");
  sub->add_option("--metamesh", o->metamesh, "Write the metamesh exchange PLY (docs/formats.md)");
  sub->add_option("--frames", o->frames, "Write this many frames (meshes) replaying the schedule (with --frames-dir)")->check(CLI::Range(2, 100000));
  sub->add_option("--frames-dir", o->frames_dir, "Directory for the frames (must exist)");
  sub->add_option("--format", o->format, "Frame format")->check(CLI::IsMember({"obj", "ply"}));
  sub->add_option("--schedule", o->schedule, "Temporal schedule: linear, cosine, or keyframes:t:θ,t:θ,...");
  sub->add_option("--spatial", o->spatial,
                  "Spatial control: a region that morphs earlier or later, e.g. feature=nose,radius=0.1,band=0.1,lead=0.5 "
                  "(or vertices=FILE / weights=FILE; see docs/morph.md)");
  sub->add_option("--duration", o->duration, "Animation length in the .glb, seconds")->check(CLI::PositiveNumber);
  sub->add_flag("--rigid", o->rigid,
                "Also turn, scale and move the source onto the target as it morphs (the alignment interpolated; the shape morphs in "
                "the target's frame): for inputs in different poses or frames, whose straight-line morph passes through a "
                "collapsed middle");
  sub->add_flag("--join", o->join,
                "Join the feature points by feature lines and start there (dissimilar shapes: a biped and a quadruped; "
                "without it the morph joins them only when the map without lines fails or comes out far too large)");
  sub->add_option("--base-size", o->base_size, "Source base domain size (as in `meshmorph maps`)");
  sub->add_option("--report", o->report, "Write a JSON report: sizes, time and memory per stage, certificate, feature errors");
  sub->add_option("--target-texture", o->target_texture, "The target's texture (PNG, JPEG, ...), for --bake");
  sub->add_option("--bake", o->bake, "Texture transfer: write OUT.png, the target's texture on the source's UV layout (needs UVs on both)");
  sub->add_option("--bake-size", o->bake_size, "Size of the --bake image, WxH (default: the target texture's)");
  return {sub, [o, &global] {
            namespace fs = std::filesystem;
            const Schedule schedule = parse_schedule(o->schedule);
            if (o->out.empty() && o->metamesh.empty() && o->frames == 0 && o->bake.empty())
              throw InputError("morph: nothing to write: give -o OUT.glb, --metamesh M.ply, --frames N --frames-dir DIR or --bake OUT.png");
            if (o->bake.empty() != o->target_texture.empty()) throw InputError("morph: --bake and --target-texture go together");
            if (!o->bake_size.empty() && o->bake.empty()) throw InputError("morph: --bake-size needs --bake");
            if ((o->frames > 0) != !o->frames_dir.empty()) throw InputError("morph: --frames and --frames-dir go together");
            std::vector<fs::path> inputs{o->source, o->target};
            if (!o->features.empty()) inputs.push_back(o->features);
            if (!o->out.empty()) {
              if (!is_glb_path(o->out)) throw InputError(o->out + ": the morph output must be a .glb file");
              check_output_path(o->out, inputs);
            }
            if (!o->metamesh.empty()) check_output_path(o->metamesh, inputs);
            if (!o->target_texture.empty()) inputs.push_back(o->target_texture);
            if (!o->report.empty()) check_output_path(o->report, inputs);
            if (!o->bake.empty()) check_output_path(o->bake, inputs);
            int bake_w = 0, bake_h = 0;
            if (!o->bake_size.empty()) {
              char x = 0;
              std::istringstream in(o->bake_size);
              if (!(in >> bake_w >> x >> bake_h) || x != 'x' || bake_w <= 0 || bake_h <= 0 || bake_w > 16384 || bake_h > 16384 || !in.eof())
                throw InputError("morph: --bake-size " + o->bake_size + " is not WxH (1..16384 each)");
            }
            if (!o->frames_dir.empty() && !fs::is_directory(o->frames_dir))
              throw InputError(o->frames_dir + ": the frames directory does not exist");
            auto progress = [&](const std::string& s) {
              if (!global.quiet) std::cerr << "morph: " << s << '\n';
            };

            auto t0 = std::chrono::steady_clock::now();
            const auto [ls, lt] = load_morphable_pair(o->source, o->target, global);
            const FeaturePairs features = read_features(o->features, ls.mesh, lt.mesh);
            std::optional<SpatialControl> spatial;
            if (!o->spatial.empty()) spatial = parse_spatial(o->spatial, ls.mesh, features.source);
            const SpatialControl* sp = spatial ? &*spatial : nullptr;
            std::optional<Image> texture;
            if (!o->target_texture.empty()) {
              if (!ls.mesh.has_uvs()) throw InputError(o->source, 0, "has no texture coordinates (vt) to bake the target's texture onto");
              if (!lt.mesh.has_uvs()) throw InputError(o->target, 0, "has no texture coordinates to look the texture up with");
              texture = read_image(o->target_texture);
            }
            const double t_read = seconds_since(t0);

            MorphRunOptions ropts;
            ropts.base_size = o->base_size;
            ropts.join_points = o->join;
            // Per stage, the peak memory by its end (the process's high-water mark: a stage's own
            // peak is at most its figure, and above the stage before's only where it raised it).
            nlohmann::json stage_peak = nlohmann::json::array({{{"stage", "read"}, {"mb", peak_megabytes()}}});
            std::string last_stage;
            ropts.on_progress = [&](std::string_view stage, double) {
              if (stage == last_stage) return;
              if (!last_stage.empty()) stage_peak.push_back({{"stage", last_stage}, {"mb", peak_megabytes()}});
              progress(last_stage = stage);
            };
            MorphRun run = run_morph(ls.mesh, lt.mesh, features, ropts);
            if (!last_stage.empty()) stage_peak.push_back({{"stage", last_stage}, {"mb", peak_megabytes()}});
            const Metamesh& m = run.metamesh;
            const Certificate& cert = run.certificate;
            if (!run.joined_lines.empty() && !global.quiet)
              std::cerr << "morph: " << (o->join && run.refined_inputs.empty() ? std::string() : run.forward_failure + "; ") << "made with the feature points joined by " << run.joined_lines.size()
                        << (run.joined_lines.size() == 1 ? " line" : " lines") << " (the report names them)"
                        << (run.reversed ? ", from " + o->target + " to " + o->source + " (the correspondence's inverse)" : std::string()) << "\n";
            else if (run.second_start && !global.quiet)
              std::cerr << "morph: " << run.forward_failure << "; made from ICP's other start (" << run.correspondence.stats.alignment << ")\n";
            else if (run.reversed && !global.quiet)
              std::cerr << "morph: from " << o->source << " to " << o->target << ": " << run.forward_failure << "; made from " << o->target
                        << " to " << o->source << " instead (the correspondence's inverse; the first way took " << run.seconds_forward << " s)\n";
            else if (!run.forward_failure.empty() && !global.quiet)  // (the other fallbacks say what they did)
              std::cerr << "morph: " << run.forward_failure << "\n";

            progress("write");
            t0 = std::chrono::steady_clock::now();
            std::optional<RigidMorph> rigid;
            if (o->rigid) {
              const BoundingBox box = lt.mesh.bounding_box();
              const Similarity& a = run.correspondence.alignment;  // from target to source when reversed
              rigid = RigidMorph{run.reversed ? inverse_similarity(a) : a, 0.5 * (box.min + box.max)};
            }
            if (!o->out.empty()) {
              const std::string s = fs::path(o->source).stem().string(), t = fs::path(o->target).stem().string();
              write_morph_glb(morph_glb(m, ls.mesh, lt.mesh, schedule, sp, o->duration, s + "-" + t, t, rigid ? &*rigid : nullptr), o->out);
            }
            if (!o->metamesh.empty()) write_metamesh_ply(m, ls.mesh, lt.mesh, o->metamesh);
            const auto [colors_s, colors_t] = o->frames ? morph_colors(m, ls.mesh, lt.mesh) : std::pair<std::vector<Color>, std::vector<Color>>{};
            for (std::size_t k = 0; k < o->frames; ++k) {
              PolygonSoup soup;
              soup.format = o->format;
              const double tk = double(k) / double(o->frames - 1);
              const std::vector<double> theta = vertex_theta(m, ls.mesh, schedule, sp, tk);
              soup.positions = rigid ? rigid_morph_positions(m, *rigid, theta, schedule.theta(tk)) : morph_positions(m, theta);
              if (!colors_s.empty()) soup.colors = blend_colors(colors_s, colors_t, theta);
              soup.triangles = m.faces;
              soup.face_line.assign(m.faces.size(), 0);
              char name[32];
              std::snprintf(name, sizeof name, "frame_%04zu.%s", k, o->format.c_str());
              write_soup(soup, fs::path(o->frames_dir) / name);
            }
            BakeStats bake_stats;
            if (texture) {
              const Image baked = bake_texture(m, ls.mesh, lt.mesh, *texture, bake_w ? bake_w : texture->width, bake_h ? bake_h : texture->height, 2, &bake_stats);
              write_png(baked, o->bake);
            }
            const double t_write = seconds_since(t0);
            stage_peak.push_back({{"stage", "write"}, {"mb", peak_megabytes()}});

            std::cout << "morph: " << ls.mesh.topology.n_faces() << " -> " << lt.mesh.topology.n_faces() << " faces; metamesh "
                      << m.source_position.size() << " vertices, " << m.faces.size() << " faces (" << run.metamesh_stats.intersections
                      << " edge crossings; the crossing estimate predicts " << run.metamesh_stats.estimate_faces << " faces)\n";
            print_verdict(cert, std::cout);
            std::cout << "time: read " << t_read << " s, correspond " << run.seconds_correspond << " s, metamesh " << run.seconds_metamesh
                      << " s, certificate " << run.seconds_certificate << " s, write " << t_write << " s; peak memory " << peak_megabytes() << " MB\n";
            if (texture)
              std::cout << "baked the target's texture onto the source's UV layout: " << o->bake << " (" << bake_stats.texels << " texels covered)\n";
            if (!o->out.empty()) std::cout << "wrote " << o->out << " (open it in Blender, three.js or any glTF viewer; schedule " << schedule.describe() << ")\n";
            if (!o->report.empty()) {
              nlohmann::json r = {
                  {"source", {{"path", o->source}, {"vertices", ls.mesh.positions.size()}, {"faces", ls.mesh.topology.n_faces()}}},
                  {"target", {{"path", o->target}, {"vertices", lt.mesh.positions.size()}, {"faces", lt.mesh.topology.n_faces()}}},
                  {"features", {{"points", features.source.points.size()}, {"lines", features.source.lines.size()},
                                {"mismatches", cert.feature_mismatches}}},
                  {"schedule", schedule.describe()},
                  {"spatial", o->spatial},
                  {"peak_memory_mb", peak_megabytes()},
                  {"peak_memory_mb_by_stage_end", stage_peak},
              };
              if (texture) r["bake"] = {{"path", o->bake}, {"texels", bake_stats.texels}, {"padded", bake_stats.padded}};
              add_run_to_report(run, r);
              r["seconds"]["read"] = t_read;
              r["seconds"]["write"] = t_write;
              write_atomically(o->report, [&](std::ostream& out) { out << r.dump(2) << '\n'; });
            }
            if (!cert.holds()) {
              // Seen only where the map squeezes a region below what doubles can orient (dissimilar
              // shapes without features, docs/correspond.md); anywhere else it is a bug.
              std::cerr << "meshmorph: error: the metamesh certificate does not hold (outputs written for inspection): on shapes "
                           "this different add feature points pairing their extremities; otherwise please report it with the inputs\n";
              return 1;
            }
            return 0;
          }};
}

Command add_verify(CLI::App& app, const GlobalOptions& /*global*/) {
  struct Opts {
    std::string source, target, metamesh, features, report;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("verify", "Check the certificate of a metamesh PLY against SOURCE and TARGET (exit 0 only when it holds)");
  sub->add_option("SOURCE", o->source, "Source mesh")->required();
  sub->add_option("TARGET", o->target, "Target mesh")->required();
  sub->add_option("METAMESH", o->metamesh, "Metamesh PLY (docs/formats.md)")->required();
  sub->add_option("--features", o->features, "Features file: feature point pairs must be one metamesh vertex");
  sub->add_option("--report", o->report, "Write the certificate as JSON");
  return {sub, [o] {
            std::vector<std::filesystem::path> inputs{o->source, o->target, o->metamesh};
            if (!o->report.empty()) check_output_path(o->report, inputs);
            const LoadedMesh ls = load_mesh(o->source), lt = load_mesh(o->target);
            const Metamesh m = read_metamesh_ply(o->metamesh, ls.mesh, lt.mesh);
            const FeaturePairs features = read_features(o->features, ls.mesh, lt.mesh);
            const Certificate c = certify(ls.mesh, lt.mesh, m, o->features.empty() ? nullptr : &features);
            std::cout << "metamesh: " << m.source_position.size() << " vertices, " << m.faces.size() << " faces\n";
            print_verdict(c, std::cout);
            if (!o->report.empty()) write_atomically(o->report, [&](std::ostream& out) { out << certificate_json(c).dump(2) << '\n'; });
            return c.holds() ? 0 : 1;
          }};
}

}  // namespace meshmorph::cli
