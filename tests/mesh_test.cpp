// Halfedge connectivity, soup-to-mesh building and the topology diagnosis, on real meshes and on
// generated ones with known topology.
#include <algorithm>
#include <random>
#include <set>

#include "meshmorph/errors.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/mesh/diagnosis.h"
#include "meshmorph/mesh/edge_paths.h"
#include "meshmorph/mesh/mesh.h"
#include "meshmorph/mesh/refine.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using test::data_mesh;
using test::known_meshes;

// Every structural invariant of a halfedge mesh, and agreement with the soup it was built from.
void expect_valid_halfedge_mesh(const Mesh& m, const PolygonSoup& soup, const Diagnosis& d) {
  const HalfedgeMesh& t = m.topology;
  ASSERT_EQ(t.n_faces(), soup.triangles.size());
  ASSERT_EQ(t.n_edges(), d.edges);
  ASSERT_EQ(t.n_vertices(), d.vertices);
  std::size_t boundary_halfedges = 0;
  for (Halfedge h : t.halfedges()) {
    ASSERT_EQ(t.next(t.prev(h)), h);
    ASSERT_EQ(t.prev(t.next(h)), h);
    ASSERT_EQ(HalfedgeMesh::opposite(HalfedgeMesh::opposite(h)), h);
    ASSERT_EQ(t.to_vertex(h), t.from_vertex(t.next(h)));
    ASSERT_NE(t.to_vertex(h), t.from_vertex(h));
    ASSERT_EQ(t.face(t.next(h)), t.face(h));
    if (t.is_boundary(h)) {
      ++boundary_halfedges;
      ASSERT_FALSE(t.is_boundary(HalfedgeMesh::opposite(h))) << "an edge with no face";
    } else {
      ASSERT_EQ(t.next(t.next(t.next(h))), h) << "faces are triangles";
    }
  }
  std::size_t loop_edges = 0;
  for (auto l : d.boundary_loop_lengths) loop_edges += l;
  EXPECT_EQ(boundary_halfedges, loop_edges);
  std::size_t valence_sum = 0;
  for (Vertex v : t.vertices()) {
    ASSERT_FALSE(t.is_isolated(v));
    std::set<std::uint32_t> seen;
    t.for_each_outgoing(v, [&](Halfedge h) {
      EXPECT_EQ(t.from_vertex(h), v);
      seen.insert(h.idx);
    });
    EXPECT_EQ(seen.size(), t.valence(v));
    valence_sum += t.valence(v);
  }
  EXPECT_EQ(valence_sum, 2 * t.n_edges());
  // Faces keep the soup's vertices in the soup's cyclic order.
  for (Face f : t.faces()) {
    const auto fv = t.face_vertices(f);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(m.input_vertex[fv[k].idx], soup.triangles[f.idx][k]);
  }
}

TEST(Diagnosis, KnownTopologyOfRealMeshes) {
  for (const auto& k : known_meshes()) {
    SCOPED_TRACE(k.file);
    PolygonSoup soup = read_soup(data_mesh(k.file));
    const Diagnosis d = diagnose(soup);
    EXPECT_TRUE(d.manifold());
    EXPECT_TRUE(d.orientable);
    EXPECT_EQ(d.faces_reoriented, 0u);
    EXPECT_EQ(d.components.size(), k.components);
    EXPECT_EQ(d.boundary_loop_lengths.size(), k.boundary_loops);
    EXPECT_EQ(d.euler_characteristic, static_cast<long>(d.vertices) - static_cast<long>(d.edges) + static_cast<long>(d.faces));
    long chi_sum = 0;
    for (const auto& c : d.components) {
      ASSERT_TRUE(c.genus.has_value());
      chi_sum += c.euler_characteristic;
      EXPECT_EQ(c.euler_characteristic, 2 - 2 * *c.genus - static_cast<long>(c.boundary_loops));
    }
    EXPECT_EQ(chi_sum, d.euler_characteristic);
    if (k.components == 1) {
      ASSERT_TRUE(d.genus.has_value());
      EXPECT_EQ(*d.genus, k.genus);
    } else {
      EXPECT_FALSE(d.genus.has_value());
      for (const auto& c : d.components) EXPECT_EQ(*c.genus, k.genus);
    }
    EXPECT_TRUE(d.usable());
    EXPECT_EQ(d.usability_problem(), "");
    const Mesh m = build_mesh(soup);
    expect_valid_halfedge_mesh(m, soup, d);
  }
}

TEST(Diagnosis, GeneratedSurfaces) {
  {
    PolygonSoup s = test::grid(5, 4);
    const Diagnosis d = diagnose(s);
    EXPECT_EQ(d.genus, 0);
    ASSERT_EQ(d.boundary_loop_lengths.size(), 1u);
    EXPECT_EQ(d.boundary_loop_lengths[0], 2u * (5 + 4));
    expect_valid_halfedge_mesh(build_mesh(s), s, d);
  }
  {
    PolygonSoup s = test::torus(12, 8);
    const Diagnosis d = diagnose(s);
    EXPECT_EQ(d.euler_characteristic, 0);
    EXPECT_EQ(d.genus, 1);
    EXPECT_TRUE(d.boundary_loop_lengths.empty());
    expect_valid_halfedge_mesh(build_mesh(s), s, d);
  }
  {
    PolygonSoup s = test::octahedron();
    const Diagnosis d = diagnose(s);
    EXPECT_EQ(d.genus, 0);
    EXPECT_EQ(d.edges, 12u);
  }
}

TEST(Diagnosis, MoebiusStripIsNotOrientable) {
  PolygonSoup s = test::moebius(16);
  const Diagnosis d = diagnose(s);
  EXPECT_TRUE(d.manifold());
  EXPECT_FALSE(d.orientable);
  EXPECT_FALSE(d.genus.has_value());
  EXPECT_FALSE(d.usable());
  EXPECT_NE(d.usability_problem().find("not orientable"), std::string::npos) << d.usability_problem();
}

TEST(Diagnosis, NonManifoldEdge) {
  // Three triangles on the edge (0, 1).
  PolygonSoup s = test::make_soup({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}}, {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  const Diagnosis d = diagnose(s);
  EXPECT_EQ(d.non_manifold_edge_count, 1u);
  ASSERT_EQ(d.non_manifold_edges.size(), 1u);
  EXPECT_EQ(d.non_manifold_edges[0], (std::array<std::uint32_t, 2>{0, 1}));
  EXPECT_FALSE(d.usable());
  EXPECT_THROW(build_mesh(s), TopologyError);
}

TEST(Diagnosis, NonManifoldVertex) {
  // Two triangles touching at vertex 0 only (a bow tie), and two closed octahedra sharing a vertex.
  PolygonSoup s = test::make_soup({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}}, {{0, 1, 2}, {0, 3, 4}});
  Diagnosis d = diagnose(s);
  EXPECT_EQ(d.non_manifold_edge_count, 0u);
  EXPECT_EQ(d.non_manifold_vertex_count, 1u);
  EXPECT_EQ(d.non_manifold_vertices, std::vector<std::uint32_t>{0});
  EXPECT_THROW(build_mesh(s), TopologyError);

  PolygonSoup o = test::octahedron();
  const auto n = static_cast<std::uint32_t>(o.positions.size());
  for (std::uint32_t v = 1; v < n; ++v) o.positions.push_back(o.positions[v] + Vec3{2, 0, 0});
  const std::size_t nf = o.triangles.size();
  for (std::size_t f = 0; f < nf; ++f) {
    auto t = o.triangles[f];
    for (auto& v : t) v = v == 0 ? 0 : v + n - 1;  // vertex 0 is shared
    o.triangles.push_back(t);
  }
  d = diagnose(o);
  EXPECT_EQ(d.non_manifold_vertex_count, 1u);
  EXPECT_EQ(d.components.size(), 1u);
  EXPECT_FALSE(d.usable());
  EXPECT_THROW(build_mesh(o), TopologyError);
}

TEST(Diagnosis, RepairsInconsistentOrientationOfARealMesh) {
  PolygonSoup original = read_soup(data_mesh("cow.off"));
  PolygonSoup s = original;
  std::mt19937 rng(7);
  std::set<std::size_t> flipped;
  while (flipped.size() < 200) flipped.insert(rng() % s.triangles.size());
  for (auto f : flipped) std::swap(s.triangles[f][1], s.triangles[f][2]);
  const Diagnosis d = diagnose(s);
  EXPECT_TRUE(d.orientable);
  EXPECT_EQ(d.faces_reoriented, flipped.size());
  EXPECT_EQ(s.triangles, original.triangles) << "the repair restores every flipped face";
  // With most faces flipped the repair flips the few others, keeping the majority orientation.
  PolygonSoup most = original;
  for (std::size_t f = 0; f < most.triangles.size(); ++f)
    if (!flipped.contains(f)) std::swap(most.triangles[f][1], most.triangles[f][2]);
  const Diagnosis dm = diagnose(most);
  EXPECT_EQ(dm.faces_reoriented, flipped.size());
  EXPECT_EQ(dm.genus, 0);
}

TEST(Diagnosis, DefectCounts) {
  // Vertex 4 is unused, vertex 5 duplicates vertex 0, face 2 is degenerate (collinear).
  PolygonSoup s = test::make_soup({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {5, 5, 5}, {0, 0, 0}, {2, 2, 0}},
                                  {{0, 1, 2}, {1, 3, 2}, {0, 3, 6}, {5, 2, 1}});
  const Diagnosis d = diagnose(s);
  EXPECT_EQ(d.unreferenced_vertices, 1u);
  EXPECT_EQ(d.file_vertices, 7u);
  EXPECT_EQ(d.vertices, 6u);
  EXPECT_EQ(d.duplicate_vertices, 1u);
  EXPECT_EQ(d.degenerate_face_count, 1u);
  EXPECT_EQ(d.degenerate_faces, std::vector<std::uint32_t>{2});
  EXPECT_EQ(d.bounding_box.max, (Vec3{2, 2, 0}));
}

TEST(Diagnosis, MorphIncompatibilityNamesBothValues) {
  auto diag = [](const char* f) {
    PolygonSoup s = read_soup(data_mesh(f));
    return diagnose(s);
  };
  const Diagnosis cow = diag("cow.off"), bull = diag("bull.off"), elk = diag("elk.off"), bones = diag("bones.off"),
                  head = diag("head.off"), devil = diag("mannequin-devil.off");
  EXPECT_EQ(morph_incompatibility(cow, bull), "");
  EXPECT_EQ(morph_incompatibility(cow, elk), "source has genus 0, target has genus 1: a morph needs the same genus");
  EXPECT_EQ(morph_incompatibility(bones, cow),
            "source has 26 connected components, target has 1 connected component: a morph needs one component on each side");
  EXPECT_EQ(morph_incompatibility(devil, head),
            "source has 1 boundary loops, target has 3: a morph needs the same number of boundary loops");
  PolygonSoup m = test::moebius(10);
  const Diagnosis md = diagnose(m);
  EXPECT_NE(morph_incompatibility(cow, md).find("target (generated) cannot be used: the surface is not orientable"), std::string::npos);
}

TEST(Mesh, SoupRoundTripKeepsFacesAndAttributes) {
  PolygonSoup s = test::grid(3, 3);
  s.uvs = {{0, 0}, {1, 0}, {0, 1}};
  s.normals = {{0, 0, 1}};
  for (std::size_t c = 0; c < 3 * s.triangles.size(); ++c) {
    s.corner_uv.push_back(static_cast<std::int32_t>(c % 3));
    s.corner_normal.push_back(0);
  }
  s.colors.assign(s.positions.size(), Color{0.5f, 0.25f, 1, 1});
  const Mesh m = build_mesh(s);
  const PolygonSoup back = to_soup(m);
  EXPECT_EQ(back.triangles, s.triangles);
  EXPECT_EQ(back.corner_uv, s.corner_uv);
  EXPECT_EQ(back.corner_normal, s.corner_normal);
  EXPECT_EQ(back.colors, s.colors);
  // The corner of face(h) at to_vertex(h) carries the soup corner's attribute.
  for (Face f : m.topology.faces()) {
    Halfedge h = m.topology.halfedge(f);
    for (int i = 0; i < 3; ++i, h = m.topology.next(h)) {
      const int k = (i + 1) % 3;
      EXPECT_EQ(m.halfedge_uv[h.idx], s.corner_uv[3 * f.idx + k]);
    }
  }
}

TEST(Mesh, UnreferencedVerticesAreDroppedButRemembered) {
  PolygonSoup s = test::make_soup({{9, 9, 9}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{1, 2, 3}});
  const Mesh m = build_mesh(s);
  EXPECT_EQ(m.positions.size(), 3u);
  EXPECT_EQ(m.input_vertex, (std::vector<std::uint32_t>{1, 2, 3}));
  EXPECT_DOUBLE_EQ(norm(m.face_vector_area(Face(0))), 0.5);
}

TEST(Triangulation, NonConvexPolygonIsCoveredExactly) {
  // An L-shaped hexagon (area 3) tilted out of the xy-plane: ear clipping must not use the reflex corner's diagonal outside.
  std::vector<Vec3> p = {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}};
  for (auto& x : p) x = {x.x, x.y * 0.6, x.y * 0.8};
  std::vector<std::array<std::uint32_t, 3>> t;
  triangulate_polygon(p, t);
  ASSERT_EQ(t.size(), 4u);
  double area = 0;
  const Vec3 up = normalized(Vec3{0, -0.8, 0.6});
  for (const auto& tri : t) {
    const Vec3 n = 0.5 * cross(p[tri[1]] - p[tri[0]], p[tri[2]] - p[tri[0]]);
    EXPECT_GT(dot(n, up), 0) << "every triangle keeps the polygon's orientation";
    area += norm(n);
  }
  EXPECT_NEAR(area, 3.0, 1e-12);
}

// Shortest paths along edges (the editor's feature lines): on cow.off a path joins its ends through
// edges, and its length is the Dijkstra distance, no longer than the path through any midpoint; on
// a mesh of three components, vertices of different components have no path.
TEST(EdgePaths, ShortestPathsJoinTheirEndsAlongEdges) {
  PolygonSoup soup = read_soup(data_mesh("cow.off"));
  diagnose(soup);
  const Mesh cow = build_mesh(soup);
  const std::vector<std::uint32_t> p = shortest_edge_path(cow, 0, 2000);
  ASSERT_GE(p.size(), 3u);
  EXPECT_EQ(p.front(), 0u);
  EXPECT_EQ(p.back(), 2000u);
  double length = 0;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    bool edge = false;
    cow.topology.for_each_outgoing(Vertex(p[i]), [&](Halfedge h) { edge = edge || cow.topology.to_vertex(h).idx == p[i + 1]; });
    EXPECT_TRUE(edge) << p[i] << " - " << p[i + 1];
    length += norm(cow.positions[p[i + 1]] - cow.positions[p[i]]);
  }
  EXPECT_NEAR(length, edge_paths(cow, {0}).distance[2000], 1e-12);
  const std::uint32_t mid = 1000;
  const double via = edge_paths(cow, {0}).distance[mid] + edge_paths(cow, {mid}).distance[2000];
  EXPECT_LE(length, via + 1e-12);
  EXPECT_EQ(shortest_edge_path(cow, 7, 7), std::vector<std::uint32_t>{7});
  PolygonSoup three = read_soup(data_mesh("blobby_3cc.off"));
  diagnose(three);
  const Mesh m = build_mesh(three);
  const std::vector<double> d = edge_paths(m, {0}).distance;
  const auto other = static_cast<std::uint32_t>(std::find(d.begin(), d.end(), HUGE_VAL) - d.begin());
  ASSERT_LT(other, m.positions.size());
  EXPECT_TRUE(shortest_edge_path(m, 0, other).empty());
}

// Boundary loops as vertex sequences: the loops the diagnosis measures (head.off has several, a
// closed mesh none), every boundary vertex in exactly one, consecutive vertices joined by a
// boundary edge with the surface on the left of each step.
TEST(BoundaryLoops, EveryBoundaryVertexOnceInOrder) {
  for (const char* name : {"head.off", "mannequin-devil.off", "cow.off"}) {
    SCOPED_TRACE(name);
    PolygonSoup soup = read_soup(data_mesh(name));
    const Diagnosis d = diagnose(soup);
    const Mesh m = build_mesh(soup);
    const auto loops = boundary_loops(m);
    std::vector<std::size_t> lengths, expected = d.boundary_loop_lengths;
    for (const auto& loop : loops) lengths.push_back(loop.size());
    std::sort(lengths.begin(), lengths.end());
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(lengths, expected);
    EXPECT_EQ(d.boundary_loop_lengths.empty(), std::string(name) == "cow.off");
    std::vector<int> times(m.positions.size(), 0);
    for (const auto& loop : loops)
      for (std::size_t i = 0; i < loop.size(); ++i) {
        ++times[loop[i]];
        const std::uint32_t a = loop[i], b = loop[(i + 1) % loop.size()];
        bool step = false;  // a -> b borders a face on its left: the face's own halfedge a -> b
        m.topology.for_each_outgoing(Vertex(a), [&](Halfedge h) {
          step = step || (m.topology.to_vertex(h).idx == b && !m.topology.is_boundary(h) && m.topology.is_boundary(m.topology.opposite(h)));
        });
        EXPECT_TRUE(step) << a << " -> " << b;
      }
    for (Vertex v : m.topology.vertices()) EXPECT_EQ(times[v.idx], m.topology.is_boundary(v) ? 1 : 0) << v.idx;
  }
}

// The nearest of some vertices: on mannequin-devil's boundary loop, against a scan, from points near
// loop vertices and from one far off; equal to nearest_vertex when `among` is every vertex.
TEST(NearestAmong, TheNearestOfAListAgainstAScan) {
  const Mesh m = build_mesh(read_soup(data_mesh("mannequin-devil.off")));
  const std::vector<std::uint32_t> loop = boundary_loops(m).front();
  std::vector<std::uint32_t> all(m.positions.size());
  for (std::uint32_t v = 0; v < all.size(); ++v) all[v] = v;
  auto scan = [&](Vec3 x) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < loop.size(); ++i)
      if (norm(m.positions[loop[i]] - x) < norm(m.positions[loop[best]] - x)) best = i;
    return best;
  };
  for (std::size_t k = 0; k < loop.size(); k += 37) {
    const Vec3 x = m.positions[loop[k]] + Vec3{1e-4, -2e-4, 3e-4};
    EXPECT_EQ(nearest_among(m, x, loop), scan(x));
    EXPECT_EQ(nearest_among(m, m.positions[loop[k]], loop), k);
    EXPECT_EQ(nearest_among(m, x, all), nearest_vertex(m, x));
  }
  const Vec3 far{1e3, -1e3, 1e3};
  EXPECT_EQ(nearest_among(m, far, loop), scan(far));
}

// A refinement is of the input: its first vertices the input's, every face inside its parent face
// (corner weights in [0, 1] summing to 1, positions those weights of the parent's corners),
// positively oriented there, the faces of each parent tiling it (their areas in weight space sum
// to the parent's), a closed manifold of the input's Euler characteristic. Returns the median of
// the faces' longest edge squared over area (4/sqrt 3 = 2.31 for an equilateral triangle).
double expect_refinement_of(const Mesh& in, const Refinement& r) {
  const Mesh& m = r.mesh;
  EXPECT_EQ(r.input_vertices, in.positions.size());
  for (std::size_t v = 0; v < in.positions.size(); ++v) EXPECT_EQ(m.positions[v], in.positions[v]);
  EXPECT_EQ(euler_characteristic(m), euler_characteristic(in));
  EXPECT_TRUE(boundary_loops(m).empty());
  const double diagonal = norm(in.bounding_box().max - in.bounding_box().min);
  std::vector<double> tiled(in.topology.n_faces(), 0.0), shape;
  for (Face f : m.topology.faces()) {
    const Face parent(r.parent[f.idx]);
    const auto pc = in.topology.face_vertices(parent);
    const auto c = m.topology.face_vertices(f);
    for (int k = 0; k < 3; ++k) {
      const Vec3 w = r.corners[f.idx][k];
      EXPECT_GE(std::min({w.x, w.y, w.z}), 0.0);
      EXPECT_NEAR(w.x + w.y + w.z, 1.0, 1e-12);
      const Vec3 at = w.x * in.positions[pc[0].idx] + w.y * in.positions[pc[1].idx] + w.z * in.positions[pc[2].idx];
      EXPECT_LT(norm(m.positions[c[k].idx] - at), 1e-12 * diagonal) << "face " << f.idx << " corner " << k;
    }
    const auto& w = r.corners[f.idx];
    const double twice = (w[1].y - w[0].y) * (w[2].z - w[0].z) - (w[2].y - w[0].y) * (w[1].z - w[0].z);
    EXPECT_GT(twice, 0.0) << "face " << f.idx << " is not positive in its parent";
    tiled[parent.idx] += twice;
    const Vec3 a = m.positions[c[0].idx], b = m.positions[c[1].idx], d = m.positions[c[2].idx];
    shape.push_back(std::pow(std::max({norm(b - a), norm(d - b), norm(a - d)}), 2) / norm(m.face_vector_area(f)));
  }
  for (Face f : in.topology.faces()) EXPECT_NEAR(tiled[f.idx], 1.0, 1e-12) << "parent " << f.idx;
  std::nth_element(shape.begin(), shape.begin() + shape.size() / 2, shape.end());
  return shape[shape.size() / 2];
}

// Refined within its faces, mpi_triang (fans of long slivers, one face 14 long and 3e-6 high) and
// 3torus (46 faces) are tiled by triangles near equilateral where their faces allow, about as many
// as asked for; refined flat, each triangle stays similar to its parent (mpi_triang's median face
// has 2.8 times the longest edge squared over area of the one refined within: 10.4 against 3.7).
// A face of no area cannot be refined within.
TEST(Refine, WithinFacesTilesEachFaceWithTrianglesOfGoodShape) {
  for (const char* name : {"mpi_triang.off", "3torus.off"}) {
    SCOPED_TRACE(name);
    const Mesh in = build_mesh(read_soup(data_mesh(name)));
    const Refinement within = refine_within_faces(in, 3000);
    EXPECT_GT(within.mesh.topology.n_faces(), 2400u);
    EXPECT_LT(within.mesh.topology.n_faces(), 4500u);
    const double within_shape = expect_refinement_of(in, within);
    EXPECT_LT(within_shape, 4.0);
    const Refinement flat = refine_flat(in, 2000);
    EXPECT_GE(flat.mesh.topology.n_faces(), 2000u);
    const double flat_shape = expect_refinement_of(in, flat);
    if (std::string(name) == "mpi_triang.off") {
      EXPECT_GT(flat_shape, 2.5 * within_shape);
    }
  }
  const Mesh degenerate = build_mesh(read_soup(data_mesh("degtri_sliding.off")));
  EXPECT_THROW(refine_within_faces(degenerate, 3000), std::invalid_argument);
}

}  // namespace
}  // namespace meshmorph
