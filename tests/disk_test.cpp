// The cut-graph disk layouts of the disk start (src/correspond/disk.h) on real meshes: a cow cut
// along a tree of edge paths and a knotted torus cut along two loops through a point, each layout
// tiles the polygon of its tour (every face counter-clockwise, the faces' areas summing to the
// polygon's), the tour runs round the graph once on either side (a boundary edge once, on its
// face's side); on a sphere a cycle, two trees or a path off the mesh's edges are refused, on the
// torus one loop alone; an open tube (blade: two boundary loops) is cut into one disk by one path
// from loop to loop and refused without it, a disk (mushroom) is one by its boundary alone.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "disk.h"
#include "meshmorph/correspond/correspond.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/mesh/edge_paths.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using detail::CutGraphDisk;

struct Cut {
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<std::array<std::uint32_t, 2>> tree;
};

std::vector<std::array<std::uint32_t, 3>> faces_of(const Mesh& m) {
  std::vector<std::array<std::uint32_t, 3>> out;
  for (Face f : m.topology.faces()) {
    const auto c = m.topology.face_vertices(f);
    out.push_back({c[0].idx, c[1].idx, c[2].idx});
  }
  return out;
}

void add_path(const std::vector<std::uint32_t>& p, std::vector<std::array<std::uint32_t, 2>>& tree) {
  for (std::size_t i = 0; i + 1 < p.size(); ++i) tree.push_back({p[i], p[i + 1]});
}

std::function<double(std::uint32_t, std::uint32_t)> edge_length(const Mesh& m) {
  return [&m](std::uint32_t a, std::uint32_t b) { return norm(m.positions[a] - m.positions[b]); };
}

double signed_area(Vec2 a, Vec2 b, Vec2 c) { return 0.5 * cross(b - a, c - a); }

// The tour: 2E steps, each following the last, every graph edge once each way; every face
// counter-clockwise, corners in the closed unit disk, the areas summing to the tour's polygon (on
// the circle at the steps' arc lengths): a tiling of it, so an embedding.
// With a boundary, its edges are the graph's too, run once, their faces on the left.
void expect_tiles(const Mesh& m, const std::vector<std::array<std::uint32_t, 2>>& graph, const CutGraphDisk& d) {
  const auto& tour = d.tour();
  const auto& topo = m.topology;
  std::size_t boundary = 0;
  for (Halfedge h : topo.halfedges()) boundary += topo.is_boundary(h) ? 1 : 0;
  ASSERT_EQ(tour.size(), 2 * graph.size() + boundary);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> steps;
  for (std::size_t i = 0; i < tour.size(); ++i) {
    EXPECT_EQ(tour[i].to, tour[(i + 1) % tour.size()].from);
    ++steps[{tour[i].from, tour[i].to}];
  }
  for (const auto& e : graph) {
    EXPECT_EQ((steps[{e[0], e[1]}]), 1);
    EXPECT_EQ((steps[{e[1], e[0]}]), 1);
  }
  for (Halfedge h : topo.halfedges())
    if (topo.is_boundary(h)) {  // (a faceless halfedge: the tour runs its twin)
      EXPECT_EQ((steps[{topo.to_vertex(h).idx, topo.from_vertex(h).idx}]), 1);
      EXPECT_EQ((steps[{topo.from_vertex(h).idx, topo.to_vertex(h).idx}]), 0);
    }
  double faces = 0;
  for (std::uint32_t f = 0; f < d.faces(); ++f) {
    const Vec2 p = d.corner(f, 0), q = d.corner(f, 1), r = d.corner(f, 2);
    for (Vec2 x : {p, q, r}) EXPECT_LE(std::hypot(x.x, x.y), 1 + 1e-12);
    EXPECT_GT(signed_area(p, q, r), 0.0);
    faces += signed_area(p, q, r);
  }
  double total = 0;
  for (const auto& s : tour) total += edge_length(m)(s.from, s.to);
  double polygon = 0, run = 0;
  for (const auto& s : tour) {
    const double a0 = 2 * M_PI * run / total, a1 = 2 * M_PI * (run + edge_length(m)(s.from, s.to)) / total;
    polygon += 0.5 * std::sin(a1 - a0);
    run += edge_length(m)(s.from, s.to);
  }
  EXPECT_NEAR(faces, polygon, 1e-9);
}

TEST(CutGraphDisk, ACowCutAlongABranchingTreeTilesItsPolygon) {
  const Mesh m = load_mesh(test::data_mesh("cow.off")).mesh;
  // A path between two far vertices, and a branch from its middle to a third off it.
  const std::uint32_t a = 0, b = static_cast<std::uint32_t>(m.positions.size() / 2), c = static_cast<std::uint32_t>(m.positions.size() - 1);
  const auto ab = shortest_edge_path(m, a, b);
  ASSERT_GE(ab.size(), 5u);
  std::vector<char> avoid(m.positions.size(), 0);
  for (std::uint32_t v : ab) avoid[v] = 1;
  const std::uint32_t mid = ab[ab.size() / 2];
  const auto branch = shortest_edge_path(m, mid, c, avoid);
  ASSERT_GE(branch.size(), 3u);
  std::vector<std::array<std::uint32_t, 2>> tree;
  add_path(ab, tree);
  add_path(branch, tree);
  const auto d = CutGraphDisk::build(faces_of(m), m.positions, tree, {a, ab[1]}, edge_length(m));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->inverted(), 0u);
  expect_tiles(m, tree, *d);
  // The tree's corners on the circle: the start at angle 0.
  const Vec2 start = d->seen_from(a, ab[1]);
  EXPECT_NEAR(std::hypot(start.x - 1, start.y), 0.0, 1e-12);
}

TEST(CutGraphDisk, RefusesACycleTwoTreesAndAPathOffTheEdges) {
  const Mesh m = load_mesh(test::data_mesh("cow.off")).mesh;
  const auto faces = faces_of(m);
  // A cycle: the ring of a vertex.
  std::vector<Vertex> ring;
  m.topology.ring(Vertex(0), ring);
  std::vector<std::array<std::uint32_t, 2>> cycle;
  for (std::size_t i = 0; i < ring.size(); ++i) cycle.push_back({ring[i].idx, ring[(i + 1) % ring.size()].idx});
  EXPECT_FALSE(CutGraphDisk::build(faces, m.positions, cycle, {cycle[0][0], cycle[0][1]}, edge_length(m)).has_value());
  // Two trees: two paths apart.
  const auto p = shortest_edge_path(m, 0, 40), q = shortest_edge_path(m, 2000, 2100);
  std::vector<std::array<std::uint32_t, 2>> two;
  add_path(p, two);
  add_path(q, two);
  EXPECT_FALSE(CutGraphDisk::build(faces, m.positions, two, {p[0], p[1]}, edge_length(m)).has_value());
  // A "tree edge" that is no mesh edge.
  std::vector<std::array<std::uint32_t, 2>> off{{0, 2000}};
  EXPECT_FALSE(CutGraphDisk::build(faces, m.positions, off, {0, 2000}, edge_length(m)).has_value());
}

// A knotted torus (knot1) cut along the two loops that join_feature_points draws through one point
// (docs/correspond.md, "Joined feature points"): one disk, its tour 2E steps, tiled; one loop alone
// leaves an annulus, refused.
TEST(CutGraphDisk, AKnottedTorusCutAlongTwoLoopsTilesItsPolygon) {
  const Mesh m = load_mesh(test::data_mesh("knot1.off")).mesh;
  FeaturePairs f;
  f.source.points = f.target.points = {0};
  const auto joined = join_feature_points(m, m, f);
  ASSERT_TRUE(joined.has_value());
  ASSERT_EQ(joined->source.lines.size(), 2u);
  std::vector<std::array<std::uint32_t, 2>> graph, one;
  add_path(joined->source.lines[0].vertices, graph);
  add_path(joined->source.lines[0].vertices, one);
  add_path(joined->source.lines[1].vertices, graph);
  const auto& l0 = joined->source.lines[0].vertices;
  const auto d = CutGraphDisk::build(faces_of(m), m.positions, graph, {l0[0], l0[1]}, edge_length(m));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->inverted(), 0u);
  expect_tiles(m, graph, *d);
  // The point is on the circle four times (a corner per wedge between the loops).
  std::size_t corners = 0;
  for (const auto& s : d->tour()) corners += s.from == l0[0] ? 1 : 0;
  EXPECT_EQ(corners, 4u);
  EXPECT_FALSE(CutGraphDisk::build(faces_of(m), m.positions, one, {l0[0], l0[1]}, edge_length(m)).has_value());
}

// An open tube (blade, two boundary loops of 120 edges) cut along the path that
// join_feature_points draws from loop to loop: one disk, its tour the path both ways and each
// boundary edge once, tiled; without the path the loops are apart (an annulus), refused, and a tour
// that would start along the boundary into the hole is refused too. A disk (mushroom) is laid out
// by its boundary alone (Floater's map of a disk).
TEST(CutGraphDisk, AnOpenTubeCutFromLoopToLoopAndADiskTileTheirPolygons) {
  const Mesh m = load_mesh(test::data_mesh("blade.off")).mesh;
  const auto loops = boundary_loops(m);
  ASSERT_EQ(loops.size(), 2u);
  const auto joined = join_feature_points(m, m, {});
  ASSERT_TRUE(joined.has_value());
  ASSERT_EQ(joined->source.lines.size(), 1u);
  const auto& path = joined->source.lines[0].vertices;
  EXPECT_TRUE(m.topology.is_boundary(Vertex(path.front())));
  EXPECT_TRUE(m.topology.is_boundary(Vertex(path.back())));
  for (std::size_t i = 1; i + 1 < path.size(); ++i) EXPECT_FALSE(m.topology.is_boundary(Vertex(path[i])));
  std::vector<std::array<std::uint32_t, 2>> graph;
  add_path(path, graph);
  const auto d = CutGraphDisk::build(faces_of(m), m.positions, graph, {path[0], path[1]}, edge_length(m));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->inverted(), 0u);
  expect_tiles(m, graph, *d);
  // The path's ends: each on the circle twice (its loop's two sides of the cut).
  std::size_t corners = 0;
  for (const auto& s : d->tour()) corners += s.from == path[0] || s.from == path.back() ? 1 : 0;
  EXPECT_EQ(corners, 4u);
  // The loops alone, from a boundary edge the right way round (the surface on the left of the
  // loop's steps): two faces left, refused. With the path, from that edge: the same tour's length;
  // the wrong way round, into the hole, refused.
  const auto& l = loops[0];
  EXPECT_FALSE(CutGraphDisk::build(faces_of(m), m.positions, {}, {l[0], l[1]}, edge_length(m)).has_value());
  EXPECT_FALSE(CutGraphDisk::build(faces_of(m), m.positions, graph, {l[1], l[0]}, edge_length(m)).has_value());
  const auto right_way = CutGraphDisk::build(faces_of(m), m.positions, graph, {l[0], l[1]}, edge_length(m));
  ASSERT_TRUE(right_way.has_value());
  EXPECT_EQ(right_way->tour().size(), d->tour().size());

  const Mesh disk = load_mesh(test::data_mesh("mushroom.off")).mesh;
  const auto dl = boundary_loops(disk);
  ASSERT_EQ(dl.size(), 1u);
  const auto dd = CutGraphDisk::build(faces_of(disk), disk.positions, {}, {dl[0][0], dl[0][1]}, edge_length(disk));
  ASSERT_TRUE(dd.has_value());
  EXPECT_EQ(dd->inverted(), 0u);
  expect_tiles(disk, {}, *dd);
}

}  // namespace
}  // namespace meshmorph
