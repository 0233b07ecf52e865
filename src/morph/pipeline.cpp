#include "meshmorph/morph/pipeline.h"

#include <algorithm>
#include <chrono>
#include <string>

namespace meshmorph {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Where each stage starts in the whole run (shares measured on 20k–100k face pairs).
double stage_start(std::string_view stage) {
  if (stage == "maps") return 0.0;
  if (stage == "align") return 0.25;
  if (stage == "trace") return 0.30;
  if (stage == "embed") return 0.40;
  if (stage == "dense map") return 0.50;
  if (stage == "metamesh") return 0.55;
  if (stage == "certificate") return 0.90;
  return 0.0;
}

}  // namespace

MorphRun run_morph(const Mesh& source, const Mesh& target, const FeaturePairs& features, const MorphRunOptions& options) {
  auto check_cancel = [&] {
    if (options.cancel && options.cancel->load(std::memory_order_relaxed)) throw Cancelled();
  };
  auto report = [&](std::string_view stage, double fraction) {
    check_cancel();
    if (options.on_progress) options.on_progress(stage, fraction);
  };
  MorphRun run;
  CorrespondOptions copts;
  copts.maps.base_size = options.base_size;
  copts.reuse = options.reuse;
  copts.keep_state = options.keep_state;
  copts.incremental = options.incremental;
  copts.on_stage = [&](std::string_view s) { report(s, stage_start(s)); };
  copts.maps.on_level = [&](std::size_t, std::size_t) { check_cancel(); };  // MAPS is long on big meshes: check per level
  copts.poll = check_cancel;  // and per traced edge, embedded region and relaxation step
  auto t0 = std::chrono::steady_clock::now();
  report("maps", 0);
  run.correspondence = correspond(source, target, features, options.pins, copts);
  run.seconds_correspond = seconds_since(t0);
  if (options.correspondence_only) {
    if (options.on_progress) options.on_progress("dense map", 1.0);
    return run;
  }

  require_bijection(run.correspondence);
  report("metamesh", stage_start("metamesh"));
  MetameshOptions mopts;
  const double m0 = stage_start("metamesh"), m1 = stage_start("certificate");
  mopts.on_progress = [&](double f) { report("metamesh", m0 + (m1 - m0) * f); };
  t0 = std::chrono::steady_clock::now();
  run.metamesh = build_metamesh(source, target, run.correspondence, &run.metamesh_stats, mopts);
  run.seconds_metamesh = seconds_since(t0);

  report("certificate", m1);
  t0 = std::chrono::steady_clock::now();
  run.certificate = certify(source, target, run.metamesh, &features);
  run.seconds_certificate = seconds_since(t0);
  if (options.on_progress) options.on_progress("certificate", 1.0);
  return run;
}

nlohmann::json certificate_json(const Certificate& c) {
  auto side = [](const CertificateSide& s) {
    return nlohmann::json{{"faces_outside", s.faces_outside},   {"faces_not_positive", s.faces_not_positive},
                          {"faces_bad_area", s.faces_bad_area}, {"max_area_error", s.max_area_error},
                          {"max_outside", s.max_outside},       {"vertices_missing", s.vertices_missing},
                          {"vertices_moved", s.vertices_moved}, {"reversed", s.reversed}};
  };
  return {{"holds", c.holds()},
          {"failures", c.failures},
          {"source", side(c.source)},
          {"target", side(c.target)},
          {"manifold", c.manifold},
          {"euler_characteristic", c.euler_characteristic},
          {"expected_euler_characteristic", c.expected_euler_characteristic},
          {"boundary_loops", c.boundary_loops},
          {"components", c.components},
          {"feature_mismatches", c.feature_mismatches},
          {"tolerance", kCertificateTolerance}};
}

void add_run_to_report(const MorphRun& run, nlohmann::json& r) {
  const Metamesh& m = run.metamesh;
  const MetameshStats& ms = run.metamesh_stats;
  const Correspondence& c = run.correspondence;
  const CorrespondStats& st = c.stats;
  r["metamesh"] = {{"vertices", m.source_position.size()}, {"faces", m.faces.size()},       {"intersections", ms.intersections},
                   {"coincident", ms.coincident},          {"welded", ms.welded},           {"flaps_removed", ms.flaps_removed}, {"redone_overlays", ms.redone_faces}, {"refined_cells", ms.refined_cells}, {"needles_flipped", ms.needles_flipped},
                   {"triangulated_overlays", ms.triangulated_overlays}, {"exact_base_faces", ms.exact_faces},   {"estimate_faces", ms.estimate_faces}};
  r["correspondence"] = {{"base_vertices", c.source_param.base.vertex.size()}, {"alignment", st.alignment}, {"initial", st.initial}, {"retried", st.retried}, {"paths", st.paths},
                         {"refined_target_faces", st.refined_faces}, {"flipped", st.flipped}, {"reused_maps_and_alignment", st.reused},
                         {"resolve", st.resolve}, {"resolved_regions", st.resolved_regions}};
  r["certificate"] = certificate_json(run.certificate);
  if (!m.faces.empty()) {
    const Distortion d = map_distortion(m);
    r["distortion"] = {{"angle_mean", d.angle_mean}, {"angle_p95", d.angle_p95}, {"angle_max", d.angle_max},
                       {"area_mean", d.area_mean},   {"area_p95", d.area_p95},   {"area_max", d.area_max}};
  }
  auto& s = r["seconds"];
  s["correspond"] = run.seconds_correspond;
  s["maps"] = st.seconds_maps;
  s["align"] = st.seconds_align;
  s["trace"] = st.seconds_trace;
  s["embed"] = st.seconds_embed;
  s["dense"] = st.seconds_dense;
  // The rest of the correspondence: indexes and trees over both meshes, M0 on the base vertices,
  // the checks.
  s["correspond_other"] = std::max(0.0, run.seconds_correspond - st.seconds_maps - st.seconds_align - st.seconds_trace - st.seconds_embed - st.seconds_dense);
  s["metamesh"] = run.seconds_metamesh;
  s["certificate"] = run.seconds_certificate;
}

}  // namespace meshmorph
