// The mutable level of the MAPS hierarchy: a triangle mesh over a subset of the fine vertices, the
// parameter points of the removed fine vertices, and the chart of a fine triangle. Private to maps/.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/maps/maps.h"
#include "meshmorph/mesh/mesh.h"

namespace meshmorph::detail {

inline constexpr std::uint32_t kNone = 0xffffffffu;

/// i mod n for i < 2n: ring and fan indices wrap at most once, and a division by a run-time n costs
/// tens of cycles in the charts' inner loops.
[[gnu::always_inline]] inline std::size_t wrap(std::size_t i, std::size_t n) { return i >= n ? i - n : i; }

/// The level faces at a vertex, in the order they were linked: up to kInline of them inline, in
/// one cache line with the count (almost every vertex), more on the heap.
class alignas(64) FaceList {
 public:
  const std::uint32_t* begin() const { return data(); }
  const std::uint32_t* end() const { return data() + size_; }
  std::size_t size() const { return size_; }
  std::uint32_t front() const { return data()[0]; }
  std::uint32_t operator[](std::size_t i) const { return data()[i]; }
  void push_back(std::uint32_t f) {
    if (!heap_ && size_ < kInline) {
      inline_[size_++] = f;
      return;
    }
    if (!heap_) heap_ = std::make_unique<std::vector<std::uint32_t>>(inline_, inline_ + size_);
    heap_->push_back(f);
    ++size_;
  }
  /// Removes f, which must be in the list; the others keep their order.
  void erase(std::uint32_t f) {
    std::uint32_t* d = heap_ ? heap_->data() : inline_;
    std::uint32_t* at = std::find(d, d + size_, f);
    std::move(at + 1, d + size_, at);
    --size_;
    if (heap_) heap_->pop_back();
  }

 private:
  const std::uint32_t* data() const { return heap_ ? heap_->data() : inline_; }
  static constexpr std::size_t kInline = 13;
  std::uint32_t size_ = 0;
  std::uint32_t inline_[kInline];
  std::unique_ptr<std::vector<std::uint32_t>> heap_;
};

class LevelMesh {
 public:
  /// The finest level: the mesh itself, every vertex alive. `rank` (#V, optional) replaces the
  /// vertex ids where the chart convention picks "the lowest-numbered" vertex, so that a renumbered
  /// copy of a mesh gets the charts of the original.
  explicit LevelMesh(const Mesh& mesh, const std::vector<std::uint32_t>* rank = nullptr);
  /// A given level: `faces` over fine vertex ids, `alive` level vertices, and for every other fine
  /// vertex its face and barycentric weights. `positions` (#V, optional) replaces the mesh's
  /// positions as the level vertices' positions (base vertices inserted where Π put them).
  LevelMesh(const Mesh& mesh, std::vector<std::array<std::uint32_t, 3>> faces, std::vector<char> alive,
            std::vector<std::uint32_t> point_face, std::vector<Vec3> point_bary,
            std::shared_ptr<const std::vector<Vec3>> positions = nullptr);

  /// The base level of a parameterization.
  static LevelMesh from_parameterization(const Mesh& mesh, const Parameterization& param);

  const Mesh& mesh() const { return mesh_; }
  /// The corners of a fine face, in face_vertices order (cached: the halfedges are far in memory).
  const std::array<std::uint32_t, 3>& fine_face(std::uint32_t t) const { return fine_faces_[t]; }
  /// Bumped whenever the faces at v change.
  std::uint32_t version(std::uint32_t v) const { return version_[v]; }
  bool alive(std::uint32_t v) const { return alive_[v]; }
  std::size_t alive_count() const { return alive_count_; }
  bool face_alive(std::uint32_t f) const { return face_alive_[f]; }
  std::size_t face_slots() const { return faces_.size(); }
  const std::array<std::uint32_t, 3>& face(std::uint32_t f) const { return faces_[f]; }
  const FaceList& vertex_faces(std::uint32_t v) const { return vertex_faces_[v]; }
  const std::vector<std::uint32_t>& face_points(std::uint32_t f) const { return face_points_[f]; }
  std::uint32_t point_face(std::uint32_t p) const { return point_face_[p]; }
  Vec3 point_bary(std::uint32_t p) const { return point_bary_[p]; }

  /// The ring of a level vertex counter-clockwise with faces[i] = (v, ring[i], ring[i+1]) (see
  /// HalfedgeMesh::ring): from the boundary on a boundary fan, else from the ring vertex of lowest
  /// rank (so that it does not depend on the order faces are stored in). False if its faces do not
  /// form one fan.
  bool ring(std::uint32_t v, std::vector<std::uint32_t>& ring, std::vector<std::uint32_t>& faces, bool& boundary) const;
  bool has_edge(std::uint32_t a, std::uint32_t b) const;
  bool is_boundary_vertex(std::uint32_t v) const { return boundary_[v]; }
  bool has_face(std::uint32_t a, std::uint32_t b, std::uint32_t c) const;

  // Editing, for the hierarchy. Killed faces keep their slot and point list until released.
  std::uint32_t add_face(std::array<std::uint32_t, 3> f);
  void kill_face(std::uint32_t f);
  void revive_face(std::uint32_t f);
  void release_face(std::uint32_t f);  // a killed face's slot may be reused
  void set_alive(std::uint32_t v, bool alive);
  /// Parameterizes a removed vertex in a face (appending it to the face's list; the caller keeps
  /// the lists of killed faces consistent).
  void set_point(std::uint32_t p, std::uint32_t face, Vec3 bary);
  void restore_point(std::uint32_t p, std::uint32_t face, Vec3 bary) { point_face_[p] = face, point_bary_[p] = bary; }

  /// The base domain's total angle at a fine vertex: the cone angle at a level vertex (the sum of
  /// its faces' angles), π on a boundary edge, 2π elsewhere. A valid parameterization has the angles
  /// of the fine triangles at the vertex, in their charts, sum to this.
  double expected_angle(std::uint32_t p);
  bool is_boundary_edge(std::uint32_t a, std::uint32_t b) const;

  /// The chart of fine face t: its corners' positions and, with `with_faces`, the level faces the
  /// chart covers with their corners' positions in it (for one face: its barycentric frame).
  struct Chart {
    std::uint32_t center = kNone;  // the level vertex whose fan the chart unfolds; kNone for one face
    Vec2 corner[3];
    double angle[3];    // the angles at the corners in the isometric chart
    static constexpr std::size_t kArc = 4;
    std::uint32_t arc[kArc];   // a fan chart's faces in order (the first kArc of them)
    std::size_t arc_size = 0;  // how many faces the fan chart unfolds (0 for a single face)
    Vec2 position[3];   // the corners in an isometric chart (corner[] may be a barycentric frame)
    std::vector<std::uint32_t> faces;
    std::vector<std::array<Vec2, 3>> face_corners;
  };
  /// A planar chart for a set of fine vertices: the fan of level vertex `center` unfolded
  /// isometrically along the shortest arc of its faces that holds them all (arc faces start..,
  /// span of them), the same unfolding as a fan chart's.
  struct Unfolding {
    std::uint32_t center = kNone;
    std::size_t start = 0, span = 0;
  };
  /// Unfolds w's fan for `points` (each a level vertex that is w or a neighbour of w, or a removed
  /// vertex in a face at w) and gives their positions. False when some point is elsewhere or the
  /// arc turns a full circle or more (it would overlap itself in the plane).
  bool unfold(std::uint32_t w, const std::vector<std::uint32_t>& points, Unfolding& u, std::vector<Vec2>& xy);
  /// The arc face strictly holding z in the unfolding, with z's barycentric weights in it.
  bool locate(const Unfolding& u, Vec2 z, std::uint32_t& face, Vec3& bary);
  /// Moves a removed vertex's parameter point, to another face or within its own.
  void move_point(std::uint32_t p, std::uint32_t face, Vec3 bary);

  /// Returns the orientation of t in its chart: +1 positive, 0 degenerate or no valid chart (a
  /// base vertex inside it, no common centre), -1 inverted. `out` is filled when it is not 0.
  int chart(Face t, Chart& out, bool with_faces);

 private:
  // A fan in two blocks, each read whole by a chart: the ids (the ring, then the faces) and per ray
  // its angle, radius and directions.
  struct FanRay {
    double angle = 0;        // cumulative angle at the centre before ring[i]; the last: the total
    double radius = 0;       // |ring[i] - centre| (ring vertices only)
    Vec2 dir, dir_wrapped;   // unit vectors at angle[i] and angle[i] + total (when dirs_ready)
  };
  struct Fan {
    std::uint32_t version = kNone;      // of the rays
    std::uint32_t ids_version = kNone;  // of the ring and faces
    std::uint32_t ring_size = 0;
    bool boundary = false;
    bool dirs_ready = false;  // dir and dir_wrapped are made only when a chart needs them
    std::vector<std::uint32_t> ids;
    std::vector<FanRay> ray;  // #faces + 1 (a boundary fan's ring has #faces + 1 vertices, a closed one #faces)
    std::span<const std::uint32_t> ring() const { return {ids.data(), ring_size}; }
    std::span<const std::uint32_t> faces() const { return {ids.data() + ring_size, ids.size() - ring_size}; }
  };
  const Fan& fan(std::uint32_t w);
  const Fan& fan_ids(std::uint32_t w) const;  // the fan's ring and faces only (what ring() gives)
  bool walk_ring(std::uint32_t v, std::vector<std::uint32_t>& ring, std::vector<std::uint32_t>& faces, bool& boundary) const;
  const Fan& fan_with_directions(std::uint32_t w);
  static double arc_turn(const Fan& fan, std::size_t start, std::size_t span);
  // For chart(): whether the straight triangle of these corners lies in the arc of `fan` from
  // `start` across `span` faces (0), or in another, which `start` and `span` then are (1), or in
  // none (-1).
  static int choose_arc(const Fan& fan, const int (&ray)[3], const std::uint8_t (&width)[3], const double (&w0)[3], const double (&w1)[3],
                         std::size_t& start, std::size_t& span);
  std::array<Vec2, 3> compute_frame(std::uint32_t f) const;
  bool fan_coordinates(const Fan& fan, std::uint32_t w, std::uint32_t x, int& ray, double& w0, double& w1) const;
  static void shortest_arc(const int* ray, const std::uint8_t* width, std::size_t count, std::size_t n, bool boundary, std::size_t& start,
                           std::size_t& span);
  static Vec2 fan_ray_point(const Fan& fan, std::size_t ray, bool wrapped);
  static Vec2 fan_point(const Fan& fan, std::size_t start, int ray, double w0, double w1);

  void touch(std::uint32_t v) { ++version_[v]; }
  void link(std::uint32_t f);
  void unlink(std::uint32_t f);

  void cache_fine_faces();  // and boundary_

  std::uint32_t rank(std::uint32_t v) const { return rank_ ? (*rank_)[v] : v; }

  const Mesh& mesh_;
  std::shared_ptr<const std::vector<Vec3>> own_positions_;  // when the level's positions are not the mesh's
  const Vec3* pos_;  // the level vertices' positions: the mesh's, or own_positions_
  const std::vector<std::uint32_t>* rank_ = nullptr;
  std::vector<std::array<std::uint32_t, 3>> fine_faces_;  // #F fine: corners (face_vertices order)
  std::vector<std::array<std::uint32_t, 3>> faces_;
  std::vector<std::array<Vec2, 3>> frames_;  // each face embedded isometrically in the plane
  std::vector<std::array<double, 3>> face_angles_;  // each face's corner angles
  std::vector<std::array<Vec2, 3>> face_rotations_;  // (cos, sin) of each face's corner angles
  std::vector<char> face_alive_;
  std::vector<std::vector<std::uint32_t>> face_points_;
  std::vector<std::uint32_t> free_faces_;
  std::vector<FaceList> vertex_faces_;
  std::vector<char> alive_;
  std::vector<char> boundary_;  // #V fine: on the mesh's boundary (removals never open or close one)
  std::size_t alive_count_ = 0;
  std::vector<std::uint32_t> point_face_;
  std::vector<Vec3> point_bary_;
  std::vector<std::uint32_t> version_;
  struct Cone {  // a level vertex's cone angle, valid while its version is this one
    std::uint32_t version = kNone;
    double angle = 0;
  };
  std::vector<Cone> cones_;
  mutable std::vector<Fan> fans_;  // made when asked for: ring() is const
  std::vector<int> rays_;  // scratch for unfold
  std::vector<std::uint8_t> widths_;
  std::vector<Vec2> weights_;
  mutable std::vector<std::uint32_t> fan_ring_, fan_faces_;  // scratch for fan_ids
};

/// The distortion sample of a fine triangle (its corners, in face order) in its chart: the linear
/// map from the triangle's isometric embedding onto the chart's isometric positions.
DistortionSample chart_distortion(const Mesh& mesh, const std::array<std::uint32_t, 3>& corners, const LevelMesh::Chart& chart);
/// σ1/σ2 of the sample's linear map (1: conformal; 1e300 when it is singular).
double angle_distortion(const DistortionSample& j);

}  // namespace meshmorph::detail
