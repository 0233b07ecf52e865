#pragma once

// The correspondence stage (paper §3.2, §4): the base-domain map M0 and the dense map M between two
// meshes of the same topology. See docs/correspond.md for the algorithm and the proof it carries.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "meshmorph/maps/feature_file.h"
#include "meshmorph/maps/inverse.h"
#include "meshmorph/maps/maps.h"

namespace meshmorph {

/// x -> scale * R x + translation (R row-major).
struct Similarity {
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  double scale = 1;
  Vec3 translation;
};
/// s applied to x: scale · rotation · x + translation (rotation row-major).
Vec3 apply_similarity(const Similarity& s, Vec3 x);
/// The similarity undoing s (s must have a non-zero scale).
Similarity inverse_similarity(const Similarity& s);

/// A user pin: the source base vertex `base_vertex` maps to the target surface point `target`.
/// With CorrespondOptions::reuse, base vertices of the reused result's MAPS; when the solve makes
/// MAPS anew (other source features, a base-face split refused), the pinned vertices stay base
/// vertices and Correspondence::pins holds the pins renumbered into the new MAPS.
struct Pin {
  std::uint32_t base_vertex = 0;
  SurfacePoint target;
};

struct Correspondence;
namespace detail {
struct CorrespondState;
}

struct CorrespondOptions {
  MapsOptions maps;        // for the source's MAPS
  bool align = true;       // global alignment (Procrustes / PCA, then ICP); false: the meshes are aligned as given
  /// With fewer than three feature points, ICP's start: the better fit of the meshes as given and
  /// their principal axes (automatic), or one of them alone (the morph's second try when the first
  /// metamesh is not certified either way round).
  enum class AlignmentStart { automatic, as_given, principal_axes };
  AlignmentStart alignment_start = AlignmentStart::automatic;
  int icp_iterations = 30;
  int relax_iterations = 0;    // §3.2: relaxation of M0 on the base vertices (0: the closest-point guess)
  double relax_factor = 0.5;   // under-relaxation: the fraction of the way to the goal per step
  /// The relaxation's measure: shortest paths on both surfaces (the paper's: Steiner points and
  /// Dijkstra, moves along the target's surface), or straight 3D lines with a projection back
  /// onto the target (docs/correspond.md compares them).
  bool relax_along_shortest_paths = false;
  int relax_steiner_points = 2;  // Steiner points per edge of both meshes, for the shortest paths
  double sphere_when_residual = 0.01;  // closed genus 0: an ICP residual above this fraction of the diagonal starts M0 from spherical charts of both base domains
  bool disk_start = true;  // ... or, when the feature lines form one tree on both meshes, from both cut open along them into one disk
  /// The traced paths refine the target; when it would grow past this many vertices (0: 50 times the
  /// target's, at least 500k) the base-domain map is too distorted for these shapes and correspond()
  /// stops with a SolverError that asks for feature points, instead of running out of time or memory.
  std::size_t max_refined_vertices = 0;
  bool align_interior = true;  // lay each region's interior out where the aligned closest-point map puts it, where that stays bijective
  bool untangle = true;        // align_interior per vertex: only the vertices around folds (and growing rings) are laid out by Tutte; false: one blend per region
  std::function<void(std::string_view stage)> on_stage;  // progress: called when a stage starts
  /// Called often in the long stages (per traced base edge, per embedded region, per relaxation
  /// step); it may throw to stop the solve (the editor's cancel).
  std::function<void()> poll;
  /// An earlier correspond() of the same meshes, features and MAPS options: its source MAPS and its
  /// alignment are reused, and only M0 is recomputed (the editor's re-solve after a pin). When it
  /// kept its state (keep_state) and was made from the same Mesh objects (still alive), its
  /// closest-point trees and indices are reused too.
  const Correspondence* reuse = nullptr;
  /// Keep in the result what a later `reuse` needs to be fast: the search structures, and the
  /// refined target with its traced paths as this solve left them (memory: about the refined target).
  bool keep_state = false;
  /// With a `reuse` that kept its state: pins added or moved, each within the star of its base
  /// vertex (the regions around its image), are re-solved there only: the paths from that vertex
  /// are traced again and the regions they bound embedded again; the rest of the map is kept. The
  /// result then depends on the order of the edits, not only on the pins. Unchanged pins give the
  /// earlier map. So are feature points whose target moved, feature points removed and pins
  /// removed (the vertex goes back to the closest-point guess; not in sphere mode), and feature
  /// points added at a base vertex: the reused MAPS is kept whenever it has every feature point
  /// as a base vertex (keeps_base_domain). Up to four feature points added at vertices that are
  /// no base vertices are inserted into the reused MAPS (make_base_chain of the vertex), each traced inside
  /// the region of the base face it splits, or of that face and the neighbour whose region holds
  /// its target. A pin moved out of its star, or a local trace that fails: M0 is recomputed as
  /// without `incremental` (on the reused MAPS with the insertions, when they are valid, and with
  /// the reused alignment). CorrespondStats::resolve says which. Pins and insertions go together:
  /// the insertions keep every base vertex's id, and the pins are re-solved after them.
  bool incremental = false;
};

struct CorrespondStats {
  double seconds_maps = 0, seconds_align = 0, seconds_trace = 0, seconds_embed = 0, seconds_dense = 0;
  std::string alignment;      // "procrustes+icp", "icp" (from the meshes as given), "pca+icp" or "none"
  double icp_rms = 0;         // point-to-plane residual after ICP
  int icp_iterations = 0;
  int relax_iterations = 0;   // relaxation steps made
  std::string initial = "closest point";  // the initial M0: "closest point" (aligned source projected), "sphere" (spherical charts) or "disk" (both cut open along the feature lines)
  std::string retried;  // why M0 was placed a second time (closest points, relaxed), or "" (docs/correspond.md)
  std::size_t paths = 0;             // traced base edges (= source base edges)
  std::size_t forced_paths = 0;      // of them, along feature lines and boundary loops
  std::size_t exact_paths = 0;       // of them, from the disk start: its straight segments exactly
  std::size_t path_retries = 0;      // paths that needed local refinement before they could be traced
  std::size_t refined_vertices = 0;  // target vertices after refinement (originals + inserted)
  std::size_t refined_faces = 0;
  std::size_t guided_regions = 0;    // regions whose embedding follows the closest-point guide (the rest: Tutte)
  std::size_t flipped = 0;           // refined target triangles with non-positive area in their base face (0 required)
  std::size_t unmapped = 0;          // source vertices whose image could not be located (0 required)
  bool target_reversed = false;      // the target's orientation was opposite the source's and was flipped
  bool reused = false;               // MAPS and the alignment came from CorrespondOptions::reuse
  std::string resolve = "full";      // "full" (M0 from the start), "local" (around moved pins only) or "unchanged" (the same pins)
  std::size_t resolved_regions = 0;  // "local": the regions embedded again (the rest kept)
};

/// The target surface cut into one region per source base face, each embedded in that face.
struct TargetEmbedding {
  std::vector<Vec3> position;                          // #R refined vertices; the first #V_t are the target's
  std::vector<std::array<std::uint32_t, 3>> faces;     // #RF refined faces (target orientation)
  std::vector<std::uint32_t> parent;                   // #RF: the target face containing it
  std::vector<std::array<Vec3, 3>> parent_bary;        // #RF: its corners' weights in that target face
  std::vector<std::uint32_t> region;                   // #RF: the source base face it lies in
  std::vector<std::array<Vec3, 3>> layout;             // #RF: its corners' weights in that base face
  std::vector<std::uint32_t> base_image;               // #B: the refined vertex M0(b) is
  std::vector<std::vector<std::uint32_t>> paths;       // per source base edge (in BaseEdges order): refined vertices
  std::vector<std::array<std::uint32_t, 2>> base_edges;  // the source base edges, (from, to) as the paths run
};

struct Correspondence {
  Parameterization source_param;  // MAPS of the source over its base domain K_s
  TargetEmbedding target;         // the target over K_s: M0 composed with the target side
  std::vector<SurfacePoint> map;      // #V_s: M(s) on the target
  std::vector<SurfacePoint> inverse;  // #V_t: M^-1(t) on the source
  Similarity alignment;               // source -> target frame
  CorrespondStats stats;
  std::vector<Pin> pins;              // the pins it was solved with, in its own MAPS (CorrespondOptions::incremental compares them)
  std::shared_ptr<const detail::CorrespondState> state;  // CorrespondOptions::keep_state, else null
  /// Π_s⁻¹ as the correspondence built it, over a copy of source_param (build_metamesh reuses it
  /// while that copy equals source_param), or null.
  std::shared_ptr<const ParameterizationIndex> source_index;
};

/// Computes M. Throws InputError for contradictory features, TopologyError for meshes that cannot
/// correspond, SolverError when a path cannot be traced.
Correspondence correspond(const Mesh& source, const Mesh& target, const FeaturePairs& features = {},
                          const std::vector<Pin>& pins = {}, const CorrespondOptions& options = {});

/// The feature points joined by feature lines, for the disk start of dissimilar shapes
/// (docs/correspond.md, "Joined feature points"): one path through all the points, in the order
/// whose lines are shortest on both meshes together (edge-path distances over the square root of
/// each area; every order for up to eight points), each line the shortest edge path between its
/// ends that keeps off the other points and the lines before it (and, where it can, off their
/// neighbours). On closed surfaces of genus g ≥ 1 first a cut graph through the first point, handle
/// by handle: two loops per handle crossing at a point, each handle after the first at another
/// feature point that has room or else a new one (appended to the points on both sides), linked
/// to the handle before, the same
/// cyclic orders on both sides, so that the lines leave one disk; one point is enough then. Made
/// from the target when the source's finds no room (without pins). Nothing when the pairs have
/// lines already, too few points, or the points cannot be joined so.
std::optional<FeaturePairs> join_feature_points(const Mesh& source, const Mesh& target, const FeaturePairs& features);

/// Whether an incremental re-solve from `reuse` (made with keep_state) with `features` keeps
/// reuse's source base domain, so that pins of its base vertices stay meaningful: the same source
/// features, or only feature points removed or added at its base vertices (the lines and the
/// features-file pins the same).
bool keeps_base_domain(const Correspondence& reuse, const FeaturePairs& features);

/// The position of a target surface point.
Vec3 surface_position(const Mesh& mesh, SurfacePoint p);

/// The regions (source base faces) holding a refined target triangle that is not positive in its
/// layout: where the map folds (none when CorrespondStats::flipped is 0). Sorted.
std::vector<std::uint32_t> flipped_regions(const Correspondence& c);
/// Throws SolverError, saying where and what to do, when the map folds or leaves source vertices
/// unmapped (CorrespondStats::flipped or unmapped): such a map is no bijection, and nothing may be
/// built on it.
void require_bijection(const Correspondence& c);

/// A map whose traced paths refine the target to more than this many faces per face of both inputs
/// is far more distorted than a map of similar shapes (about 0.6; docs/morph.md, "Turning round").
inline constexpr std::size_t kDistortedRefinement = 4;

/// The correspondence of a pair made whichever way maps it (M is a bijection: its inverse serves as
/// well): from source to target, or from target to source when that way fails (a SolverError, or a
/// map that folds) or is far more distorted (kDistortedRefinement) and the other way round is less
/// so. `correspondence` is then from target to source: its MAPS is the target's, its `inverse` is M
/// on the source's vertices, its alignment maps the target into the source's frame. Not for pins or
/// reused state (they belong to the source's base domain). When neither way maps the pair: the
/// first way's map if it was made (one that folds: require_bijection says where), else throws as
/// correspond() does, with the first way's message.
struct EitherWay {
  Correspondence correspondence;
  bool reversed = false;
  std::string why;            // when reversed: why not from source to target
  double seconds_first = 0;   // the time the way from source to target took
  /// When reversed because the map from source to target was far more distorted (not failed):
  /// that map, to fall back on when the reversed one's metamesh is not certified or far larger
  /// than the estimate (run_morph).
  std::optional<Correspondence> first_way;
};
/// correspond() of the pair the other way round, from target to source: the target's MAPS (of the
/// default size: options.maps.base_size is the source's), the features' sides exchanged (no pins).
Correspondence correspond_turned_round(const Mesh& source, const Mesh& target, const FeaturePairs& features, const CorrespondOptions& options = {});
EitherWay correspond_either_way(const Mesh& source, const Mesh& target, const FeaturePairs& features, const CorrespondOptions& options = {});

/// Each refined target vertex as a point of the target surface (its target face and weights).
std::vector<SurfacePoint> refined_vertex_points(const TargetEmbedding& te);

}  // namespace meshmorph
