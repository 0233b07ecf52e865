// The MAPS hierarchy on real meshes: Π is a valid parameterization (no fine triangle inverted in
// its base chart, barycentric coordinates valid), the base domain keeps the topology, features are
// kept (points as base vertices, lines and boundary loops as base chains), bad features are refused.
#include <algorithm>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"
#include "meshmorph/geometry/barycentric.h"
#include "meshmorph/maps/inverse.h"
#include "meshmorph/maps/maps.h"
#include "meshmorph/mesh/edge_paths.h"
#include "test_meshes.h"

namespace meshmorph {
namespace {

using test::data_mesh;

MapsOptions sized(std::size_t base_size) {
  MapsOptions o;
  o.base_size = base_size;
  return o;
}

struct BaseTopology {
  long euler;
  std::size_t boundary_loops;
  std::set<std::pair<std::uint32_t, std::uint32_t>> boundary_edges;  // as Mesh vertex ids, directed as in the faces
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;           // undirected, as Mesh vertex ids (min, max)
};

BaseTopology base_topology(const Parameterization& p) {
  PolygonSoup s;
  s.path = "base";
  for (auto v : p.base.vertex) (void)v, s.positions.push_back({});
  s.triangles = p.base.faces;
  s.face_line.assign(s.triangles.size(), 0);
  const Diagnosis d = diagnose(s);
  EXPECT_TRUE(d.manifold());
  EXPECT_TRUE(d.orientable);
  EXPECT_EQ(d.faces_reoriented, 0u) << "base faces are consistently oriented";
  EXPECT_EQ(d.unreferenced_vertices, 0u);
  BaseTopology b{d.euler_characteristic, d.boundary_loop_lengths.size(), {}, {}};
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> count;
  for (const auto& f : p.base.faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = p.base.vertex[f[k]], c = p.base.vertex[f[(k + 1) % 3]];
      b.edges.insert(std::minmax(a, c));
      count[std::minmax(a, c)]++;
    }
  for (const auto& f : p.base.faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = p.base.vertex[f[k]], c = p.base.vertex[f[(k + 1) % 3]];
      if (count[std::minmax(a, c)] == 1) b.boundary_edges.insert({a, c});
    }
  return b;
}

// The base edge a point lies on (a zero barycentric weight), as Mesh vertex ids, or (-1, -1).
std::pair<std::int64_t, std::int64_t> edge_of(const Parameterization& p, std::uint32_t v) {
  const BasePoint& bp = p.point[v];
  const auto& f = p.base.faces[bp.face];
  const double w[3] = {bp.bary.x, bp.bary.y, bp.bary.z};
  for (int k = 0; k < 3; ++k)
    if (w[k] == 0) return {p.base.vertex[f[(k + 1) % 3]], p.base.vertex[f[(k + 2) % 3]]};
  return {-1, -1};
}

// Every property MAPS promises, on one mesh with its features.
void expect_valid_maps(const Mesh& m, const Diagnosis& d, const Features& features, const Parameterization& p) {
  const std::size_t nv = m.positions.size();
  ASSERT_EQ(p.point.size(), nv);
  EXPECT_EQ(count_inverted_triangles(m, p), 0u);
  EXPECT_EQ(p.stats.removed + p.base.vertex.size(), nv);
  EXPECT_TRUE(std::is_sorted(p.stats.level_vertices.rbegin(), p.stats.level_vertices.rend()));
  const BaseTopology b = base_topology(p);
  EXPECT_EQ(b.euler, d.euler_characteristic) << "the base domain has the mesh's topology";
  EXPECT_EQ(b.boundary_loops, d.boundary_loop_lengths.size());
  for (std::uint32_t v = 0; v < nv; ++v) {
    const BasePoint& bp = p.point[v];
    ASSERT_LT(bp.face, p.base.faces.size());
    EXPECT_GE(std::min({bp.bary.x, bp.bary.y, bp.bary.z}), 0.0);
    EXPECT_NEAR(bp.bary.x + bp.bary.y + bp.bary.z, 1.0, 1e-12);
    if (p.base_vertex_of[v] >= 0) {
      const auto& f = p.base.faces[bp.face];
      const int k = f[0] == static_cast<std::uint32_t>(p.base_vertex_of[v]) ? 0 : f[1] == static_cast<std::uint32_t>(p.base_vertex_of[v]) ? 1 : 2;
      ASSERT_EQ(f[k], static_cast<std::uint32_t>(p.base_vertex_of[v]));
      EXPECT_EQ((k == 0 ? bp.bary.x : k == 1 ? bp.bary.y : bp.bary.z), 1.0);
    }
  }
  // Boundary loops are base chains: every boundary vertex is a base vertex or lies on a base
  // boundary edge.
  const HalfedgeMesh& t = m.topology;
  for (Vertex v : t.vertices()) {
    if (!t.is_boundary(v) || p.base_vertex_of[v.idx] >= 0) continue;
    const auto [a, c] = edge_of(p, v.idx);
    ASSERT_GE(a, 0) << "boundary vertex " << v.idx << " is inside a base face";
    EXPECT_TRUE(b.boundary_edges.contains({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(c)}) ||
                b.boundary_edges.contains({static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(a)}))
        << "boundary vertex " << v.idx << " lies on an interior base edge";
  }
  for (auto fp : features.points) EXPECT_GE(p.base_vertex_of[fp], 0) << "feature point " << fp;
  // Feature lines are base chains: the line's base vertices are joined by base edges, and every
  // line vertex between two of them lies on that edge.
  for (const auto& line : features.lines) {
    const auto& l = line.vertices;
    EXPECT_GE(p.base_vertex_of[l.front()], 0);
    EXPECT_GE(p.base_vertex_of[l.back()], 0);
    std::size_t prev = 0;
    for (std::size_t i = 1; i < l.size(); ++i) {
      if (p.base_vertex_of[l[i]] < 0) continue;
      const std::uint32_t a = l[prev], c = l[i];
      EXPECT_TRUE(b.edges.contains(std::minmax(a, c))) << line.name << ": base vertices " << a << " and " << c << " are not joined";
      for (std::size_t j = prev + 1; j < i; ++j) {
        const auto e = edge_of(p, l[j]);
        EXPECT_EQ(std::minmax<std::int64_t>(e.first, e.second), std::minmax<std::int64_t>(a, c)) << line.name << ": vertex " << l[j];
      }
      prev = i;
    }
  }
}

// A path of mesh edges from `start`, walking `steps` edges, each to the unvisited neighbour
// farthest along `dir`, never entering `avoid`.
FeatureLine walk_line(const Mesh& m, std::uint32_t start, Vec3 dir, int steps, const std::string& name,
                      const std::vector<std::uint32_t>& avoid = {}) {
  FeatureLine line{{start}, name};
  std::set<std::uint32_t> seen(avoid.begin(), avoid.end());
  seen.insert(start);
  for (int s = 0; s < steps; ++s) {
    std::uint32_t best = Handle<VertexTag>::invalid_index;
    double best_d = -1e300;
    m.topology.for_each_outgoing(Vertex(line.vertices.back()), [&](Halfedge h) {
      const std::uint32_t w = m.topology.to_vertex(h).idx;
      const double dd = dot(m.positions[w], dir);
      if (!seen.contains(w) && dd > best_d) best_d = dd, best = w;
    });
    if (best == Handle<VertexTag>::invalid_index) break;
    line.vertices.push_back(best);
    seen.insert(best);
  }
  return line;
}

TEST(Maps, ValidOnRealMeshesWithoutFeatures) {
  for (const char* file : {"cow.off", "armadillo.off", "knot1.off", "elephant.off", "mannequin-devil.off", "head.off"}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    const Parameterization p = build_maps(lm.mesh);
    EXPECT_LT(p.base.vertex.size(), lm.mesh.positions.size() / 8) << "the hierarchy reduces the mesh";
    EXPECT_LE(p.base.vertex.size(), std::max<std::size_t>(default_base_size(lm.mesh.positions.size()), 200));
    expect_valid_maps(lm.mesh, lm.diagnosis, {}, p);
    // As coarse as the checks allow.
    const Parameterization coarse = build_maps(lm.mesh, {}, sized(1));
    EXPECT_LE(coarse.base.vertex.size(), p.base.vertex.size());
    expect_valid_maps(lm.mesh, lm.diagnosis, {}, coarse);
  }
}

TEST(Maps, KeepsFeaturePointsAndLines) {
  for (const char* file : {"cow.off", "knot1.off", "elephant.off", "mannequin-devil.off"}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    const Mesh& m = lm.mesh;
    const auto n = static_cast<std::uint32_t>(m.positions.size());
    Features f;
    f.points = {n / 7, n / 3, (2 * n) / 3};
    f.point_names = {"a", "b", "c"};
    // Two lines: one open, and one starting at a feature point.
    f.lines.push_back(walk_line(m, n / 2, {1, 0.2, 0.1}, 12, "east"));
    f.lines.push_back(walk_line(m, n / 3, {0, 1, 0.3}, 8, "north"));
    // Keep the lines apart (a crossing is an error, tested below).
    std::set<std::uint32_t> first(f.lines[0].vertices.begin(), f.lines[0].vertices.end());
    auto& second = f.lines[1].vertices;
    for (std::size_t i = 1; i < second.size(); ++i)
      if (first.contains(second[i])) {
        second.resize(i);
        break;
      }
    ASSERT_GE(second.size(), 2u);
    const Parameterization p = build_maps(m, f);
    expect_valid_maps(m, lm.diagnosis, f, p);
  }
}

TEST(Maps, EveryVertexAFeatureKeepsTheMesh) {
  const LoadedMesh lm = load_mesh(data_mesh("cactus.off"));
  Features f;
  for (std::uint32_t v = 0; v < lm.mesh.positions.size(); ++v) f.points.push_back(v);
  const Parameterization p = build_maps(lm.mesh, f);
  EXPECT_EQ(p.base.vertex.size(), lm.mesh.positions.size());
  EXPECT_EQ(p.base.faces.size(), lm.mesh.topology.n_faces());
  expect_valid_maps(lm.mesh, lm.diagnosis, f, p);
}

TEST(Maps, BaseSizeStopsTheHierarchy) {
  const LoadedMesh lm = load_mesh(data_mesh("cow.off"));
  const Parameterization p = build_maps(lm.mesh, {}, sized(500));
  EXPECT_LE(p.base.vertex.size(), 500u);
  EXPECT_GT(p.base.vertex.size(), 400u);
  expect_valid_maps(lm.mesh, lm.diagnosis, {}, p);
}

TEST(Maps, FlatRegionsAreRemovedFirst) {
  // A grid with a sharp bump: the first removals (stopped early by base_size) are all flat.
  PolygonSoup s = test::grid(20, 20);
  for (auto& q : s.positions) {
    const double d2 = (q.x - 0.5) * (q.x - 0.5) + (q.y - 0.5) * (q.y - 0.5);
    if (d2 < 0.04) q.z = 0.3 * std::exp(-d2 / 0.005);
  }
  const Diagnosis d = diagnose(s);
  const Mesh m = build_mesh(s);
  const Parameterization p = build_maps(m, {}, sized(m.positions.size() - 40));
  std::size_t removed = 0;
  for (std::uint32_t v = 0; v < m.positions.size(); ++v) {
    if (p.base_vertex_of[v] >= 0) continue;
    ++removed;
    const Vec3 q = m.positions[v];
    EXPECT_GT((q.x - 0.5) * (q.x - 0.5) + (q.y - 0.5) * (q.y - 0.5), 0.06) << "vertex " << v << " on the bump went first";
  }
  EXPECT_EQ(removed, 40u);
  expect_valid_maps(m, d, {}, build_maps(m, {}, sized(1)));
}

TEST(Maps, BadFeaturesAreRefusedByName) {
  const LoadedMesh lm = load_mesh(data_mesh("cow.off"));
  const Mesh& m = lm.mesh;
  auto message = [&](const Features& f) {
    try {
      validate_features(m, f);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Features f;
  f.points = {5, 999999};
  f.point_names = {"nose", "tail"};
  EXPECT_EQ(message(f), "feature point 'tail': vertex 999999 out of range (the mesh has 2904 vertices)");
  f.points = {5, 5};
  EXPECT_EQ(message(f), "feature point 'tail': vertex 5 is already feature point 'nose'");
  f = {};
  f.lines.push_back({{0, 1500}, "mouth"});
  EXPECT_NE(message(f).find("feature line 'mouth': vertices 0 and 1500 are not joined by a mesh edge"), std::string::npos) << message(f);
  const FeatureLine a = walk_line(m, 100, {1, 0, 0}, 10, "a");
  FeatureLine b{{}, "b"};
  // b crosses a at a's middle vertex: from one neighbour of it, through it, to another.
  const std::uint32_t mid = a.vertices[5];
  std::vector<std::uint32_t> nbrs;
  m.topology.for_each_outgoing(Vertex(mid), [&](Halfedge h) { nbrs.push_back(m.topology.to_vertex(h).idx); });
  for (auto x : nbrs)
    if (x != a.vertices[4] && x != a.vertices[6] && b.vertices.empty()) b.vertices = {x, mid};
  for (auto y : nbrs)
    if (y != a.vertices[4] && y != a.vertices[6] && y != b.vertices[0] && b.vertices.size() == 2) b.vertices.push_back(y);
  f.lines = {a, b};
  EXPECT_NE(message(f).find("feature line 'b' crosses feature line 'a' at vertex " + std::to_string(mid)), std::string::npos) << message(f);
  // Meeting at a shared end is fine.
  FeatureLine c = walk_line(m, a.vertices.back(), {0, 1, 0}, 5, "c", a.vertices);
  ASSERT_GE(c.vertices.size(), 3u);
  f.lines = {a, c};
  EXPECT_EQ(message(f), "accepted");
  const Parameterization p = build_maps(m, f);
  expect_valid_maps(m, lm.diagnosis, f, p);
}


// Π⁻¹(Π(p)) = p within 1e-9 of the bounding-box diagonal, for every vertex and for random points
// of every fine triangle; Π of a vertex through the index agrees with the hierarchy's Π.
void expect_round_trips(const Mesh& m, const Parameterization& p) {
  const ParameterizationIndex index(m, p);
  EXPECT_GE(index.entries(), m.topology.n_faces());
  const double tol = 1e-9 * m.bounding_box().diagonal();
  double worst = 0;
  for (std::uint32_t v = 0; v < m.positions.size(); ++v) {
    const SurfacePoint s = index.to_surface(p.point[v]);
    worst = std::max(worst, norm(index.position(s) - m.positions[v]));
  }
  EXPECT_LE(worst, tol) << "vertices";
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  worst = 0;
  double worst_base = 0;
  for (Face f : m.topology.faces()) {
    double a = u(rng), b = u(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const SurfacePoint s{f.idx, {1 - a - b, a, b}};
    const BasePoint bp = index.to_base(s);
    EXPECT_NEAR(bp.bary.x + bp.bary.y + bp.bary.z, 1.0, 1e-12);
    worst = std::max(worst, norm(index.position(index.to_surface(bp)) - index.position(s)));
    // A corner of the face: Π through the index matches the hierarchy's Π of that vertex.
    const auto fv = m.topology.face_vertices(f);
    const BasePoint corner = index.to_base({f.idx, {1, 0, 0}});
    worst_base = std::max(worst_base, norm(index.base_position(corner) - index.base_position(p.point[fv[0].idx])));
  }
  EXPECT_LE(worst, tol) << "random surface points";
  EXPECT_LE(worst_base, tol) << "Π of vertices";
  // And the other way: Π is onto and one to one. Random points of every base face lie in exactly
  // one fine triangle's chart (points within 1e-9 of a chart's edge are skipped as ambiguous), and
  // Π(Π⁻¹(b)) = b. (No inverted triangle and every vertex winding once do not alone say this: a
  // triangle charted across the outside of its arc was positive there and left base faces bare.)
  std::vector<std::vector<const ParameterizationIndex::Entry*>> over(p.base.faces.size());
  for (Face f : m.topology.faces())
    for (const auto& e : index.charts(f.idx)) over[e.base_face].push_back(&e);
  std::size_t bare = 0, twice = 0, samples = 0;
  worst = 0;
  for (std::uint32_t b = 0; b < p.base.faces.size(); ++b)
    for (int k = 0; k < 24; ++k) {
      double x = u(rng), y = u(rng);
      if (x + y > 1) x = 1 - x, y = 1 - y;
      int inside = 0;
      bool ambiguous = false;
      for (const auto* e : over[b]) {
        const double w = min_weight(barycentric_weights({x, y}, e->corner[0], e->corner[1], e->corner[2]));
        if (std::abs(w) <= 1e-9) ambiguous = true;
        if (w > 0) ++inside;
      }
      if (ambiguous) continue;
      ++samples;
      bare += inside == 0, twice += inside > 1;
      const BasePoint bp{b, {1 - x - y, x, y}};
      if (inside == 0) continue;
      const BasePoint back = index.to_base(index.to_surface(bp));
      worst = std::max(worst, norm(index.base_position(back) - index.base_position(bp)));
    }
  EXPECT_GT(samples, 20 * p.base.faces.size());
  EXPECT_EQ(bare, 0u) << "base points over no fine triangle";
  EXPECT_EQ(twice, 0u) << "base points over two fine triangles";
  EXPECT_LE(worst, tol) << "Π(Π⁻¹(b)) for random base points";
}

TEST(Maps, InverseRoundTrips) {
  for (const char* file : {"cow.off", "knot1.off", "elephant.off", "mannequin-devil.off", "head.off"}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    expect_round_trips(lm.mesh, build_maps(lm.mesh));
    expect_round_trips(lm.mesh, build_maps(lm.mesh, {}, sized(1)));
  }
  const LoadedMesh cow = load_mesh(data_mesh("cow.off"));
  Features f;
  f.lines.push_back(walk_line(cow.mesh, 10, {1, 0, 0}, 15, "l"));
  expect_round_trips(cow.mesh, build_maps(cow.mesh, f));
}


// 3torus (genus 3, 46 triangles) refined flat three times (each triangle into four at its edges'
// midpoints: 2944 triangles, flat in groups of 64), with the eight lines join_feature_points draws
// through its highest vertex: fine triangles charted in the fan of a base vertex reach past the
// fan's outer edges where its ray's vertex is flat (the faces beyond that vertex not in the fan),
// and two base faces there were bare (Π⁻¹ found no fine triangle over them: an internal error in
// the morph of elephant onto it). The index carries such triangles into the faces they reach.
TEST(Maps, TrianglesReachingPastTheirFanAreIndexedWhereTheyReach) {
  // (Its quads split as fans from their first corner: the charts, and so the bare faces, depend on it.)
  std::ifstream in(data_mesh("3torus.off"));
  std::string header;
  std::size_t nv = 0, nf = 0, ne = 0;
  in >> header >> nv >> nf >> ne;
  std::vector<Vec3> positions(nv);
  for (Vec3& p : positions) in >> p.x >> p.y >> p.z;
  std::vector<std::array<std::uint32_t, 3>> faces;
  for (std::size_t f = 0; f < nf; ++f) {
    std::size_t n = 0;
    in >> n;
    std::vector<std::uint32_t> c(n);
    for (std::uint32_t& v : c) in >> v;
    for (std::size_t i = 1; i + 1 < n; ++i) faces.push_back({c[0], c[i], c[i + 1]});
  }
  ASSERT_EQ(faces.size(), 46u);
  for (int round = 0; round < 3; ++round) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> middle;
    auto mid = [&](std::uint32_t a, std::uint32_t b) {
      const auto [it, fresh] = middle.try_emplace(std::minmax(a, b), static_cast<std::uint32_t>(positions.size()));
      if (fresh) positions.push_back(0.5 * (positions[a] + positions[b]));
      return it->second;
    };
    std::vector<std::array<std::uint32_t, 3>> finer;
    for (const auto& [a, b, c] : faces) {
      const std::uint32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      finer.insert(finer.end(), {{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}});
    }
    faces = std::move(finer);
  }
  const Mesh m = build_mesh(test::make_soup(positions, faces));
  ASSERT_EQ(m.topology.n_faces(), 2944u);
  FeaturePairs point;
  point.source.points = point.target.points = {static_cast<std::uint32_t>(
      std::max_element(m.positions.begin(), m.positions.end(), [](Vec3 a, Vec3 b) { return a.z < b.z; }) - m.positions.begin())};
  const auto joined = join_feature_points(m, m, point);
  ASSERT_TRUE(joined.has_value());
  ASSERT_EQ(joined->source.lines.size(), 8u);
  const Parameterization p = build_maps(m, joined->source);
  EXPECT_EQ(count_inverted_triangles(m, p), 0u);
  expect_round_trips(m, p);
}

// rotor_small (genus 1, flat faces of a few long triangles, so base vertices of higher valence
// than their fine vertices have triangles) once had fine triangles charted the wrong way round a
// base vertex: around it the arc of fewest faces turned more than half a turn, a triangle whose
// corners lay more than half a turn apart along it went round the other way, outside the arc,
// positive there — and eight base faces at that vertex were left bare (Π⁻¹ found no fine triangle
// over them; the morph stopped on an internal error). Such triangles are now also judged in the
// arc they lie in. The reduction stops above the default size here (refused folds).
TEST(Maps, TrianglesAreJudgedInTheArcTheyLieIn) {
  const LoadedMesh lm = load_mesh(data_mesh("rotor_small.off"));
  for (std::size_t size : {std::size_t(0), std::size_t(1)}) {
    const Parameterization p = build_maps(lm.mesh, {}, sized(size));
    EXPECT_LT(p.base.vertex.size(), lm.mesh.positions.size() / 8);
    expect_valid_maps(lm.mesh, lm.diagnosis, {}, p);
    expect_round_trips(lm.mesh, p);
  }
}

// elephant-with-holes (genus 3, 106 boundary loops) once ended with two fine triangles charted in
// no fan: removing a boundary vertex closes its open ring by a new boundary edge, which made a
// lower-numbered vertex the centre of triangles nearby — whose charts there were not valid, and
// were not checked, the closing edge not being counted among the new edges. The hierarchy was
// taken as valid and Π⁻¹ stopped on an internal error ("fine face 1331 has no valid chart"); the
// morph of the mesh against itself with it. Now the closing edge is rechecked like any new edge.
TEST(Maps, ABoundaryVertexRemovalRechecksWhatItsClosingEdgeRecentres) {
  const LoadedMesh lm = load_mesh(data_mesh("elephant-with-holes.off"));
  for (std::size_t size : {std::size_t(0), std::size_t(755)}) {
    SCOPED_TRACE(size);
    const Parameterization p = build_maps(lm.mesh, {}, sized(size));
    expect_valid_maps(lm.mesh, lm.diagnosis, {}, p);
    expect_round_trips(lm.mesh, p);
  }
}

// plane (a flat square, 841 vertices) once lost its corners into flat base faces: removing a
// corner, flattened with its right angle doubled, closes its ring with a face on its two boundary
// neighbours and its diagonal neighbour, which are collinear in space (quality 1.3e-5); the fine
// triangles charted in it, and at 100 base vertices five around a vertex nearby, were squeezed to
// a line up to rounding (angle distortion 1e300, two source edges' crossings with the target on one
// point of the base domain: plane <-> mushroom's metamesh not positive at P_t). Such removals are
// refused now, unless a face they replace was as flat.
TEST(Maps, ASquareCornerIsNotRemovedIntoAFlatFace) {
  const LoadedMesh lm = load_mesh(data_mesh("plane.off"));
  for (std::size_t size : {std::size_t(800), std::size_t(100)}) {
    SCOPED_TRACE(size);
    const Parameterization p = build_maps(lm.mesh, {}, sized(size));
    EXPECT_GT(p.stats.refused_sliver, 0u);
    expect_valid_maps(lm.mesh, lm.diagnosis, {}, p);
    expect_round_trips(lm.mesh, p);
    const Distortion d = measure_distortion(lm.mesh, p);
    EXPECT_LT(d.angle_max, 20.0);  // (before: 1e300 at 100 base vertices, 6.3e4 at 800; now 13.3 and 1)
    EXPECT_LT(d.angle_mean, 1.2);  // (3e297 and 314 before; now 1.08 and 1)
    // Every fine triangle keeps a shape in its chart: the chart's shape quality against its own in
    // space (4e-14 at worst before).
    const ParameterizationIndex index(lm.mesh, p);
    auto quality = [](Vec3 a, Vec3 b, Vec3 c) {
      return 4 * std::sqrt(3.0) * 0.5 * norm(cross(b - a, c - a)) / (squared_norm(b - a) + squared_norm(c - b) + squared_norm(a - c));
    };
    double worst = 1;
    for (Face f : lm.mesh.topology.faces()) {
      const auto fv = lm.mesh.topology.face_vertices(f);
      const auto& e = index.charts(f.idx).front();
      const auto& bf = p.base.faces[e.base_face];
      Vec3 q[3];
      for (int k = 0; k < 3; ++k)
        q[k] = (1 - e.corner[k].x - e.corner[k].y) * lm.mesh.positions[p.base.vertex[bf[0]]] + e.corner[k].x * lm.mesh.positions[p.base.vertex[bf[1]]] +
               e.corner[k].y * lm.mesh.positions[p.base.vertex[bf[2]]];
      worst = std::min(worst, quality(q[0], q[1], q[2]) / quality(lm.mesh.positions[fv[0].idx], lm.mesh.positions[fv[1].idx], lm.mesh.positions[fv[2].idx]));
    }
    EXPECT_GT(worst, 0.1);
  }
}

// boeing (a CAD model: 122 pieces, boundaries with sharp spikes) once ended with a winding off by
// 1.1e-6 at a boundary vertex: a spike's removal, flattened by z^a with a ≈ 10, had put two
// boundary vertices 0.13 apart 3e-11 apart on their base edge (a chart angle of 1.6e-11), and
// `meshmorph maps` stopped on an internal error. Such flattenings are refused (test
// OneRing.ASharpSpikeWithNeighboursFarApartIsNotFlattened).
TEST(Maps, ABoundarySpikeIsNotFlattenedOntoAPoint) {
  const LoadedMesh lm = load_mesh(data_mesh("boeing.off"));
  const Parameterization p = build_maps(lm.mesh, {}, sized(0));
  EXPECT_EQ(count_inverted_triangles(lm.mesh, p), 0u);
  expect_valid_maps(lm.mesh, lm.diagnosis, {}, p);
  expect_round_trips(lm.mesh, p);
}

TEST(Maps, SmoothingLowersDistortionAndKeepsTheProof) {
  for (const char* file : {"armadillo.off", "mannequin-devil.off", "knot1.off"}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    MapsOptions raw = sized(1);
    raw.smoothing_iterations = 0;
    const Parameterization plain = build_maps(lm.mesh, {}, raw);
    const Parameterization smooth = build_maps(lm.mesh, {}, sized(1));
    EXPECT_EQ(plain.base.faces, smooth.base.faces) << "smoothing moves parameter points only";
    const Distortion a = measure_distortion(lm.mesh, plain), b = measure_distortion(lm.mesh, smooth);
    EXPECT_LE(b.angle_mean + b.area_mean, a.angle_mean + a.area_mean);
    if (smooth.stats.smoothing_moves > 0) {
      EXPECT_LT(b.angle_mean + b.area_mean, a.angle_mean + a.area_mean);
    }
    expect_valid_maps(lm.mesh, lm.diagnosis, {}, smooth);
    expect_round_trips(lm.mesh, smooth);
  }
}

// Vertices whose 1-ring spans several base faces are smoothed too, in the unfolding of a base
// vertex's fan: they move into other base faces, the distortion drops well below what smoothing
// inside the faces gives, the worst triangle gets no worse, and every check of the proof holds,
// with a feature line and on a mesh with a boundary.
TEST(Maps, SmoothingAcrossBaseEdgesMovesPointsIntoOtherFacesAndKeepsTheProof) {
  struct Case {
    const char* file;
    bool with_line;
  };
  for (const Case c : {Case{"mannequin-devil.off", false}, Case{"knot1.off", false}, Case{"homer.off", false}, Case{"cow.off", true}}) {
    SCOPED_TRACE(c.file);
    const LoadedMesh lm = load_mesh(data_mesh(c.file));
    Features f;
    if (c.with_line) f.lines.push_back(walk_line(lm.mesh, 10, {1, 0, 0}, 15, "l"));
    MapsOptions across;
    across.smooth_across_base_edges = true;
    const Parameterization a = build_maps(lm.mesh, f);
    const Parameterization b = build_maps(lm.mesh, f, across);
    ASSERT_EQ(a.base.faces, b.base.faces) << "smoothing moves parameter points only";
    std::size_t other_face = 0;
    for (std::size_t v = 0; v < a.point.size(); ++v) other_face += a.point[v].face != b.point[v].face;
    EXPECT_GT(other_face, a.point.size() / 50) << "points move across base edges";
    const Distortion da = measure_distortion(lm.mesh, a), db = measure_distortion(lm.mesh, b);
    EXPECT_LT(db.angle_mean - 1, 0.9 * (da.angle_mean - 1));
    EXPECT_LT(db.area_mean, da.area_mean);
    EXPECT_LE(db.angle_max, da.angle_max * 1.001);
    expect_valid_maps(lm.mesh, lm.diagnosis, f, b);
    expect_round_trips(lm.mesh, b);
  }
}

// The editor's new feature point at a vertex that is no base vertex: its base face is split in
// three at Π(v). Π does not move (every point is where it was in the old face), the other base
// vertices and faces keep their ids, the proof holds and Π⁻¹ round-trips; a refused split leaves
// the parameterization as it was (the new vertex sits where Π put it, so the faces keep their
// shapes, but a fine triangle near it can reach past the faces its chart names): measured 16 of
// 29 on cow (5.8k faces, 179 base vertices), 37 of 40 on bunny00 (75k faces).
TEST(Maps, InsertingABaseVertexSplitsItsFaceAndKeepsTheProof) {
  for (const auto& [file, min_share] : {std::pair{"cow.off", 0.45}, std::pair{"bunny00.off", 0.85}}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    const Mesh& m = lm.mesh;
    const Parameterization p = build_maps(m);
    std::size_t tried = 0, split = 0;
    for (std::uint32_t v = 0; v < m.positions.size() && tried < 40; v += 97) {
      if (p.base_vertex_of[v] >= 0) continue;
      ++tried;
      Parameterization q = p;
      if (!insert_base_vertex(m, q, v)) {
        EXPECT_EQ(q.base.faces, p.base.faces);
        EXPECT_EQ(q.base.vertex, p.base.vertex);
        continue;
      }
      ++split;
      const std::uint32_t f = p.point[v].face;
      ASSERT_EQ(q.base.vertex.size(), p.base.vertex.size() + 1);
      ASSERT_EQ(q.base.faces.size(), p.base.faces.size() + 2);
      EXPECT_EQ(q.base.vertex.back(), v);
      EXPECT_EQ(q.base_vertex_of[v], std::int32_t(p.base.vertex.size()));
      for (std::uint32_t g = 0; g < p.base.faces.size(); ++g)
        if (g != f) {
          EXPECT_EQ(q.base.faces[g], p.base.faces[g]);
        }
      // Every point of the split face, in the old face's weights, where it was.
      const Vec3 sv = p.point[v].bary;
      const auto& old_face = p.base.faces[f];
      double worst = 0;
      for (std::uint32_t x = 0; x < m.positions.size(); ++x) {
        if (p.point[x].face != f) {
          EXPECT_TRUE(q.point[x].face == p.point[x].face && q.point[x].bary == p.point[x].bary) << x;
          continue;
        }
        const auto& nf = q.base.faces[q.point[x].face];
        Vec3 at;
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t c = nf[k];
          const double w = q.point[x].bary[k];
          if (c == q.base.vertex.size() - 1) at += w * sv;
          else at[old_face[0] == c ? 0 : old_face[1] == c ? 1 : 2] += w;
        }
        worst = std::max(worst, norm(at - p.point[x].bary));
      }
      EXPECT_LT(worst, 1e-12);
      if (split <= 3) expect_round_trips(m, q);
    }
    std::printf("  %s: %zu of %zu splits valid\n", file, split, tried);
    EXPECT_GE(double(split), min_share * double(tried));
  }
}

// A feature line's vertices that MAPS removed lie on its base chain's edges: each can become a base
// vertex by splitting its edge there (the editor shortening the line). The two faces at the edge
// become four, no other face changes, every point of the two faces is where it was (in the old
// face's weights), the proof holds — or the split is refused, nothing changed, where a fine
// triangle would have no valid chart (the new vertex sits where Π put it, on the edge, so the
// faces keep their shapes; a triangle can still reach past the faces its chart names). A vertex
// inside a base face is refused.
TEST(Maps, SplittingABaseEdgeAtALineVertexKeepsTheProof) {
  const LoadedMesh lm = load_mesh(data_mesh("cow.off"));
  const Mesh& m = lm.mesh;
  const auto a = static_cast<std::uint32_t>(m.positions.size() / 3), b = static_cast<std::uint32_t>(m.positions.size() / 2);
  Features f;
  f.lines.push_back({shortest_edge_path(m, a, b), "line"});
  const Parameterization p = build_maps(m, f);
  std::size_t tried = 0, split = 0;
  for (const std::uint32_t v : f.lines[0].vertices) {
    if (p.base_vertex_of[v] >= 0) continue;
    ++tried;
    Parameterization q = p;
    std::uint32_t e0 = 0, e1 = 0;
    if (!split_base_edge(m, q, v, &e0, &e1)) {  // (its new charts would invert a fine triangle)
      EXPECT_EQ(q.base.faces, p.base.faces);
      EXPECT_EQ(q.base.vertex, p.base.vertex);
      continue;
    }
    ++split;
    ASSERT_EQ(q.base.vertex.size(), p.base.vertex.size() + 1);
    ASSERT_EQ(q.base.faces.size(), p.base.faces.size() + 2);
    EXPECT_EQ(q.base_vertex_of[v], std::int32_t(p.base.vertex.size()));
    const auto s = static_cast<std::uint32_t>(p.base.vertex.size());
    // v on the edge e0-e1, at its weights there.
    const auto& vf = p.base.faces[p.point[v].face];
    const Vec3 vw = p.point[v].bary;
    std::vector<std::uint32_t> changed;
    for (std::uint32_t g = 0; g < p.base.faces.size(); ++g) {
      const auto& c = p.base.faces[g];
      const bool at_edge = (c[0] == e0 || c[1] == e0 || c[2] == e0) && (c[0] == e1 || c[1] == e1 || c[2] == e1);
      if (!at_edge) {
        EXPECT_EQ(q.base.faces[g], c);
        continue;
      }
      changed.push_back(g);
    }
    ASSERT_EQ(changed.size(), 2u);
    double worst = 0;
    for (std::uint32_t x = 0; x < m.positions.size(); ++x) {
      const std::uint32_t g = p.point[x].face;
      if (std::find(changed.begin(), changed.end(), g) == changed.end()) {
        EXPECT_TRUE(q.point[x].face == g && q.point[x].bary == p.point[x].bary) << x;
        continue;
      }
      const auto& old_face = p.base.faces[g];
      const auto& nf = q.base.faces[q.point[x].face];
      Vec3 at;  // x's point in the old face's weights
      for (int k = 0; k < 3; ++k) {
        const double w = q.point[x].bary[k];
        if (nf[k] == s) {
          for (int j = 0; j < 3; ++j) {  // s in the old face: its weights on the edge's ends
            const std::uint32_t c = vf[j];
            if (c == e0 || c == e1) at[old_face[0] == c ? 0 : old_face[1] == c ? 1 : 2] += w * vw[j];
          }
        } else {
          at[old_face[0] == nf[k] ? 0 : old_face[1] == nf[k] ? 1 : 2] += w;
        }
      }
      worst = std::max(worst, norm(at - p.point[x].bary));
    }
    EXPECT_LT(worst, 1e-12);
    EXPECT_EQ(count_inverted_triangles(m, q), 0u);
    if (split <= 2) expect_round_trips(m, q);
  }
  std::printf("  %zu of %zu line vertices off the base vertices split\n", split, tried);
  EXPECT_GE(split, 12u);  // (measured: 19 of 28 on the cow's coarse base)
  // A vertex inside a base face is no edge's.
  for (std::uint32_t v = 0; v < m.positions.size(); ++v) {
    if (p.base_vertex_of[v] >= 0 || min_weight(p.point[v].bary) <= 0) continue;
    Parameterization q = p;
    EXPECT_FALSE(split_base_edge(m, q, v));
    EXPECT_EQ(q.base.faces, p.base.faces);
    break;
  }
}

// A path of mesh edges made a base chain without a new hierarchy (the editor lengthening a line or
// drawing one anew): paths of a random walk's ends, 8 steps apart, on the cow (with a feature line
// kept) and on bunny00. Each made chain: the path a chain, every old base vertex kept with its id,
// the kept line still a chain, no fine triangle inverted, the round trips and Π one to one and
// onto — or refused with nothing changed. Most are made.
TEST(Maps, MakingAPathABaseChainKeepsTheProof) {
  for (const auto& [file, min_share] : {std::pair{"cow.off", 0.85}, std::pair{"bunny00.off", 0.9}}) {
    SCOPED_TRACE(file);
    const LoadedMesh lm = load_mesh(data_mesh(file));
    const Mesh& m = lm.mesh;
    Features f;
    f.lines.push_back({shortest_edge_path(m, static_cast<std::uint32_t>(m.positions.size() / 3), static_cast<std::uint32_t>(m.positions.size() / 2)), "kept"});
    const Parameterization p = build_maps(m, f);
    const auto& kept = f.lines[0].vertices;
    std::mt19937 rng(7);
    std::size_t tried = 0, made = 0, checked = 0;
    while (tried < 20) {
      std::uint32_t a = static_cast<std::uint32_t>(rng() % m.positions.size()), b = a;
      for (int k = 0; k < 8; ++k) {
        std::vector<std::uint32_t> ring;
        m.topology.for_each_outgoing(Vertex(b), [&](Halfedge h) { ring.push_back(m.topology.to_vertex(h).idx); });
        b = ring[rng() % ring.size()];
      }
      const std::vector<std::uint32_t> path = shortest_edge_path(m, a, b);
      if (path.size() < 3 || std::any_of(path.begin(), path.end(), [&](std::uint32_t v) { return std::find(kept.begin(), kept.end(), v) != kept.end(); }))
        continue;
      ++tried;
      Parameterization q = p;
      if (!make_base_chain(m, q, path, f)) {
        EXPECT_EQ(q.base.faces, p.base.faces);
        EXPECT_EQ(q.base.vertex, p.base.vertex);
        continue;
      }
      ++made;
      EXPECT_TRUE(is_base_chain(q, path));
      EXPECT_TRUE(is_base_chain(q, kept));
      ASSERT_GE(q.base.vertex.size(), p.base.vertex.size());
      EXPECT_TRUE(std::equal(p.base.vertex.begin(), p.base.vertex.end(), q.base.vertex.begin()));
      EXPECT_LE(q.base.vertex.size(), p.base.vertex.size() + path.size() + 8);  // (the path's vertices, and one a repair round at most)
      EXPECT_EQ(count_inverted_triangles(m, q), 0u);
      if (checked++ < 3) expect_round_trips(m, q);
    }
    std::printf("  %s: %zu of %zu paths made base chains\n", file, made, tried);
    EXPECT_GE(double(made), min_share * double(tried));
  }
}

}  // namespace
}  // namespace meshmorph
