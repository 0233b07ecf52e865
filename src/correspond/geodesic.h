// Approximate shortest paths on a triangle mesh's surface and straightest walks along it: the
// tools of §3.2's relaxation of M0 on the target. Private to correspond/.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/maps/inverse.h"
#include "meshmorph/mesh/mesh.h"

namespace meshmorph::detail {

/// Shortest paths over the surface by Lanthier, Maheshwari and Sack's fixed scheme: `steiner`
/// points on every edge, and a graph that joins every two points of a face by a straight segment
/// inside it (the graph is implicit: a point's neighbours are the points of its faces). Its path
/// lengths exceed the true geodesic ones by a factor that falls with the number of points.
class SteinerGraph {
 public:
  static constexpr int kMaxSteiner = 4;
  static constexpr std::size_t kMaxFaceNodes = 3 + 3 * kMaxSteiner;
  /// `steiner` points on every edge: 1 to kMaxSteiner.
  explicit SteinerGraph(const Mesh& mesh, int steiner = 2);

  /// The discrete logarithm at `from`: for each of `to`, a vector in the plane of from's face
  /// pointing toward the shortest path's point halfway along it (the first segment alone is
  /// quantized to the few graph points of from's face), as long as the path. The search
  /// stops once every target is reached or the paths pass `max_length` (then false: some target
  /// is farther than that).
  bool log_map(SurfacePoint from, std::span<const SurfacePoint> to, double max_length, std::vector<Vec3>& out);

  std::size_t nodes() const { return position_.size(); }

 private:
  Vec3 point(SurfacePoint p) const;
  std::size_t face_nodes(std::uint32_t f, std::uint32_t (&out)[kMaxFaceNodes]) const;

  const Mesh& mesh_;
  int steiner_;
  double eps_ = 0;
 public:
  double half_ = 0.5;
 private:  // a point this close to the path's start is at it
  std::vector<Vec3> position_;  // vertices, then each edge's Steiner points from halfedge(e, 0)'s start
  std::vector<double> dist_;
  std::vector<std::uint32_t> prev_, stamp_, target_stamp_;
  std::uint32_t round_ = 0;
};

/// Walks from p along the surface in the direction of v (a vector in the plane of p's face) for
/// |v|, as a straightest line: across an edge the direction keeps its angle with the edge. Stops
/// early at the mesh boundary.
SurfacePoint walk_on_surface(const Mesh& mesh, SurfacePoint p, Vec3 v);

}  // namespace meshmorph::detail
