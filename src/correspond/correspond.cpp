#include "meshmorph/correspond/correspond.h"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "align.h"
#include "closest_point.h"
#include "disk.h"
#include "geodesic.h"
#include "meshmorph/errors.h"
#include "meshmorph/geometry/barycentric.h"
#include "meshmorph/geometry/grid_cover.h"
#include "meshmorph/geometry/predicates.h"
#include "refined_mesh.h"
#include "sphere.h"
#include "state.h"

namespace meshmorph {
namespace {

// Vertex v as a surface point: unit weight at v in a face around it.
SurfacePoint vertex_point(const Mesh& m, std::uint32_t v) {
  const HalfedgeMesh& t = m.topology;
  const Halfedge h = t.halfedge(Vertex(v));
  const Face f = t.face(t.is_boundary(h) ? HalfedgeMesh::opposite(h) : h);
  const auto c = t.face_vertices(f);
  return {f.idx, {c[0].idx == v ? 1.0 : 0.0, c[1].idx == v ? 1.0 : 0.0, c[2].idx == v ? 1.0 : 0.0}};
}

// The same source vertices pinned by the features file (MAPS keeps them as base vertices).
bool same_pinned_vertices(const FeaturePairs& a, const FeaturePairs& b) {
  if (a.pins.size() != b.pins.size()) return false;
  for (std::size_t i = 0; i < a.pins.size(); ++i)
    if (a.pins[i].source_vertex != b.pins[i].source_vertex) return false;
  return true;
}


// Whether a parameterization made for the features `kept` serves `now` as well: the same lines and
// features-file pins, and every feature point of `now` a base vertex of it.
// (`missing`: how many of them may be no base vertex.)
bool maps_keeps(const Parameterization& param, const FeaturePairs& kept, const FeaturePairs& now, std::size_t missing = 0) {
  if (kept.source.lines.size() != now.source.lines.size() || !same_pinned_vertices(kept, now)) return false;
  for (std::size_t i = 0; i < now.source.lines.size(); ++i)
    if (kept.source.lines[i].vertices != now.source.lines[i].vertices) return false;
  const auto absent = std::count_if(now.source.points.begin(), now.source.points.end(),
                                    [&](std::uint32_t v) { return v >= param.base_vertex_of.size() || param.base_vertex_of[v] < 0; });
  return static_cast<std::size_t>(absent) <= missing;
}

// The base edge that fine vertex x lies on (Π(x) strictly inside it), as its two base vertices;
// false when x is a base vertex or inside a base face.
bool base_edge_of(const Parameterization& param, std::uint32_t x, std::uint32_t& a, std::uint32_t& b) {
  if (param.base_vertex_of[x] >= 0) return false;
  const BasePoint& p = param.point[x];
  int zero = -1;
  for (int k = 0; k < 3; ++k)
    if (p.bary[k] == 0) {
      if (zero >= 0) return false;
      zero = k;
    }
  if (zero < 0) return false;
  a = param.base.faces[p.face][(zero + 1) % 3], b = param.base.faces[p.face][(zero + 2) % 3];
  return true;
}

// The ends of a changed source line that are no base vertices of `param` but lie on a base edge
// that the line runs along from its nearest base vertex inward: where the line was shortened,
// they are split into the kept MAPS (split_base_edge), after which the line is a chain of it
// (is_base_chain). False when the line cannot become a chain that way (its inner vertices off the
// base edges, an end inside a base face, no base vertex on it).
bool ends_to_split(const Parameterization& param, const std::vector<std::uint32_t>& path, std::vector<std::uint32_t>& ends) {
  if (path.size() < 2) return false;
  std::size_t first = path.size(), last = 0;
  for (std::size_t i = 0; i < path.size(); ++i)
    if (param.base_vertex_of[path[i]] >= 0) first = std::min(first, i), last = i;
  if (first == path.size()) return false;
  for (const bool front : {true, false}) {
    const std::size_t inner = front ? first : last;
    const std::uint32_t end = front ? path.front() : path.back();
    if (param.base_vertex_of[end] >= 0) continue;
    std::uint32_t a = 0, b = 0;
    if (!base_edge_of(param, end, a, b)) return false;
    const auto in = static_cast<std::uint32_t>(param.base_vertex_of[path[inner]]);
    if (a != in && b != in) return false;
    // Every vertex from the end to the inner base vertex on that edge.
    const std::uint32_t other = a == in ? b : a;
    for (std::size_t j = front ? 0 : inner + 1; j < (front ? inner : path.size()); ++j)
      if (!on_base_edge(param, path[j], in, other)) return false;
    ends.push_back(end);
  }
  return true;
}

// Whether a parameterization made for the features `kept` can serve `now`, whose lines changed on
// the source side: the same feature points and pins. Each changed line is either a chain of it
// once the base edges at its ends are split (`ends`, ends_to_split: a shortened line), or is to be
// made one by inserting base vertices and flipping base edges (`to_chain`, make_base_chain: a line
// lengthened or drawn anew), which the local re-solve tries.
bool maps_keeps_for_lines(const Parameterization& param, const FeaturePairs& kept, const FeaturePairs& now, std::vector<std::uint32_t>& ends,
                          std::vector<std::size_t>& to_chain) {
  ends.clear();
  to_chain.clear();
  if (kept.source.lines.size() != now.source.lines.size() || kept.source.points != now.source.points || !same_pinned_vertices(kept, now)) return false;
  bool changed = false;
  for (std::size_t i = 0; i < now.source.lines.size(); ++i) {
    const auto& line = now.source.lines[i].vertices;
    if (kept.source.lines[i].vertices == line) continue;
    changed = true;
    if (std::vector<std::uint32_t> e; ends_to_split(param, line, e)) ends.insert(ends.end(), e.begin(), e.end());
    else to_chain.push_back(i);
  }
  return changed;
}

// At most this many feature points added at once at vertices that are no base vertices are
// inserted into a kept MAPS (the editor's re-solve); more make MAPS anew.
constexpr std::size_t kMaxInserted = 4;

// Region embedding systems up to this many unknowns are solved by a dense LU, larger ones by the
// sparse LU.
constexpr int kDenseEmbedding = 160;

using detail::RefinedMesh;
constexpr std::uint32_t none = RefinedMesh::none;

// The point of a polyline nearest to x: its squared distance, and where it is (k + f: a share f
// of the way along segment k).
struct PolylinePoint {
  double d2 = 1e300, at = 0;
};
PolylinePoint nearest_on_polyline(const std::vector<Vec3>& line, Vec3 x) {
  PolylinePoint out;
  for (std::size_t k = 0; k + 1 < line.size(); ++k) {
    const Vec3 a = line[k], d = line[k + 1] - a;
    const double l2 = squared_norm(d);
    const double f = l2 > 0 ? std::clamp(dot(x - a, d) / l2, 0.0, 1.0) : 0;
    const double dist = squared_norm(a + f * d - x);
    if (dist < out.d2) out.d2 = dist, out.at = double(k) + f;
  }
  return out;
}

// The arc length along polyline `line` (its vertices' arcs `arc`, one per point) of its point
// nearest to x.
double arc_of_nearest(const std::vector<Vec3>& line, const std::vector<double>& arc, Vec3 x) {
  const double at = nearest_on_polyline(line, x).at;
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(at), line.size() - 2);
  return arc[k] + (at - double(k)) * (arc[k + 1] - arc[k]);
}

// Area-weighted vertex normals (not normalized).
std::vector<Vec3> vertex_normals(const Mesh& m) {
  std::vector<Vec3> n(m.positions.size());
  for (Face f : m.topology.faces()) {
    const Vec3 a = m.face_vector_area(f);
    for (Vertex v : m.topology.face_vertices(f)) n[v.idx] += a;
  }
  return n;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Arc length positions along a polyline of mesh vertices (closed: one more step back to the start).
std::vector<double> arc_lengths(const Mesh& m, const std::vector<std::uint32_t>& poly, bool closed) {
  std::vector<double> s(poly.size() + (closed ? 1 : 0), 0.0);
  for (std::size_t i = 1; i < s.size(); ++i) s[i] = s[i - 1] + norm(m.positions[poly[i % poly.size()]] - m.positions[poly[i - 1]]);
  return s;
}

// The source base domain's graph: edges and the counter-clockwise rotation at every base vertex.
struct BaseGraph {
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::unordered_map<std::uint64_t, std::uint32_t> edge_of;
  std::vector<std::vector<std::uint32_t>> rotation;
  std::uint32_t edge(std::uint32_t a, std::uint32_t b) const {
    const auto it = edge_of.find(edge_key(a, b));
    return it == edge_of.end() ? none : it->second;
  }
  std::size_t rotation_index(std::uint32_t a, std::uint32_t b) const {
    const auto& r = rotation[a];
    return static_cast<std::size_t>(std::find(r.begin(), r.end(), b) - r.begin());
  }
};

BaseGraph base_graph(const BaseDomain& base) {
  BaseGraph g;
  const HalfedgeMesh hm = HalfedgeMesh::from_triangles(base.vertex.size(), base.faces);
  g.rotation.resize(base.vertex.size());
  std::vector<Vertex> ring;
  for (Vertex v : hm.vertices()) {
    hm.ring(v, ring);
    for (Vertex w : ring) g.rotation[v.idx].push_back(w.idx);
  }
  for (const auto& f : base.faces)
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t a = f[i], b = f[(i + 1) % 3];
      if (g.edge_of.emplace(edge_key(a, b), static_cast<std::uint32_t>(g.edges.size())).second) g.edges.push_back({a, b});
    }
  return g;
}

// A chain: a run of source base vertices along a feature line or boundary loop, and the target
// polyline it maps onto, matched by arc length between anchors.
struct Chain {
  std::vector<std::uint32_t> source, target;  // fine vertex polylines
  bool closed = false;
  std::vector<std::pair<double, double>> anchors;  // (source arc, target arc), increasing source arc
  std::string name;
};

// Where arc position s of the source maps on the target, piecewise linearly between anchors.
double map_arc(const Chain& c, double s, double ls, double lt) {
  const auto& a = c.anchors;
  if (!c.closed) {
    for (std::size_t i = 0; i + 1 < a.size(); ++i)
      if (s <= a[i + 1].first || i + 2 == a.size()) {
        const double d = a[i + 1].first - a[i].first;
        const double u = d > 0 ? (s - a[i].first) / d : 0;
        return a[i].second + u * (a[i + 1].second - a[i].second);
      }
    return a.front().second;
  }
  // Closed: anchors sorted by source arc; the last wraps to the first.
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto& p = a[i];
    auto q = a[(i + 1) % a.size()];
    double qs = q.first, qt = q.second;
    if (i + 1 == a.size()) qs += ls;
    while (qt <= p.second) qt += lt;
    double ss = s;
    if (ss < p.first) ss += ls;
    if (ss >= p.first && ss <= qs) {
      const double u = qs > p.first ? (ss - p.first) / (qs - p.first) : 0;
      return std::fmod(p.second + u * (qt - p.second), lt);
    }
  }
  return std::fmod(s - a[0].first + a[0].second + 10 * lt, lt);
}

// The volume a closed mesh encloses, signed: positive when its faces turn outward.
double signed_volume(const Mesh& m) {
  double v = 0;
  for (Face f : m.topology.faces()) {
    const auto c = m.topology.face_vertices(f);
    v += dot(m.positions[c[0].idx], cross(m.positions[c[1].idx], m.positions[c[2].idx]));
  }
  return v / 6;
}

// The traced paths refined the target past CorrespondOptions::max_refined_vertices.
struct RefinementBudget : SolverError {
  using SolverError::SolverError;
};

class Builder {
 public:
  Builder(const Mesh& source, const Mesh& target, const FeaturePairs& features, const std::vector<Pin>& pins,
          const CorrespondOptions& options, Correspondence& out)
      : s_(source), t_(target), target_diagonal_(target.bounding_box().diagonal()), features_(features), pins_(pins), options_(options), out_(out) {}

  void run();

 private:
  void full_solve();
  bool resolve_locally();
  bool feature_changes(std::vector<Pin>& moved, std::vector<std::uint32_t>& added, std::vector<std::uint32_t>& removed,
                       std::vector<std::array<std::uint32_t, 2>>& inserted, std::vector<std::size_t>& moved_lines,
                       std::vector<std::uint32_t>& moved_loops) const;
  Chain line_chain(std::size_t i) const;
  bool move_chain(const Chain& c, std::size_t line, std::vector<char>& dirty, const std::vector<std::uint32_t>& released = {});
  std::vector<std::pair<double, std::uint32_t>> refined_on_edge(std::uint32_t a, std::uint32_t b) const;
  bool insert_vertex(std::uint32_t v, std::uint32_t w, std::vector<char>& dirty);
  void clear_path(std::uint32_t e, std::vector<char>& dirty);
  void mark_near_link(const std::vector<char>& star, const std::vector<char>& centre);
  bool trace_spokes(std::uint32_t b, std::uint32_t rerouted);
  bool trace_shortest_first(const std::vector<std::uint32_t>& edges);
  std::uint32_t path_through(std::uint32_t w, const std::vector<std::uint32_t>& edges) const;
  bool same_feature_targets() const;
  bool move_image(const Pin& pin, std::vector<char>& dirty);
  bool split_line_end(std::uint32_t v, std::vector<char>& dirty);
  bool chain_line(std::size_t line, std::vector<char>& dirty);
  std::vector<std::uint32_t> edges_gone(const Parameterization& param) const;
  bool trace_untraced(bool& any);
  void adopt_split(Parameterization param, const std::vector<std::uint32_t>& gone, std::vector<char>& dirty);
  void save_state();
  void copy_refined_out();
  std::uint32_t locate(SurfacePoint p);
  std::uint32_t locate(SurfacePoint p, Vec3& bw);
  void stage(std::string_view name) { if (options_.on_stage) options_.on_stage(name); }
  void poll() { if (options_.poll) options_.poll(); }
  void check_topology() const;
  void align();
  void build_chains();
  void place_chain(const Chain& c);
  std::uint32_t insert_point(SurfacePoint p, bool exact = false);
  void place_images();
  void relax(const std::vector<char>& free, std::vector<Vec3>& x, std::vector<SurfacePoint>& at);
  void relax_on_surface(const std::vector<char>& free, const std::vector<std::vector<double>>& weight, std::vector<Vec3>& x,
                        std::vector<SurfacePoint>& at);
  void ensure_room();
  void ensure_room(std::uint32_t b);
  Vec2 layout_corner(std::uint32_t f, int k) const;
  Vec2 layout_copy(std::uint32_t v, Vec2 p) const;
  bool insert_disk_path(std::uint32_t e);
  void insert_disk_paths();
  void split_chords(const std::vector<std::uint32_t>& around);
  std::vector<std::uint32_t> sector(std::uint32_t b, std::uint32_t toward);
  void build_guide(std::uint32_t e);
  bool trace(std::uint32_t e);
  void record_path(std::uint32_t e, std::vector<std::uint32_t> path);
  void mark_near(std::uint32_t e);
  SurfacePoint refined_point(std::uint32_t v) const;
  bool trace_or_refine(std::uint32_t e);
  void trace_all();
  std::vector<double> edge_parameter(std::uint32_t e) const;
  std::vector<std::uint32_t> assign_regions() const;
  void embed();
  void embed_regions(const std::vector<std::vector<std::uint32_t>>& faces_of, const std::vector<char>* only);
  void count_flipped();
  void dense_map(const std::vector<char>* only = nullptr);

  const Mesh& s_;
  const Mesh& t_;
  double target_diagonal_;
  const FeaturePairs& features_;
  std::vector<Pin> pins_;  // (renumbered when MAPS is made anew from a reused result's: full_solve)
  const CorrespondOptions& options_;
  Correspondence& out_;

  const detail::CorrespondState* reused_ = nullptr;  // the reused result's state, when it fits
  bool kept_maps_ = false;  // reusing a MAPS made for more feature points (incremental)
  // Feature points added at vertices that are no base vertices, whose local re-solve failed: the
  // full solve splits them into the kept MAPS (when the splits are valid) rather than making it anew.
  std::vector<std::uint32_t> split_points_;
  bool split_maps_ = false;  // the full solve runs on the kept MAPS with those splits
  // Lines changed on the source side that a kept MAPS still holds as chains once the base edges at
  // these ends are split (the editor shortening a line), or that base vertices inserted into it
  // make chains of (lengthened, drawn anew: lines_to_chain_): re-solved locally, or MAPS anew.
  bool source_lines_changed_ = false;
  std::vector<std::uint32_t> line_ends_;
  std::vector<std::size_t> lines_to_chain_;
  std::shared_ptr<const detail::ClosestPoint> closest_;
  std::shared_ptr<const Parameterization> source_param_;     // a copy of out_.source_param that source_index_ refers to
  std::shared_ptr<const ParameterizationIndex> source_index_;
  std::shared_ptr<const detail::ClosestPoint> source_closest_;
  std::vector<Vec3> source_normal_, target_normal_;  // per vertex (area weighted)
  // A source direction in the target's frame, facing the way the target's faces do; and back.
  Vec3 to_target_normal(Vec3 n) const {
    const Vec3 d = apply_similarity(out_.alignment, n) - apply_similarity(out_.alignment, Vec3{});
    return out_.stats.target_reversed ? -1.0 * d : d;
  }
  Vec3 to_source_normal(Vec3 n) const {
    const Vec3 d = detail::apply_inverse(out_.alignment, n + out_.alignment.translation);
    return out_.stats.target_reversed ? -1.0 * d : d;
  }
  std::vector<std::vector<Vec3>> guide_;  // per base edge: the source base edge projected onto the target
  // The initial M0 through spherical charts of both base domains (closed genus 0 shapes that ICP
  // cannot bring together): the target's MAPS, its chart, and each source base vertex's direction.
  bool sphere_ = false;
  // The second placement of M0 after the first start's paths ran out of the refinement budget or
  // its map folded: from the closest points, relaxed (CorrespondStats::retried).
  bool retry_ = false;
  // The first placement for dissimilar closed shapes whose feature lines cut both into one disk
  // (a tree on a sphere): both cut open along the lines and laid out in it (detail::CutGraphDisk).
  bool disk_ = false;
  bool skip_disk_ = false;  // the disk start failed: the spherical one next, then the second placement
  std::optional<detail::CutGraphDisk> disk_source_, disk_target_;
  std::uint32_t disk_cells_ = 0;
  std::vector<std::vector<std::uint32_t>> disk_cell_faces_;  // per cell of a grid over the disk: the target faces there
  bool place_by_disk(const std::vector<char>& free, std::vector<Vec3>& x, std::vector<SurfacePoint>& at);
  SurfacePoint from_disk(Vec2 p) const;
  bool retry_again();
  std::string start_name() const;

  static constexpr int kRetryRelaxIterations = 30;
  void retried(const std::string& why) {
    out_.stats.retried += (out_.stats.retried.empty() ? "" : "; then ") + why + (retry_ ? ": placed again from the closest points, relaxed" : ": placed again without the disk");
  }
  // A re-solve of a map the disk start made (its state keeps no disk): guides are chords between the images.
  bool chord_guides_ = false;
  int relax_iterations() const { return retry_ ? std::max(options_.relax_iterations, kRetryRelaxIterations) : options_.relax_iterations; }
  std::shared_ptr<const detail::TargetSphere> target_sphere_;
  std::vector<Vec3> sphere_image_;
  SurfacePoint from_sphere(Vec3 y) const;
  Vec3 sphere_direction(SurfacePoint p) const;
  bool place_by_sphere(const std::vector<char>& free, std::vector<Vec3>& x, std::vector<SurfacePoint>& at);
  std::unique_ptr<RefinedMesh> r_;
  BaseGraph g_;
  std::vector<Chain> chains_;
  std::vector<std::uint32_t> image_;        // per base vertex: refined vertex, or none
  std::vector<char> blocked_;               // per refined vertex: 1 image, 2 path interior
  std::vector<char> near_;                  // per refined vertex: next to a path (paths keep apart)
  std::unordered_set<std::uint64_t> path_edges_;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> first_steps_;  // per base vertex: (refined neighbour, base neighbour)
  std::vector<std::vector<std::uint32_t>> paths_;  // per base edge
  std::vector<char> traced_;
  std::vector<char> fixed_;            // per base vertex: placed by a feature, a chain or a features-file pin
  std::vector<char> guided_;           // per region: embedded toward the closest-point guide
  std::vector<std::uint32_t> region_;  // per refined face: its region (after embedding, or as the reused result left it)
  std::vector<std::vector<double>> edge_t_;  // per base edge: edge_parameter() of its path
  std::vector<std::vector<double>> forced_t_;  // per base edge along a chain: its path's parameters from Π_s; from the disk's segment exactly: along it (else empty)
  // Dijkstra scratch
  std::vector<double> dist_;
  std::vector<std::uint32_t> prev_, stamp_;
  std::uint32_t round_ = 0;
};

void Builder::check_topology() const {
  const int xs = euler_characteristic(s_), xt = euler_characteristic(t_);
  const auto ls = boundary_loops(s_).size(), lt = boundary_loops(t_).size();
  if (ls != lt)
    throw TopologyError("source has " + std::to_string(ls) + " boundary loops, target has " + std::to_string(lt) + ": a correspondence needs the same number");
  if (xs != xt)
    throw TopologyError("source has Euler characteristic " + std::to_string(xs) + ", target has " + std::to_string(xt) +
                        ": a correspondence needs the same genus");
  if (features_.source.points.size() != features_.target.points.size() || features_.source.lines.size() != features_.target.lines.size())
    throw InputError("", 0, "feature pairs: source and target have different numbers of points or lines");
}

void Builder::align() {
  auto t0 = std::chrono::steady_clock::now();
  stage("align");
  if (!closest_) closest_ = std::make_shared<const detail::ClosestPoint>(t_);
  std::vector<Vec3> from, to;
  for (std::size_t i = 0; i < features_.source.points.size(); ++i) {
    from.push_back(s_.positions[features_.source.points[i]]);
    to.push_back(t_.positions[features_.target.points[i]]);
  }
  Similarity start;
  // (A reused result of other feature targets is aligned anew, the features take part — unless
  // incremental, the editor's re-solve, which keeps what it can: a dragged target moves it little.)
  if (options_.reuse && ((options_.incremental && (reused_ || split_maps_)) || same_feature_targets())) {
    start = options_.reuse->alignment;
    out_.stats.alignment = options_.reuse->stats.alignment;
    out_.stats.icp_rms = options_.reuse->stats.icp_rms;
    out_.stats.icp_iterations = 0;
  } else if (!options_.align) {
    out_.stats.alignment = "none";
  } else {
    if (from.size() >= 3) {
      start = detail::procrustes(from, to);
      out_.stats.alignment = "procrustes+icp";
    } else {
      // The meshes as given, or their principal axes: whichever ICP takes closer. As given is
      // kept without trying the axes when its residual is below 0.1% of the target's diagonal:
      // the shapes then lie on one another, and no other pose fits better by more than that.
      // (800 points here change the choice on sphere -> cow, and the correspondence with it.)
      using Start = CorrespondOptions::AlignmentStart;
      const auto pca_start = [&] { return detail::icp(s_, t_, *closest_, detail::pca_alignment(s_, t_, *closest_), from, to, 10); };
      if (options_.alignment_start != Start::automatic) {  // one start alone: the morph's second try
        const bool given = options_.alignment_start == Start::as_given;
        start = (given ? detail::icp(s_, t_, *closest_, Similarity{}, from, to, 10) : pca_start()).transform;
        out_.stats.alignment = given ? "icp" : "pca+icp";
      } else {
        const auto as_given = detail::icp(s_, t_, *closest_, Similarity{}, from, to, 10);
        const bool fits = as_given.rms < 1e-3 * t_.bounding_box().diagonal();
        const auto from_pca = fits ? as_given : pca_start();
        // Residuals compared per unit of the aligned source's size: a source much smaller than the
        // target, left at its own scale, lies on it with a small residual however badly it covers
        // it (cylinder -> mannequin-devil, 15 times smaller: 0.40 as given against 1.36 at the
        // principal axes' scale of 11.3, whose map is the far better one).
        bool given = fits || as_given.rms / as_given.transform.scale <= from_pca.rms / from_pca.transform.scale;
        start = given ? as_given.transform : from_pca.transform;
        out_.stats.alignment = given ? "icp" : "pca+icp";
        // Neither makes the shapes lie on one another: the principal axes of the surfaces
        // (area-weighted) too, kept only when they do — within 0.5 % of the diagonal (a cow against
        // its remesh turned half round: 0.19 %, where the vertex averages, which follow the two
        // vertex densities, land 1.9 % off; different shapes: 1.1 % (bear -> bear_bis) and more).
        // Between different shapes a lower residual is no better map (sphere -> cow and homer ->
        // man grew by half with these axes), so they stay out.
        const double diagonal = t_.bounding_box().diagonal();
        if (!fits && std::min(as_given.rms, from_pca.rms) > 5e-3 * diagonal) {
          const auto by_area = detail::icp(s_, t_, *closest_, detail::pca_alignment(s_, t_, *closest_, true), from, to, 10);
          if (by_area.rms < 5e-3 * diagonal) start = by_area.transform, out_.stats.alignment = "area pca+icp";
        }
      }
    }
    // (Coarse to fine — 800 points, then 3000 — is faster but lands elsewhere enough to change the
    // correspondence of sphere -> cow a lot: the traced paths are sensitive to the alignment.)
    const auto r = detail::icp(s_, t_, *closest_, start, from, to, options_.icp_iterations, from.size() >= 3);
    start = r.transform;
    out_.stats.icp_rms = r.rms;
    out_.stats.icp_iterations = r.iterations;
  }
  out_.alignment = start;
  // Orientation: whether the target's faces turn the other way round from the source's. Closed
  // meshes say so themselves: the sign of the volume they enclose (the alignment is a proper
  // similarity, which keeps it). With a boundary, the target's normals at the aligned source's
  // faces should agree with theirs (which shapes this different may not: closed ones do not rely on
  // it, or the map of two outward meshes could come out mirrored and the morph turn inside out).
  if (boundary_loops(s_).empty() && boundary_loops(t_).empty()) {
    out_.stats.target_reversed = (signed_volume(s_) < 0) != (signed_volume(t_) < 0);
  } else {
    double agree = 0;
    const std::size_t step = std::max<std::size_t>(1, s_.topology.n_faces() / 2000);
    for (std::size_t f = 0; f < s_.topology.n_faces(); f += step) {
      const auto c = s_.topology.face_vertices(Face(static_cast<std::uint32_t>(f)));
      const Vec3 a = apply_similarity(start, s_.positions[c[0].idx]), b = apply_similarity(start, s_.positions[c[1].idx]),
                 d = apply_similarity(start, s_.positions[c[2].idx]);
      const SurfacePoint p = closest_->closest((a + b + d) / 3.0);
      agree += dot(normalized(cross(b - a, d - a)), normalized(t_.face_vector_area(Face(p.face))));
    }
    out_.stats.target_reversed = agree < 0;
  }
  r_ = std::make_unique<RefinedMesh>(t_, out_.stats.target_reversed);
  out_.stats.seconds_align = seconds_since(t0);
}

// Feature line i's chain: its source and target polylines, anchored at their ends.
Chain Builder::line_chain(std::size_t i) const {
  Chain c;
  c.source = features_.source.lines[i].vertices;
  c.target = features_.target.lines[i].vertices;
  c.name = features_.source.lines[i].name;
  const auto as = arc_lengths(s_, c.source, false), at = arc_lengths(t_, c.target, false);
  c.anchors = {{0.0, 0.0}, {as.back(), at.back()}};
  return c;
}

void Builder::build_chains() {
  const auto& fs = features_.source;
  const auto& ft = features_.target;
  for (std::size_t i = 0; i < fs.lines.size(); ++i) chains_.push_back(line_chain(i));
  auto ls = boundary_loops(s_), lt = boundary_loops(t_);
  if (out_.stats.target_reversed)
    for (auto& l : lt) std::reverse(l.begin(), l.end());
  // Pair loops: by the feature points on them, else one each, or by the nearest aligned centroid.
  auto centroid = [](const Mesh& m, const std::vector<std::uint32_t>& l) {
    Vec3 c;
    for (auto v : l) c += m.positions[v];
    return c / double(l.size());
  };
  auto loop_of = [](const std::vector<std::vector<std::uint32_t>>& loops, std::uint32_t v) {
    for (std::size_t j = 0; j < loops.size(); ++j)
      if (std::find(loops[j].begin(), loops[j].end(), v) != loops[j].end()) return j;
    return loops.size();
  };
  std::vector<std::size_t> pair(ls.size(), lt.size());
  std::vector<char> used(lt.size(), 0);
  for (std::size_t i = 0; i < fs.points.size(); ++i) {
    const std::size_t a = loop_of(ls, fs.points[i]), b = loop_of(lt, ft.points[i]);
    if ((a == ls.size()) != (b == lt.size())) throw InputError("", 0, "feature point " + std::to_string(i) + ": on a boundary on one side only");
    if (a == ls.size()) continue;
    if (pair[a] != lt.size() ? pair[a] != b : used[b])
      throw InputError("", 0, "feature point " + std::to_string(i) + ": pairs boundary loops that other feature points pair otherwise");
    pair[a] = b, used[b] = 1;
  }
  for (std::size_t i = 0; i < ls.size(); ++i) {
    if (pair[i] != lt.size()) continue;
    const Vec3 c = apply_similarity(out_.alignment, centroid(s_, ls[i]));
    std::size_t best = lt.size();
    double bd = 1e300;
    for (std::size_t j = 0; j < lt.size(); ++j)
      if (!used[j] && norm(centroid(t_, lt[j]) - c) < bd) bd = norm(centroid(t_, lt[j]) - c), best = j;
    if (best == lt.size()) throw InputError("", 0, "boundary loops: cannot pair the loops automatically");
    pair[i] = best, used[best] = 1;
  }
  for (std::size_t n = 0; n < ls.size(); ++n) {
    auto& l = ls[n];
    const std::size_t best = pair[n];
    Chain ch;
    ch.closed = true;
    ch.name = "boundary loop";
    // Start the source loop at a base vertex.
    const auto first = std::find_if(l.begin(), l.end(), [&](std::uint32_t v) { return out_.source_param.base_vertex_of[v] >= 0; });
    MM_ASSERT(first != l.end(), "a boundary loop without base vertices");
    std::rotate(l.begin(), first, l.end());
    ch.source = l;
    ch.target = lt[best];
    const auto as = arc_lengths(s_, ch.source, true), at = arc_lengths(t_, ch.target, true);
    // Anchors: paired feature points on the loop; else the target point nearest the start.
    for (std::size_t i = 0; i < fs.points.size(); ++i) {
      const auto si = std::find(ch.source.begin(), ch.source.end(), fs.points[i]);
      const auto ti = std::find(ch.target.begin(), ch.target.end(), ft.points[i]);  // (on the paired loop: above)
      if (si != ch.source.end()) ch.anchors.push_back({as[si - ch.source.begin()], at[ti - ch.target.begin()]});
    }
    if (ch.anchors.empty()) {
      const Vec3 q = apply_similarity(out_.alignment, s_.positions[ch.source[0]]);
      double bd2 = 1e300, arc = 0;
      for (std::size_t k = 0; k < ch.target.size(); ++k) {
        const Vec3 a = t_.positions[ch.target[k]], b = t_.positions[ch.target[(k + 1) % ch.target.size()]];
        const double len = norm(b - a);
        const double u = len > 0 ? std::clamp(dot(q - a, b - a) / (len * len), 0.0, 1.0) : 0;
        const double d = norm(a + u * (b - a) - q);
        if (d < bd2) bd2 = d, arc = at[k] + u * len;
      }
      ch.anchors.push_back({0.0, arc});
    }
    std::sort(ch.anchors.begin(), ch.anchors.end());
    chains_.push_back(std::move(ch));
  }
}

// Places the chain's base vertices on its target polyline and records the forced paths.
void Builder::place_chain(const Chain& c) {
  const auto as = arc_lengths(s_, c.source, c.closed), at = arc_lengths(t_, c.target, c.closed);
  const double ls = as.back(), lt = at.back();
  const std::size_t nseg = c.target.size() - (c.closed ? 0 : 1);
  // Inserted refined vertices per target segment, by segment parameter.
  std::vector<std::vector<std::pair<double, std::uint32_t>>> on(nseg);
  // (On a refined mesh that was cut before, a local re-solve's, the segments' refined vertices.)
  for (std::size_t k = 0; k < nseg; ++k) on[k] = refined_on_edge(c.target[k], c.target[(k + 1) % c.target.size()]);
  const auto existing = on;
  std::vector<std::pair<std::uint32_t, std::pair<std::size_t, double>>> placed;  // base vertex, (segment, u)
  std::vector<std::size_t> placed_source;  // its index in c.source
  for (std::size_t i = 0; i < c.source.size(); ++i) {
    const std::int32_t b = out_.source_param.base_vertex_of[c.source[i]];
    if (b < 0) continue;
    placed_source.push_back(i);
    double tarc = map_arc(c, as[i], ls, lt);
    if (!c.closed && i == 0) tarc = 0;
    if (!c.closed && i + 1 == c.source.size()) tarc = lt;
    std::size_t k = static_cast<std::size_t>(std::upper_bound(at.begin(), at.end(), tarc) - at.begin());
    k = std::clamp<std::size_t>(k, 1, nseg) - 1;
    const double len = at[k + 1] - at[k];
    const double u = len > 0 ? std::clamp((tarc - at[k]) / len, 0.0, 1.0) : 0;
    placed.push_back({static_cast<std::uint32_t>(b), {k, u}});
  }
  // Snap to polyline vertices when within 5% of the segment, else split the refined edge.
  for (std::size_t j = 0; j < placed.size(); ++j) {
    auto& [b, su] = placed[j];
    auto& [k, u] = su;
    std::uint32_t v = none;
    const std::uint32_t a0 = c.target[k], a1 = c.target[(k + 1) % c.target.size()];
    // (An open chain's ends are its line's end vertices: no other base vertex of it snaps there,
    // where a line sharing the end needs it.)
    auto end_of_other = [&](std::uint32_t a) { return !c.closed && (a == c.target.front() || a == c.target.back()) && j != 0 && j + 1 != placed.size(); };
    // (Not past a neighbour placed on the same segment: the images keep the chain's order.)
    const bool first_here = j == 0 || placed[j - 1].second.first != k, last_here = j + 1 == placed.size() || placed[j + 1].second.first != k;
    if (u < 0.05 && first_here && (!blocked_[a0] || image_[b] == a0) && !end_of_other(a0)) v = a0, u = 0;
    else if (u > 0.95 && last_here && (!blocked_[a1] || image_[b] == a1) && !end_of_other(a1)) v = a1, u = 1;
    // Or to the nearest free refined vertex the segment had, within 5% of it (a re-solve's: a
    // vertex split next to one would make slivers).
    if (v == none) {
      double nearest = 0.05, at = u;
      for (const auto& [uu, vv] : existing[k])
        if (!blocked_[vv] && std::abs(uu - u) < nearest) nearest = std::abs(uu - u), v = vv, at = uu;
      u = at;
    }
    if (v == none) {
      auto& list = on[k];
      double ulo = 0, uhi = 1;
      std::uint32_t vlo = a0, vhi = a1;
      for (const auto& [uu, vv] : list) {
        if (uu <= u && uu >= ulo) ulo = uu, vlo = vv;
        if (uu >= u && uu <= uhi) uhi = uu, vhi = vv;
      }
      v = r_->split_edge_between(vlo, vhi, uhi > ulo ? (u - ulo) / (uhi - ulo) : 0.5);
      MM_ASSERT(v != none, "a chain edge is not a mesh edge");
      blocked_.resize(r_->n_vertices(), 0);
      list.push_back({u, v});
    }
    if (image_[b] != none && image_[b] != v) throw InputError("", 0, "feature line \"" + c.name + "\": its base vertices cannot be placed consistently");
    image_[b] = v;
    blocked_[v] = 1;
  }
  // The refined polyline, then the forced path between consecutive placed base vertices.
  std::vector<std::uint32_t> seq;
  std::vector<double> pos;  // (segment + u) of each seq entry
  for (std::size_t k = 0; k < nseg; ++k) {
    seq.push_back(c.target[k]);
    pos.push_back(double(k));
    auto list = on[k];
    std::sort(list.begin(), list.end());
    for (const auto& [u, v] : list) seq.push_back(v), pos.push_back(k + u);
  }
  if (!c.closed) seq.push_back(c.target.back()), pos.push_back(double(nseg));
  auto index_of = [&](std::uint32_t v) { return static_cast<std::size_t>(std::find(seq.begin(), seq.end(), v) - seq.begin()); };
  const std::size_t np = placed.size();
  for (std::size_t j = 0; j + (c.closed ? 0 : 1) < np; ++j) {
    const std::uint32_t b0 = placed[j].first, b1 = placed[(j + 1) % np].first;
    const std::uint32_t e = g_.edge(b0, b1);
    if (e == none) throw InvariantError("chain \"" + c.name + "\": consecutive base vertices without a base edge");
    // (An open chain's next vertex after this one: a closed feature line's end is its start too.)
    const std::size_t i0 = index_of(image_[b0]);
    const std::size_t i1 = c.closed ? index_of(image_[b1])
                                    : static_cast<std::size_t>(std::find(seq.begin() + std::ptrdiff_t(i0) + 1, seq.end(), image_[b1]) - seq.begin());
    if (i1 == seq.size()) throw InputError("", 0, "feature line \"" + c.name + "\": its base vertices cannot be placed in order along it");
    std::vector<std::uint32_t> path;
    for (std::size_t i = i0;; i = (i + 1) % seq.size()) {
      path.push_back(seq[i]);
      if (i == i1 && path.size() > 1) break;
      if (path.size() > seq.size() + 1) throw InvariantError("chain \"" + c.name + "\": path does not close");
    }
    // Each path vertex's parameter along the base edge: its target arc, carried back to the source
    // loop (linearly between the two base vertices' arcs) and read off Π_s there, so that a source
    // vertex at parameter u lands where the source's u is on the target (arc length would not:
    // MAPS' flattenings space a boundary edge's vertices otherwise).
    {
      const std::size_t n = c.source.size();
      auto target_arc = [&](std::size_t i) { const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(pos[i]), nseg - 1); return at[k] + (pos[i] - double(k)) * (at[k + 1] - at[k]); };
      const double t0 = target_arc(i0);
      double t1 = target_arc(i1);
      if (t1 <= t0) t1 += lt;
      const std::size_t s0 = placed_source[j], s1 = placed_source[(j + 1) % np];
      const double a0 = as[s0];
      double a1 = as[s1];
      if (a1 <= a0) a1 += ls;
      // Π_s parameter of a source vertex along base edge b0 -> b1 (none when it is not on it).
      const auto& base = out_.source_param.base;
      auto along = [&](std::uint32_t v) -> double {
        if (out_.source_param.base_vertex_of[v] == std::int32_t(b0)) return 0.0;
        if (out_.source_param.base_vertex_of[v] == std::int32_t(b1)) return 1.0;
        const BasePoint& bp = out_.source_param.point[v];
        double w0 = -1, w1 = -1;
        for (int k = 0; k < 3; ++k) {
          if (base.faces[bp.face][k] == b0) w0 = bp.bary[k];
          if (base.faces[bp.face][k] == b1) w1 = bp.bary[k];
        }
        return w0 >= 0 && w1 >= 0 && w0 + w1 > 0 ? w1 / (w0 + w1) : -1.0;
      };
      std::vector<double> param(path.size());
      bool ok = true;
      double run = 0;
      std::size_t m = 0;  // source polyline step: c.source[(s0 + m) % n] .. [(s0 + m + 1) % n]
      auto src_arc = [&](std::size_t mm) { double x = as[(s0 + mm) % n] + ((s0 + mm) % n < s0 ? ls : 0.0); if (mm > 0 && (s0 + mm) % n == s0) x += ls; return x; };
      for (std::size_t q = 0; q < path.size() && ok; ++q) {
        const std::size_t i = (i0 + q) % seq.size();
        double t = target_arc(i);
        if (t < t0) t += lt;
        const double f = t1 > t0 ? std::clamp((t - t0) / (t1 - t0), 0.0, 1.0) : 0.0;
        const double sa = a0 + f * (a1 - a0);
        while (m + 1 < n && src_arc(m + 1) < sa) ++m;
        const double x0 = src_arc(m), x1 = src_arc(m + 1);
        const double u = x1 > x0 ? std::clamp((sa - x0) / (x1 - x0), 0.0, 1.0) : 0.0;
        const double p0 = along(c.source[(s0 + m) % n]), p1 = along(c.source[(s0 + m + 1) % n]);
        if (p0 < 0 || p1 < 0) ok = false;
        run = std::max(run, (1 - u) * p0 + u * p1);
        param[q] = run;
      }
      if (ok) {
        std::vector<double> arc(path.size(), 0.0);
        for (std::size_t q = 1; q < path.size(); ++q) arc[q] = arc[q - 1] + norm(r_->position(path[q]) - r_->position(path[q - 1]));
        for (std::size_t q = 0; q < path.size(); ++q) param[q] = 0.9 * param[q] + 0.1 * (arc.back() > 0 ? arc[q] / arc.back() : 0.0);
        if (g_.edges[e][0] != b0) {
          std::reverse(param.begin(), param.end());
          for (double& x : param) x = 1 - x;
        }
        forced_t_[e] = std::move(param);
      }
    }
    if (g_.edges[e][0] != b0) std::reverse(path.begin(), path.end());
    record_path(e, std::move(path));
    ++out_.stats.forced_paths;
  }
}

void Builder::record_path(std::uint32_t e, std::vector<std::uint32_t> path) {
  const std::uint32_t a = g_.edges[e][0], b = g_.edges[e][1];
  MM_ASSERT(path.front() == image_[a] && path.back() == image_[b], "path ends");
  for (std::size_t i = 1; i + 1 < path.size(); ++i) blocked_[path[i]] = 2;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) path_edges_.insert(edge_key(path[i], path[i + 1]));
  first_steps_[a].push_back({path[1], b});
  first_steps_[b].push_back({path[path.size() - 2], a});
  traced_[e] = 1;
  paths_[e] = std::move(path);
}

// The refined vertices next to e's path are next to a path (trace()'s cost keeps off them).
void Builder::mark_near(std::uint32_t e) {
  std::vector<std::uint32_t> ring;
  near_.resize(r_->n_vertices(), 0);
  for (std::uint32_t p : paths_[e]) {
    r_->ring(p, ring);
    for (std::uint32_t w : ring) near_[w] = 1;
  }
}

// A refined vertex as a point of the target (from one of its faces).
SurfacePoint Builder::refined_point(std::uint32_t v) const {
  std::vector<std::uint32_t> ring;
  r_->ring(v, ring);
  const std::uint32_t h = r_->find_halfedge(v, ring.front());
  MM_ASSERT(h != none, "a refined vertex without a face");
  return {r_->parent(h / 3), r_->parent_bary(h / 3)[h % 3]};
}

// The refined face containing a target surface point (the most inside of its parent's children).
std::uint32_t Builder::locate(SurfacePoint p) {
  Vec3 bw;
  return locate(p, bw);
}

std::uint32_t Builder::locate(SurfacePoint p, Vec3& bw) {
  BestTriangle best;
  const Vec2 x{p.bary.y, p.bary.z};  // (all in the parent's barycentric plane)
  for (std::uint32_t f : r_->children(p.face)) {
    const auto& c = r_->parent_bary(f);
    best.consider(f, x, {c[0].y, c[0].z}, {c[1].y, c[1].z}, {c[2].y, c[2].z});
  }
  MM_ASSERT(best.id != none, "point location in the refined target");
  bw = clamp_normalize(best.weights);
  return best.id;
}

// Inserts a target surface point as a refined vertex (snapping to a free vertex very close to it).
// `exact` (pins): the vertex is at the point itself.
std::uint32_t Builder::insert_point(SurfacePoint p, bool exact) {
  Vec3 bw;
  const std::uint32_t best = locate(p, bw);
  const auto fv = r_->face(best);
  if (exact) {
    for (int i = 0; i < 3; ++i)
      if (bw[i] >= 1 - 1e-12 && !blocked_[fv[i]]) return fv[i];
    for (int i = 0; i < 3; ++i) {
      if (bw[i] > 1e-12 || path_edges_.count(edge_key(fv[(i + 1) % 3], fv[(i + 2) % 3]))) continue;
      const double wa = bw[(i + 1) % 3], wb = bw[(i + 2) % 3];
      if (wa > 1e-12 && wb > 1e-12) return r_->split_edge(3 * best + (i + 1) % 3, wb / (wa + wb));
    }
    if (min_weight(bw) > 1e-12) return r_->split_face(best, bw);
    // (On a path or at a blocked vertex: nudged inside, as a guessed image is.)
  }
  for (int i = 0; i < 3; ++i)
    if (bw[i] > 0.97 && !blocked_[fv[i]]) return fv[i];
  for (int i = 0; i < 3; ++i) {
    if (bw[i] > 0.03) continue;
    const std::uint32_t a = fv[(i + 1) % 3], b = fv[(i + 2) % 3];
    if (path_edges_.count(edge_key(a, b))) break;
    const double wa = bw[(i + 1) % 3], wb = bw[(i + 2) % 3];
    const double t = std::clamp(wb / (wa + wb), 0.1, 0.9);
    return r_->split_edge(3 * best + (i + 1) % 3, t);
  }
  // Away from corners used already, so that no two images coincide.
  const Vec3 third{1.0 / 3, 1.0 / 3, 1.0 / 3};
  if (min_weight(bw) < 0.02) bw = 0.9 * bw + 0.1 * third;
  return r_->split_face(best, bw);
}

void Builder::place_images() {
  const auto& base = out_.source_param.base;
  // Feature points not on a chain: their target vertex.
  for (std::size_t i = 0; i < features_.source.points.size(); ++i) {
    const std::int32_t b = out_.source_param.base_vertex_of[features_.source.points[i]];
    MM_ASSERT(b >= 0, "a feature point is not a base vertex");
    const std::uint32_t v = features_.target.points[i];
    if (image_[b] != none) {
      if (image_[b] != v) throw InputError("", 0, "feature point " + std::to_string(i) + ": its pair contradicts a feature line or boundary");
      continue;
    }
    if (blocked_[v]) throw InputError("", 0, "feature point " + std::to_string(i) + ": its target lies on a feature line or boundary the source point is not on");
    image_[b] = v;
    blocked_[v] = 1;
  }
  // The features file's pins: their source vertices are base vertices (MAPS kept them).
  std::vector<Pin> pins = pins_;
  for (const VertexPin& vp : features_.pins) {
    const std::int32_t b = out_.source_param.base_vertex_of[vp.source_vertex];
    MM_ASSERT(b >= 0, "a pinned vertex is not a base vertex");
    Pin p{static_cast<std::uint32_t>(b), {}};
    if (vp.target_vertex) {
      p.target = vertex_point(t_, *vp.target_vertex);
    } else {
      p.target = closest_->closest(*vp.target_xyz);
    }
    for (const Pin& q : pins)
      if (q.base_vertex == p.base_vertex) throw InputError("", 0, "pin \"" + vp.name + "\": its source vertex is pinned in the editor too");
    pins.push_back(p);
  }
  fixed_.assign(base.vertex.size(), 0);
  for (std::uint32_t b = 0; b < base.vertex.size(); ++b) fixed_[b] = image_[b] != none;
  for (std::size_t i = 0; i < pins.size(); ++i) {
    const Pin& p = pins[i];
    if (p.base_vertex >= base.vertex.size()) throw InputError("", 0, "pin: base vertex " + std::to_string(p.base_vertex) + " out of range");
    if (image_[p.base_vertex] != none) throw InputError("", 0, "pin: base vertex " + std::to_string(p.base_vertex) + " is fixed by a feature");
    if (i >= pins_.size()) fixed_[p.base_vertex] = 1;  // a features-file pin: not the editor's to move
    const std::uint32_t v = insert_point(p.target, true);
    blocked_.resize(r_->n_vertices(), 0);
    image_[p.base_vertex] = v;
    blocked_[v] = 1;
  }
  // The rest: the closest target point to the aligned source (the initial guess), relaxed.
  const std::size_t nb = base.vertex.size();
  std::vector<char> free(nb, 0);
  std::vector<Vec3> x(nb);
  std::vector<SurfacePoint> at(nb);
  for (std::uint32_t b = 0; b < nb; ++b) {
    if (image_[b] != none) {
      x[b] = r_->position(image_[b]);
      continue;
    }
    free[b] = 1;
    // (Facing the source's normal: on a thin part the nearest point may be on the far side.)
    at[b] = closest_->closest_facing(apply_similarity(out_.alignment, s_.positions[base.vertex[b]]), to_target_normal(source_normal_[base.vertex[b]]), &x[b]);
  }
  // Shapes that ICP cannot bring together (a residual above sphere_when_residual of the
  // diagonal) make the closest-point guess fold: start from one disk when the feature lines cut
  // both open into one (place_by_disk), else from the base domains' spherical charts.
  if (!retry_ && out_.stats.icp_rms > options_.sphere_when_residual * t_.bounding_box().diagonal()) {
    if (options_.disk_start && !skip_disk_ && place_by_disk(free, x, at)) out_.stats.initial = "disk";
    else if (place_by_sphere(free, x, at)) out_.stats.initial = "sphere";
  }
  if (!sphere_ && !disk_) relax(free, x, at);
  for (std::uint32_t b = 0; b < nb; ++b) {
    if (!free[b]) continue;
    const std::uint32_t v = insert_point(at[b], disk_);  // (from the disk exactly there: its paths are the disk's segments)
    blocked_.resize(r_->n_vertices(), 0);
    image_[b] = v;
    blocked_[v] = 1;
  }
}

// A direction on the target's sphere as a target surface point: its target base point, Π_t⁻¹.
SurfacePoint Builder::from_sphere(Vec3 y) const { return target_sphere_->index->to_surface(target_sphere_->chart->locate(y)); }

// Π_t of a target surface point, as a direction on the target's sphere.
Vec3 Builder::sphere_direction(SurfacePoint p) const { return target_sphere_->chart->direction(target_sphere_->index->to_base(p)); }

// The initial M0 for closed genus 0 shapes that differ: both base domains charted on the
// sphere, the source's rotated onto the target's (Kabsch on every base vertex's guess, fixed ones
// weighing 10), each free vertex then mapped through the target's chart and Π_t⁻¹. Homeomorphisms
// composed: the images keep the source's cyclic orders. False (nothing changed) when a chart fails.
bool Builder::place_by_sphere(const std::vector<char>& free, std::vector<Vec3>& x, std::vector<SurfacePoint>& at) {
  if (euler_characteristic(s_) != 2 || !boundary_loops(s_).empty()) return false;
  const auto& sb = out_.source_param.base;
  const auto source_sphere = detail::SphereChart::build(sb.vertex.size(), sb.faces);
  if (!source_sphere) return false;
  // (Kept in the state: a re-solve of the same meshes and target features reuses it.)
  if (target_sphere_ && !same_feature_vertices(target_sphere_->features, features_.target)) target_sphere_.reset();
  if (!target_sphere_) {
    auto ts = std::make_shared<detail::TargetSphere>();
    ts->features = features_.target;
    ts->param = build_maps(t_, features_.target, options_.maps);
    ts->chart = detail::SphereChart::build(ts->param.base.vertex.size(), ts->param.base.faces);
    if (!ts->chart) return false;
    ts->index = std::make_unique<ParameterizationIndex>(t_, ts->param);
    target_sphere_ = std::move(ts);
  }
  const std::size_t nb = sb.vertex.size();
  std::vector<Vec3> from(nb), goal(nb);
  std::vector<double> w(nb);
  for (std::uint32_t b = 0; b < nb; ++b) {
    from[b] = source_sphere->vertex(b);
    goal[b] = sphere_direction(free[b] ? at[b] : closest_->closest(x[b]));
    w[b] = free[b] ? 1.0 : 10.0;
  }
  // Then refined where the composed map fits the aligned source better: the sum of squared 3D
  // distances between each base vertex's image and its aligned source position (fixed ones
  // weighing 10), over small turns about the axes, halving.
  std::vector<Vec3> aligned(nb);
  for (std::uint32_t b = 0; b < nb; ++b) aligned[b] = free[b] ? apply_similarity(out_.alignment, s_.positions[sb.vertex[b]]) : x[b];
  auto misfit = [&](const std::array<double, 9>& r) {
    double e = 0;
    for (std::uint32_t b = 0; b < nb; ++b) e += w[b] * squared_norm(surface_position(t_, from_sphere(detail::rotate(r, from[b]))) - aligned[b]);
    return e;
  };
  auto turn = [](const std::array<double, 9>& r, int axis, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    std::array<double, 9> q{1, 0, 0, 0, 1, 0, 0, 0, 1};
    const int i = (axis + 1) % 3, j = (axis + 2) % 3;
    q[3 * i + i] = c, q[3 * i + j] = -s, q[3 * j + i] = s, q[3 * j + j] = c;
    std::array<double, 9> out{};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int k = 0; k < 3; ++k) out[3 * a + b] += q[3 * a + k] * r[3 * k + b];
    return out;
  };
  auto rot = detail::best_rotation(from, goal, w);
  double best = misfit(rot);
  for (double angle = 0.5; angle > 0.01; angle /= 2) {
    bool improved = true;
    while (improved) {
      improved = false;
      for (int axis = 0; axis < 3; ++axis)
        for (double sign : {1.0, -1.0}) {
          const auto r = turn(rot, axis, sign * angle);
          const double e = misfit(r);
          if (e < best) best = e, rot = r, improved = true;
        }
    }
  }
  std::vector<Vec3> y(nb);
  for (std::uint32_t b = 0; b < nb; ++b) y[b] = detail::rotate(rot, from[b]);
  // Fixed vertices (feature points, pins, chains) are where they must be, and a rotation cannot put
  // them all there: a Möbius map after it carries their directions onto their targets' (exactly
  // for up to three) and the free vertices along (weakly held where the rotation put them), so that
  // the images around a feature agree with it and its paths need not wind round the others.
  std::vector<Vec3> fit_from, fit_to;
  std::vector<double> fit_w;
  std::size_t n_free = 0;
  for (std::uint32_t b = 0; b < nb; ++b)
    if (!free[b]) fit_from.push_back(y[b]), fit_to.push_back(goal[b]), fit_w.push_back(1.0);
    else ++n_free;
  if (!fit_from.empty()) {
    for (std::uint32_t b = 0; b < nb; ++b)
      if (free[b]) fit_from.push_back(y[b]), fit_to.push_back(y[b]), fit_w.push_back(0.05 / double(n_free));
    const detail::SphereMobius t = detail::fit_mobius(fit_from, fit_to, fit_w);
    for (std::uint32_t b = 0; b < nb; ++b) y[b] = free[b] ? t(y[b]) : goal[b];
  }
  for (std::uint32_t b = 0; b < nb; ++b)
    if (free[b]) at[b] = from_sphere(y[b]), x[b] = surface_position(t_, at[b]);
  sphere_image_ = std::move(y);
  sphere_ = true;
  return true;
}

// The first placement of M0 for dissimilar closed shapes whose feature lines cut both meshes into
// one disk (a tree on a sphere; of genus g loops, such as a torus's two through one point), the
// lines meeting in the same cyclic orders: the source base domain and the target mesh cut open
// along their sides of the lines and laid out in the unit disk, the lines' two sides on the circle at the same angles (by target arc length; the chains'
// images are already on the target lines by it). Each free base vertex goes to its disk position
// located among the target's triangles: both layouts are embeddings, so the images keep every
// cyclic order of the source base domain, and the guides are the straight segments of the disk.
// False (nothing changed) when the lines form no such graph or a layout fails.
bool Builder::place_by_disk(const std::vector<char>& free, std::vector<Vec3>& x, std::vector<SurfacePoint>& at) {
  const auto& fs = features_.source;
  const auto& ft = features_.target;
  // (Without lines, a disk: the boundary alone cuts it into one, the tours starting where the
  // loop's chain starts.)
  const bool by_boundary = fs.lines.empty();
  if (by_boundary && (euler_characteristic(s_) != 1 || chains_.size() != 1)) return false;
  // (On a sphere, lines reaching at least three points: one short line leaves the rest of the
  // shapes a disk whose layout crowds their protrusions; the spherical start does better there.
  // Of genus g, CutGraphDisk checks that the lines leave one disk.)
  std::unordered_set<std::uint32_t> ends;
  for (const FeatureLine& l : fs.lines) ends.insert(l.vertices.front()), ends.insert(l.vertices.back());
  if (euler_characteristic(s_) == 2 && ends.size() < 3) return false;
  const auto& base = out_.source_param.base;
  const std::size_t nb = base.vertex.size();
  // The source tree: consecutive base vertices along each line's chain, each at its image's arc
  // along the target line; the target tree: the target lines' edges.
  struct Step {
    std::uint32_t line, from;  // the line, and the edge's end that comes first along it
    double length;
  };
  using Steps = std::unordered_map<std::uint64_t, Step>;  // per tree edge
  std::vector<std::array<std::uint32_t, 2>> source_tree, target_tree;
  Steps source_step, target_step;
  std::array<std::uint32_t, 2> source_start{none, none};
  for (std::uint32_t i = 0; i < fs.lines.size(); ++i) {
    const auto& tl = ft.lines[i].vertices;
    std::vector<Vec3> poly;
    for (std::uint32_t v : tl) poly.push_back(t_.positions[v]);
    const auto arc = arc_lengths(t_, tl, false);
    auto tau = [&](std::uint32_t b) { return arc_of_nearest(poly, arc, r_->position(image_[b])); };
    std::vector<std::uint32_t> chain;
    std::vector<double> chain_tau;
    const auto& sl = fs.lines[i].vertices;
    for (std::size_t k = 0; k < sl.size(); ++k)  // (the ends at the ends of the target line: a closed one's too)
      if (const std::int32_t b = out_.source_param.base_vertex_of[sl[k]]; b >= 0)
        chain.push_back(std::uint32_t(b)), chain_tau.push_back(k == 0 ? 0.0 : k + 1 == sl.size() ? arc.back() : tau(std::uint32_t(b)));
    for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
      source_tree.push_back({chain[k], chain[k + 1]});
      source_step[edge_key(chain[k], chain[k + 1])] = {i, chain[k], std::abs(chain_tau[k + 1] - chain_tau[k])};
    }
    if (i == 0 && chain.size() >= 2) source_start = {chain[0], chain[1]};
    for (std::size_t k = 0; k + 1 < tl.size(); ++k) {
      target_tree.push_back({tl[k], tl[k + 1]});
      target_step[edge_key(tl[k], tl[k + 1])] = {i, tl[k], arc[k + 1] - arc[k]};
    }
  }
  std::array<std::uint32_t, 2> target_start{none, none};
  double target_start_arc = 0;
  if (!by_boundary) target_start = {ft.lines[0].vertices[0], ft.lines[0].vertices[1]};
  // The boundary loops, the chains after the lines' (CutGraphDisk's graph holds them without
  // being given): the source's steps between consecutive base vertices of a loop's chain, each as
  // long as the target loop's arc between their images; the target's, its loop's edges. (Both
  // tours run a loop the way of the chain or both against it: the chains pair the loops the same
  // way round.)
  for (std::size_t c = fs.lines.size(); c < chains_.size(); ++c) {
    const Chain& ch = chains_[c];
    const std::uint32_t label = static_cast<std::uint32_t>(c);
    const auto& tl = ch.target;
    std::vector<Vec3> poly;
    for (std::uint32_t v : tl) poly.push_back(t_.positions[v]);
    poly.push_back(t_.positions[tl[0]]);
    const auto arc = arc_lengths(t_, tl, true);
    const double total = arc.back();
    auto tau = [&](std::uint32_t b) { return arc_of_nearest(poly, arc, r_->position(image_[b])); };
    std::vector<std::uint32_t> chain;
    for (std::uint32_t v : ch.source)
      if (const std::int32_t b = out_.source_param.base_vertex_of[v]; b >= 0) chain.push_back(std::uint32_t(b));
    if (chain.size() < 3) return false;
    for (std::size_t k = 0; k < chain.size(); ++k) {
      const std::uint32_t a = chain[k], b = chain[(k + 1) % chain.size()];
      double d = tau(b) - tau(a);
      if (d <= 0) d += total;
      source_step[edge_key(a, b)] = {label, a, d};
    }
    for (std::size_t k = 0; k < tl.size(); ++k)
      target_step[edge_key(tl[k], tl[(k + 1) % tl.size()])] = {label, tl[k], arc[k + 1] - arc[k]};
    if (by_boundary) {  // (the target's tour from the vertex before the first image, at its arc before it)
      const double t0 = tau(chain[0]);
      std::size_t k = 0;
      while (k + 1 < tl.size() && arc[k + 1] <= t0) ++k;
      source_start = {chain[0], chain[1]};
      target_start = {tl[k], tl[(k + 1) % tl.size()]};
      target_start_arc = arc[k] - t0;
    }
  }
  if (source_start[0] == none || target_start[0] == none) return false;
  auto length = [](const Steps& steps) {
    return [&steps](std::uint32_t a, std::uint32_t b) {
      const auto it = steps.find(edge_key(a, b));
      return it == steps.end() ? 0.0 : it->second.length;
    };
  };
  std::vector<Vec3> source_positions(nb);
  for (std::uint32_t b = 0; b < nb; ++b) source_positions[b] = base.at(s_.positions, b);
  auto ds = detail::CutGraphDisk::build(base.faces, source_positions, source_tree, {source_start[0], source_start[1]}, length(source_step));
  if (!ds || ds->inverted()) return false;
  std::vector<std::array<std::uint32_t, 3>> target_faces;
  target_faces.reserve(t_.topology.n_faces());
  for (Face f : t_.topology.faces()) {
    const auto c = t_.topology.face_vertices(f);
    target_faces.push_back(out_.stats.target_reversed ? std::array<std::uint32_t, 3>{c[0].idx, c[2].idx, c[1].idx}
                                                      : std::array<std::uint32_t, 3>{c[0].idx, c[1].idx, c[2].idx});
  }
  auto dt = detail::CutGraphDisk::build(target_faces, t_.positions, target_tree, {target_start[0], target_start[1]}, length(target_step),
                                        target_start_arc);
  if (!dt) return false;
  // The same tours: the lines in the same order and directions on both sides.
  // (A step along no line or chain, a boundary edge that is no chain's, makes the tours differ.)
  auto lines_of = [](const std::vector<detail::CutGraphDisk::Step>& tour, const Steps& steps, std::int64_t unknown) {
    std::vector<std::int64_t> out;
    for (const auto& st : tour) {
      const auto it = steps.find(edge_key(st.from, st.to));
      if (it == steps.end()) return std::vector<std::int64_t>{unknown};
      const Step& step = it->second;
      const std::int64_t label = 2 * std::int64_t(step.line) + (st.from == step.from ? 0 : 1);
      if (out.empty() || out.back() != label) out.push_back(label);
    }
    return out;
  };
  if (lines_of(ds->tour(), source_step, -1) != lines_of(dt->tour(), target_step, -2)) return false;
  // A grid over the disk for locating points among the target's triangles.
  disk_cells_ = std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::sqrt(double(target_faces.size()) / 2)));
  disk_cell_faces_.assign(std::size_t(disk_cells_) * disk_cells_, {});
  for (std::uint32_t f = 0; f < target_faces.size(); ++f) {
    const std::array<Vec2, 3> pts{0.5 * (dt->corner(f, 0) + Vec2{1, 1}), 0.5 * (dt->corner(f, 1) + Vec2{1, 1}), 0.5 * (dt->corner(f, 2) + Vec2{1, 1})};
    for_each_covered_cell(pts, disk_cells_, 1e-9, [&](std::uint32_t i, std::uint32_t j) { disk_cell_faces_[std::size_t(j) * disk_cells_ + i].push_back(f); });
  }
  disk_source_ = std::move(ds);
  disk_target_ = std::move(dt);
  for (std::uint32_t b = 0; b < nb; ++b)
    if (free[b]) at[b] = from_disk(disk_source_->seen_from(b, b)), x[b] = surface_position(t_, at[b]);
  disk_ = true;
  return true;
}

// The target point at a disk position (the target's layout; the nearest triangle when none holds it).
SurfacePoint Builder::from_disk(Vec2 p) const {
  const Vec2 q = 0.5 * (p + Vec2{1, 1});
  const auto cell = [&](double v) { return static_cast<std::uint32_t>(std::clamp(std::floor(v * disk_cells_), 0.0, double(disk_cells_ - 1))); };
  BestTriangle best;
  for (std::uint32_t f : disk_cell_faces_[std::size_t(cell(q.y)) * disk_cells_ + cell(q.x)])
    best.consider(f, p, disk_target_->corner(f, 0), disk_target_->corner(f, 1), disk_target_->corner(f, 2));
  if (best.id == BestTriangle::none)
    for (std::uint32_t f = 0; f < disk_target_->faces(); ++f) best.consider(f, p, disk_target_->corner(f, 0), disk_target_->corner(f, 1), disk_target_->corner(f, 2));
  Vec3 w = clamp_normalize(best.weights);
  if (out_.stats.target_reversed) std::swap(w.y, w.z);  // (the layout's faces are the target's reversed)
  return {best.id, w};
}

// §3.2's relaxation of M0 on the base vertices: each free image moves on the target toward the
// combination of its base neighbours' images that reproduces the source there (mean value weights
// of the source base ring, plus the ring's offset from its centre, both carried by the alignment),
// under-relaxed, projected back onto the target. A map that is a similarity is left where it is
// (the truth is a fixed point); a folded closest-point guess (dissimilar shapes) unfolds.
void Builder::relax(const std::vector<char>& free, std::vector<Vec3>& x, std::vector<SurfacePoint>& at) {
  const int iterations = relax_iterations();
  const double factor = options_.relax_factor;
  if (iterations <= 0) return;
  const auto& base = out_.source_param.base;
  const std::size_t nb = base.vertex.size();
  const Vec3 origin = apply_similarity(out_.alignment, Vec3{});
  auto linear = [&](Vec3 v) { return apply_similarity(out_.alignment, v) - origin; };
  std::vector<std::vector<double>> weight(nb);
  std::vector<Vec3> offset(nb);
  for (std::uint32_t b = 0; b < nb; ++b) {
    if (!free[b]) continue;
    const auto& ring = g_.rotation[b];
    const std::size_t k = ring.size();
    const Vec3 c = s_.positions[base.vertex[b]];
    auto& w = weight[b];
    w.assign(k, 0.0);
    double total = 0;
    for (std::size_t j = 0; j < k; ++j) {
      const Vec3 p = s_.positions[base.vertex[ring[j]]] - c, q = s_.positions[base.vertex[ring[(j + 1) % k]]] - c;
      const double half_tan = norm(cross(p, q)) / (norm(p) * norm(q) + dot(p, q));  // tan(angle / 2)
      w[j] += half_tan / norm(p);
      w[(j + 1) % k] += half_tan / norm(q);
    }
    for (double v : w) total += v;
    if (!(total > 0) || !std::isfinite(total)) {
      w.assign(k, 1.0 / double(k));
    } else {
      for (double& v : w) v /= total;
    }
    Vec3 mean;
    for (std::size_t j = 0; j < k; ++j) mean += w[j] * s_.positions[base.vertex[ring[j]]];
    offset[b] = linear(c - mean);
  }
  if (options_.relax_along_shortest_paths) return relax_on_surface(free, weight, x, at);
  std::vector<Vec3> next = x;
  for (int it = 0; it < iterations; ++it) {
    poll();
    double moved = 0, scale = 0;
    for (std::uint32_t b = 0; b < nb; ++b) {
      if (!free[b]) continue;
      const auto& ring = g_.rotation[b];
      Vec3 goal = offset[b];
      double reach = 0;
      for (std::size_t j = 0; j < ring.size(); ++j) goal += weight[b][j] * x[ring[j]], reach += norm(x[ring[j]] - x[b]);
      reach /= double(ring.size());
      // Under-relaxed, and at most a third of the mean distance to the neighbours per step, so
      // that the projection back onto the target stays on the same part of the surface.
      Vec3 step = factor * (goal - x[b]);
      const double len = norm(step);
      if (len > reach / 3) step = (reach / 3 / len) * step;
      Vec3 q;
      at[b] = closest_->closest(x[b] + step, &q);
      next[b] = q;
      moved = std::max(moved, norm(q - x[b]));
      scale = std::max(scale, reach);
    }
    x = next;
    ++out_.stats.relax_iterations;
    if (moved <= 1e-4 * scale) break;
  }
}

// The paper's relaxation (§3.2) along shortest paths. Each free image moves along the target
// surface so that the shortest-path lengths to its base neighbours' images take the shape of the
// source's lengths from the base vertex to its neighbours (both by Lanthier's Steiner points and
// Dijkstra; the source's scaled to the target's around each vertex): a gradient step of the
// mean-value-weighted squared length differences, each path pulling or pushing along its tangent
// vector (the discrete logarithm). At the truth of an isometry the differences vanish, so the
// paths' quantized directions hardly move it. Under-relaxed, at most a third of the mean path
// length per step; Jacobi steps until no image moves more than 1e-4 of that length.
void Builder::relax_on_surface(const std::vector<char>& free, const std::vector<std::vector<double>>& weight, std::vector<Vec3>& x,
                               std::vector<SurfacePoint>& at) {
  const auto& base = out_.source_param.base;
  const std::size_t nb = base.vertex.size();
  detail::SteinerGraph graph(t_, options_.relax_steiner_points), source_graph(s_, options_.relax_steiner_points);
  const double source_diag = s_.bounding_box().diagonal(), diag = t_.bounding_box().diagonal();
  // The source's path lengths (fixed: the source does not move).
  std::vector<std::vector<double>> source_length(nb);
  std::vector<SurfacePoint> ring_points;
  std::vector<Vec3> log;
  for (std::uint32_t b = 0; b < nb; ++b) {
    if (!free[b]) continue;
    ring_points.clear();
    for (std::uint32_t n : g_.rotation[b]) ring_points.push_back(vertex_point(s_, base.vertex[n]));
    if (!source_graph.log_map(vertex_point(s_, base.vertex[b]), ring_points, 0.5 * source_diag, log)) continue;
    for (const Vec3& v : log) source_length[b].push_back(norm(v));
  }
  for (std::uint32_t b = 0; b < nb; ++b)
    if (!free[b]) at[b] = closest_->closest(x[b]);
  std::vector<SurfacePoint> next = at;
  for (int it = 0; it < relax_iterations(); ++it) {
    poll();
    double moved = 0, scale = 0;
    for (std::uint32_t b = 0; b < nb; ++b) {
      if (!free[b] || source_length[b].empty()) continue;
      const auto& ring = g_.rotation[b];
      ring_points.clear();
      for (std::uint32_t n : ring) ring_points.push_back(at[n]);
      if (!graph.log_map(at[b], ring_points, 0.5 * diag, log)) continue;  // a neighbour across the shape: stay
      // The source's lengths scaled to the target's around this vertex: only the shape of the
      // ring's distances is matched (the discrete lengths' excess differs between meshes of
      // different resolution, and would otherwise pull the images inward or outward).
      double lt = 0, ls = 0;
      for (std::size_t j = 0; j < ring.size(); ++j) lt += weight[b][j] * norm(log[j]), ls += weight[b][j] * source_length[b][j];
      const double lambda = ls > 0 ? lt / ls : 1.0;
      Vec3 goal;
      double reach = 0;
      for (std::size_t j = 0; j < ring.size(); ++j) {
        const double l = norm(log[j]);
        if (l > 0) goal += weight[b][j] * ((l - lambda * source_length[b][j]) / l) * log[j];
        reach += l;
      }
      reach /= double(ring.size());
      Vec3 step = options_.relax_factor * goal;
      const double len = norm(step);
      if (len > reach / 3) step = (reach / 3 / len) * step;
      next[b] = detail::walk_on_surface(t_, at[b], step);
      moved = std::max(moved, norm(step));
      scale = std::max(scale, reach);
    }
    at = next;
    ++out_.stats.relax_iterations;
    if (moved <= 1e-4 * scale) break;
  }
  for (std::uint32_t b = 0; b < nb; ++b)
    if (free[b]) x[b] = surface_position(t_, at[b]);
}

// Refined face f's corner k in the target's disk layout (its weights in its target face, whose
// layout corners run the other way round when the target is reversed, as the refined faces do).
Vec2 Builder::layout_corner(std::uint32_t f, int k) const {
  const Vec3 w = r_->parent_bary(f)[k];
  const std::uint32_t p = r_->parent(f);
  const bool rev = out_.stats.target_reversed;
  return w.x * disk_target_->corner(p, 0) + w.y * disk_target_->corner(p, rev ? 2 : 1) + w.z * disk_target_->corner(p, rev ? 1 : 2);
}

// The target layout's copy of refined vertex v nearest to the source layout's p (an image on a
// line has one per side; on its target edge it lies on the chord between the edge's ends, not on
// the circle as the source layout's chain vertex does).
Vec2 Builder::layout_copy(std::uint32_t v, Vec2 p) const {
  Vec2 best{1e300, 1e300};
  std::vector<std::uint32_t> ring;
  r_->ring(v, ring);
  for (std::uint32_t w : ring)
    if (const std::uint32_t x = r_->find_halfedge(v, w); x != RefinedMesh::none)
      if (const Vec2 q = layout_corner(x / 3, int(x % 3)); dot(q - p, q - p) < dot(best - p, best - p)) best = q;
  return best;
}

// From the disk start, base edge e's path as its guide exactly: the straight segment of the disk
// between its ends' positions, through the target's layout, inserted into the refined target by
// splitting every refined edge it crosses at the crossing (each split joins the crossing to the
// one before, in the face between them). The segments of the source base domain's layout do not
// cross (it is an embedding), nor do they cross the target lines, so no path winds: traced by
// A*, paths between images crowded into one target triangle (cow -> dino's joined lines put 15 of
// 131 base vertices, a horn's, into one triangle of the dino's head) wound round each other to
// 160 times their guides' length, and that one triangle held 253k of the metamesh's 481k faces.
// The path's parameters are the crossings' along the segment, where the base edge's points are
// carried. False, with nothing recorded (the edge is traced by A* then; the splits made stay),
// where the segment passes through a refined vertex or along an edge, or meets a path or the
// target's boundary.
bool Builder::insert_disk_path(std::uint32_t e) {
  const std::uint32_t a = g_.edges[e][0], b = g_.edges[e][1];
  const std::uint32_t va = image_[a], vb = image_[b];
  constexpr double near = 1e-9;
  auto len = [](Vec2 v) { return std::sqrt(dot(v, v)); };
  std::vector<std::uint32_t> ring;
  const Vec2 pa = layout_copy(va, disk_source_->seen_from(a, b)), pb = layout_copy(vb, disk_source_->seen_from(b, a));
  const Vec2 d = pb - pa;
  const double dd = dot(d, d);
  if (!(dd > 0) || !(len(pa) < 2) || !(len(pb) < 2)) return false;
  std::vector<std::uint32_t> path{va};
  std::vector<double> u{0.0};
  std::uint32_t cur = va;
  for (std::size_t guard = 0; guard < 100000 && cur != vb; ++guard) {
    // The face at cur (at cur's copy on the segment) whose corner there holds the direction to pb;
    // or the edge from cur to vb itself.
    const Vec2 pc = cur == va ? pa : pa + u.back() * d;
    std::uint32_t h = RefinedMesh::none;
    Vec2 p0, p1, p2;  // (h's face's corners from cur)
    bool to_vb = false;
    r_->ring(cur, ring);
    for (std::uint32_t w : ring) {
      const std::uint32_t x = r_->find_halfedge(cur, w);
      if (x == RefinedMesh::none) continue;
      const std::uint32_t f = x / 3;
      const int k = int(x % 3);
      const Vec2 q0 = layout_corner(f, k), q1 = layout_corner(f, (k + 1) % 3), q2 = layout_corner(f, (k + 2) % 3);
      if (len(q0 - pc) > near) continue;  // (another copy of cur)
      if (w == vb && len(q1 - pb) <= near) to_vb = true;
      else if (orient2d(q0, q1, pb) > 0 && orient2d(q0, pb, q2) > 0) h = x, p0 = q0, p1 = q1, p2 = q2;
    }
    if (to_vb) {
      if (path_edges_.count(edge_key(cur, vb))) return false;
      path.push_back(vb);
      u.push_back(1.0);
      break;
    }
    if (h == RefinedMesh::none) return false;
    const std::uint32_t across = RefinedMesh::next(h);  // the edge opposite cur
    const std::uint32_t x = r_->from(across), y = r_->to(across);
    if (x == vb || y == vb) return false;  // (vb a corner there but at another copy)
    if (orient2d(p1, p2, pb) > 0) return false;  // (pb inside a face that does not hold vb)
    const std::uint32_t o = r_->opposite(across);
    if (o == RefinedMesh::none || path_edges_.count(edge_key(x, y))) return false;
    // (Across a target edge the face beyond must continue the layout, not be a cut's other side.)
    if (len(layout_corner(o / 3, int(o % 3)) - p2) > near || len(layout_corner(o / 3, int((o % 3 + 1) % 3)) - p1) > near) return false;
    const Vec2 q = pb - p0, r = p2 - p1, s1 = p1 - p0;
    const double t = -cross(q, s1) / cross(q, r);
    if (!(t > near && t < 1 - near)) return false;
    const double along = dot((1 - t) * p1 + t * p2 - pa, d) / dd;
    if (!(along > u.back() && along < 1)) return false;
    cur = r_->split_edge(across, t);
    blocked_.resize(r_->n_vertices(), 0);
    path.push_back(cur);
    u.push_back(along);
  }
  if (path.back() != vb) return false;
  record_path(e, path);
  forced_t_[e] = std::move(u);
  return true;
}

// Every base edge's path from the disk start as its guide exactly (insert_disk_path), where it can
// be; the others are traced. The images are where the source layout puts them, but the chains'
// images lie on the target layout's chords, inside the circle (and a free image just inside the
// circle outside it goes to its nearest point): drawn at those places a base face can turn over
// (dino -> cow's joined lines: one of 358, its corners up to 1.7e-4 off), and a segment beside
// it would leave a base vertex on the wrong side. The edges at the corners of such faces are traced.
void Builder::insert_disk_paths() {
  const auto& base = out_.source_param.base;
  std::vector<char> turned(image_.size(), 0);
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) {
    Vec2 p[3];
    for (int k = 0; k < 3; ++k) p[k] = layout_copy(image_[base.faces[f][k]], disk_source_->corner(f, k));
    if (orient2d(p[0], p[1], p[2]) <= 0)
      for (std::uint32_t b : base.faces[f]) turned[b] = 1;
  }
  std::size_t exact = 0;
  for (std::uint32_t e = 0; e < g_.edges.size(); ++e) {
    if (traced_[e] || turned[g_.edges[e][0]] || turned[g_.edges[e][1]]) continue;
    poll();
    if (!insert_disk_path(e)) continue;
    ++exact;
    mark_near(e);  // (as trace() does: the paths traced after keep off)
  }
  near_.resize(r_->n_vertices(), 0);
  out_.stats.exact_paths = exact;
}

// Every image needs more free neighbours than base edges: split the edges of its link (each split
// adds a neighbour) until it has.
void Builder::ensure_room() {
  for (std::uint32_t b = 0; b < image_.size(); ++b) ensure_room(b);
}

void Builder::ensure_room(std::uint32_t b) {
  std::vector<std::uint32_t> ring;
  const std::uint32_t v = image_[b];
  for (int guard = 0; guard < 64; ++guard) {
    const bool closed = r_->ring(v, ring);
    if (ring.size() >= g_.rotation[b].size() + 3) break;
    std::uint32_t best = none;
    double bl = -1;
    for (std::size_t i = 0; i + (closed ? 0 : 1) < ring.size(); ++i) {
      const std::uint32_t x = ring[i], y = ring[(i + 1) % ring.size()];
      const double l = norm(r_->position(x) - r_->position(y));
      if (!path_edges_.count(edge_key(x, y)) && l > bl) bl = l, best = r_->find_halfedge(x, y);
    }
    if (best == none) break;
    r_->split_edge(best, 0.5);
    blocked_.resize(r_->n_vertices(), 0);
  }
}

// Splits every edge that joins two blocked vertices without being a path edge (a chord), so that
// every region keeps a free corridor and no region has a chord (Floater's condition).
void Builder::split_chords(const std::vector<std::uint32_t>& around) {
  std::vector<std::uint32_t> ring;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> chords;
  std::unordered_set<std::uint64_t> seen;
  for (std::uint32_t p : around) {
    if (!blocked_[p]) continue;
    r_->ring(p, ring);
    for (std::uint32_t n : ring)
      if (blocked_[n] && !path_edges_.count(edge_key(p, n)) && seen.insert(edge_key(p, n)).second) chords.push_back({p, n});
  }
  for (const auto& [a, b] : chords) r_->split_edge_between(a, b, 0.5);
  blocked_.resize(r_->n_vertices(), 0);
}

// The refined neighbours of image(b) through which a path toward base neighbour `toward` may leave
// so that the paths around b keep the base domain's cyclic order.
std::vector<std::uint32_t> Builder::sector(std::uint32_t b, std::uint32_t toward) {
  std::vector<std::uint32_t> ring;
  r_->ring(image_[b], ring);
  const std::size_t m = ring.size();
  const auto& steps = first_steps_[b];
  std::vector<std::uint32_t> out;
  if (steps.empty()) return ring;
  const std::size_t k = g_.rotation_index(b, toward), nr = g_.rotation[b].size();
  // Cyclic predecessor and successor of k among the traced paths at b.
  std::size_t pred = 0, succ = 0, dp = nr + 1, ds = nr + 1;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::size_t j = g_.rotation_index(b, steps[i].second);
    const std::size_t back = (k + nr - j) % nr, fwd = (j + nr - k) % nr;
    if (back < dp) dp = back, pred = i;
    if (fwd < ds) ds = fwd, succ = i;
  }
  auto pos = [&](std::uint32_t v) {
    const std::size_t p = static_cast<std::size_t>(std::find(ring.begin(), ring.end(), v) - ring.begin());
    MM_ASSERT(p < m, "a traced path left its base vertex through a vertex that is no longer a neighbour");
    return p;
  };
  const std::size_t pp = pos(steps[pred].first), ps = pos(steps[succ].first);
  for (std::size_t i = (pp + 1) % m; i != ps; i = (i + 1) % m) out.push_back(ring[i]);
  return out;
}

// The source's base edge e (a curve on the source surface, Π_s⁻¹ of the straight base edge), moved
// by the alignment and projected onto the target: the route a path should follow.
void Builder::build_guide(std::uint32_t e) {
  const std::uint32_t a = g_.edges[e][0], b = g_.edges[e][1];
  const auto& faces = out_.source_param.base.faces;
  std::uint32_t f = none;
  int ia = 0, ib = 0;
  for (std::uint32_t k = 0; k < faces.size() && f == none; ++k)
    for (int i = 0; i < 3; ++i)
      if (faces[k][i] == a && faces[k][(i + 1) % 3] == b) f = k, ia = i, ib = (i + 1) % 3;
      else if (faces[k][i] == b && faces[k][(i + 1) % 3] == a) f = k, ib = i, ia = (i + 1) % 3;
  MM_ASSERT(f != none, "a base edge without a face");
  constexpr int steps = 16;
  auto& g = guide_[e];
  g.clear();
  g.push_back(r_->position(image_[a]));
  for (int k = 1; k < steps; ++k) {
    const double u = double(k) / steps;
    if (disk_) {  // the straight segment of the disk, through the target's layout
      const Vec2 p = (1 - u) * disk_source_->seen_from(a, b) + u * disk_source_->seen_from(b, a);
      g.push_back(surface_position(t_, from_disk(p)));
      continue;
    }
    if (chord_guides_) {  // the chord between the images, onto the target (a re-solve of a disk start's map)
      Vec3 q;
      closest_->closest((1 - u) * g.front() + u * r_->position(image_[b]), &q);
      g.push_back(q);
      continue;
    }
    if (sphere_) {  // the great arc between the two directions, through the target's chart
      const Vec3 arc = (1 - u) * sphere_image_[a] + u * sphere_image_[b];
      if (norm(arc) > 1e-9) {  // (ends never antipodal in practice)
        g.push_back(surface_position(t_, from_sphere(normalized(arc))));
        continue;
      }
    }
    Vec3 w;
    w[ia] = 1 - u, w[ib] = u;
    const SurfacePoint sp = source_index_->to_surface({f, w});
    Vec3 q;
    const auto c = s_.topology.face_vertices(Face(sp.face));
    const Vec3 n = sp.bary.x * source_normal_[c[0].idx] + sp.bary.y * source_normal_[c[1].idx] + sp.bary.z * source_normal_[c[2].idx];
    closest_->closest_facing(apply_similarity(out_.alignment, surface_position(s_, sp)), to_target_normal(n), &q);
    g.push_back(q);
  }
  g.push_back(r_->position(image_[b]));
}

bool Builder::trace(std::uint32_t e) {
  const std::uint32_t a = g_.edges[e][0], b = g_.edges[e][1];
  const std::uint32_t va = image_[a], vb = image_[b];
  const std::vector<std::uint32_t> start = sector(a, b), end = sector(b, a);
  const std::size_t n = r_->n_vertices();
  if (dist_.size() < n) dist_.resize(n), prev_.resize(n), stamp_.resize(n, 0);
  ++round_;
  std::unordered_set<std::uint32_t> end_set(end.begin(), end.end());
  const Vec3 goal = r_->position(vb);
  // Two base vertices on one point (a chain's crowded onto a much shorter target line): no path has
  // a length to follow, and the map could not be one to one. (Merely close is fine: with its
  // features cow -> dino has two closer than 10^-12 of the diagonal, and its morph is certified.)
  if (!(norm(goal - r_->position(va)) > 0))
    throw SolverError("correspondence: the base vertices " + std::to_string(a) + " and " + std::to_string(b) +
                      " map to one point of the target (a feature line or boundary loop far shorter or coarser there?); add feature points along it");
  using Item = std::pair<double, std::uint32_t>;  // (dist + heuristic, vertex)
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  // A direct edge a-b, if both sectors allow it.
  const bool direct = std::find(start.begin(), start.end(), vb) != start.end() && end_set.count(va);
  for (std::uint32_t s : start) {
    if (blocked_[s]) continue;
    stamp_[s] = round_;
    dist_[s] = norm(r_->position(s) - r_->position(va));
    prev_[s] = va;
    queue.push({dist_[s] + norm(r_->position(s) - goal), s});
  }
  // Cost: length, more away from the guide (a soft corridor of width about a tenth of the edge).
  const auto& guide = guide_[e];
  double glen = 0;
  for (std::size_t i = 1; i < guide.size(); ++i) glen += norm(guide[i] - guide[i - 1]);
  const double rho2 = std::pow(0.03 * std::max(glen, 1e-9 * target_diagonal_), 2);  // (a guide of no length: still finite)
  auto penalty = [&](Vec3 x) { return 1 + nearest_on_polyline(guide, x).d2 / rho2; };
  std::vector<std::uint32_t> ring;
  double best = direct ? norm(goal - r_->position(va)) : 1e300;
  std::uint32_t best_last = direct ? va : none;
  while (!queue.empty()) {
    const auto [key, v] = queue.top();
    queue.pop();
    if (key >= best) break;
    const double dv = dist_[v];
    if (key > dv + norm(r_->position(v) - goal) + 1e-12 * (1 + key)) continue;  // stale
    if (end_set.count(v)) {
      const double total = dv + norm(r_->position(v) - goal) * penalty(goal);
      if (total < best) best = total, best_last = v;
    }
    r_->ring(v, ring);
    for (std::uint32_t w : ring) {
      if (blocked_[w]) continue;
      const double d = dv + norm(r_->position(w) - r_->position(v)) * (penalty(r_->position(w)) + (w < near_.size() && near_[w] ? 2.0 : 0.0));
      if (!(d < 1e300) || (stamp_[w] == round_ && d >= dist_[w])) continue;  // (never a NaN in the queue: it would never leave)
      stamp_[w] = round_;
      dist_[w] = d;
      prev_[w] = v;
      queue.push({d + norm(r_->position(w) - goal), w});
    }
  }
  if (best_last == none) return false;
  std::vector<std::uint32_t> path{vb};
  for (std::uint32_t v = best_last; v != va; v = prev_[v]) path.push_back(v);
  path.push_back(va);
  std::reverse(path.begin(), path.end());
  record_path(e, path);
  split_chords(paths_[e]);
  mark_near(e);
  return true;
}

// Traces e; when it is blocked, refines around both ends and tries once more.
bool Builder::trace_or_refine(std::uint32_t e) {
  if (trace(e)) return true;
  ++out_.stats.path_retries;
  std::vector<std::uint32_t> ring, around;
  for (std::uint32_t b : g_.edges[e]) {
    r_->ring(image_[b], ring);
    around.insert(around.end(), ring.begin(), ring.end());
  }
  for (std::uint32_t v : around) {
    r_->ring(v, ring);
    for (std::uint32_t w : ring)
      if (!path_edges_.count(edge_key(v, w)) && v < w) r_->split_edge_between(v, w, 0.5);
  }
  blocked_.resize(r_->n_vertices(), 0);
  return trace(e);
}

void Builder::trace_all() {
  const auto t0 = std::chrono::steady_clock::now();
  stage("trace");
  const std::size_t ne = g_.edges.size(), nb = image_.size();
  guide_.assign(ne, {});
  for (std::uint32_t e = 0; e < ne; ++e)
    if (!traced_[e]) build_guide(e);
  // Spanning tree first (Praun et al.: no cycle, so no region yet to get wrong), then the rest, short first.
  std::vector<std::uint32_t> order(ne), parent(nb);
  std::iota(parent.begin(), parent.end(), 0u);
  std::function<std::uint32_t(std::uint32_t)> find = [&](std::uint32_t x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  std::iota(order.begin(), order.end(), 0u);
  auto length = [&](std::uint32_t e) { return norm(r_->position(image_[g_.edges[e][0]]) - r_->position(image_[g_.edges[e][1]])); };
  std::vector<double> len(ne);
  for (std::uint32_t e = 0; e < ne; ++e) len[e] = length(e);
  std::sort(order.begin(), order.end(), [&](std::uint32_t x, std::uint32_t y) { return len[x] < len[y]; });
  for (std::uint32_t e = 0; e < ne; ++e)
    if (traced_[e]) parent[find(g_.edges[e][0])] = find(g_.edges[e][1]);
  std::vector<std::uint32_t> tree, rest;
  for (std::uint32_t e : order) {
    if (traced_[e]) continue;
    const std::uint32_t x = find(g_.edges[e][0]), y = find(g_.edges[e][1]);
    if (x != y) parent[x] = y, tree.push_back(e);
    else rest.push_back(e);
  }
  tree.insert(tree.end(), rest.begin(), rest.end());
  const std::size_t budget = options_.max_refined_vertices ? options_.max_refined_vertices
                                                           : std::max<std::size_t>(500000, 50 * t_.positions.size());
  std::size_t done = 0;
  for (std::uint32_t e : tree) {
    poll();
    if (r_->n_vertices() > budget)
      throw RefinementBudget("correspondence: after " + std::to_string(done) + " of " + std::to_string(tree.size()) +
                        " base edges the traced paths have refined the target to " + std::to_string(r_->n_vertices()) +
                        " vertices (it has " + std::to_string(t_.positions.size()) +
                        "): the base-domain map is too distorted for these shapes; " +
                        (features_.source.points.size() >= 2 && features_.source.lines.empty()
                             ? std::string("join the feature points by feature lines, a path from one to the next (meshmorph morph --join does; docs/correspond.md)")
                             : std::string("add feature points pairing their extremities (docs/correspond.md)")));
    ++done;
    if (!trace_or_refine(e))
      throw SolverError("correspondence: the base edge " + std::to_string(g_.edges[e][0]) + "-" + std::to_string(g_.edges[e][1]) +
                        " cannot be traced on the target without crossing another (add feature points near it)");
  }
  out_.stats.paths = ne;
  out_.stats.seconds_trace = seconds_since(t0);
}

// The canonical parameter of each vertex of e's path along the base edge (from edges[e][0]; a
// multiple of 2^-53 so that 1 - t is exact): 0 at the first, 1 at the last. Where the path has a
// guide — Π_s⁻¹ of the straight base edge, sampled at even parameters and carried onto the target —
// a path vertex takes mostly the parameter of its nearest guide point (9/10; the rest its arc
// length, which keeps the parameters strictly increasing): a source point at parameter u of the
// base edge then maps to where the guide says u is, not to the same share of the path's length
// (on cow <-> remesh 0.59% -> 0.42% mean error). Forced paths (feature lines, boundaries) by arc length.
std::vector<double> Builder::edge_parameter(std::uint32_t e) const {
  const auto& p = paths_[e];
  if (e < forced_t_.size() && forced_t_[e].size() == p.size()) {
    std::vector<double> t(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) t[i] = i + 1 == p.size() ? 1.0 : i == 0 ? 0.0 : quantize_edge_parameter(forced_t_[e][i]);
    return t;
  }
  std::vector<double> s(p.size(), 0);
  for (std::size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + norm(r_->position(p[i]) - r_->position(p[i - 1]));
  const std::vector<Vec3>* guide = e < guide_.size() && guide_[e].size() >= 2 ? &guide_[e] : nullptr;
  std::vector<double> g(p.size(), 0.0);
  if (guide) {
    const double n = double(guide->size() - 1);
    double run = 0;  // (non-decreasing along the path)
    for (std::size_t i = 0; i < p.size(); ++i) {
      run = std::max(run, nearest_on_polyline(*guide, r_->position(p[i])).at / n);
      g[i] = run;
    }
  }
  std::vector<double> t(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double arc = s.back() > 0 ? s[i] / s.back() : 0;
    t[i] = i + 1 == p.size() ? 1.0 : i == 0 ? 0.0 : quantize_edge_parameter(guide ? 0.9 * g[i] + 0.1 * arc : arc);
  }
  return t;
}

// Per refined face, the source base face whose region it lies in: a flood fill from each base
// face's first path edge, stopped by path edges.
std::vector<std::uint32_t> Builder::assign_regions() const {
  const auto& base = out_.source_param.base;
  const std::size_t nf = r_->n_faces();
  std::vector<std::uint32_t> region(nf, none);
  std::vector<std::uint32_t> stack;
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) {
    const auto& bf = base.faces[f];
    const std::uint32_t e = g_.edge(bf[0], bf[1]);
    const auto& p = paths_[e];
    const bool forward = g_.edges[e][0] == bf[0];
    const std::uint32_t h = forward ? r_->find_halfedge(p[0], p[1]) : r_->find_halfedge(p[p.size() - 1], p[p.size() - 2]);
    if (h == none) throw InvariantError("embedding: a path edge is not an edge");
    if (region[h / 3] != none) throw SolverError("correspondence: the traced regions do not match the base faces (a path went around the wrong side)");
    region[h / 3] = f;
    stack.push_back(h / 3);
    while (!stack.empty()) {
      const std::uint32_t g = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t hh = 3 * g + k, o = r_->opposite(hh);
        if (o == none || path_edges_.count(edge_key(r_->from(hh), r_->to(hh)))) continue;
        if (region[o / 3] == f) continue;
        if (region[o / 3] != none) throw SolverError("correspondence: two traced regions touch across a non-path edge");
        region[o / 3] = f;
        stack.push_back(o / 3);
      }
    }
  }
  for (std::uint32_t f = 0; f < nf; ++f)
    if (region[f] == none) throw SolverError("correspondence: part of the target lies in no traced region");
  return region;
}

// Cuts the refined target into regions and embeds each in its base face.
void Builder::embed() {
  const auto t0 = std::chrono::steady_clock::now();
  stage("embed");
  region_ = assign_regions();
  edge_t_.resize(paths_.size());
  for (std::uint32_t e = 0; e < paths_.size(); ++e) edge_t_[e] = edge_parameter(e);
  std::vector<std::vector<std::uint32_t>> faces_of(out_.source_param.base.faces.size());
  for (std::uint32_t f = 0; f < region_.size(); ++f) faces_of[region_[f]].push_back(f);
  out_.target.layout.assign(r_->n_faces(), {});
  guided_.assign(faces_of.size(), 0);
  embed_regions(faces_of, nullptr);
  out_.target.region = region_;
  count_flipped();
  out_.stats.seconds_embed = seconds_since(t0);
}

// The refined triangles that are not positive in their base face, and the guided regions.
void Builder::count_flipped() {
  const auto& te = out_.target;
  std::size_t flipped = 0;
  for (const auto& l : te.layout)
    if (orient2d(Vec2{l[0].y, l[0].z}, Vec2{l[1].y, l[1].z}, Vec2{l[2].y, l[2].z}) <= 0) ++flipped;
  out_.stats.flipped = flipped;
  out_.stats.guided_regions = static_cast<std::size_t>(std::count(guided_.begin(), guided_.end(), 1));
}

// Embeds each region (all, or those `only` marks) in its base face: mean value weights (a Tutte
// map with a convex boundary, bijective), blended toward the closest-point guide where that stays
// bijective. Writes out_.target.layout of their faces and guided_.
void Builder::embed_regions(const std::vector<std::vector<std::uint32_t>>& faces_of, const std::vector<char>* only) {
  const auto& base = out_.source_param.base;
  const std::size_t nv = r_->n_vertices();
  auto& te = out_.target;
  std::vector<std::int32_t> local(nv, -1);
  std::vector<Vec2> xy(nv);
  std::vector<char> on_boundary(nv, 0);
  std::vector<std::uint32_t> ring;
  const auto& edge_t = edge_t_;
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) {
    if (only && !(*only)[f]) continue;
    poll();
    const auto& bf = base.faces[f];
    // The region is laid out in the base face's barycentric frame (w1, w2): corners (0,0), (1,0),
    // (0,1). Convex combinations and orientations are affine-invariant, so this is the isometric
    // layout up to an affine map, and a point on a base edge at canonical parameter t (a multiple
    // of 2^-53, see edge_parameters) gets exact coordinates, the same in both faces of the edge.
    std::vector<std::uint32_t> bverts;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t e = g_.edge(bf[k], bf[(k + 1) % 3]);
      const bool forward = g_.edges[e][0] == bf[k];
      const auto& p = paths_[e];
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double u = forward ? edge_t[e][i] : 1 - edge_t[e][i];
        xy[p[i]] = k == 0 ? Vec2{u, 0} : k == 1 ? Vec2{1 - u, u} : Vec2{0, 1 - u};
        if (!on_boundary[p[i]]) bverts.push_back(p[i]);
        on_boundary[p[i]] = 1;
      }
    }
    // Interior vertices: those of the region's faces not on its boundary.
    std::vector<std::uint32_t> inner;
    std::vector<std::pair<std::uint32_t, int>> first_face;  // per interior vertex: a face and corner it is at
    for (std::uint32_t g : faces_of[f])
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = r_->face(g)[k];
        if (!on_boundary[v] && local[v] < 0) local[v] = static_cast<std::int32_t>(inner.size()), inner.push_back(v), first_face.push_back({g, k});
      }
    // Mean value weights of each interior vertex's ring (3D angles), and the Tutte layout: every
    // interior vertex the weighted mean of its neighbours, the boundary fixed on the base face's
    // edges (convex), so that the layout is an embedding (Floater).
    std::vector<std::vector<std::pair<std::uint32_t, double>>> weights(inner.size());
    for (std::size_t i = 0; i < inner.size(); ++i) {
      const std::uint32_t v = inner[i];
      const bool closed = r_->ring(v, ring);
      MM_ASSERT(closed, "an interior region vertex on the mesh boundary");
      const std::size_t m = ring.size();
      const Vec3 pv = r_->position(v);
      std::vector<double> tan_half(m);
      for (std::size_t j = 0; j < m; ++j) {  // tan(θ/2) = |a × c| / (|a| |c| + a · c), no trigonometry
        const Vec3 a = r_->position(ring[j]) - pv, c = r_->position(ring[(j + 1) % m]) - pv;
        tan_half[j] = norm(cross(a, c)) / (norm(a) * norm(c) + dot(a, c));
      }
      for (std::size_t j = 0; j < m; ++j) {
        const double len = std::max(norm(r_->position(ring[j]) - pv), 1e-300);
        weights[i].push_back({ring[j], (tan_half[(j + m - 1) % m] + tan_half[j]) / len});
      }
      // A degenerate refined triangle (a zero or straight angle at v, coincident points) gives no
      // usable mean-value weights: that vertex takes Tutte's uniform ones, which keep the system
      // an M-matrix.
      bool usable = true;
      for (const auto& [u, w] : weights[i]) usable = usable && std::isfinite(w) && w > 0;
      if (!usable)
        for (auto& e : weights[i]) e.second = 1;
    }
    // Solves for the vertices `solve` marks (all when null), the others staying where xy has them.
    auto solve_layout = [&](const std::vector<char>* solve) {
      std::vector<std::int32_t> row(inner.size(), -1);
      std::vector<std::size_t> rows;
      for (std::size_t i = 0; i < inner.size(); ++i)
        if (!solve || (*solve)[i]) row[i] = static_cast<std::int32_t>(rows.size()), rows.push_back(i);
      if (rows.empty()) return;
      std::vector<Eigen::Triplet<double>> trip;
      Eigen::VectorXd bx = Eigen::VectorXd::Zero(rows.size()), by = Eigen::VectorXd::Zero(rows.size());
      for (std::size_t r = 0; r < rows.size(); ++r) {
        const int ri = static_cast<int>(r);
        double sum = 0;
        for (const auto& [u, w] : weights[rows[r]]) {
          sum += w;
          const std::int32_t lu = on_boundary[u] ? -1 : local[u];
          if (lu >= 0 && row[lu] >= 0) trip.emplace_back(ri, row[lu], -w);
          else bx[ri] += w * xy[u].x, by[ri] += w * xy[u].y;
        }
        trip.emplace_back(ri, ri, sum);
      }
      const int nr = static_cast<int>(rows.size());
      Eigen::VectorXd x, y;
      if (nr <= kDenseEmbedding) {
        // Most regions are small: a dense LU is quicker there than the sparse one's analysis.
        Eigen::MatrixXd a = Eigen::MatrixXd::Zero(nr, nr);
        for (const auto& e : trip) a(e.row(), e.col()) += e.value();
        const Eigen::PartialPivLU<Eigen::MatrixXd> lu(a);
        Eigen::MatrixXd rhs(nr, 2);
        rhs.col(0) = bx, rhs.col(1) = by;
        const Eigen::MatrixXd sol = lu.solve(rhs);
        x = sol.col(0), y = sol.col(1);
        if (!sol.allFinite()) throw SolverError("correspondence: the region embedding system is singular");
      } else {
        Eigen::SparseMatrix<double> a(nr, nr);
        a.setFromTriplets(trip.begin(), trip.end());
        Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
        lu.compute(a);
        if (lu.info() != Eigen::Success) throw SolverError("correspondence: the region embedding system is singular");
        x = lu.solve(bx), y = lu.solve(by);
      }
      for (std::size_t r = 0; r < rows.size(); ++r) xy[inner[rows[r]]] = {x[static_cast<int>(r)], y[static_cast<int>(r)]};
    };
    auto positive = [&] {
      for (std::uint32_t g : faces_of[f]) {
        const auto& c = r_->face(g);
        if (orient2d(xy[c[0]], xy[c[1]], xy[c[2]]) <= 0) return false;
      }
      return true;
    };
    solve_layout(nullptr);
    // Projection guide: where the aligned closest source point of each interior vertex says it
    // belongs in this base face. Every vertex that has one goes there, except around the faces that
    // would fold: those vertices, and rings around them growing until no face folds, are laid out
    // by the mean value weights with the rest held (checked exactly). When that does not come
    // right, the Tutte layout is blended toward the goals as far as every face stays positive
    // (λ = 1, 1/2, 1/4, 1/8, else 0): the Tutte embedding is the certified fallback.
    guided_[f] = 0;
    if (!inner.empty() && options_.align_interior && !sphere_ && !chord_guides_ && !disk_) {
      std::vector<Vec2> goal(inner.size());
      std::vector<char> has(inner.size(), 0);
      std::uint32_t hint = ~0u;
      for (std::size_t i = 0; i < inner.size(); ++i) {
        const auto [g, k] = first_face[i];
        const auto& pb = r_->parent_bary(g)[k];
        const auto pc = t_.topology.face_vertices(Face(r_->parent(g)));
        const Vec3 n = pb.x * target_normal_[pc[0].idx] + pb.y * target_normal_[pc[1].idx] + pb.z * target_normal_[pc[2].idx];
        // (The last answer as the hint: inner vertices come in the target's order, near one another.)
        SurfacePoint sp = source_closest_->closest_facing(detail::apply_inverse(out_.alignment, r_->position(inner[i])), to_source_normal(n), nullptr, hint);
        hint = sp.face;
        // A nearest point is often on a source edge or vertex (outside a convex crease every target
        // vertex projects onto the crease): goals exactly on a source edge make target edges run
        // along it and the metamesh grow faces of zero source area. A thousandth inside the face.
        if (min_weight(sp.bary) < 1e-3) sp.bary = 0.999 * sp.bary + Vec3{1e-3 / 3, 1e-3 / 3, 1e-3 / 3};
        const BasePoint bp = source_index_->to_base(sp);
        if (bp.face != f) continue;
        goal[i] = {bp.bary.y, bp.bary.z};
        has[i] = 1;
      }
      std::vector<Vec2> tutte(inner.size());
      for (std::size_t i = 0; i < inner.size(); ++i) tutte[i] = xy[inner[i]];
      if (options_.untangle) {
        std::vector<char> solve(inner.size());
        for (std::size_t i = 0; i < inner.size(); ++i) solve[i] = !has[i];
        for (int round = 0; round < 8 && !guided_[f]; ++round) {
          for (std::size_t i = 0; i < inner.size(); ++i) xy[inner[i]] = solve[i] ? tutte[i] : goal[i];
          solve_layout(&solve);
          std::size_t held = 0;
          for (char c : solve) held += !c;
          if (positive()) {
            guided_[f] = 1;
            break;
          }
          if (!held) break;
          // Free the corners of every folded face, then `round` rings around them.
          for (std::uint32_t g : faces_of[f]) {
            const auto& c = r_->face(g);
            if (orient2d(xy[c[0]], xy[c[1]], xy[c[2]]) > 0) continue;
            for (std::uint32_t v : c)
              if (!on_boundary[v]) solve[static_cast<std::size_t>(local[v])] = 1;
          }
          for (int ring_step = 0; ring_step < round; ++ring_step) {
            std::vector<char> grown = solve;
            for (std::uint32_t g : faces_of[f]) {
              const auto& c = r_->face(g);
              bool any = false;
              for (std::uint32_t v : c) any = any || (!on_boundary[v] && solve[static_cast<std::size_t>(local[v])]);
              if (!any) continue;
              for (std::uint32_t v : c)
                if (!on_boundary[v]) grown[static_cast<std::size_t>(local[v])] = 1;
            }
            solve = std::move(grown);
          }
        }
        if (!guided_[f])
          for (std::size_t i = 0; i < inner.size(); ++i) xy[inner[i]] = tutte[i];
      }
      for (double lambda : {1.0, 0.5, 0.25, 0.125}) {
        if (guided_[f]) break;
        for (std::size_t i = 0; i < inner.size(); ++i)
          xy[inner[i]] = has[i] ? (1 - lambda) * tutte[i] + lambda * goal[i] : tutte[i];
        if (positive()) {
          guided_[f] = 1;
          break;
        }
        for (std::size_t i = 0; i < inner.size(); ++i) xy[inner[i]] = tutte[i];
      }
    }
    // Corner weights in the base face.
    for (std::uint32_t g : faces_of[f]) {
      const auto& c = r_->face(g);
      for (int k = 0; k < 3; ++k) te.layout[g][k] = {1 - xy[c[k]].x - xy[c[k]].y, xy[c[k]].x, xy[c[k]].y};
    }
    for (std::uint32_t v : inner) local[v] = -1;
    for (std::uint32_t v : bverts) on_boundary[v] = 0;
  }
}

// M on the source vertices (each located in the embedded regions of its base face) and M^-1 on the
// target vertices; all of them, or those of the base faces `only` marks (the rest kept).
void Builder::dense_map(const std::vector<char>* only) {
  const auto t0 = std::chrono::steady_clock::now();
  stage("dense map");
  const auto& te = out_.target;
  const auto& param = out_.source_param;
  const std::size_t nb = param.base.faces.size();
  auto wanted = [&](std::uint32_t f) { return !only || (*only)[f]; };
  // Per base face a bucket grid over (w1, w2) of its refined faces.
  std::vector<std::vector<std::uint32_t>> faces_of(nb);
  for (std::uint32_t g = 0; g < te.faces.size(); ++g)
    if (wanted(te.region[g])) faces_of[te.region[g]].push_back(g);
  std::vector<std::uint32_t> k(nb, 1);
  std::vector<std::vector<std::vector<std::uint32_t>>> grid(nb);
  auto uv = [&](std::uint32_t g, int c) { return Vec2{te.layout[g][c].y, te.layout[g][c].z}; };
  for (std::uint32_t f = 0; f < nb; ++f) {
    if (!wanted(f)) continue;
    k[f] = std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::sqrt(faces_of[f].size() / 2.0)));
    grid[f].assign(std::size_t(k[f]) * k[f], {});
    for (std::uint32_t g : faces_of[f]) {
      const Vec2 c[3] = {uv(g, 0), uv(g, 1), uv(g, 2)};
      for_each_covered_cell(std::span<const Vec2>(c, 3), k[f], 1e-9, [&](std::uint32_t i, std::uint32_t j) { grid[f][j * k[f] + i].push_back(g); });
    }
  }
  out_.map.resize(s_.positions.size());
  std::size_t unmapped = 0;
  for (std::size_t v = 0; v < s_.positions.size(); ++v) {
    const BasePoint& bp = param.point[v];
    const std::uint32_t f = bp.face;
    if (!wanted(f)) continue;
    const Vec2 x{bp.bary.y, bp.bary.z};
    const auto cell = [&](double c) { return std::min<std::uint32_t>(k[f] - 1, static_cast<std::uint32_t>(std::clamp(c, 0.0, 1.0) * k[f])); };
    BestTriangle best;
    auto consider = [&](std::uint32_t g) { best.consider(g, x, uv(g, 0), uv(g, 1), uv(g, 2)); };
    for (std::uint32_t g : grid[f][cell(x.y) * k[f] + cell(x.x)]) consider(g);
    if (best.score < -1e-9)
      for (std::uint32_t g : faces_of[f]) consider(g);
    if (best.id == none || best.score < -1e-6) {
      ++unmapped;
      out_.map[v] = {};
      continue;
    }
    const Vec3 bw = clamp_normalize(best.weights);
    const auto& pb = te.parent_bary[best.id];
    out_.map[v] = {te.parent[best.id], clamp_normalize(bw.x * pb[0] + bw.y * pb[1] + bw.z * pb[2])};
  }
  // (A local re-solve keeps the other base faces' vertices, located before.)
  out_.stats.unmapped = unmapped;
  // Inverse: every target vertex is a refined vertex with a layout in a region.
  const ParameterizationIndex& index = *source_index_;
  out_.inverse.resize(t_.positions.size());
  std::vector<char> done(t_.positions.size(), 0);
  for (std::uint32_t g = 0; g < te.faces.size(); ++g) {
    if (!wanted(te.region[g])) continue;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = te.faces[g][c];
      if (v >= done.size() || done[v]) continue;
      done[v] = 1;
      out_.inverse[v] = index.to_surface({te.region[g], clamp_normalize(te.layout[g][c])});
    }
  }
  out_.stats.seconds_dense = seconds_since(t0);
}

void Builder::run() {
  check_topology();
  source_normal_ = vertex_normals(s_);
  target_normal_ = vertex_normals(t_);
  const Correspondence* reuse = options_.reuse;
  const bool same_meshes = reuse && reuse->state && reuse->state->source == &s_ && reuse->state->target == &t_;
  const bool same_maps = same_meshes && same_feature_vertices(reuse->state->features.source, features_.source) && same_pinned_vertices(reuse->state->features, features_);
  // The editor's re-solve after a feature point was removed (or added at a base vertex): the kept
  // MAPS still has every feature point as a base vertex, so the re-solve keeps it, local or full
  // (and the editor's pins, ids of its base vertices, stay meaningful).
  const bool kept_maps = !same_maps && same_meshes && options_.incremental && maps_keeps(reuse->source_param, reuse->state->features, features_);
  // Feature points added at vertices that are no base vertices (up to kMaxInserted): the local
  // re-solve inserts them into the kept MAPS one by one; when it fails, the full solve splits them
  // into the kept MAPS too, and makes MAPS anew only when a split is refused.
  const bool insert_some = !same_maps && !kept_maps && same_meshes && options_.incremental &&
                           maps_keeps(reuse->source_param, reuse->state->features, features_, kMaxInserted);
  // Lines changed on the source side, with the same feature points: the local re-solve splits the
  // ends of shortened ones into the kept MAPS, makes the others chains of it (make_base_chain), and
  // places the chains anew; when that fails, MAPS anew.
  source_lines_changed_ = !same_maps && !kept_maps && !insert_some && same_meshes && options_.incremental && !reuse->state->sphere &&
                          maps_keeps_for_lines(reuse->source_param, reuse->state->features, features_, line_ends_, lines_to_chain_);
  if (same_maps || kept_maps || insert_some || source_lines_changed_) {
    reused_ = reuse->state.get();
    source_param_ = reused_->source_param;
    source_index_ = reused_->source_index;
    closest_ = reused_->closest;
    source_closest_ = reused_->source_closest;
    target_sphere_ = reused_->target_sphere;  // (a full solve of other target features makes its own)
  }
  kept_maps_ = kept_maps;
  if (!(reused_ && options_.incremental && resolve_locally())) {
    if (insert_some) {  // (the reused MAPS lacks the new points)
      for (std::uint32_t v : features_.source.points)
        if (reuse->source_param.base_vertex_of[v] < 0) split_points_.push_back(v);
    }
    if (insert_some || source_lines_changed_) {
      reused_ = nullptr;
      source_param_.reset();
      source_index_.reset();
      target_sphere_.reset();
    }
    full_solve();
  }
  if (options_.keep_state) {
    if (out_.stats.resolve != "unchanged") save_state();
  } else {
    out_.state.reset();
  }
  // Π_s⁻¹ for the metamesh, kept alive with the copy of the parameterization it refers to (the
  // metamesh uses it only while that copy equals source_param).
  if (source_index_ && source_param_) {
    auto keep = std::make_shared<std::pair<std::shared_ptr<const Parameterization>, std::shared_ptr<const ParameterizationIndex>>>(source_param_, source_index_);
    out_.source_index = std::shared_ptr<const ParameterizationIndex>(keep, keep->second.get());
  }
}

void Builder::full_solve() {
  auto t0 = std::chrono::steady_clock::now();
  out_ = Correspondence{};
  out_.pins = pins_;
  stage("maps");
  // (A reused result with a kept state says what it was solved for: other source features need
  // MAPS anew. Without a state the caller vouches for the same features.)
  const auto* kept_state = options_.reuse ? options_.reuse->state.get() : nullptr;
  std::optional<Parameterization> split;
  if (!split_points_.empty()) {
    split = options_.reuse->source_param;
    for (std::uint32_t v : split_points_)
      if (!make_base_chain(s_, *split, {v}, features_.source)) {
        split.reset();
        break;
      }
  }
  if (split) {
    out_.source_param = std::move(*split);
    out_.stats.reused = true;
    split_maps_ = true;
  } else if (options_.reuse && (!kept_state || kept_maps_ || (same_feature_vertices(kept_state->features.source, features_.source) && same_pinned_vertices(kept_state->features, features_)))) {
    out_.source_param = options_.reuse->source_param;
    out_.stats.reused = true;
  } else {
    // Pinned vertices are base vertices: MAPS keeps them as it keeps feature points.
    Features kept = features_.source;
    kept.point_names.resize(kept.points.size());
    for (const VertexPin& p : features_.pins) kept.points.push_back(p.source_vertex), kept.point_names.push_back(p.name);
    // The editor's pins name base vertices of the reused result's MAPS: their vertices stay base
    // vertices of the new one (as pinned vertices are), and the pins are renumbered into it.
    std::vector<std::uint32_t> pinned;
    if (options_.reuse)
      for (const Pin& p : pins_) {
        const auto& old_base = options_.reuse->source_param.base;
        if (p.base_vertex >= old_base.vertex.size()) throw InputError("", 0, "pin: base vertex " + std::to_string(p.base_vertex) + " out of range");
        const std::uint32_t v = old_base.vertex[p.base_vertex];
        pinned.push_back(v);
        if (std::find(kept.points.begin(), kept.points.end(), v) == kept.points.end())
          kept.points.push_back(v), kept.point_names.push_back("pin of base vertex " + std::to_string(p.base_vertex));
      }
    out_.source_param = build_maps(s_, kept, options_.maps);
    for (std::size_t i = 0; i < pinned.size(); ++i) pins_[i].base_vertex = static_cast<std::uint32_t>(out_.source_param.base_vertex_of[pinned[i]]);
    out_.pins = pins_;
  }
  out_.stats.seconds_maps = seconds_since(t0);
  if (!source_index_) {
    source_param_ = std::make_shared<const Parameterization>(out_.source_param);
    source_index_ = std::make_shared<const ParameterizationIndex>(s_, *source_param_);
  }
  if (options_.align_interior && !source_closest_) source_closest_ = std::make_shared<const detail::ClosestPoint>(s_);
  validate_features(t_, features_.target);
  align();
  g_ = base_graph(out_.source_param.base);
  // M0 on the base vertices, the paths, the embedding and the dense map; when the paths refine the
  // target past the budget, or the map folds, from the spherical start or an unrelaxed closest-point
  // one: once more from the closest points, relaxed (on dissimilar shapes with feature points the
  // sphere's crowding can wind the paths where the aligned closest points do not: cow -> bull with
  // six features).
  retry_ = false;
  skip_disk_ = false;
  chord_guides_ = false;
  for (;;) {
    const std::size_t nb = out_.source_param.base.vertex.size();
    image_.assign(nb, none);
    first_steps_.assign(nb, {});
    paths_.assign(g_.edges.size(), {});
    traced_.assign(g_.edges.size(), 0);
    forced_t_.assign(g_.edges.size(), {});
    blocked_.assign(r_->n_vertices(), 0);
    near_.clear();
    path_edges_.clear();
    chains_.clear();
    sphere_ = false;
    sphere_image_.clear();
    disk_ = false;
    out_.stats.initial = "closest point";
    out_.stats.relax_iterations = 0;
    out_.stats.exact_paths = 0;
    try {
      // Chain vertices (feature lines, boundary loops) first: their paths are forced.
      build_chains();
      for (const Chain& c : chains_) place_chain(c);
      place_images();
      if (disk_) insert_disk_paths();
      ensure_room();
      {
        std::vector<std::uint32_t> all(r_->n_vertices());
        std::iota(all.begin(), all.end(), 0u);
        split_chords(all);
      }
      trace_all();
    } catch (const RefinementBudget&) {
      const std::string why = start_name() + " refined the target past the budget (" + std::to_string(r_->n_vertices()) + " vertices)";
      if (!retry_again()) throw;
      retried(why);
      continue;
    } catch (const SolverError& e) {  // (a base edge that cannot be traced: from the disk start, the others still may)
      if (!disk_) throw;
      const std::string why = start_name() + " failed (" + e.what() + ")";
      retry_again();
      retried(why);
      continue;
    }
    copy_refined_out();
    embed();
    dense_map();
    // A map that folds (flipped refined triangles or unmapped vertices): the same second try.
    if (out_.stats.flipped || out_.stats.unmapped) {
      const std::string why = start_name() + "'s map folded (" + std::to_string(out_.stats.flipped) + " refined triangles flipped, " +
                              std::to_string(out_.stats.unmapped) + " vertices unmapped)";
      if (retry_again()) {
        retried(why);
        continue;
      }
    }
    break;
  }
}

// Whether full_solve() places M0 again, and if so makes ready for it: after the disk start without
// it (the spherical or closest-point start), then once more from the closest points, relaxed; not
// after a second placement, nor after a closest-point start relaxed as much.
bool Builder::retry_again() {
  const bool relaxed_closest = !sphere_ && options_.relax_iterations >= kRetryRelaxIterations;
  if (disk_) {
    skip_disk_ = true;
  } else {
    if (retry_ || relaxed_closest) return false;
    retry_ = true;
  }
  out_.target = TargetEmbedding{};
  out_.stats.flipped = out_.stats.unmapped = 0;
  stage("trace");
  r_ = std::make_unique<RefinedMesh>(t_, out_.stats.target_reversed);
  return true;
}

std::string Builder::start_name() const {
  if (disk_) return "the disk start (cut open along the lines)";
  if (sphere_) return "the spherical start";
  return retry_ ? "the second placement (closest points, relaxed)" : "the closest-point start";
}

// The refined mesh is final: copy it out.
void Builder::copy_refined_out() {
  auto& te = out_.target;
  te.position.resize(r_->n_vertices());
  for (std::uint32_t v = 0; v < r_->n_vertices(); ++v) te.position[v] = r_->position(v);
  te.faces.resize(r_->n_faces());
  te.parent.resize(r_->n_faces());
  te.parent_bary.resize(r_->n_faces());
  for (std::uint32_t f = 0; f < r_->n_faces(); ++f) te.faces[f] = r_->face(f), te.parent[f] = r_->parent(f), te.parent_bary[f] = r_->parent_bary(f);
  te.base_image = image_;
  te.base_edges = g_.edges;
  te.paths = paths_;
  out_.stats.refined_vertices = r_->n_vertices();
  out_.stats.refined_faces = r_->n_faces();
}

void Builder::save_state() {
  auto st = std::make_shared<detail::CorrespondState>();
  st->source = &s_;
  st->target = &t_;
  st->features = features_;
  st->source_param = source_param_;
  st->source_index = source_index_;
  st->closest = closest_;
  st->source_closest = source_closest_;
  st->target_sphere = target_sphere_;
  st->sphere = sphere_;
  st->sphere_image = std::move(sphere_image_);
  st->chord_guides = chord_guides_ || disk_;  // (a re-solve keeps no disk: chords between the images)
  blocked_.resize(r_->n_vertices(), 0);
  near_.resize(r_->n_vertices(), 0);  // (per refined vertex: the splits after the last path too)
  st->refined = std::move(r_);
  st->blocked = std::move(blocked_);
  st->near = std::move(near_);
  st->path_edges = std::move(path_edges_);
  st->first_steps = std::move(first_steps_);
  st->fixed = std::move(fixed_);
  st->guided = std::move(guided_);
  st->edge_t = std::move(edge_t_);
  out_.state = std::move(st);
}

// The editor's re-solve (CorrespondOptions::incremental): the earlier result with only the star of
// each added, moved or removed pin or feature point solved again. False when that cannot be done
// here; full_solve() then starts over (and reports whatever is wrong with the pins).
bool Builder::resolve_locally() {
  const Correspondence& old = *options_.reuse;
  if (old.stats.flipped || old.stats.unmapped || !reused_->refined) return false;
  std::vector<Pin> moved_features;
  std::vector<std::uint32_t> added, released;  // base vertices: feature points added, removed
  std::vector<std::array<std::uint32_t, 2>> inserted;  // feature points at new base vertices
  std::vector<std::size_t> moved_lines;                 // feature lines whose target side changed
  std::vector<std::uint32_t> moved_loops;               // feature points moved along a boundary loop
  if (!feature_changes(moved_features, added, released, inserted, moved_lines, moved_loops)) return false;
  if (inserted.size() > kMaxInserted) return false;
  const bool chains_moved = !moved_lines.empty() || !moved_loops.empty();
  if (chains_moved && !inserted.empty()) return false;
  if (!moved_features.empty() || !released.empty() || !inserted.empty() || chains_moved) {  // as a full solve checks them
    validate_features(s_, features_.source);
    validate_features(t_, features_.target);
  }
  const std::size_t nb = old.source_param.base.vertex.size();
  for (const Pin& q : old.pins)
    if (std::none_of(pins_.begin(), pins_.end(), [&](const Pin& p) { return p.base_vertex == q.base_vertex; })) released.push_back(q.base_vertex);
  for (std::uint32_t b : added)
    if (std::any_of(pins_.begin(), pins_.end(), [&](const Pin& p) { return p.base_vertex == b; })) return false;  // refused by the full solve
  std::vector<Pin> moved;
  std::vector<char> seen(nb, 0);
  for (const Pin& p : pins_) {
    if (p.base_vertex >= nb || seen[p.base_vertex]++ || reused_->fixed[p.base_vertex] || p.target.face >= t_.topology.n_faces()) return false;
    const auto q = std::find_if(old.pins.begin(), old.pins.end(), [&](const Pin& o) { return o.base_vertex == p.base_vertex; });
    if (q != old.pins.end() && q->target.face == p.target.face && q->target.bary == p.target.bary) continue;
    moved.push_back(p);
  }
  moved.insert(moved.end(), moved_features.begin(), moved_features.end());
  // A base vertex no longer held (its feature point or editor pin removed) goes where a full solve
  // guesses a free one: the target point closest to its aligned source position, facing its way.
  // In sphere mode (images from the base domains' spherical charts) it goes to the mean direction
  // of its neighbours' images on the target's sphere instead.
  const BaseGraph old_graph = reused_->sphere && !released.empty() ? base_graph(old.source_param.base) : BaseGraph{};
  for (std::uint32_t b : released) {
    const std::uint32_t v = old.source_param.base.vertex[b];
    if (reused_->sphere) {
      Vec3 d;
      for (std::uint32_t n : old_graph.rotation[b]) d += reused_->sphere_image[n];
      if (!(norm(d) > 0)) return false;
      moved.push_back({b, from_sphere(normalized(d))});
      continue;
    }
    Vec3 x;
    const Vec3 n = apply_similarity(old.alignment, source_normal_[v]) - apply_similarity(old.alignment, Vec3{});
    moved.push_back({b, closest_->closest_facing(apply_similarity(old.alignment, s_.positions[v]), old.stats.target_reversed ? -1.0 * n : n, &x)});
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (moved.empty() && inserted.empty() && !chains_moved) {
    out_ = old;
  } else {  // (what the re-solve makes anew is not copied)
    out_.source_param = old.source_param;
    out_.target.layout = old.target.layout;
    out_.map = old.map;
    out_.inverse = old.inverse;
    out_.alignment = old.alignment;
    out_.stats = old.stats;
  }
  out_.pins = pins_;
  auto& st = out_.stats;
  st.reused = true;
  st.seconds_maps = st.seconds_align = st.seconds_trace = st.seconds_embed = st.seconds_dense = 0;
  st.icp_iterations = 0;
  st.resolved_regions = 0;
  if (moved.empty() && inserted.empty() && !chains_moved) {
    st.resolve = "unchanged";
    return true;
  }
  stage("trace");
  // The state the earlier solve left, copied: it stays valid for its own result.
  sphere_ = reused_->sphere;
  sphere_image_ = reused_->sphere_image;
  chord_guides_ = reused_->chord_guides;
  r_ = std::make_unique<RefinedMesh>(*reused_->refined);
  blocked_ = reused_->blocked;
  near_ = reused_->near;
  path_edges_ = reused_->path_edges;
  first_steps_ = reused_->first_steps;
  fixed_ = reused_->fixed;
  for (std::uint32_t b : released) fixed_[b] = 0;
  for (std::uint32_t b : added) fixed_[b] = 1;
  guided_ = reused_->guided;
  edge_t_ = reused_->edge_t;  // (the regions kept were laid out with these)
  g_ = base_graph(out_.source_param.base);
  image_ = old.target.base_image;
  paths_ = old.target.paths;
  traced_.assign(g_.edges.size(), 1);
  guide_.assign(g_.edges.size(), {});
  region_ = old.target.region;
  const std::size_t old_faces = r_->n_faces();
  std::vector<char> dirty(out_.source_param.base.faces.size(), 0);
  try {
    for (const auto& [v, w] : inserted)
      if (!insert_vertex(v, w, dirty)) return false;
    // Lines changed on the source side: their ends split into the kept MAPS, each then a chain of
    // it. The base vertices of the old chains that no line, feature point or pin holds now are
    // placed anew with the first chain (`released`).
    std::vector<std::uint32_t> released_chain;
    if (source_lines_changed_) {
      // (An end whose split is refused: its line made a chain with flips instead.)
      const std::size_t kept_vertices = out_.source_param.base.vertex.size();
      std::vector<std::size_t> to_chain = lines_to_chain_;
      for (std::uint32_t v : line_ends_) {
        if (split_line_end(v, dirty)) continue;
        std::size_t line = features_.source.lines.size();
        for (std::size_t i = 0; i < features_.source.lines.size(); ++i)
          if (const auto& l = features_.source.lines[i].vertices; l.front() == v || l.back() == v) line = i;
        if (line == features_.source.lines.size()) return false;
        if (std::find(to_chain.begin(), to_chain.end(), line) == to_chain.end()) to_chain.push_back(line);
      }
      for (std::size_t i : to_chain)
        if (!chain_line(i, dirty)) return false;
      for (std::size_t i : moved_lines)
        if (!is_base_chain(out_.source_param, features_.source.lines[i].vertices)) return false;
      const auto& base = out_.source_param.base;
      auto held = [&](std::uint32_t v) {
        for (const auto& l : features_.source.lines)
          if (std::find(l.vertices.begin(), l.vertices.end(), v) != l.vertices.end()) return true;
        if (std::find(features_.source.points.begin(), features_.source.points.end(), v) != features_.source.points.end()) return true;
        for (const VertexPin& p : features_.pins)
          if (p.source_vertex == v) return true;
        for (const Pin& p : pins_)
          if (base.vertex[p.base_vertex] == v) return true;
        return false;
      };
      for (const auto& l : reused_->features.source.lines)
        for (std::uint32_t v : l.vertices) {
          const std::int32_t b = out_.source_param.base_vertex_of[v];
          if (b >= 0 && !held(v) && std::find(released_chain.begin(), released_chain.end(), std::uint32_t(b)) == released_chain.end())
            released_chain.push_back(static_cast<std::uint32_t>(b));
        }
      // And the base vertices a chain's repair added off the line: free, placed with it.
      for (auto b = static_cast<std::uint32_t>(kept_vertices); b < base.vertex.size(); ++b)
        if (!held(base.vertex[b])) released_chain.push_back(b);
      for (std::uint32_t b : released_chain) fixed_[b] = 0;
    }
    for (std::size_t i : moved_lines) {
      if (!move_chain(line_chain(i), i, dirty, released_chain)) return false;
      released_chain.clear();
      region_ = assign_regions();
    }
    // Edges a chain's flips made away from the chains (their ends' images kept): traced now.
    bool traced_more = false;
    if (!trace_untraced(traced_more)) return false;
    if (traced_more) region_ = assign_regions();
    if (!moved_loops.empty()) {  // the boundary loops' chains, anchored at the feature points now
      chains_.clear();
      build_chains();
      for (const Chain& c : chains_) {
        if (!c.closed || std::none_of(moved_loops.begin(), moved_loops.end(),
                                      [&](std::uint32_t v) { return std::find(c.source.begin(), c.source.end(), v) != c.source.end(); }))
          continue;
        if (!move_chain(c, none, dirty)) return false;
        region_ = assign_regions();
      }
    }
    for (const Pin& p : moved) {
      if (!move_image(p, dirty)) return false;
      region_ = assign_regions();
    }
  } catch (const SolverError&) {
    return false;
  }
  st.seconds_trace = seconds_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  stage("embed");
  // Also the regions whose faces changed (a split beside a path end that needed room).
  for (std::uint32_t f = 0; f < r_->n_faces(); ++f)
    if (f >= old_faces) dirty[region_[f]] = 1;
    else if (r_->face(f) != old.target.faces[f] || region_[f] != old.target.region[f]) dirty[old.target.region[f]] = dirty[region_[f]] = 1;
  copy_refined_out();
  auto& te = out_.target;
  te.layout.resize(r_->n_faces());
  std::vector<std::vector<std::uint32_t>> faces_of(dirty.size());
  for (std::uint32_t f = 0; f < region_.size(); ++f)
    if (dirty[region_[f]]) faces_of[region_[f]].push_back(f);
  try {
    embed_regions(faces_of, &dirty);
  } catch (const SolverError&) {
    return false;
  }
  te.region = region_;
  count_flipped();
  if (st.flipped) return false;
  st.resolved_regions = static_cast<std::size_t>(std::count(dirty.begin(), dirty.end(), 1));
  st.seconds_embed = seconds_since(t1);
  dense_map(&dirty);
  if (st.unmapped) return false;
  st.resolve = "local";
  return true;
}

// Whether this solve's feature targets are the reused result's (true when that is not known: the
// caller of `reuse` vouches for the same features).
bool Builder::same_feature_targets() const {
  if (!options_.reuse || !options_.reuse->state) return true;
  std::vector<Pin> moved;
  std::vector<std::uint32_t> added, removed;
  std::vector<std::array<std::uint32_t, 2>> inserted;
  std::vector<std::size_t> moved_lines;
  std::vector<std::uint32_t> moved_loops;
  return feature_changes(moved, added, removed, inserted, moved_lines, moved_loops) && moved.empty() && removed.empty() && inserted.empty() &&
         moved_lines.empty() && moved_loops.empty();
}

// The feature points changed since the reused solve: those whose target moved or that were added
// at a base vertex of the kept MAPS, as pins of their base vertices (`added` lists the new ones),
// the base vertices of those removed, those added at vertices that are no base vertices
// (`inserted`, with their targets), the lines whose target side changed (`moved_lines`; a point at
// their ends moves with them; also those changed on the source side that the kept MAPS holds as
// chains once their ends are split, source_lines_changed_) and the points moved along a boundary
// loop (`moved_loops`, their source vertices: the loop's chain moves with them). False when
// anything else about the features changed (another line's source side, the file's pins) or a
// changed point is held some other way, which a local re-solve cannot follow.
bool Builder::feature_changes(std::vector<Pin>& moved, std::vector<std::uint32_t>& added, std::vector<std::uint32_t>& removed,
                              std::vector<std::array<std::uint32_t, 2>>& inserted, std::vector<std::size_t>& moved_lines,
                              std::vector<std::uint32_t>& moved_loops) const {
  const FeaturePairs& a = options_.reuse->state->features;
  const FeaturePairs& f = features_;
  const Parameterization& param = options_.reuse->source_param;
  if (a.source.lines.size() != f.source.lines.size() || a.target.lines.size() != f.target.lines.size()) return false;
  moved_lines.clear();
  moved_loops.clear();
  for (std::size_t i = 0; i < f.source.lines.size(); ++i) {
    const bool source_side = a.source.lines[i].vertices != f.source.lines[i].vertices;
    if (source_side && !source_lines_changed_) return false;
    if (source_side || a.target.lines[i].vertices != f.target.lines[i].vertices) moved_lines.push_back(i);
  }
  // A point at an end of a moved line moves with its chain (validate_features checks that it
  // still pairs the two ends).
  auto on_moved_line = [&](std::uint32_t v) {
    for (std::size_t i : moved_lines)
      if (f.source.lines[i].vertices.front() == v || f.source.lines[i].vertices.back() == v) return true;
    return false;
  };
  if (a.pins.size() != f.pins.size()) return false;
  for (std::size_t i = 0; i < f.pins.size(); ++i)
    if (a.pins[i].source_vertex != f.pins[i].source_vertex || a.pins[i].target_vertex != f.pins[i].target_vertex ||
        a.pins[i].target_xyz.has_value() != f.pins[i].target_xyz.has_value() ||
        (a.pins[i].target_xyz && !(*a.pins[i].target_xyz == *f.pins[i].target_xyz)))
      return false;
  // A point whose image is held some other way (a boundary loop, a line) is not the star's.
  auto lone = [&](std::uint32_t v) {
    if (v >= param.base_vertex_of.size() || s_.topology.is_boundary(Vertex(v))) return false;
    for (const auto& line : f.source.lines)
      if (std::find(line.vertices.begin(), line.vertices.end(), v) != line.vertices.end()) return false;
    return true;
  };
  auto own_star = [&](std::uint32_t v) { return lone(v) && param.base_vertex_of[v] >= 0; };
  moved.clear();
  added.clear();
  removed.clear();
  inserted.clear();
  for (std::size_t i = 0; i < f.source.points.size(); ++i) {
    const std::uint32_t v = f.source.points[i], w = f.target.points[i];
    const auto j = std::find(a.source.points.begin(), a.source.points.end(), v);
    const bool kept = j != a.source.points.end();
    if (kept && a.target.points[static_cast<std::size_t>(j - a.source.points.begin())] == w) continue;
    if (kept && on_moved_line(v)) continue;
    // A point moved along a boundary loop: the loop's chain is placed anew (anchored at it).
    if (kept && s_.topology.is_boundary(Vertex(v)) && t_.topology.is_boundary(Vertex(w)) &&
        std::none_of(f.source.lines.begin(), f.source.lines.end(), [&](const FeatureLine& l) {
          return std::find(l.vertices.begin(), l.vertices.end(), v) != l.vertices.end();
        })) {
      moved_loops.push_back(v);
      continue;
    }
    if (!kept && lone(v) && param.base_vertex_of[v] < 0 && !t_.topology.is_boundary(Vertex(w))) {
      inserted.push_back({v, w});  // a new base vertex
      continue;
    }
    if (!own_star(v) || t_.topology.is_boundary(Vertex(w))) return false;
    const auto b = static_cast<std::uint32_t>(param.base_vertex_of[v]);
    moved.push_back({b, vertex_point(t_, w)});
    if (!kept) added.push_back(b);
  }
  for (std::uint32_t v : a.source.points) {
    if (std::find(f.source.points.begin(), f.source.points.end(), v) != f.source.points.end()) continue;
    if (!own_star(v)) return false;
    removed.push_back(static_cast<std::uint32_t>(param.base_vertex_of[v]));
  }
  return true;
}

// The one of `edges` whose traced path passes through refined vertex w (not at an end), or none.
std::uint32_t Builder::path_through(std::uint32_t w, const std::vector<std::uint32_t>& edges) const {
  for (std::uint32_t e : edges) {
    if (e == none) continue;
    const auto& path = paths_[e];
    if (path.size() > 2 && std::find(path.begin() + 1, path.end() - 1, w) != path.end() - 1) return e;
  }
  return none;
}

// Removes base edge e's traced path (to be traced again): its interior is free, its refined edges
// are no path edges, its first steps are forgotten; the base faces on both sides are dirty.
void Builder::clear_path(std::uint32_t e, std::vector<char>& dirty) {
  const auto [a, b] = g_.edges[e];
  auto& path = paths_[e];
  for (std::size_t i = 1; i + 1 < path.size(); ++i) blocked_[path[i]] = 0;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) path_edges_.erase(edge_key(path[i], path[i + 1]));
  auto drop = [&](std::uint32_t from, std::uint32_t to) {
    auto& steps = first_steps_[from];
    steps.erase(std::remove_if(steps.begin(), steps.end(), [&](const auto& st) { return st.second == to; }), steps.end());
  };
  drop(a, b);
  drop(b, a);
  path.clear();
  traced_[e] = 0;
  const auto& faces = out_.source_param.base.faces;
  for (std::uint32_t g = 0; g < faces.size(); ++g) {
    auto has = [&](std::uint32_t x) { return faces[g][0] == x || faces[g][1] == x || faces[g][2] == x; };
    if (has(a) && has(b)) dirty[g] = 1;
  }
}

// Next-to-a-path marks inside the base faces marked in `star` (around the base vertices marked in
// `centre`, whose paths were removed): cleared, then set from the paths that bound it only.
void Builder::mark_near_link(const std::vector<char>& star, const std::vector<char>& centre) {
  const auto& base = out_.source_param.base;
  for (std::uint32_t g = 0; g < region_.size(); ++g)
    if (star[region_[g]])
      for (std::uint32_t v : r_->face(g)) near_[v] = 0;
  std::vector<std::uint32_t> ring;
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) {
    if (!star[f]) continue;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t x = base.faces[f][k], y = base.faces[f][(k + 1) % 3];
      if (centre[x] || centre[y]) continue;
      for (std::uint32_t p : paths_[g_.edge(x, y)]) {
        r_->ring(p, ring);
        for (std::uint32_t w : ring) near_[w] = 1;
      }
    }
  }
}

// The refined vertices strictly inside target edge a-b, in order from a, with their parameters
// along it (none on a refined mesh that did not cut it).
std::vector<std::pair<double, std::uint32_t>> Builder::refined_on_edge(std::uint32_t a, std::uint32_t b) const {
  std::vector<std::pair<double, std::uint32_t>> out;
  if (r_->find_halfedge(a, b) != none || r_->find_halfedge(b, a) != none) return out;
  const Vec3 pa = r_->position(a), d = r_->position(b) - pa;
  const double l2 = dot(d, d);
  if (!(l2 > 0)) return out;
  std::vector<std::uint32_t> ring;
  std::uint32_t x = a;
  double at = 0;
  for (std::size_t guard = 0; guard < r_->n_vertices(); ++guard) {
    r_->ring(x, ring);
    if (std::find(ring.begin(), ring.end(), b) != ring.end()) return out;
    // The next one along the edge: ahead of x, on the segment (to rounding).
    std::uint32_t next = none;
    double best = 1e-9 * std::sqrt(l2), next_at = 0;
    for (std::uint32_t y : ring) {
      const Vec3 q = r_->position(y) - pa;
      const double u = dot(q, d) / l2;
      if (!(u > at && u < 1)) continue;
      const double off = norm(q - u * d);
      if (off <= best) best = off, next = y, next_at = u;
    }
    if (next == none) break;
    out.push_back({next_at, next});
    x = next, at = next_at;
  }
  throw InvariantError("correspondence: a target edge's refined vertices do not lead along it");
}

// Feature line i whose target side changed (the same source path; the editor redrawing it), or a
// boundary loop (line = none) whose feature points moved along the target's loop: the chain's
// base vertices are placed anew on the target polyline, when every vertex of that
// polyline lies in the regions around them (the stars of the chain's base vertices, enclosed by
// the paths of their links) and off the paths that stay: the paths from those base vertices are
// removed, the chain placed and its forced paths recorded as a full solve does, and the other
// paths from them traced again inside those regions. Marks the stars' base faces dirty.
bool Builder::move_chain(const Chain& c, std::size_t line, std::vector<char>& dirty, const std::vector<std::uint32_t>& released) {
  const auto& base = out_.source_param.base;
  const auto& base_of = out_.source_param.base_vertex_of;
  std::vector<char> in_chain(base.vertex.size(), 0), centre(base.vertex.size(), 0);
  std::vector<std::uint32_t> chain;
  for (std::uint32_t v : c.source)
    if (base_of[v] >= 0) in_chain[base_of[v]] = centre[base_of[v]] = 1, chain.push_back(static_cast<std::uint32_t>(base_of[v]));
  for (std::uint32_t b : released) centre[b] = 1;
  std::vector<std::uint32_t> moving = chain;  // the base vertices whose images are placed anew
  moving.insert(moving.end(), released.begin(), released.end());
  // Alone: no other line or boundary holds a vertex of it, on either side.
  for (std::size_t j = 0; j < features_.source.lines.size(); ++j) {
    if (j == line) continue;
    for (std::uint32_t v : features_.source.lines[j].vertices)
      if (std::find(c.source.begin(), c.source.end(), v) != c.source.end()) return false;
    for (std::uint32_t w : features_.target.lines[j].vertices)
      if (std::find(c.target.begin(), c.target.end(), w) != c.target.end()) return false;
  }
  if (!c.closed) {  // (a boundary loop's chain is all boundary)
    for (std::uint32_t v : c.source)
      if (s_.topology.is_boundary(Vertex(v))) return false;
    for (std::uint32_t w : c.target)
      if (t_.topology.is_boundary(Vertex(w))) return false;
  }
  std::vector<char> star(base.faces.size(), 0);
  for (std::uint32_t f = 0; f < base.faces.size(); ++f)
    star[f] = centre[base.faces[f][0]] || centre[base.faces[f][1]] || centre[base.faces[f][2]];
  std::vector<std::uint32_t> own;  // the paths from the chain's (and the released) base vertices, cleared below
  for (std::uint32_t b : moving)
    for (std::uint32_t n : g_.rotation[b]) {
      const std::uint32_t e = g_.edge(b, n);
      if (std::find(own.begin(), own.end(), e) == own.end()) own.push_back(e);
    }
  // Every refined vertex of the new polyline: an image of the chain, on one of its paths, or free
  // inside the star.
  std::vector<std::uint32_t> ring;
  auto reachable = [&](std::uint32_t x) {
    if (x < blocked_.size() && blocked_[x] == 1) return std::any_of(moving.begin(), moving.end(), [&](std::uint32_t b) { return image_[b] == x; });
    if (x < blocked_.size() && blocked_[x] == 2) return path_through(x, own) != none;
    r_->ring(x, ring);
    const std::uint32_t h = r_->find_halfedge(x, ring.front());
    return h != none && star[region_[h / 3]];
  };
  for (std::size_t k = 0; k < c.target.size(); ++k) {
    if (!reachable(c.target[k])) return false;
    if (k + 1 < c.target.size() || c.closed)
      for (const auto& [u, x] : refined_on_edge(c.target[k], c.target[(k + 1) % c.target.size()]))
        if (!reachable(x)) return false;
  }
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) dirty[f] |= star[f];
  for (std::uint32_t e : own) clear_path(e, dirty);
  forced_t_.resize(g_.edges.size());
  for (std::uint32_t e : own) forced_t_[e].clear();
  for (std::uint32_t b : moving) {
    if (image_[b] != none) blocked_[image_[b]] = 0;  // (none: a base vertex just split in)
    image_[b] = none;
  }
  mark_near_link(star, centre);
  // (place_chain counts the chain's forced paths again; a line changed on the source side had
  // its old chain's: the base vertices of the kept MAPS on its old path)
  std::size_t before = chain.size();
  if (source_lines_changed_ && line != none) {
    before = 0;
    for (std::uint32_t v : reused_->features.source.lines[line].vertices) before += options_.reuse->source_param.base_vertex_of[v] >= 0;
  }
  out_.stats.forced_paths -= c.closed ? before : before - 1;
  try {
    place_chain(c);
  } catch (const InputError&) {
    return false;
  }
  blocked_.resize(r_->n_vertices(), 0);
  // A released base vertex goes amid its neighbours' images (the chain's new ones among them, so
  // that it stays on its side of the chain): the target point closest to their mean, facing its
  // way, inside the star (off the images and paths there). Without three placed neighbours: the
  // point a full solve guesses for a free one, closest to its aligned source position.
  for (std::uint32_t b : released) {
    const std::uint32_t v = base.vertex[b];
    Vec3 mean;
    std::size_t placed = 0;
    for (std::uint32_t n : g_.rotation[b])
      if (image_[n] != none) mean += r_->position(image_[n]), ++placed;
    const Vec3 guess = placed >= 3 ? mean / double(placed) : apply_similarity(out_.alignment, s_.positions[v]);
    Vec3 x;
    const SurfacePoint tp = closest_->closest_facing(guess, to_target_normal(source_normal_[v]), &x);
    if (!star[region_[locate(tp)]]) return false;
    const std::uint32_t w = insert_point(tp, false);
    blocked_.resize(r_->n_vertices(), 0);
    if (blocked_[w]) return false;
    image_[b] = w;
    blocked_[w] = 1;
  }
  // In sphere mode the paths' guides are great arcs between the images' directions on the
  // target's sphere: the chain's directions follow its new images.
  if (sphere_)
    for (std::uint32_t b : moving) sphere_image_[b] = sphere_direction(refined_point(image_[b]));
  std::vector<std::uint32_t> on_chain;
  for (std::uint32_t e : own)
    if (traced_[e]) on_chain.insert(on_chain.end(), paths_[e].begin(), paths_[e].end());
  for (std::uint32_t b : moving) ensure_room(b);
  split_chords(on_chain);
  near_.resize(r_->n_vertices(), 0);
  // The other paths from the chain.
  std::vector<std::uint32_t> todo;
  for (std::uint32_t e : own)
    if (!traced_[e]) todo.push_back(e);
  if (!trace_shortest_first(todo)) return false;
  for (std::uint32_t e : own) edge_t_[e] = edge_parameter(e);
  return true;
}

// A feature point added at a source vertex v that is no base vertex (the editor's new feature,
// target vertex w): v joins the kept MAPS as a new base vertex (make_base_chain of v alone: the
// base face F that holds it split in three, and where its fine edges to base vertices or the
// charts ask for it, base edges flipped). Its image is w. With F split only, w must lie in F's
// region, or in a neighbour's (the path of the edge they share is traced again, last, around the
// new image) or on one of F's boundary paths (that path too); the three paths from it to the
// images of F's corners are traced inside, which its boundary paths enclose. With flips, w must
// lie in the region of a face that changed (the paths of the edges flipped away are removed), and
// every path now missing is traced: v's spokes, then the flipped edges away from v. The per-edge
// state is carried over to the new base graph's numbering. Marks the faces that changed dirty.
bool Builder::insert_vertex(std::uint32_t v, std::uint32_t w, std::vector<char>& dirty) {
  const SurfacePoint tp = vertex_point(t_, w);
  const std::uint32_t face = out_.source_param.point[v].face;
  Parameterization param = out_.source_param;
  if (!make_base_chain(s_, param, {v}, features_.source)) return false;
  // (A repair that made another vertex a base vertex too: left to the full solve.)
  if (param.base.vertex.size() != out_.source_param.base.vertex.size() + 1) return false;
  const auto old_faces = out_.source_param.base.faces;
  bool split_only = param.base.faces.size() == old_faces.size() + 2;
  for (std::uint32_t f = 0; f < old_faces.size() && split_only; ++f) split_only = f == face || param.base.faces[f] == old_faces[f];
  std::array<std::uint32_t, 2> reroute{none, none};  // an edge whose path is traced again, around the image
  std::vector<std::uint32_t> gone;                   // (with flips) the edges that are no more
  if (split_only) {
    if (w < blocked_.size() && blocked_[w] == 2) {  // on a path of F's boundary
      const auto& c = old_faces[face];
      const std::uint32_t e = path_through(w, {g_.edge(c[0], c[1]), g_.edge(c[1], c[2]), g_.edge(c[2], c[0])});
      if (e == none) return false;
      reroute = g_.edges[e];
    } else if (const std::uint32_t g = region_[locate(tp)]; g != face) {  // in a neighbour's region
      const auto& c = old_faces[face];
      const auto& d = old_faces[g];
      auto corner_of_g = [&](std::uint32_t x) { return d[0] == x || d[1] == x || d[2] == x; };
      for (int k = 0; k < 3 && reroute[0] == none; ++k)
        if (corner_of_g(c[k]) && corner_of_g(c[(k + 1) % 3])) reroute = {c[k], c[(k + 1) % 3]};
      if (reroute[0] == none) return false;
    }
  } else {
    gone = edges_gone(param);
    if (w < blocked_.size() && blocked_[w] == 1) return false;  // at another image
    if (w < blocked_.size() && blocked_[w] == 2 && path_through(w, gone) == none) return false;  // on a path that stays
    if (!(w < blocked_.size() && blocked_[w] == 2)) {
      const std::uint32_t g = region_[locate(tp)];
      if (param.base.faces[g] == old_faces[g]) return false;  // in a region that stays
    }
    for (std::uint32_t k : gone) clear_path(k, dirty);  // (in the old numbering)
  }
  adopt_split(std::move(param), gone, dirty);
  const auto s = static_cast<std::uint32_t>(out_.source_param.base.vertex.size() - 1);
  const std::uint32_t rerouted = reroute[0] != none ? g_.edge(reroute[0], reroute[1]) : none;
  if (rerouted != none) clear_path(rerouted, dirty);
  // The image, exactly at w (not on a path, not at another image), with room around it.
  const std::uint32_t x = insert_point(tp, true);
  if (norm(r_->position(x) - t_.positions[w]) > 1e-9 * t_.bounding_box().diagonal()) return false;
  blocked_.resize(r_->n_vertices(), 0);
  image_[s] = x;
  blocked_[x] = 1;
  if (sphere_) sphere_image_[s] = sphere_direction(tp);
  ensure_room(s);
  split_chords({x});
  near_.resize(r_->n_vertices(), 0);
  bool flipped_away = false;  // (edges flipped away from v)
  if (!trace_spokes(s, rerouted) || !trace_untraced(flipped_away)) return false;
  region_ = assign_regions();
  return true;
}

// The end v of a line shortened on the source side, on the base edge a-b of its kept chain: the
// edge is split at Π(v) (split_base_edge; the other base vertices and faces keep their ids), its
// path removed (the chain is placed anew after), and the per-edge state carried to the new base
// graph's numbering. v's image and its four paths are made by move_chain. Marks the faces at v
// dirty.
bool Builder::split_line_end(std::uint32_t v, std::vector<char>& dirty) {
  Parameterization param = out_.source_param;
  std::uint32_t a = 0, b = 0;
  if (!split_base_edge(s_, param, v, &a, &b)) return false;
  const std::uint32_t e = g_.edge(a, b);  // (the old graph's, still this solve's)
  if (e == none) return false;
  clear_path(e, dirty);  // (in the old numbering: the edge is gone from the new one)
  adopt_split(std::move(param), {e}, dirty);  // (its four new edges untraced, its faces dirty)
  forced_t_.assign(g_.edges.size(), {});
  return true;
}

// Source line `line`, lengthened or drawn anew, made a chain of the kept MAPS (make_base_chain:
// its vertices inserted as base vertices, base edges flipped; the other lines' chains kept): the
// paths of the edges that are no more removed, the per-edge state carried to the new base graph,
// the new base vertices' edges untraced (their images and paths are made by move_chain, an edge
// flipped elsewhere traced after it). Marks the faces that changed dirty.
bool Builder::chain_line(std::size_t line, std::vector<char>& dirty) {
  Parameterization param = out_.source_param;
  Features keep = features_.source;
  keep.lines.erase(keep.lines.begin() + static_cast<std::ptrdiff_t>(line));
  if (!make_base_chain(s_, param, features_.source.lines[line].vertices, keep)) return false;
  const std::vector<std::uint32_t> gone = edges_gone(param);
  for (std::uint32_t k : gone) clear_path(k, dirty);  // (in the old numbering)
  adopt_split(std::move(param), gone, dirty);  // (the new vertices' edges untraced, the changed faces dirty)
  forced_t_.assign(g_.edges.size(), {});
  return true;
}

// The edges of this solve's base graph that `param`'s base domain has no more (split or flipped).
std::vector<std::uint32_t> Builder::edges_gone(const Parameterization& param) const {
  const BaseGraph next = base_graph(param.base);
  std::vector<std::uint32_t> gone;
  for (std::uint32_t k = 0; k < g_.edges.size(); ++k)
    if (next.edge(g_.edges[k][0], g_.edges[k][1]) == none) gone.push_back(k);
  return gone;
}

// Traces every base edge still without a path (the new edges of flips away from the vertices
// placed anew), shortest first; `any` says whether there were such. False when one fails, or an
// end has no image.
bool Builder::trace_untraced(bool& any) {
  std::vector<std::uint32_t> left;
  for (std::uint32_t e = 0; e < g_.edges.size(); ++e)
    if (!traced_[e]) left.push_back(e);
  any = !left.empty();
  if (left.empty()) return true;
  if (!trace_shortest_first(left)) return false;
  for (std::uint32_t e : left) edge_t_[e] = edge_parameter(e);
  return true;
}

// A kept MAPS with base vertices more (appended: insert_base_vertex, split_base_edge,
// make_base_chain; the other base vertices keep their ids) becomes this solve's: the base graph
// anew, the paths and their parameters carried to its numbering by their ends (turned where it
// runs the other way; `gone`: the old edges that are no more, their paths cleared), every other
// path traced, an edge new to the graph untraced, the per-vertex and per-face state sized for the
// new base vertices (no image yet) and faces, and the faces that changed or are new marked dirty.
void Builder::adopt_split(Parameterization param, const std::vector<std::uint32_t>& gone, std::vector<char>& dirty) {
  const BaseGraph old = std::move(g_);
  g_ = base_graph(param.base);
  std::vector<std::vector<std::uint32_t>> paths(g_.edges.size());
  std::vector<std::vector<double>> edge_t(g_.edges.size());
  std::vector<char> carried(g_.edges.size(), 0);
  for (std::uint32_t k = 0; k < old.edges.size(); ++k) {
    if (std::find(gone.begin(), gone.end(), k) != gone.end()) continue;
    const auto [x, y] = old.edges[k];
    const std::uint32_t n = g_.edge(x, y);
    if (n == none) throw InvariantError("correspondence: a base edge lost by a split");
    paths[n] = std::move(paths_[k]);
    carried[n] = 1;
    if (k < edge_t_.size()) edge_t[n] = std::move(edge_t_[k]);
    if (g_.edges[n][0] != x) {
      std::reverse(paths[n].begin(), paths[n].end());
      std::reverse(edge_t[n].begin(), edge_t[n].end());
      for (double& t : edge_t[n]) t = 1 - t;
    }
  }
  paths_ = std::move(paths);
  edge_t_ = std::move(edge_t);
  traced_.assign(carried.begin(), carried.end());
  guide_.assign(g_.edges.size(), {});
  const std::size_t nb = param.base.vertex.size(), nf = param.base.faces.size();
  image_.resize(nb, none);
  if (sphere_) sphere_image_.resize(nb);
  fixed_.resize(nb, 1);
  first_steps_.resize(nb);
  guided_.resize(nf, 0);
  dirty.resize(nf, 0);
  const auto& old_faces = out_.source_param.base.faces;
  for (std::uint32_t f = 0; f < nf; ++f)
    if (f >= old_faces.size() || param.base.faces[f] != old_faces[f]) dirty[f] = 1;
  out_.source_param = std::move(param);
  source_param_ = std::make_shared<const Parameterization>(out_.source_param);
  source_index_ = std::make_shared<const ParameterizationIndex>(s_, *source_param_);
}

// Moves base vertex b's image to the pin, when the pin lies in one of the regions around it: the
// paths from b are removed, the new image inserted, and the paths traced again inside the star,
// which the paths of b's link enclose. Marks the star's base faces dirty.
bool Builder::move_image(const Pin& pin, std::vector<char>& dirty) {
  const std::uint32_t b = pin.base_vertex;
  const auto& base = out_.source_param.base;
  std::vector<char> star(base.faces.size(), 0);
  for (std::uint32_t f = 0; f < base.faces.size(); ++f)
    star[f] = base.faces[f][0] == b || base.faces[f][1] == b || base.faces[f][2] == b;
  // A target vertex on a path of the star's boundary (between two neighbours of b): that path is
  // traced again last, around the new image. Otherwise the target must lie inside the star.
  std::uint32_t rerouted = none;
  {
    const auto fv = t_.topology.face_vertices(Face(pin.target.face));
    std::uint32_t w = none;
    for (int k = 0; k < 3; ++k)
      if (pin.target.bary[k] == 1) w = fv[k].idx;
    std::vector<std::uint32_t> own;  // b's paths, which are traced again anyway
    for (std::uint32_t n : g_.rotation[b]) own.push_back(g_.edge(b, n));
    if (w != none && w < blocked_.size() && blocked_[w] == 2 && path_through(w, own) == none) {
      std::vector<std::uint32_t> link;
      for (std::uint32_t f = 0; f < base.faces.size(); ++f)
        if (star[f])
          for (int k = 0; k < 3; ++k)
            if (base.faces[f][k] != b && base.faces[f][(k + 1) % 3] != b) link.push_back(g_.edge(base.faces[f][k], base.faces[f][(k + 1) % 3]));
      rerouted = path_through(w, link);
      if (rerouted == none) return false;
    } else if (!star[region_[locate(pin.target)]]) {
      return false;
    }
  }
  for (std::uint32_t f = 0; f < base.faces.size(); ++f) dirty[f] |= star[f];
  for (std::uint32_t n : g_.rotation[b]) {
    const std::uint32_t e = g_.edge(b, n);
    auto& path = paths_[e];
    for (std::size_t i = 1; i + 1 < path.size(); ++i) blocked_[path[i]] = 0;
    for (std::size_t i = 0; i + 1 < path.size(); ++i) path_edges_.erase(edge_key(path[i], path[i + 1]));
    auto& steps = first_steps_[n];
    steps.erase(std::remove_if(steps.begin(), steps.end(), [&](const auto& s) { return s.second == b; }), steps.end());
    path.clear();
    traced_[e] = 0;
  }
  first_steps_[b].clear();
  blocked_[image_[b]] = 0;
  image_[b] = none;
  if (rerouted != none) clear_path(rerouted, dirty);
  std::vector<char> centre(base.vertex.size(), 0);
  centre[b] = 1;
  mark_near_link(star, centre);
  const std::uint32_t v = insert_point(pin.target, true);
  // A target on a path that stays (the star's boundary) or at another image cannot be the image
  // here: insert_point nudged it. The full solve places it first, exactly.
  if (norm(r_->position(v) - surface_position(t_, pin.target)) > 1e-9 * t_.bounding_box().diagonal()) return false;
  blocked_.resize(r_->n_vertices(), 0);
  image_[b] = v;
  blocked_[v] = 1;
  if (sphere_) sphere_image_[b] = sphere_direction(pin.target);
  ensure_room(b);
  split_chords({v});
  near_.resize(r_->n_vertices(), 0);
  return trace_spokes(b, rerouted);
}

// Traces the paths from base vertex b's image (shortest first), then the cleared path `rerouted`
// (or none) last, around their ends, and gives them their parameters.
bool Builder::trace_spokes(std::uint32_t b, std::uint32_t rerouted) {
  std::vector<std::uint32_t> spokes;
  for (std::uint32_t n : g_.rotation[b]) {
    const std::uint32_t e = g_.edge(b, n);
    spokes.push_back(e);
    traced_[e] = 0;
  }
  if (!trace_shortest_first(spokes)) return false;
  if (rerouted != none) {
    build_guide(rerouted);
    if (!trace_or_refine(rerouted)) return false;
    spokes.push_back(rerouted);
  }
  for (std::uint32_t e : spokes) edge_t_[e] = edge_parameter(e);
  return true;
}

// Traces the (cleared) base edges `edges`, shortest between its images first, every guide built
// before the first trace. False when one cannot be traced.
bool Builder::trace_shortest_first(const std::vector<std::uint32_t>& edges) {
  std::vector<double> len;
  for (std::uint32_t e : edges)
    if (image_[g_.edges[e][0]] == none || image_[g_.edges[e][1]] == none) return false;  // (an end not placed: not traced here)
  for (std::uint32_t e : edges) len.push_back(norm(r_->position(image_[g_.edges[e][0]]) - r_->position(image_[g_.edges[e][1]])));
  std::vector<std::size_t> order(edges.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return len[i] < len[j]; });
  for (std::uint32_t e : edges) build_guide(e);
  for (std::size_t i : order)
    if (!trace_or_refine(edges[i])) return false;
  return true;
}

}  // namespace

Vec3 surface_position(const Mesh& mesh, SurfacePoint p) {
  const auto c = mesh.topology.face_vertices(Face(p.face));
  return p.bary.x * mesh.positions[c[0].idx] + p.bary.y * mesh.positions[c[1].idx] + p.bary.z * mesh.positions[c[2].idx];
}

std::vector<std::uint32_t> flipped_regions(const Correspondence& c) {
  const auto& te = c.target;
  std::vector<char> flipped(c.source_param.base.faces.size(), 0);
  for (std::size_t g = 0; g < te.layout.size(); ++g) {
    const auto& l = te.layout[g];
    if (orient2d(Vec2{l[0].y, l[0].z}, Vec2{l[1].y, l[1].z}, Vec2{l[2].y, l[2].z}) <= 0) flipped[te.region[g]] = 1;
  }
  std::vector<std::uint32_t> out;
  for (std::uint32_t f = 0; f < flipped.size(); ++f)
    if (flipped[f]) out.push_back(f);
  return out;
}

void require_bijection(const Correspondence& c) {
  const CorrespondStats& st = c.stats;
  if (!st.flipped && !st.unmapped) return;
  std::string what = "correspondence: the map is not a bijection (";
  if (st.flipped) what += std::to_string(st.flipped) + " target triangles folded in " + std::to_string(flipped_regions(c).size()) + " base regions";
  if (st.flipped && st.unmapped) what += ", ";
  if (st.unmapped) what += std::to_string(st.unmapped) + " source vertices unmapped";
  throw SolverError(what + "): the base-domain map is too distorted for these shapes; add feature points pairing their extremities (docs/correspond.md)");
}

std::vector<SurfacePoint> refined_vertex_points(const TargetEmbedding& te) {
  std::vector<SurfacePoint> out(te.position.size());
  std::vector<char> done(te.position.size(), 0);
  for (std::size_t g = 0; g < te.faces.size(); ++g)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = te.faces[g][k];
      if (done[v]) continue;
      done[v] = 1;
      out[v] = {te.parent[g], te.parent_bary[g][k]};
    }
  return out;
}

bool keeps_base_domain(const Correspondence& reuse, const FeaturePairs& features) {
  if (!reuse.state) return false;
  const FeaturePairs& kept = reuse.state->features;
  return (same_feature_vertices(kept.source, features.source) && same_pinned_vertices(kept, features)) || maps_keeps(reuse.source_param, kept, features);
}

Correspondence correspond(const Mesh& source, const Mesh& target, const FeaturePairs& features, const std::vector<Pin>& pins,
                          const CorrespondOptions& options) {
  Correspondence out;
  Builder(source, target, features, pins, options, out).run();
  return out;
}

}  // namespace meshmorph
