// MAPS: the multiresolution adaptive parameterization of a mesh over a coarse base domain
// (Lee, Sweldens, Schröder, Cowsar, Dobkin 1998; paper §3.1). Feature points become base vertices,
// feature lines and boundary loops become chains of base edges.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/mesh/mesh.h"

namespace meshmorph {

/// A path of mesh edges given by its vertices (Mesh vertex ids, not file ids). A closed line repeats
/// its first vertex at the end.
struct FeatureLine {
  std::vector<std::uint32_t> vertices;
  std::string name;
};

/// The features of one mesh: points that must be base vertices, lines that must be base chains.
struct Features {
  std::vector<std::uint32_t> points;   // Mesh vertex ids
  std::vector<std::string> point_names;  // same size as points, or empty
  std::vector<FeatureLine> lines;
};

/// A point of the base domain: a base face and barycentric weights of its three corners.
struct BasePoint {
  std::uint32_t face = 0;
  Vec3 bary;  // weights of faces[face][0..2]; non-negative, summing to 1
};

/// The coarsest level of the hierarchy. Base vertices are fine vertices (positions unchanged).
struct BaseDomain {
  std::vector<std::uint32_t> vertex;                  // #B: the Mesh vertex each base vertex is
  std::vector<std::array<std::uint32_t, 3>> faces;  // #BF: counter-clockwise base vertex ids
  /// #B, or empty: where each base vertex is in the base domain's own geometry (its faces' shapes,
  /// the charts). Empty for a hierarchy: every base vertex at its fine vertex. A base vertex
  /// inserted afterwards (insert_base_vertex, split_base_edge) sits where Π put it, on the face or
  /// edge it split, so that the charts stay as they were; the others stay at their fine vertices.
  std::vector<Vec3> position;
  Vec3 at(const std::vector<Vec3>& fine, std::uint32_t b) const { return position.empty() ? fine[vertex[b]] : position[b]; }
};

struct MapsOptions {
  std::size_t base_size = 0;     // stop when a level has at most this many vertices; 0: default_base_size(); 1: as coarse as allowed
  double lambda = 0.5;           // priority weight of area against curvature (MAPS' λ)
  std::size_t max_valence = 16;  // vertices of higher valence are not removed at that level
  int smoothing_iterations = 3;  // MAPS' smoothing passes, kept only if they lower the distortion; 0: none
  /// The smoothing moves vertices across base edges too (lower distortion), not only within their
  /// base face. Off by default: the morph's metameshes come out larger with it (docs/maps.md).
  bool smooth_across_base_edges = false;
  std::function<void(std::size_t level, std::size_t vertices)> on_level;  // progress, after each level
};

/// Why removals were refused, over the whole hierarchy (a vertex can be refused on several levels).
struct MapsStats {
  std::vector<std::size_t> level_vertices;  // vertices per level, finest first
  std::size_t removed = 0;
  std::size_t refused_valence = 0;   // valence above max_valence
  std::size_t refused_flatten = 0;   // the flattening is not a valid chart (an angle a·θ >= π), or z^a draws a neighbour in past 1e-3
  std::size_t refused_retriangulation = 0;  // no valid constrained triangulation of the hole
  std::size_t refused_link = 0;      // a new edge exists already (the link condition)
  std::size_t refused_fold = 0;      // a fine triangle would fold in its base chart
  std::size_t refused_sliver = 0;    // a new face nearly flat in space, flatter than the old (kSliverQuality)
  std::size_t smoothing_moves = 0;   // parameter points moved by the smoothing (0 if it was not kept)
};

/// Π: every fine vertex as a point of the base domain, the base domain itself, and the hierarchy's
/// statistics. Π of a base vertex is a corner of one of its faces.
struct Parameterization {
  BaseDomain base;
  std::vector<BasePoint> point;  // #V: Π(v) for every Mesh vertex
  std::vector<std::int32_t> base_vertex_of;  // #V: the base vertex a Mesh vertex is, or -1
  MapsStats stats;
};

/// The default base size: 1/64 of the vertices, at least 100 and at most 2000 (on bunny00, 37.7k
/// vertices, it gives 589 base vertices at a mean angle distortion of 1.05; see docs/maps.md).
std::size_t default_base_size(std::size_t vertices);

/// Builds the MAPS hierarchy of `mesh`, keeping `features`; boundary loops act as feature lines.
/// Every removal is refused that would break the link condition, change the topology, fold the
/// flattening or invert a fine triangle in its base chart (see count_inverted_triangles).
/// Throws InputError for invalid features (see validate_features).
Parameterization build_maps(const Mesh& mesh, const Features& features = {}, const MapsOptions& options = {});

/// Throws InputError naming the feature (by name, else by index) when a point id is out of range or
/// repeated, a line is not a path of mesh edges, or two lines share a vertex other than a common end.
void validate_features(const Mesh& mesh, const Features& features);

/// How far Π is from an isometry, over the fine triangles (weights: their areas). For each triangle
/// the linear map J from the triangle to its base chart (both isometric) has singular values
/// σ1 >= σ2: the angle distortion is σ1/σ2 (1: conformal), the area distortion |log(det J / s)|,
/// with s the ratio of the base domain's total area to the mesh's (0: area-preserving up to scale).
struct Distortion {
  double angle_mean = 0, angle_p95 = 0, angle_max = 0;
  double area_mean = 0, area_p95 = 0, area_max = 0;
};
Distortion measure_distortion(const Mesh& mesh, const Parameterization& param);

/// One triangle's linear map J between two isometric 2D embeddings, and its weight (its area).
struct DistortionSample {
  double weight;
  double j00, j01, j10, j11;
};
/// The embedding of triangle (a, b, c) with a at 0 and b on the x axis: b = (l1, 0), c = (px, py).
struct TriangleFrame {
  double l1 = 0, px = 0, py = 0;
};
TriangleFrame triangle_frame(Vec3 a, Vec3 b, Vec3 c);
/// J mapping the triangle of `from` onto the triangle whose edges b - a, c - a are e1, e2.
DistortionSample linear_map(const TriangleFrame& from, Vec2 e1, Vec2 e2);
/// Angle distortion σ1/σ2 and area distortion |log(det J / s)| (s: the weighted mean of det J) as
/// weighted mean, 95th percentile and maximum (a degenerate J counts as angle distortion 1e300);
/// without `percentiles` only the means (no sorting).
Distortion summarize_distortion(const std::vector<DistortionSample>& samples, bool percentiles = true);

/// The number of fine triangles that are inverted, degenerate or overlapping others in their
/// base-domain chart: a triangle counts when its chart orientation is not positive, when its
/// chart holds a base vertex strictly inside, or when at one of its corners the fine triangles'
/// angles do not add up to the base domain's angle there (they wind around it more than once). The
/// chart of a fine triangle is the isometric unfolding of the base faces its corners lie in: one
/// face's own plane, or the fan around a base vertex common to all of them unfolded along the
/// shortest arc that holds them, every face of the arc holding a corner (../shared/DESIGN.md,
/// "Charts"). A triangle with no such chart counts as inverted. 0 for a valid parameterization.
std::size_t count_inverted_triangles(const Mesh& mesh, const Parameterization& param);

/// Makes fine vertex v a base vertex without a new hierarchy (the editor adding a feature point):
/// the base face holding Π(v) is split in three at Π(v), v becomes base vertex #B (appended; the
/// others keep their ids), the split face keeps its index for its first third and the other two
/// are appended, and the points in it are re-expressed in the third holding them. Π itself does
/// not move. False, with `param` unchanged, when v is a base vertex already, Π(v) lies on a base
/// edge, or the new charts would invert a fine triangle (count_inverted_triangles is not 0).
bool insert_base_vertex(const Mesh& mesh, Parameterization& param, std::uint32_t v);

/// Makes fine vertex v, whose Π(v) lies on base edge p-q, a base vertex by splitting that edge
/// there (the editor shortening a feature line: its new end lies on the line's base chain): each
/// face at the edge is split in two, v becomes base vertex #B (appended), each split face keeps its
/// index for its half at p and the halves at q are appended, and the points in the faces are
/// re-expressed in the half holding them. Π does not move. False, with `param` unchanged, when v is
/// a base vertex already, Π(v) is not on a base edge, or the new charts would invert a fine
/// triangle. `p` and `q` get the edge's ends when given.
bool split_base_edge(const Mesh& mesh, Parameterization& param, std::uint32_t v, std::uint32_t* p = nullptr, std::uint32_t* q = nullptr);

/// Whether fine vertex x lies on base edge a-b (Π(x) strictly inside it; false for a base vertex).
bool on_base_edge(const Parameterization& param, std::uint32_t x, std::uint32_t a, std::uint32_t b);
/// Whether a path of fine vertices is a chain of base edges: its ends are base vertices, and every
/// vertex between two consecutive base vertices on it lies on the base edge joining them.
bool is_base_chain(const Parameterization& param, const std::vector<std::uint32_t>& path);
/// Makes a path of mesh edges a chain of base edges without a new hierarchy (the editor
/// lengthening or redrawing a feature line): every vertex of it that is not a base vertex, or
/// that lies between two base vertices of it not joined along a base edge, becomes one (the base
/// face split in three at it, or the base edge it lies on split in two; appended as
/// insert_base_vertex and split_base_edge do, where Π put it; a vertex within 1e-9 in weight of a
/// base edge is put on it); where its fine edges to base vertices are not base edges (and, in a
/// second try when the first leaves invalid charts, where a fine neighbour lies in a face across
/// its star), the base edge between is flipped (its two faces keep their indices; never an edge
/// of a chain of `keep`'s lines or of the path). Fine triangles then left without a valid chart
/// are repaired round by round (at most 16) by the move that leaves fewest — another flip at their
/// corners' faces, or one of their corners made a base vertex too — or, where none leaves fewer,
/// up to six times by one that leaves as many. Π does not move (but for those snapped weights).
/// False, with `param` unchanged, when some triangle stays invalid (count_inverted_triangles),
/// the path is not a chain, or a chain of `keep` would break; true at once for a chain already.
/// A path of one vertex makes it a base vertex.
bool make_base_chain(const Mesh& mesh, Parameterization& param, const std::vector<std::uint32_t>& path, const Features& keep = {});
}  // namespace meshmorph
