#include "meshmorph/morph/pipeline.h"

#include "meshmorph/mesh/refine.h"

#include <algorithm>
#include <chrono>
#include <optional>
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

// A certified metamesh more than this many times the crossing estimate (pairs of similar shapes
// come within 1.2) makes the morph try ICP's other start too (run_morph).
constexpr double kLargeMetamesh = 4;
// With feature points that join_feature_points can join, a map refining the target past this many
// times the inputs' faces (similar shapes: 1-3; cow -> dino with six points 48) goes straight to
// the joined lines, before its metamesh is made; the first try's budget is the same. (At 16 the
// hard pairs spent twice as long on the map without lines: armadillo -> bunny00 24.7 s -> 13.7 s
// at 8; a map refining past 8 makes a metamesh past kLargeMetamesh anyway.)
constexpr std::size_t kJoinWhenRefined = 8;

// A certified metamesh past `times` (kLargeMetamesh) its crossing estimate.
bool far_larger(const MorphRun& r, double times = kLargeMetamesh) {
  return r.certificate.holds() && double(r.metamesh.faces.size()) > times * double(r.metamesh_stats.estimate_faces);
}
// A certified metamesh of the first try without lines past this many times the estimate is made
// the other way round too (either_way's `far`; 4 until the disk start's paths were its segments
// exactly, which made most maps from one disk smaller than 4 times and left some between 3 and 4
// that the other way round makes far smaller: mannequin-devil -> plane 262k -> 55.0k).
constexpr double kTurnRoundMetamesh = 3;

// "N faces, K times the estimate" of a run's metamesh, for the reasons a fallback gives.
std::string size_said(const MorphRun& r) {
  return std::to_string(r.metamesh.faces.size()) + " faces, " +
         std::to_string(r.metamesh.faces.size() / std::max<std::size_t>(1, r.metamesh_stats.estimate_faces)) + " times the estimate";
}

MorphRun run_morph_once(const Mesh& source, const Mesh& target, const FeaturePairs& features, const MorphRunOptions& options) {
  auto check_cancel = [&] {
    if (options.cancel && options.cancel->load(std::memory_order_relaxed)) throw Cancelled();
  };
  auto report = [&](std::string_view stage, double fraction) {
    check_cancel();
    if (options.on_progress) options.on_progress(stage, fraction);
  };
  const double m0 = stage_start("metamesh"), m1 = stage_start("certificate");
  CorrespondOptions copts;
  copts.maps.base_size = options.base_size;
  copts.reuse = options.reuse;
  copts.keep_state = options.keep_state;
  copts.incremental = options.incremental;
  copts.max_refined_vertices = options.max_refined_vertices;
  copts.on_stage = [&](std::string_view s) { report(s, stage_start(s)); };
  copts.maps.on_level = [&](std::size_t, std::size_t) { check_cancel(); };  // MAPS is long on big meshes: check per level
  copts.poll = check_cancel;  // and per traced edge, embedded region and relaxation step
  // The metamesh of out.correspondence (from target to source when out.reversed: its sides are
  // exchanged after), and its certificate.
  // (`stop_past`, when given: the overlay stops past that many faces too.)
  auto overlay_and_certify = [&](MorphRun& out, std::size_t stop_past = 0) {
    require_bijection(out.correspondence);
    report("metamesh", m0);
    MetameshOptions mopts;
    mopts.on_progress = [&](double fr) { report("metamesh", m0 + (m1 - m0) * fr); };
    mopts.max_faces = options.max_metamesh_faces;
    if (stop_past) mopts.max_faces = mopts.max_faces ? std::min(mopts.max_faces, stop_past) : stop_past;
    auto t0 = std::chrono::steady_clock::now();
    out.metamesh = out.reversed ? swap_sides(build_metamesh(target, source, out.correspondence, &out.metamesh_stats, mopts))
                                : build_metamesh(source, target, out.correspondence, &out.metamesh_stats, mopts);
    out.seconds_metamesh = seconds_since(t0);
    // Made from target to source, the faces are oriented as the target's; where that is opposite to
    // the source's (the correspondence says so), turn them: a metamesh is oriented as the source.
    if (out.reversed && out.correspondence.stats.target_reversed)
      for (auto& f : out.metamesh.faces) std::swap(f[1], f[2]);
    report("certificate", m1);
    t0 = std::chrono::steady_clock::now();
    out.certificate = certify(source, target, out.metamesh, &features);
    out.seconds_certificate = seconds_since(t0);
  };
  auto done = [&](MorphRun& out) {
    if (options.on_progress) options.on_progress(options.correspondence_only ? "dense map" : "certificate", 1.0);
    return std::move(out);
  };

  MorphRun run;
  auto t0 = std::chrono::steady_clock::now();
  report("maps", 0);
  // Pins and reused state belong to the source's base domain: only a plain run may turn round.
  const bool may_reverse = options.pins.empty() && features.pins.empty() && !options.reuse && !options.keep_state && !options.incremental &&
                           !options.correspondence_only;
  if (!may_reverse) {
    run.correspondence = correspond(source, target, features, options.pins, copts);
    run.seconds_correspond = seconds_since(t0);
    if (options.correspondence_only) return done(run);
    overlay_and_certify(run);
    return done(run);
  }
  // Whichever way maps the pair; a metamesh from source to target that is not certified, the other
  // way round too. The first certified is kept (else the first made).
  // (`skipped`, when given: no metamesh is made for a map that refines more than
  // kJoinWhenRefined times the inputs' faces, and it is set.)
  // (`far`: a certified metamesh far larger than the estimate is tried the other way round too —
  // for the first try without lines only: the joined lines' and the other starts' maps are tries
  // of their own, and their overlays the other way round can be slow to stop: knot -> rotor's
  // joined lines' map the first way overlaid for 25 s and stopped past the 160k faces of the one
  // turned round.)
  auto either_way = [&](const CorrespondOptions& o, const FeaturePairs& pairs, bool* skipped = nullptr, bool far = false) {
    auto t1 = std::chrono::steady_clock::now();
    EitherWay ew = correspond_either_way(source, target, pairs, o);
    MorphRun first;
    first.correspondence = std::move(ew.correspondence);
    first.reversed = ew.reversed;
    first.forward_failure = std::move(ew.why);
    first.seconds_forward = ew.reversed ? ew.seconds_first : 0;
    first.seconds_correspond = seconds_since(t1) - first.seconds_forward;
    if (skipped && first.correspondence.stats.refined_faces > kJoinWhenRefined * (source.topology.n_faces() + target.topology.n_faces())) {
      *skipped = true;
      return first;
    }
    overlay_and_certify(first);
    const bool held = first.certificate.holds();
    // Another map's metamesh in place of `first`'s: stopped past first's faces when that is
    // certified (then false: no smaller); true when certified.
    auto certified_instead = [&](MorphRun& other) {
      try {
        overlay_and_certify(other, held ? first.metamesh.faces.size() : 0);
      } catch (const MetameshTooLarge&) {
        if (held) return false;
        throw;
      }
      if (!other.certificate.holds()) return false;
      other.seconds_forward = first.seconds_correspond + first.seconds_metamesh + first.seconds_certificate;
      return true;
    };
    // Made the other way round for the first way's distortion, and not certified, or certified but
    // past kTurnRoundMetamesh times the estimate: the first way's metamesh too, kept if it is
    // certified and smaller (nefertiti -> plane, two disks: turned round 27.8k faces, past 3 times
    // the estimate; the first way 14.9k).
    if (first.reversed && ew.first_way && (!held || (far && far_larger(first, kTurnRoundMetamesh)))) {
      MorphRun forward;
      forward.correspondence = std::move(*ew.first_way);
      forward.seconds_correspond = ew.seconds_first;
      if (!certified_instead(forward)) return first;
      forward.forward_failure = "made from target to source, the metamesh is " + (held ? size_said(first) : std::string("not certified")) +
                                "; made from source to target after all";
      return forward;
    }
    // Not certified, or certified but past kTurnRoundMetamesh times the estimate: the other way
    // round too, kept if certified and smaller (its map inserting no more than twice the vertices
    // this one did). (triceratops -> dino: 1.78M faces, 30 times the estimate; from dino 1.29M.)
    if ((held && !(far && far_larger(first, kTurnRoundMetamesh))) || first.reversed) return first;
    MorphRun back;
    t1 = std::chrono::steady_clock::now();
    try {
      CorrespondOptions ob = o;
      // (Aligned from the start the first way's alignment took, not the turned-round pair's own
      // choice: mannequin-devil -> plane by its principal axes, 262k faces, 3.8 times the
      // estimate; plane -> mannequin-devil from the meshes as given, its own choice, 299k; from
      // the axes 55.0k.)
      if (o.alignment_start == CorrespondOptions::AlignmentStart::automatic && pairs.source.points.size() < 3)
        ob.alignment_start = first.correspondence.stats.alignment == "icp" ? CorrespondOptions::AlignmentStart::as_given
                                                                           : CorrespondOptions::AlignmentStart::principal_axes;
      if (held) {  // (the source refined by twice the vertices the target was)
        const std::size_t inserted = first.correspondence.stats.refined_vertices - std::min(first.correspondence.stats.refined_vertices, target.positions.size());
        const std::size_t budget = source.positions.size() + 2 * inserted;
        ob.max_refined_vertices = o.max_refined_vertices ? std::min(o.max_refined_vertices, budget) : budget;
      }
      back.correspondence = correspond_turned_round(source, target, pairs, ob);
      back.reversed = true;
      back.seconds_correspond = seconds_since(t1);
      if (!certified_instead(back)) return first;
    } catch (const MetameshTooLarge&) {
      throw;
    } catch (const SolverError&) {
      return first;
    }
    back.forward_failure = held ? "the metamesh is " + size_said(first) : "the metamesh is not certified";
    return back;
  };
  // Not certified either way, or certified but far larger than the crossing estimate says a map
  // that keeps the shapes' proportions makes: once more from ICP's other start (the meshes as
  // given, or their principal axes: the one the first try did not take); the second is kept if it
  // is certified and the first is not, or it is smaller. The map is that sensitive to the
  // alignment: cow <-> bull's from the principal axes is not certified either way, from the meshes
  // as given it is; spool -> sphere966's is 9.3 times the estimate from the axes, 1.9 from the
  // meshes as given. After a certified first try the second may refine no more than it did, so it
  // stops early when it would be larger. (Not when neither way maps the pair: no pair tried was
  // mapped from the other start then, and the failure took twice as long.)
  // Feature points but no lines on a closed pair (or a pair of genus 0 with two or more boundary
  // loops, points or none), not certified either way or certified but far larger than the
  // estimate: once more with the points joined by lines (join_feature_points; of genus g two loops
  // per handle first; with boundary loops, paths joining them),
  // which the correspondence cuts both shapes open along into one disk where they differ
  // (docs/correspond.md, "The disk start"); kept if it is certified and the first is not, or smaller.
  // Cow -> dino with six points: 2.25M faces, 39 times the estimate, 17 s; joined 481k, 8.3 times, 3.7 s.
  std::optional<FeaturePairs> joined;
  const std::int64_t chi = euler_characteristic(source);
  const std::size_t loops = boundary_loops(source).size();
  const bool closed = chi % 2 == 0 && chi <= 2 && loops == 0;
  if ((closed || (loops > 0 && std::int64_t(loops) == 2 - chi)) && copts.disk_start) joined = join_feature_points(source, target, features);
  // The morph with the joined lines, when certified. (Of genus g the join's choices follow its
  // source — the handles' loops and where they link — so when its lines fail, the lines joined
  // from the target are tried too: helmet -> elephant with one point each is certified so.)
  auto with_joined = [&]() -> std::optional<MorphRun> {
    auto attempt = [&](const FeaturePairs& lines) -> std::optional<MorphRun> {
      try {
        MorphRun j = either_way(copts, lines);
        if (!j.certificate.holds()) return std::nullopt;
        j.joined_lines = lines.source.lines;
        return j;
      } catch (const SolverError&) {
      } catch (const InputError&) {  // (MAPS or the chains cannot keep the lines)
      }
      return std::nullopt;
    };
    if (auto j = attempt(*joined)) return j;
    if (chi == 2 || !features.pins.empty()) return std::nullopt;
    check_cancel();
    const std::optional<FeaturePairs> back = join_feature_points(target, source, turned_round(features));
    if (!back) return std::nullopt;
    const FeaturePairs from_target = turned_round(*back);
    if (same_feature_vertices(from_target.source, joined->source) && same_feature_vertices(from_target.target, joined->target)) return std::nullopt;
    return attempt(from_target);
  };
  // (Asked for: the joined lines first; without them only when that fails.)
  if (joined && options.join_points) {
    if (auto j = with_joined()) return done(*j);
    joined.reset();
  }
  std::string first_failure;
  bool skipped = false;
  try {
    // (With lines to fall back on, the first try stops at that refinement too.)
    CorrespondOptions first = copts;
    if (joined) first.max_refined_vertices = kJoinWhenRefined * (source.topology.n_faces() + target.topology.n_faces()) / 2;
    run = either_way(first, features, joined ? &skipped : nullptr, true);
  } catch (const SolverError& e) {
    if (!joined) throw;
    first_failure = e.what();
  }
  bool certified = first_failure.empty() && !skipped && run.certificate.holds();
  auto large = [&] { return certified && far_larger(run); };
  if (joined && (!certified || large())) {
    const double first_seconds = seconds_since(t0);
    if (auto j = with_joined(); j && (!certified || j->metamesh.faces.size() < run.metamesh.faces.size())) {
      j->forward_failure = !first_failure.empty() ? "without lines the traced paths wound past " + std::to_string(kJoinWhenRefined) + " times the inputs' faces"
                          : skipped ? "without lines the traced paths refined the target to " + std::to_string(run.correspondence.stats.refined_faces) + " faces"
                          : certified ? "without lines the metamesh is " + size_said(run)
                                      : "without lines the metamesh is not certified either way round";
      j->seconds_forward = first_seconds;
      return done(*j);
    }
    // (The map without lines after all, with the whole budget: its metamesh now.)
    if (skipped || !first_failure.empty()) {
      run = either_way(copts, features);
      certified = run.certificate.holds();
    }
  }
  if ((certified && !large()) || features.source.points.size() >= 3 || !copts.align) return done(run);
  const std::string used = run.correspondence.stats.alignment;
  CorrespondOptions other = copts;
  other.alignment_start = used == "icp" ? CorrespondOptions::AlignmentStart::principal_axes : CorrespondOptions::AlignmentStart::as_given;
  if (certified) other.max_refined_vertices = run.correspondence.stats.refined_vertices;
  const double first_seconds = seconds_since(t0);
  try {
    MorphRun second = either_way(other, features);
    if (second.certificate.holds() && (!certified || second.metamesh.faces.size() < run.metamesh.faces.size())) {
      second.second_start = true;
      second.forward_failure = certified ? "the metamesh from ICP's first start (" + used + ") is " + size_said(run)
                                         : "the metamesh from ICP's first start (" + used + ") is not certified either way round";
      second.seconds_forward = first_seconds;
      return done(second);
    }
  } catch (const SolverError&) {
  }
  return done(run);
}

// Below this many faces a closed shape with handles may be too coarse for the joined lines (3torus,
// 19 vertices and 46 triangles, cannot hold the six loops of its three handles apart); such a
// shape is refined (kRefinements). (Refined flat: 3torus at 736 faces: 3torus -> elephant 2.73M
// metamesh faces, 139 times the estimate, in 73 s, elephant -> 3torus not mapped, helmet <->
// 3torus 348k; at 2944: 234k in 2.8 s, 234k, 248k and 187k.)
constexpr std::size_t kCoarseFaces = 500;
// The refinements of coarse inputs tried in turn: flat (each triangle into four, to 2000 faces or
// more), then within the faces to about 3000 and 6000 faces (even triangles of good shape where
// the faces allow: mpi_triang's fans of long slivers, not mapped refined flat against hole, elk,
// knot, knot1 and rotor_small, are mapped so against all twelve other tori).
struct RefinementWay {
  bool within;
  std::size_t faces;
};
constexpr RefinementWay kRefinements[] = {{false, 2000}, {true, 3000}, {true, 6000}};
// The traced paths of a morph between refined inputs may refine the target to this many vertices
// per face of both (refined) inputs. (pinion_small -> mpi_triang refined within to 3000 faces:
// turned round, 865k refined faces, a metamesh of 7.45M faces, 365 times the estimate, not
// certified, after 232 s.)
constexpr std::size_t kRefinedBudget = 16;

// A metamesh of refined inputs as a metamesh of the inputs: its points in the input faces, the
// refinement's new vertices no input vertex.
void onto_inputs(Metamesh& m, const Refinement* source, const Refinement* target) {
  auto side = [&](const Refinement& r, std::vector<SurfacePoint>& points, std::vector<std::int32_t>& vertex, std::vector<std::uint32_t>& face) {
    for (std::size_t v = 0; v < points.size(); ++v) {
      SurfacePoint& p = points[v];
      const auto& w = r.corners[p.face];
      p.bary = p.bary.x * w[0] + p.bary.y * w[1] + p.bary.z * w[2];
      p.face = r.parent[p.face];
      if (vertex[v] >= 0 && std::size_t(vertex[v]) >= r.input_vertices) vertex[v] = -1;
    }
    for (std::uint32_t& f : face) f = r.parent[f];
  };
  if (source) side(*source, m.source_point, m.source_vertex, m.source_face);
  if (target) side(*target, m.target_point, m.target_vertex, m.target_face);
}

}  // namespace

MorphRun run_morph(const Mesh& source, const Mesh& target, const FeaturePairs& features, const MorphRunOptions& options) {
  // Closed shapes with handles, one of them coarse: when the morph of the inputs as given is not
  // certified, or far larger than the estimate, the coarse ones are refined (kRefinements, in turn)
  // and the morph made between them, its metamesh then of the inputs as given and certified against
  // them. Kept: the first certified that is smaller than every one before and within
  // kLargeMetamesh of its estimate, else the smallest certified (in faces: a refined pair's
  // estimate is larger — P -> pipe as given 9 030 faces, 7.4 times the estimate, refined flat
  // 124k, 3.5 times). (Only for a plain run: pins and kept states belong to the inputs' base domains.)
  const std::int64_t chi = euler_characteristic(source);
  const bool coarse = source.topology.n_faces() < kCoarseFaces || target.topology.n_faces() < kCoarseFaces;
  const bool plain = options.pins.empty() && features.pins.empty() && !options.reuse && !options.keep_state && !options.incremental &&
                     !options.correspondence_only && features.source.lines.empty() && !features.source.points.empty();
  if (!(coarse && plain && chi <= 0 && boundary_loops(source).empty())) return run_morph_once(source, target, features, options);
  const auto started = std::chrono::steady_clock::now();
  std::optional<MorphRun> best, first;  // the smallest certified; the first made
  std::string why, error;
  try {
    MorphRun run = run_morph_once(source, target, features, options);
    if (run.certificate.holds() && !far_larger(run)) return run;
    why = run.certificate.holds() ? "the metamesh is " + size_said(run) : "the metamesh is not certified";
    (run.certificate.holds() ? best : first) = std::move(run);
  } catch (const SolverError& e) {
    error = e.what();
    why = "the map failed (" + error + ")";
  }
  for (const RefinementWay& way : kRefinements) {
    if (options.cancel && options.cancel->load(std::memory_order_relaxed)) throw Cancelled();
    auto refine = [&](const Mesh& m) -> std::optional<Refinement> {
      if (m.topology.n_faces() >= kCoarseFaces) return std::nullopt;
      if (!way.within) return refine_flat(m, way.faces);
      try {
        return refine_within_faces(m, way.faces);
      } catch (const std::invalid_argument&) {  // (a face too thin for its points)
        return std::nullopt;
      }
    };
    const std::optional<Refinement> rs = refine(source), rt = refine(target);
    if (!rs && !rt) continue;
    const Mesh& s = rs ? rs->mesh : source;
    const Mesh& t = rt ? rt->mesh : target;
    MorphRunOptions budget = options;
    budget.max_refined_vertices = kRefinedBudget * (s.topology.n_faces() + t.topology.n_faces());
    if (best) budget.max_metamesh_faces = best->metamesh.faces.size();  // (only a smaller one is kept)
    const double before = seconds_since(started);
    MorphRun run;
    try {
      run = run_morph_once(s, t, features, budget);
    } catch (const SolverError&) {
      continue;
    }
    onto_inputs(run.metamesh, rs ? &*rs : nullptr, rt ? &*rt : nullptr);
    run.certificate = certify(source, target, run.metamesh, &features);
    auto said = [](const char* name, const Mesh& from, const std::optional<Refinement>& r) {
      return r ? std::string(name) + " " + std::to_string(from.topology.n_faces()) + " -> " + std::to_string(r->mesh.topology.n_faces()) + " faces" : std::string();
    };
    run.refined_inputs = std::string(way.within ? "within their faces: " : "flat: ") + said("source", source, rs) + (rs && rt ? ", " : "") + said("target", target, rt);
    run.forward_failure = "on the inputs as given " + why + "; made between them refined " + run.refined_inputs +
                          (run.forward_failure.empty() ? "" : "; then " + run.forward_failure);
    run.seconds_forward += before;
    if (run.certificate.holds()) {
      if (best && run.metamesh.faces.size() >= best->metamesh.faces.size()) continue;
      if (!far_larger(run)) return run;
      best = std::move(run);
    } else if (!first) {
      first = std::move(run);
    }
  }
  if (best) return std::move(*best);
  if (first) return std::move(*first);
  throw SolverError(error + "; not mapped on the inputs refined either");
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
                   {"coincident", ms.coincident},          {"welded", ms.welded},           {"flaps_removed", ms.flaps_removed}, {"redone_overlays", ms.redone_faces}, {"refined_cells", ms.refined_cells}, {"needles_flipped", ms.needles_flipped}, {"unorientable_welded", ms.unorientable_welded},
                   {"triangulated_overlays", ms.triangulated_overlays}, {"exact_base_faces", ms.exact_faces},   {"estimate_faces", ms.estimate_faces}};
  r["correspondence"] = {{"direction", run.reversed ? "target to source" : "source to target"}, {"second_start", run.second_start}, {"base_vertices", c.source_param.base.vertex.size()}, {"alignment", st.alignment}, {"initial", st.initial}, {"retried", st.retried}, {"paths", st.paths}, {"exact_paths", st.exact_paths},
                         {"refined_target_faces", st.refined_faces}, {"flipped", st.flipped}, {"reused_maps_and_alignment", st.reused},
                         {"resolve", st.resolve}, {"resolved_regions", st.resolved_regions}};
  if (!run.refined_inputs.empty()) r["correspondence"]["refined_inputs"] = run.refined_inputs;
  if (!run.joined_lines.empty()) {
    nlohmann::json lines = nlohmann::json::array();
    for (const FeatureLine& l : run.joined_lines) lines.push_back({{"name", l.name}, {"source_vertices", l.vertices.size()}});
    r["correspondence"]["joined_lines"] = std::move(lines);
  }
  r["certificate"] = certificate_json(run.certificate);
  if (!m.faces.empty()) {
    const Distortion d = map_distortion(m);
    r["distortion"] = {{"angle_mean", d.angle_mean}, {"angle_p95", d.angle_p95}, {"angle_max", d.angle_max},
                       {"area_mean", d.area_mean},   {"area_p95", d.area_p95},   {"area_max", d.area_max}};
  }
  auto& s = r["seconds"];
  s["correspond"] = run.seconds_correspond;
  if (run.reversed) s["forward_attempt"] = run.seconds_forward;  // the way from source to target that failed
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
