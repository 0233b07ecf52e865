// The whole morph after reading: correspondence, metamesh and certificate, as one library call with
// progress and cancellation, so the CLI (`meshmorph morph`) and the editor (`meshmorph serve`) run
// the same code.
#pragma once

#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/maps/feature_file.h"
#include "meshmorph/metamesh/certificate.h"
#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

/// Thrown by run_morph when its cancel flag was set.
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
};

struct MorphRunOptions {
  std::size_t base_size = 0;  // source base domain size (0: MAPS' default)
  std::vector<Pin> pins;      // user pins of source base vertices (see correspond())
  bool correspondence_only = false;  // stop after the correspondence (the editor's map preview)
  bool join_points = false;  // join the feature points by lines (join_feature_points) and start there; else only after the map without fails
  const Correspondence* reuse = nullptr;  // an earlier run's correspondence of the same inputs (CorrespondOptions::reuse)
  bool keep_state = false;   // CorrespondOptions::keep_state (the editor: its next run reuses this one)
  bool incremental = false;  // CorrespondOptions::incremental (the editor's re-solve after a pin)
  std::size_t max_refined_vertices = 0;  // CorrespondOptions::max_refined_vertices (0: its default)
  std::size_t max_metamesh_faces = 0;    // MetameshOptions::max_faces of every overlay (0: none)
  /// Progress: the stage running ("maps", "align", "trace", "embed", "dense map", "metamesh",
  /// "certificate") and the share of the whole run done, in [0, 1]. Called from the running thread.
  std::function<void(std::string_view stage, double fraction)> on_progress;
  /// When set and it becomes true, run_morph throws Cancelled at its next check (several per second).
  const std::atomic<bool>* cancel = nullptr;
};

struct MorphRun {
  /// From source to target; when `reversed`, from target to source (its alignment maps the target
  /// into the source's frame, its MAPS is the target's).
  Correspondence correspondence;
  /// The metamesh was made from the correspondence from target to source, with its sides exchanged
  /// (see run_morph); forward_failure says why not from source to target.
  bool reversed = false;
  /// Made from ICP's other start (the meshes as given, or their principal axes) after the first
  /// start's metamesh was not certified either way round; forward_failure says so.
  bool second_start = false;
  /// Made with the feature points joined by these lines (join_feature_points; source side) after
  /// the map without them was not certified or far larger than the estimate; forward_failure says which.
  std::vector<FeatureLine> joined_lines;
  /// Made between the inputs refined (the same surfaces: flat, each triangle into four, or within
  /// their faces, refine_within_faces) because one was coarse and the morph of the inputs as given
  /// was not certified or far larger than the estimate; says how. The metamesh and the certificate
  /// are of the inputs as given, the correspondence of the refined.
  std::string refined_inputs;
  std::string forward_failure;
  double seconds_forward = 0;  // when reversed: the time the way from source to target took
  Metamesh metamesh;  // empty when correspondence_only
  MetameshStats metamesh_stats;
  Certificate certificate;
  double seconds_correspond = 0, seconds_metamesh = 0, seconds_certificate = 0;
};

/// Correspondence, metamesh and certificate of a morphable pair (see morph_incompatibility).
/// Throws InputError/TopologyError for inputs that cannot be morphed, SolverError when a stage
/// fails, Cancelled when cancelled.
///
/// When nothing ties the run to the source's base domain (no pins, no reuse, no kept state, the
/// whole morph asked for), the correspondence is made whichever way maps the pair
/// (correspond_either_way: from target to source when from source to target fails or is far more
/// distorted), and a metamesh from source to target that is not certified is tried the other way
/// round too; when neither is certified (and fewer than three feature points leave ICP its choice of
/// start), both ways again from ICP's other start (`second_start`). A metamesh from target to
/// source has its sides exchanged (swap_sides): the result is always the morph from source to
/// target (`reversed` says how it was made; docs/morph.md).
MorphRun run_morph(const Mesh& source, const Mesh& target, const FeaturePairs& features, const MorphRunOptions& options = {});

/// The certificate as JSON (the "certificate" object of the morph report; docs/formats.md).
nlohmann::json certificate_json(const Certificate& certificate);

/// The sizes, counts and seconds of a run as JSON (the morph report's "metamesh", "correspondence"
/// and "seconds" objects, merged into `report`).
void add_run_to_report(const MorphRun& run, nlohmann::json& report);

}  // namespace meshmorph
