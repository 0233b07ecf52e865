// The morph (paper §5): P(θ) = (1 − θ)·P_s + θ·P_t over the metamesh, θ = 0 the source, θ = 1 the
// target, and the temporal schedule θ(t) for t in [0, 1]. See docs/morph.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/io/gltf.h"
#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

/// θ(t): linear (θ = t), cosine (½ − ½ cos πt: eases in and out) or keyframes t:θ joined by a
/// monotone cubic (Fritsch–Carlson: smooth, and never overshoots between keys).
struct Schedule {
  enum class Kind { linear, cosine, keyframes } kind = Kind::linear;
  std::vector<std::array<double, 2>> keys;  // keyframes: (t, θ), t strictly increasing in [0, 1]
  std::vector<double> slopes;               // keyframes: dθ/dt at each key
  double theta(double t) const;
  std::string describe() const;
};

/// Parses "linear", "cosine" or "keyframes:t:θ,t:θ,..." (at least two keys, t increasing in [0, 1],
/// θ in [0, 1]). Throws InputError with the reason.
Schedule parse_schedule(std::string_view text);

/// Spatial control (paper §5, θ(t, i)): a region of the source, weights w in [0, 1] per source
/// vertex, runs ahead of the rest by `lead` of the animation's time (behind when lead < 0). Vertex i
/// follows the schedule S delayed by d_i: θ_i(t) = S(clamp((t − d_i) / (1 − |lead|), 0, 1)) with
/// d_i = |lead|·(1 − w_i) for lead > 0 and |lead|·w_i for lead < 0, so every vertex is at the
/// source at t = 0 and at the target at t = 1, and a smooth w gives a smooth transition band.
struct SpatialControl {
  std::vector<double> weight;  // #V_s
  double lead = 0.5;           // in (−1, 1)
};

/// Region weights: 1 within `radius` of the seed vertices (shortest paths along mesh edges),
/// falling to 0 at radius + band by a smoothstep.
std::vector<double> region_weights(const Mesh& mesh, const std::vector<std::uint32_t>& seeds, double radius, double band);

/// Parses a spatial control: comma-separated key=value, one of `feature=NAME` (a source feature
/// point of `features`), `vertices=FILE` (source vertex ids, file order, whitespace separated) or
/// `weights=FILE` (one weight in [0, 1] per source vertex, file order), with `radius=R`, `band=B`
/// (both as fractions of the source's bounding box diagonal; defaults 0.1 and 0.1, radius 0 for
/// vertices) and `lead=L` (default 0.5; negative: later). Throws InputError naming what is wrong.
SpatialControl parse_spatial(std::string_view text, const Mesh& source, const Features& features);

/// θ of every metamesh vertex at time t (the temporal schedule alone when spatial is null).
std::vector<double> vertex_theta(const Metamesh& m, const Mesh& source, const Schedule& schedule, const SpatialControl* spatial, double t);

/// The metamesh at θ, one value for all vertices or one per vertex.
std::vector<Vec3> morph_positions(const Metamesh& m, double theta);
std::vector<Vec3> morph_positions(const Metamesh& m, const std::vector<double>& theta);

/// Per-vertex colours of the metamesh on one side (interpolated in the input face of each point),
/// or empty when that input has none.
std::vector<Color> side_colors(const Mesh& mesh, const std::vector<SurfacePoint>& points);

/// The colours of a morph at P_s and P_t: each side's own, or the other side's where one has none;
/// both empty when neither input has colours.
std::pair<std::vector<Color>, std::vector<Color>> morph_colors(const Metamesh& m, const Mesh& source, const Mesh& target);

/// Colours blended per vertex by θ.
std::vector<Color> blend_colors(const std::vector<Color>& a, const std::vector<Color>& b, const std::vector<double>& theta);

/// A morph that also turns the source onto the target (`meshmorph morph --rigid`), for inputs in
/// different poses or frames (cow.off faces +x, bull.off −x: the linear morph passes through a
/// collapsed middle). The shape morphs in the target's frame, (1 − θ_i)·A(P_s) + θ_i·P_t with A the
/// correspondence's alignment, carried by the pose at(θ): A⁻¹ at θ = 0, the identity at θ = 1 —
/// the rotation slerped, the scale and the pivot (the target's bounding-box centre, which A⁻¹
/// sends into the source's pose) moved linearly.
struct RigidMorph {
  Similarity alignment;  // source -> target frame
  Vec3 pivot;
  /// The pose at θ, as y -> scale · rotation · y + translation.
  Similarity at(double theta) const;
};

/// Frame positions of a rigid morph at time t: the shape for per-vertex θ carried by the pose at
/// the schedule's θ(t); exactly P_s where every θ is 0 at t = 0, P_t where every θ is 1 at t = 1.
std::vector<Vec3> rigid_morph_positions(const Metamesh& m, const RigidMorph& r, const std::vector<double>& theta, double pose_theta);

/// The .glb content of a morph: the metamesh at P_s with normals; without spatial control one
/// target (P_t) and the schedule sampled over `duration` seconds (2 keys for linear, 61
/// otherwise); with it, 16 keyframe targets (the shapes at t = k/16) and weights that pass from
/// one to the next. With `rigid`: the metamesh at A(P_s) (normals turned with it), the targets in
/// the target's frame, and the node's pose animated over the same keys (61 at least without
/// spatial control).
MorphGlb morph_glb(const Metamesh& m, const Mesh& source, const Mesh& target, const Schedule& schedule, const SpatialControl* spatial,
                   double duration, std::string name, std::string target_name, const RigidMorph* rigid = nullptr);

/// Area-weighted vertex normals (unit; zero for a vertex in no face of non-zero area).
std::vector<Vec3> vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<std::uint32_t, 3>>& faces);

}  // namespace meshmorph
