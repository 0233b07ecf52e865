// A mesh cut open along a cut graph of its edges (the feature lines: a tree on a sphere, a graph
// whose complement is one disk on a surface of genus g; with the boundary loops, paths joining
// them), laid out in the unit disk: an
// initial M0 for dissimilar shapes whose feature lines form such a graph on both meshes.
// The source base domain and the target mesh, each cut along its side of the lines and laid out
// with the lines' two sides on the circle at the same angles, give one disk; a source point's
// disk position located among the target's triangles is its image. Both layouts are embeddings
// (Floater's mean value coordinates, a convex boundary), so the images keep every cyclic order of
// the source base domain. Private to correspond/.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "meshmorph/geometry/vec.h"

namespace meshmorph::detail {

/// The layout of a triangle mesh cut along a cut graph of its edges in the unit disk: a connected
/// graph whose complement is one disk (a tree on a sphere; on a surface of genus g, E - V = 2g - 1
/// and one face, e.g. two loops through a point of a torus that cross there). The mesh's boundary
/// edges belong to the graph without being given (an annulus: one path from loop to loop). The
/// boundary is the tour round the graph, the cut open side on its left (a boundary edge's one
/// side: the tour runs along it with its face on the left), run counter-clockwise round the
/// circle; each step a->b of the tour takes an arc in proportion to step(a, b). A vertex off the
/// graph has one position; a graph vertex one per wedge between its graph edges.
/// ("tree" below: the graph's edges.)
class CutGraphDisk {
 public:
  struct Step {
    std::uint32_t from, to;
  };
  /// Nothing when the tree edges do not cut the mesh into one disk (a cycle on a sphere, two
  /// components, a separating loop, too few loops for the genus, boundary loops not joined) or the
  /// layout fails. `faces`: counter-clockwise triangles; `positions`: for the mean value weights;
  /// the tour starts along tree edge start.from -> start.to (along a boundary edge, the way its
  /// face is on the left).
  /// (`inverted`: how many faces of the layout are not counter-clockwise, in floating point.)
  /// (`start_arc`: where along the tour, in step lengths, the start lies past angle 0; the tour
  /// from angle 0 then starts before it, e.g. at a point inside the last step.)
  static std::optional<CutGraphDisk> build(std::span<const std::array<std::uint32_t, 3>> faces, std::span<const Vec3> positions,
                                          std::span<const std::array<std::uint32_t, 2>> tree, Step start,
                                          const std::function<double(std::uint32_t, std::uint32_t)>& step, double start_arc = 0);

  /// The tour's steps, in order from the start.
  const std::vector<Step>& tour() const { return tour_; }
  /// The position of v as its neighbour w sees it (w not a tree neighbour of v when v is on the tree).
  Vec2 seen_from(std::uint32_t v, std::uint32_t w) const;
  /// The position of face f's corner k.
  Vec2 corner(std::uint32_t f, int k) const;
  std::size_t faces() const { return faces_.size(); }
  std::size_t inverted() const { return inverted_; }

 private:
  // The wedge of tree vertex v that holds its ring neighbour at ring index i (i itself not a tree
  // edge), or that holds the sector from ring index i to i + 1 (sector = true): the ring index of
  // the tree neighbour where the wedge starts (counter-clockwise).
  std::uint32_t wedge(std::uint32_t v, std::uint32_t i, bool sector) const;
  std::uint32_t ring_index(std::uint32_t v, std::uint32_t w) const;

  std::vector<std::array<std::uint32_t, 3>> faces_;
  std::vector<std::uint32_t> ring_start_, ring_;   // per vertex, its ring counter-clockwise (CSR)
  std::vector<char> tree_edge_;                    // per ring entry: a tree edge
  std::vector<char> on_tree_;                      // per vertex
  std::vector<Vec2> xy_;                           // per vertex off the tree
  std::vector<Vec2> wedge_xy_;                     // per ring entry that starts a wedge
  std::vector<Step> tour_;
  std::size_t inverted_ = 0;
};

}  // namespace meshmorph::detail
