// Halfedge connectivity of a manifold, oriented triangle mesh with typed index handles.
// Model: pmp-library src/pmp/surface_mesh.h. Positions and attributes live outside (mesh.h), so that
// connectivity and geometry stay apart.
#pragma once

#include <array>
#include <compare>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace meshmorph {

/// A typed index; the default-constructed handle is invalid.
template <class Tag>
struct Handle {
  static constexpr std::uint32_t invalid_index = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t idx = invalid_index;
  constexpr Handle() = default;
  constexpr explicit Handle(std::uint32_t i) : idx(i) {}
  constexpr bool valid() const { return idx != invalid_index; }
  friend constexpr auto operator<=>(Handle, Handle) = default;
};
using Vertex = Handle<struct VertexTag>;
using Halfedge = Handle<struct HalfedgeTag>;
using Edge = Handle<struct EdgeTag>;
using Face = Handle<struct FaceTag>;

/// A range 0..n of handles, for range-for loops.
template <class H>
class HandleRange {
 public:
  struct Iterator {
    std::uint32_t i;
    H operator*() const { return H(i); }
    Iterator& operator++() { ++i; return *this; }
    bool operator!=(const Iterator& o) const { return i != o.i; }
  };
  explicit HandleRange(std::size_t n) : n_(static_cast<std::uint32_t>(n)) {}
  Iterator begin() const { return {0}; }
  Iterator end() const { return {n_}; }

 private:
  std::uint32_t n_;
};

/// Connectivity of a triangle mesh. Halfedges 2e and 2e+1 form edge e. The halfedge h of a face
/// points to vertex to_vertex(h); "corner h" is that vertex as seen from face(h). Boundary halfedges
/// have no face. A boundary vertex's halfedge() is its outgoing boundary halfedge.
class HalfedgeMesh {
 public:
  HalfedgeMesh() = default;

  /// Builds the connectivity of `faces` (counter-clockwise vertex triples, #F) over `n_vertices`
  /// vertices. Preconditions: every edge has at most two faces which traverse it in opposite
  /// directions, every vertex is manifold. Throws TopologyError otherwise. Isolated vertices are allowed.
  static HalfedgeMesh from_triangles(std::size_t n_vertices, std::span<const std::array<std::uint32_t, 3>> faces);

  std::size_t n_vertices() const { return vertex_halfedge_.size(); }
  std::size_t n_halfedges() const { return to_.size(); }
  std::size_t n_edges() const { return to_.size() / 2; }
  std::size_t n_faces() const { return face_halfedge_.size(); }

  HandleRange<Vertex> vertices() const { return HandleRange<Vertex>(n_vertices()); }
  HandleRange<Halfedge> halfedges() const { return HandleRange<Halfedge>(n_halfedges()); }
  HandleRange<Edge> edges() const { return HandleRange<Edge>(n_edges()); }
  HandleRange<Face> faces() const { return HandleRange<Face>(n_faces()); }

  Vertex to_vertex(Halfedge h) const { return to_[h.idx]; }
  Vertex from_vertex(Halfedge h) const { return to_[h.idx ^ 1u]; }
  Halfedge next(Halfedge h) const { return next_[h.idx]; }
  Halfedge prev(Halfedge h) const { return prev_[h.idx]; }
  static Halfedge opposite(Halfedge h) { return Halfedge(h.idx ^ 1u); }
  static Edge edge(Halfedge h) { return Edge(h.idx >> 1); }
  static Halfedge halfedge(Edge e, int i) { return Halfedge((e.idx << 1) | static_cast<std::uint32_t>(i)); }
  Face face(Halfedge h) const { return face_[h.idx]; }
  Halfedge halfedge(Vertex v) const { return vertex_halfedge_[v.idx]; }
  Halfedge halfedge(Face f) const { return face_halfedge_[f.idx]; }

  bool is_boundary(Halfedge h) const { return !face_[h.idx].valid(); }
  bool is_boundary(Edge e) const { return is_boundary(halfedge(e, 0)) || is_boundary(halfedge(e, 1)); }
  bool is_boundary(Vertex v) const { const Halfedge h = halfedge(v); return h.valid() && is_boundary(h); }
  bool is_isolated(Vertex v) const { return !halfedge(v).valid(); }

  /// The next outgoing halfedge of from_vertex(h), counter-clockwise.
  Halfedge ccw_rotated(Halfedge h) const { return opposite(prev(h)); }
  /// The next outgoing halfedge of from_vertex(h), clockwise.
  Halfedge cw_rotated(Halfedge h) const { return next(opposite(h)); }

  /// The three vertices of a face, in order.
  std::array<Vertex, 3> face_vertices(Face f) const {
    const Halfedge h = halfedge(f);
    return {from_vertex(h), to_vertex(h), to_vertex(next(h))};
  }
  /// Number of edges at v.
  std::size_t valence(Vertex v) const;

  /// The neighbours of v counter-clockwise, r_0 .. r_K-1, such that every face at v is
  /// (v, r_i, r_i+1): K faces for an interior vertex (the ring closes), K - 1 for a boundary vertex,
  /// whose ring starts and ends at its two boundary neighbours. Replaces the contents of `out`.
  void ring(Vertex v, std::vector<Vertex>& out) const;

  /// Calls fn(h) for every outgoing halfedge of v, counter-clockwise, starting at halfedge(v).
  template <class Fn>
  void for_each_outgoing(Vertex v, Fn&& fn) const {
    const Halfedge start = halfedge(v);
    if (!start.valid()) return;
    Halfedge h = start;
    do {
      fn(h);
      h = ccw_rotated(h);
    } while (h != start);
  }

 private:
  std::vector<Vertex> to_;                 // #H: vertex a halfedge points to
  std::vector<Halfedge> next_, prev_;      // #H
  std::vector<Face> face_;                 // #H: invalid on boundary halfedges
  std::vector<Halfedge> vertex_halfedge_;  // #V: outgoing; the boundary one for boundary vertices
  std::vector<Halfedge> face_halfedge_;    // #F
};

/// One key per undirected edge {a, b} (either order), for hash sets and maps of vertex pairs.
constexpr std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

}  // namespace meshmorph
