// The overlay of the source and target tilings of every source base face.
//
// Common domain: the source base domain K_s, each base face in its barycentric frame (w1, w2)
// with corners (0,0), (1,0), (0,1). The source is there by Π_s: a fine edge is straight in the
// chart of a fine triangle next to it (ParameterizationIndex::charts) and is cut where it crosses a
// base edge; the crossing is computed once and stored as a canonical edge parameter (a multiple of
// 2^-53), so both faces of the base edge see the same exact point. The target is there by its
// embedding (TargetEmbedding::layout), whose region boundaries lie on the base edges at canonical
// parameters too. Per base face both sets of segments go into one CGAL constrained triangulation
// with exact constructions; its faces are labelled by flood fill from the oriented segments with
// the source and the target triangle they lie in, and every vertex gets its point on both inputs.

#include "meshmorph/metamesh/metamesh.h"

#include <CGAL/Constrained_triangulation_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/intersections.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "meshmorph/errors.h"
#include "meshmorph/geometry/barycentric.h"
#include "meshmorph/geometry/grid_cover.h"
#include "meshmorph/geometry/predicates.h"
#include "meshmorph/metamesh/certificate.h"

namespace meshmorph {
namespace {

// A sliver: its longest edge squared at least 10^4 times its area.
bool is_sliver(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double longest2 = std::max({squared_norm(b - a), squared_norm(c - b), squared_norm(a - c)});
  return !(longest2 < 1e4 * norm(cross(b - a, c - a)) / 2);
}

// The point at weights w of triangle (a, b, c). On an edge (one weight zero) that borders a
// sliver: of the 125 double points within two units in the last place of it in each coordinate,
// the one least far from the edge's line in the planes of both faces beside it, on which the areas
// of the metamesh faces tiling them depend. Rounded coordinate by coordinate, such a point can lie
// half a unit off the line, and on a sliver that changes the area past the certificate's 1e-9:
// mpi_triang's faces 1 long and 3e-7 high, 14 from the origin, were tiled to within 1.0-1.9e-9 of
// their areas (mpi_triang -> hole now 5.9e-11). Elsewhere, where rounding stays far below the
// tolerance, the weighted sum in doubles: the overlay's repairs of faces that their doubles cannot
// orient were made for it (with the nearest doubles everywhere, cactus -> camel kept one such face).
// (`thin`: per corner, whether the edge opposite it borders a sliver, this face or the one across;
// `across`: per corner, the corner of the face across that edge opposite it, or nullptr.)
Vec3 weighted_point(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& w, const std::array<char, 3>& thin,
                    const std::array<const Vec3*, 3>& across) {
  const int zero = w.x == 0 ? 0 : w.y == 0 ? 1 : w.z == 0 ? 2 : -1;
  if (zero < 0 || (w.x == 0) + (w.y == 0) + (w.z == 0) != 1 || !thin[zero]) return w.x * a + w.y * b + w.z * c;
  using L = long double;
  const Vec3* corner[3] = {&a, &b, &c};
  const Vec3& u = *corner[(zero + 1) % 3];
  const Vec3& v = *corner[(zero + 2) % 3];
  const L wu = zero == 0 ? w.y : zero == 1 ? w.z : w.x, wv = zero == 0 ? w.z : zero == 1 ? w.x : w.y;
  L p[3], d[3];
  for (int k = 0; k < 3; ++k) p[k] = wu * L(u[k]) + wv * L(v[k]), d[k] = L(v[k]) - L(u[k]);
  // Per coordinate the doubles from two below to two above it.
  constexpr int kSteps = 5;
  double x[3][kSteps];
  for (int k = 0; k < 3; ++k) {
    double r = double(p[k]);
    if (L(r) > p[k]) r = std::nextafter(r, -HUGE_VAL);  // (r: the double at or below)
    x[k][2] = r;
    x[k][1] = std::nextafter(r, -HUGE_VAL), x[k][0] = std::nextafter(x[k][1], -HUGE_VAL);
    x[k][3] = std::nextafter(r, HUGE_VAL), x[k][4] = std::nextafter(x[k][3], HUGE_VAL);
  }
  // The area of the faces tiling an input face changes with a boundary point's distance from the
  // edge's line in that face's plane: judged in both faces' planes (the certificate's measure).
  auto unit_normal = [](const Vec3& x, const Vec3& y, const Vec3& z, L out[3]) {
    const L e[3] = {L(y.x) - L(x.x), L(y.y) - L(x.y), L(y.z) - L(x.z)}, f[3] = {L(z.x) - L(x.x), L(z.y) - L(x.y), L(z.z) - L(x.z)};
    out[0] = e[1] * f[2] - e[2] * f[1], out[1] = e[2] * f[0] - e[0] * f[2], out[2] = e[0] * f[1] - e[1] * f[0];
    const L n = std::sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2]);
    for (int k = 0; k < 3; ++k) out[k] = n > 0 ? out[k] / n : 0;
  };
  L n1[3], n2[3];
  unit_normal(a, b, c, n1);
  const Vec3* o = across[zero];
  if (o) unit_normal(v, u, *o, n2);
  Vec3 best;
  L best_off = -1, best_near = 0;
  for (int i0 = 0; i0 < kSteps; ++i0)
    for (int i1 = 0; i1 < kSteps; ++i1)
      for (int i2 = 0; i2 < kSteps; ++i2) {
        const double y[3] = {x[0][i0], x[1][i1], x[2][i2]};
        L q[3], cr[3];
        for (int k = 0; k < 3; ++k) q[k] = L(y[k]) - L(u[k]);
        cr[0] = q[1] * d[2] - q[2] * d[1], cr[1] = q[2] * d[0] - q[0] * d[2], cr[2] = q[0] * d[1] - q[1] * d[0];
        const L s1 = std::abs(cr[0] * n1[0] + cr[1] * n1[1] + cr[2] * n1[2]), s2 = o ? std::abs(cr[0] * n2[0] + cr[1] * n2[1] + cr[2] * n2[2]) : 0;
        const L off = std::max(s1, s2);
        const L near = (L(y[0]) - p[0]) * (L(y[0]) - p[0]) + (L(y[1]) - p[1]) * (L(y[1]) - p[1]) + (L(y[2]) - p[2]) * (L(y[2]) - p[2]);
        if (best_off < 0 || off < best_off || (off == best_off && near < best_near)) best_off = off, best_near = near, best = {y[0], y[1], y[2]};
      }
  return best;
}

struct VertexInfo {
  std::int32_t local = -1;  // index into the face's local vertices
  Vec2 x;                   // its coordinates, rounded (to follow constraints; never for decisions of topology)
};
struct FaceInfo {
  std::int32_t label[2] = {-1, -1};  // [0]: source fine face, [1]: target refined face
  std::uint8_t wall[2] = {0, 0};     // bit i: edge i is a segment of that side
};
// A constrained triangulation of one base face. Constraints never cross where there is no vertex:
// crossings are inserted as vertices first.
template <class K>
struct Overlay2 {
  using Kernel = K;
  using Vb = CGAL::Triangulation_vertex_base_with_info_2<VertexInfo, K>;
  using Fbb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, K>;
  using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
  using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
  using CT = CGAL::Constrained_triangulation_2<K, Tds, CGAL::No_constraint_intersection_requiring_constructions_tag>;
};
// Fast: each crossing rounded to the nearest double point, the two segments it lies on bent
// through it; exact predicates (CGAL refuses any crossing the rounding would create, and then the
// face is redone exactly). Exact: each crossing constructed exactly from its two input segments.
using Fast = Overlay2<CGAL::Exact_predicates_inexact_constructions_kernel>;
using Exact = Overlay2<CGAL::Exact_predicates_exact_constructions_kernel>;

// The overlay of one base face before its vertices get metamesh ids.
struct LocalOverlay {
  struct Vertex {
    std::uint64_t key[2];  // the input points it is (source and/or target side), or none
    int keys = 0;
    Vec2 x;
    // A crossing: the target and the source piece it lies on (indices into the overlay's pieces)
    // and its parameters along them, which give its points on both inputs without locating it.
    std::uint32_t target_piece = 0xffffffffu, source_piece = 0xffffffffu;
    double target_t = 0, source_t = 0;
    std::uint32_t target_end = 0xffffffffu;  // an input point that ends a target piece: 2 * piece + end (its weights are the piece's)
    // Its weights in the target face asked for last (the fold checks and the commit ask once per
    // face around it), or none yet.
    mutable std::uint32_t weights_face = 0xffffffffu;
    mutable Vec3 weights{};
  };
  std::vector<Vertex> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<std::array<std::int32_t, 2>> labels;  // per face: source fine face, target refined face
  // Per face, whether it folds (or is flat) in its target face (Overlay::folds), when the overlay
  // knows (the direct one tests its ears anyway); else empty.
  std::vector<char> folds;
  std::size_t crossings = 0;
  // The direct overlay's: its input points are vertices [0, inputs), crossings follow; 0 for the
  // triangulated one.
  std::size_t inputs = 0;
};

struct FastPathFailed {};

constexpr std::uint32_t none = 0xffffffffu;
constexpr double kOnEdge = 1e-14;  // a Π weight this small is a point on the base edge


// The point at parameter u from corner k to corner k+1 of a base face, in its frame; exact when u
// is a quantized parameter.
Vec2 edge_point(int k, double u) { return k == 0 ? Vec2{u, 0} : k == 1 ? Vec2{1 - u, u} : Vec2{0, 1 - u}; }

// Where segments s0 s1 and p0 p1 cross, by parameter along each (in doubles: for the order along
// them and the rounded point).
std::pair<double, double> crossing_parameters(const Vec2 (&s)[2], const Vec2 (&p)[2]) {
  const Vec2 ds = s[1] - s[0], dp = p[1] - p[0];
  const double den = cross(ds, dp);
  return {cross(p[0] - s[0], dp) / den, cross(p[0] - s[0], ds) / den};
}

// A triangulation of the simple counter-clockwise polygon x (rounded coordinates) by its interior
// diagonals with as few triangles that fold in the target face (`folds` of the corners' weights uv)
// as there can be, and among those the one whose worst triangle is best shaped: dynamic programming
// over the diagonals (exact orientations). Triangles as corner indices into x; false when no
// triangulation was found (the polygon is not simple in the rounded coordinates).
template <class Folds>
bool least_folding_triangulation(const std::vector<Vec2>& x, const std::vector<Vec2>& uv, Folds&& folds,
                                 std::vector<std::array<std::size_t, 3>>& out) {
  const std::size_t n = x.size();
  auto left = [&](std::size_t a, std::size_t b, std::size_t c) { return orient2d(x[a], x[b], x[c]) > 0; };
  auto left_on = [&](std::size_t a, std::size_t b, std::size_t c) { return orient2d(x[a], x[b], x[c]) >= 0; };
  // Whether a-b leaves a into the polygon's inside (O'Rourke's in-cone test).
  auto in_cone = [&](std::size_t a, std::size_t b) {
    const std::size_t a0 = (a + n - 1) % n, a1 = (a + 1) % n;
    if (left_on(a, a1, a0)) return left(a, b, a0) && left(b, a, a1);
    return !(left_on(a, b, a1) && left_on(b, a, a0));
  };
  // Whether a-b meets no edge it does not end on (touching counts).
  auto clear = [&](std::size_t a, std::size_t b) {
    for (std::size_t e = 0; e < n; ++e) {
      const std::size_t e1 = (e + 1) % n;
      if (e == a || e == b || e1 == a || e1 == b) continue;
      const int p = orient2d(x[a], x[b], x[e]), q = orient2d(x[a], x[b], x[e1]);
      const int r = orient2d(x[e], x[e1], x[a]), s = orient2d(x[e], x[e1], x[b]);
      if (p * q <= 0 && r * s <= 0) return false;
    }
    return true;
  };
  std::vector<char> side(n * n, 0);  // a polygon edge or an interior diagonal
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b)
      side[a * n + b] = b == a + 1 || (a == 0 && b == n - 1) || (in_cone(a, b) && in_cone(b, a) && clear(a, b));
  struct Best {
    int folds = 0;
    double worst = HUGE_VAL;  // the worst triangle's shape
    std::size_t split = 0;
    bool ok = false;
  };
  auto better = [](const Best& p, const Best& q) { return !q.ok || p.folds < q.folds || (p.folds == q.folds && p.worst > q.worst); };
  std::vector<Best> best(n * n);
  for (std::size_t a = 0; a + 1 < n; ++a) best[a * n + a + 1] = {0, HUGE_VAL, 0, true};
  for (std::size_t len = 2; len < n; ++len)
    for (std::size_t a = 0; a + len < n; ++a) {
      const std::size_t b = a + len;
      if (!side[a * n + b]) continue;
      Best& here = best[a * n + b];
      for (std::size_t m = a + 1; m < b; ++m) {
        const Best &l = best[a * n + m], &r = best[m * n + b];
        if (!l.ok || !r.ok || !side[a * n + m] || !side[m * n + b] || !left(a, m, b)) continue;
        const Vec2 p = x[a], q = x[m], s = x[b];
        const double shape = cross(q - p, s - p) / std::max({dot(q - p, q - p), dot(s - q, s - q), dot(p - s, p - s)});
        const Best c{l.folds + r.folds + (folds(uv[a], uv[m], uv[b]) ? 1 : 0), std::min({l.worst, r.worst, shape}), m, true};
        if (better(c, here)) here = c;
      }
    }
  if (!best[n - 1].ok) return false;
  out.clear();
  std::vector<std::pair<std::size_t, std::size_t>> todo{{0, n - 1}};
  while (!todo.empty()) {
    const auto [a, b] = todo.back();
    todo.pop_back();
    if (b == a + 1) continue;
    const std::size_t m = best[a * n + b].split;
    out.push_back({a, m, b});
    todo.push_back({a, m});
    todo.push_back({m, b});
  }
  return true;
}

// Half-edges [b, e) leaving point o, sorted counter-clockwise by the exact orientation of the
// points they head toward (toward(h)), from the direction +x on. Throws FastPathFailed when two
// leave in one direction (overlapping segments).
template <class Toward>
void sort_counter_clockwise(Vec2 o, std::uint32_t* b, std::uint32_t* e, Toward&& toward) {
  auto half = [&](Vec2 d) { return d.y > o.y || (d.y == o.y && d.x > o.x) ? 0 : 1; };
  bool tie = false;
  std::sort(b, e, [&](std::uint32_t x, std::uint32_t y) {
    const Vec2 dx = toward(x), dy = toward(y);
    const int hx = half(dx), hy = half(dy);
    if (hx != hy) return hx < hy;
    const int s = orient2d(o, dx, dy);
    if (s == 0 && x != y) tie = true;
    return s > 0;
  });
  if (tie) throw FastPathFailed{};
}

// The faces of a planar graph of twin half-edges (2i, 2i + 1) whose vertices list their outgoing
// half-edges counter-clockwise (first/outgoing, and each half-edge's place there): the face to the
// left of each half-edge, walked by turning to the clockwise-next edge at its end (end_of(h): the
// index of h's end vertex in first). A face holding a half-edge with the outside on its left is
// not kept (its half-edges get none - 1). Faces as runs of face_edges from face_begin. Throws
// FastPathFailed when a walk does not close or mixes the inside and the outside.
template <class Outside, class EndOf>
void trace_faces(std::size_t n, Outside&& outside_edge, EndOf&& end_of, const std::vector<std::uint32_t>& first,
                 const std::vector<std::uint32_t>& outgoing, const std::vector<std::uint32_t>& position, std::vector<std::uint32_t>& face_of,
                 std::vector<std::uint32_t>& face_begin, std::vector<std::uint32_t>& face_edges) {
  face_of.assign(n, none);
  face_begin.assign(1, 0);
  face_edges.clear();
  for (std::uint32_t h0 = 0; h0 < n; ++h0) {
    if (face_of[h0] != none) continue;
    const auto id = static_cast<std::uint32_t>(face_begin.size() - 1);
    std::uint32_t h = h0;
    bool outside = false, inside = false;
    for (std::size_t steps = 0;; ++steps) {
      if (steps > n) throw FastPathFailed{};
      face_of[h] = id;
      face_edges.push_back(h);
      (outside_edge(h) ? outside : inside) = true;
      const std::uint32_t w = end_of(h), t = h ^ 1u;
      const std::uint32_t deg = first[w + 1] - first[w];
      h = outgoing[first[w] + (position[t] + deg - 1) % deg];
      if (h == h0) break;
      if (face_of[h] != none) throw FastPathFailed{};
    }
    if (outside && inside) throw FastPathFailed{};
    if (outside) {
      for (std::uint32_t q = face_begin.back(); q < face_edges.size(); ++q) face_of[face_edges[q]] = none - 1;
      face_edges.resize(face_begin.back());
      continue;
    }
    face_begin.push_back(static_cast<std::uint32_t>(face_edges.size()));
  }
}

// Every pair (source piece s, target piece t) whose segments may meet: near(s, t) once per pair
// whose boxes share a cell of a bucket grid over the target pieces, then done(s) after each s.
// Pieces are the entries of `pieces` listed in `sources` and `targets` (anything with x[2]).
template <class P, class Near, class Done>
void for_each_candidate(const std::vector<P>& pieces, const std::vector<std::uint32_t>& sources, const std::vector<std::uint32_t>& targets,
                        Near&& near, Done&& done) {
  const auto k = static_cast<std::uint32_t>(std::clamp(std::sqrt(double(targets.size()) / 2.0), 1.0, 512.0));
  auto cells = [&](const P& p, auto&& fn) {
    for_each_covered_cell(std::span<const Vec2>(p.x, 2), k, 1e-9, [&](std::uint32_t i, std::uint32_t j) { fn(j * k + i); });
  };
  std::vector<std::uint32_t> begin(std::size_t(k) * k + 1, 0);
  for (std::uint32_t t : targets) cells(pieces[t], [&](std::uint32_t c) { ++begin[c + 1]; });
  for (std::size_t c = 1; c < begin.size(); ++c) begin[c] += begin[c - 1];
  std::vector<std::uint32_t> entries(begin.back()), fill(begin.begin(), begin.end() - 1);
  for (std::uint32_t t : targets) cells(pieces[t], [&](std::uint32_t c) { entries[fill[c]++] = t; });
  std::vector<std::uint32_t> seen(pieces.size(), 0xffffffffu);
  for (std::uint32_t i : sources) {
    cells(pieces[i], [&](std::uint32_t c) {
      for (std::uint32_t e = begin[c]; e < begin[c + 1]; ++e) {
        const std::uint32_t t = entries[e];
        if (seen[t] == i) continue;
        seen[t] = i;
        near(i, t);
      }
    });
    done(i);
  }
}

// Where a source vertex is on the base domain: inside a face, on a base edge (a -> b at t, a < b),
// or a base vertex.
struct Location {
  enum Kind : std::uint8_t { face, edge, vertex } kind = face;
  std::uint32_t f = 0;        // face: the base face
  std::uint32_t a = 0, b = 0;  // edge: base vertices a < b; vertex: a
  double t = 0;
  Vec2 x;  // face: the frame coordinates
};

class Overlay {
 public:
  Overlay(const Mesh& s, const Mesh& t, const Correspondence& c, const MetameshOptions& o)
      : s_(s), t_(t), c_(c), param_(c.source_param), own_index_(reusable(s, c) ? nullptr : std::make_unique<ParameterizationIndex>(s, c.source_param)),
        index_(own_index_ ? *own_index_ : *c.source_index), options_(o) {}
  Metamesh run(MetameshStats* stats);
  // +1 where the target's faces run the way the base domain's (and the source's) do, -1 where the
  // target is oriented the other way: the sign a face must have at P_t.
  int target_sign() const { return target_sign_; }

 private:
  struct Piece {  // one oriented segment of a source fine edge or a target refined edge in a base face
    std::uint8_t side;
    std::int32_t left, right;  // the triangles on either side (-1 for none)
    std::uint64_t key[2];      // endpoint keys
    Vec2 x[2];
    std::uint32_t refined[2] = {0xffffffffu, 0xffffffffu};  // target: the refined triangles left and right (or none)
    std::uint32_t edge_vertex[2] = {0, 0};  // source: the fine edge u -> v it is part of,
    double edge_t[2] = {0, 1};             // from u + edge_t[0] (v - u) to u + edge_t[1] (v - u)
  };
  // Endpoint keys: kind in the top 2 bits.
  static std::uint64_t key_source(std::uint32_t u) { return (std::uint64_t(0) << 62) | u; }
  static std::uint64_t key_refined(std::uint32_t r) { return (std::uint64_t(1) << 62) | r; }
  static std::uint64_t key_crossing(std::uint32_t fine_edge, std::uint32_t base_edge) {
    return (std::uint64_t(2) << 62) | (std::uint64_t(fine_edge) << 24) | base_edge;
  }

  void locate_sources();
  bool belongs(const Location& l, std::uint32_t f) const;
  Vec2 coords(const Location& l, std::uint32_t f) const;
  int local_edge(std::uint32_t f, std::uint32_t a, std::uint32_t b) const;
  void source_pieces();
  std::unordered_map<std::uint32_t, Vec2> snap_targets() const;
  Vec2 target_xy(std::uint32_t g, int c) const {  // a refined triangle's corner in its base face
    if (const std::uint32_t r = c_.target.faces[g][c]; snapped_[r])
      if (const auto it = snap_.find(r); it != snap_.end()) return it->second;
    return {c_.target.layout[g][c].y, c_.target.layout[g][c].z};
  }
  void target_pieces();
  void overlay_face(std::uint32_t f, Metamesh& m);
  template <class O>
  LocalOverlay overlay_local(std::uint32_t f, const std::vector<Piece>& pieces, const std::vector<std::pair<std::uint64_t, Vec2>>& points,
                             bool exact) const;
  LocalOverlay overlay_direct(std::uint32_t f, const std::vector<Piece>& pieces, const std::vector<std::pair<std::uint64_t, Vec2>>& points) const;
  struct EarScratch {
    std::vector<std::uint32_t> poly, all_poly;
    std::vector<int> turns;
    std::vector<Vec2> uv, all_uv, xs;
    std::vector<std::array<std::size_t, 3>> dp;
  };
  void triangulate_polygon(std::uint32_t f, LocalOverlay& out, std::array<std::int32_t, 2> label, EarScratch& s) const;
  void refine_cells(std::uint32_t f, const std::vector<Piece>& pieces, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& added,
                    LocalOverlay& local, const std::vector<std::uint32_t>& cells) const;
  bool folds_in_target(std::uint32_t f, const LocalOverlay& local, std::vector<std::uint32_t>& cells) const;
  Vec2 target_uv(std::uint32_t f, const LocalOverlay& local, std::uint32_t i, std::uint32_t tf) const;
  bool folds(Vec2 a, Vec2 b, Vec2 c) const;
  int target_sign_ = 1;  // the orientation of the target faces' weights against the base face's
  void commit(std::uint32_t f, const LocalOverlay& local, Metamesh& m);
  std::int32_t id_of(std::uint64_t key) const;
  void set_id(std::uint64_t key, std::int32_t id);

  const Mesh& s_;
  const Mesh& t_;
  const Correspondence& c_;
  const Parameterization& param_;
  // The correspondence's Π_s⁻¹ when it indexes this mesh and a parameterization equal to
  // c.source_param, else our own.
  static bool reusable(const Mesh& s, const Correspondence& c) {
    if (!c.source_index || &c.source_index->mesh() != &s) return false;
    const Parameterization& p = c.source_index->parameterization();
    if (&p == &c.source_param) return true;
    const Parameterization& q = c.source_param;
    if (p.base.vertex != q.base.vertex || p.base.faces != q.base.faces || p.base.position != q.base.position || p.point.size() != q.point.size()) return false;
    for (std::size_t i = 0; i < p.point.size(); ++i)
      if (p.point[i].face != q.point[i].face || p.point[i].bary.x != q.point[i].bary.x || p.point[i].bary.y != q.point[i].bary.y ||
          p.point[i].bary.z != q.point[i].bary.z)
        return false;
    return true;
  }
  std::unique_ptr<ParameterizationIndex> own_index_;
  const ParameterizationIndex& index_;
  const MetameshOptions& options_;
  std::unordered_map<std::uint64_t, std::uint32_t> base_edge_;  // base vertex pair -> base edge id
  std::vector<Location> loc_;                                    // #V_s
  std::unordered_map<std::uint64_t, double> crossing_t_;         // key_crossing -> canonical t
  std::vector<std::vector<Piece>> pieces_;                       // per base face
  std::vector<std::vector<std::pair<std::uint32_t, Piece>>> interior_;  // per base face: refined edges inside a target face (its id), constraints only where needed
  std::vector<std::vector<std::pair<std::uint64_t, Vec2>>> points_;  // per base face: input points
  std::vector<std::int32_t> source_id_, refined_id_;
  std::unordered_map<std::uint64_t, std::int32_t> crossing_id_;
  std::vector<char> done_;  // per metamesh vertex: points computed
  // Each input face's corners, flat (the commit asks per vertex; through the half-edges that was
  // a chain of dependent loads).
  std::vector<std::array<Vertex, 3>> source_fv_, target_fv_;
  // Per input face, per corner i: whether the edge opposite it borders a sliver, and the vertex of
  // the face across it opposite it (or -1) (weighted_point).
  std::vector<std::array<char, 3>> source_thin_, target_thin_;
  std::vector<std::array<std::int32_t, 3>> source_across_, target_across_;
  std::array<const Vec3*, 3> across_points(const Mesh& mesh, const std::array<std::int32_t, 3>& across) const {
    std::array<const Vec3*, 3> out{};
    for (int k = 0; k < 3; ++k) out[k] = across[k] >= 0 ? &mesh.positions[across[k]] : nullptr;
    return out;
  }
  std::unordered_map<std::uint32_t, Vec2> snap_;  // refined target vertices moved onto a source vertex
  std::vector<char> snapped_;                     // #RV: in snap_ (looked up only then: a hash look-up per corner was 1% of a morph)
  std::vector<std::uint32_t> across_;    // 3 #RF: the refined triangle across edge k (corner k to k + 1) of each, or none
  std::vector<std::uint32_t> local_of_;  // #RF: a refined triangle's index in the locator of its base face
  Vec3 target_weights(std::uint32_t f, std::uint32_t target_face, Vec2 x) const;
  // The weights of vertex i of a local overlay in target face tf: from its piece, else located
  // (target_weights); kept in the vertex for the next ask.
  Vec3 local_target_weights(std::uint32_t f, const LocalOverlay& local, std::size_t i, std::uint32_t tf) const;
  const std::vector<Piece>* local_pieces_ = nullptr;  // the pieces of the local overlay being checked and committed
  const Vec3* crossing_target_weights(const Piece& p, double t, std::uint32_t tf, Vec3& out) const;
  static bool on_edge_weights(const Piece& p, double t, const std::array<Vertex, 3>& sv, Vec3& out);
  // The refined triangles of the base face being overlaid with their neighbours across each edge
  // (rebuilt per face), for point location by walking from the last triangle found.
  struct Locator {
    std::uint32_t k = 1;                            // a k x k bucket grid: a triangle near x to start from
    std::vector<std::uint32_t> start;               // per cell: a triangle (index) covering it, or none
    std::vector<std::uint32_t> tri;                 // refined triangles of the region
    std::vector<std::array<std::uint32_t, 3>> across;  // per triangle, edge k (corner k to k + 1): the neighbour's index, or none
    std::vector<std::array<Vec2, 3>> xy;               // per triangle: its corners (target_xy)
    std::vector<std::uint32_t> by_parent;              // the region's refined triangles (ids) ordered by their target face
    mutable std::uint32_t hint = 0;
  } locator_;
  void build_locator(std::uint32_t f);
  std::vector<std::vector<std::uint32_t>> region_tris_;  // per base face: its refined triangles
  std::size_t intersections_ = 0, coincident_ = 0, exact_faces_ = 0, redone_ = 0, triangulated_overlays_ = 0, refined_cells_ = 0;
};

// The weights in a source face (corners sv) of the point at parameter t along a source piece, on
// its fine edge; false when that edge is not one of the face's.
bool Overlay::on_edge_weights(const Piece& p, double t, const std::array<Vertex, 3>& sv, Vec3& out) {
  const double tau = p.edge_t[0] + t * (p.edge_t[1] - p.edge_t[0]);
  int found = 0;
  for (int k = 0; k < 3; ++k) {
    out[k] = sv[k].idx == p.edge_vertex[0] ? 1 - tau : sv[k].idx == p.edge_vertex[1] ? tau : 0.0;
    found += sv[k].idx == p.edge_vertex[0] || sv[k].idx == p.edge_vertex[1];
  }
  return found == 2;
}

std::int32_t Overlay::id_of(std::uint64_t key) const {
  const std::uint64_t kind = key >> 62, v = key & ((std::uint64_t(1) << 62) - 1);
  if (kind == 0) return source_id_[v];
  if (kind == 1) return refined_id_[v];
  const auto it = crossing_id_.find(key);
  return it == crossing_id_.end() ? -1 : it->second;
}

void Overlay::set_id(std::uint64_t key, std::int32_t id) {
  const std::uint64_t kind = key >> 62, v = key & ((std::uint64_t(1) << 62) - 1);
  if (kind == 0) source_id_[v] = id;
  else if (kind == 1) refined_id_[v] = id;
  else crossing_id_[key] = id;
}

int Overlay::local_edge(std::uint32_t f, std::uint32_t a, std::uint32_t b) const {
  const auto& bf = param_.base.faces[f];
  for (int k = 0; k < 3; ++k)
    if ((bf[k] == a && bf[(k + 1) % 3] == b) || (bf[k] == b && bf[(k + 1) % 3] == a)) return k;
  return -1;
}

bool Overlay::belongs(const Location& l, std::uint32_t f) const {
  const auto& bf = param_.base.faces[f];
  switch (l.kind) {
    case Location::face: return l.f == f;
    case Location::edge: return local_edge(f, l.a, l.b) >= 0;
    case Location::vertex: return bf[0] == l.a || bf[1] == l.a || bf[2] == l.a;
  }
  return false;
}

Vec2 Overlay::coords(const Location& l, std::uint32_t f) const {
  const auto& bf = param_.base.faces[f];
  if (l.kind == Location::face) return l.x;
  if (l.kind == Location::vertex) {
    const int k = bf[0] == l.a ? 0 : bf[1] == l.a ? 1 : 2;
    return k == 0 ? Vec2{0, 0} : k == 1 ? Vec2{1, 0} : Vec2{0, 1};
  }
  const int k = local_edge(f, l.a, l.b);
  return edge_point(k, bf[k] == l.a ? l.t : 1 - l.t);
}

void Overlay::locate_sources() {
  loc_.resize(s_.positions.size());
  for (std::uint32_t u = 0; u < loc_.size(); ++u) {
    Location& l = loc_[u];
    const BasePoint& p = param_.point[u];
    const auto& bf = param_.base.faces[p.face];
    if (param_.base_vertex_of[u] >= 0) {
      l.kind = Location::vertex, l.a = static_cast<std::uint32_t>(param_.base_vertex_of[u]);
      continue;
    }
    const double w[3] = {p.bary.x, p.bary.y, p.bary.z};
    int zero = -1, zeros = 0;
    for (int k = 0; k < 3; ++k)
      if (w[k] <= kOnEdge) zero = k, ++zeros;
    if (zeros >= 2) {  // at a corner up to rounding: only base vertices are there
      int k = 0;
      for (int j = 1; j < 3; ++j)
        if (w[j] > w[k]) k = j;
      throw SolverError("metamesh: source vertex " + std::to_string(u) + " sits on base vertex " + std::to_string(bf[k]) +
                        " of the parameterization");
    }
    if (zeros == 1) {
      // On the edge opposite corner `zero`: from corner zero+1 to zero+2.
      const int i = (zero + 1) % 3, j = (zero + 2) % 3;
      double t = w[j] / (w[i] + w[j]);
      std::uint32_t a = bf[i], b = bf[j];
      if (a > b) std::swap(a, b), t = 1 - t;
      l.kind = Location::edge, l.a = a, l.b = b;
      l.t = std::clamp(quantize_edge_parameter(t), std::ldexp(1.0, -53), 1 - std::ldexp(1.0, -53));
      continue;
    }
    l.kind = Location::face, l.f = p.face, l.x = {p.bary.y, p.bary.z};
  }
}

// Every source fine edge, cut into pieces by the base edges it crosses.
void Overlay::source_pieces() {
  const auto& topo = s_.topology;
  const auto& base = param_.base;
  std::unordered_set<std::uint64_t> made;  // (fine edge, base face) pairs done
  made.reserve(topo.n_edges() * 2);
  for (Face tf : topo.faces()) {
    const auto charts = index_.charts(tf.idx);
    Halfedge h = topo.halfedge(tf);
    for (int k = 0; k < 3; ++k, h = topo.next(h)) {
      // The edge runs as its even halfedge does; its pieces are made in every base face that the
      // chart of either of its triangles covers (once per face: an edge can cross a face that
      // holds no corner of one of its triangles).
      const bool even = (h.idx & 1u) == 0;
      const Halfedge he = even ? h : HalfedgeMesh::opposite(h), ho = HalfedgeMesh::opposite(he);
      const std::uint32_t u = topo.from_vertex(he).idx, v = topo.to_vertex(he).idx, fe = HalfedgeMesh::edge(h).idx;
      const std::int32_t left = topo.is_boundary(he) ? -1 : static_cast<std::int32_t>(topo.face(he).idx);
      const std::int32_t right = topo.is_boundary(ho) ? -1 : static_cast<std::int32_t>(topo.face(ho).idx);
      const int cu = even ? k : (k + 1) % 3, cv = even ? (k + 1) % 3 : k;  // their corners in tf
      const Location& lu = loc_[u];
      const Location& lv = loc_[v];
      for (const auto& e : charts) {
        const std::uint32_t f = e.base_face;
        if (!made.insert(std::uint64_t(fe) * base.faces.size() + f).second) continue;
        const bool in_u = belongs(lu, f), in_v = belongs(lv, f);
        const Vec2 A = in_u ? coords(lu, f) : e.corner[cu], B = in_v ? coords(lv, f) : e.corner[cv];
        // Clip A + s (B - A) to the face: w2 = y >= 0 (edge 0), w0 = 1 - x - y >= 0 (edge 1), w1 = x >= 0 (edge 2).
        auto fk = [](int j, Vec2 p) { return j == 0 ? p.y : j == 1 ? 1 - p.x - p.y : p.x; };
        double s_in = 0, s_out = 1;
        int e_in = -1, e_out = -1;
        bool empty = false;
        for (int j = 0; j < 3; ++j) {
          const double fa = fk(j, A), fb = fk(j, B);
          if (fa < 0 && fb < 0) { empty = true; break; }
          if (fa < 0) {  // enters here (only when u is not in the face: its own coordinates are in it)
            const double s = fa / (fa - fb);
            if (e_in < 0 || s > s_in) s_in = s, e_in = j;
          } else if (fb < 0) {  // leaves here; at once when it starts on this edge and runs outward
            const double s = fa / (fa - fb);
            if (e_out < 0 || s < s_out) s_out = s, e_out = j;
          }
        }
        if (empty || !(s_out > s_in)) continue;
        if (!in_u && e_in < 0) {
          // Π puts u outside this face but the chart just inside (rounding): enter at the nearest edge.
          e_in = 0;
          for (int j = 1; j < 3; ++j)
            if (fk(j, A) < fk(e_in, A)) e_in = j;
        }
        if (!in_v && e_out < 0) {
          e_out = 0;
          for (int j = 1; j < 3; ++j)
            if (fk(j, B) < fk(e_out, B)) e_out = j;
        }
        Piece piece{0, left, right, {}, {}};
        auto crossing = [&](int j, double s, int end) {
          const auto& bf = base.faces[f];
          const std::uint32_t a = bf[j], b = bf[(j + 1) % 3];
          const std::uint32_t be = base_edge_.at(edge_key(a, b));
          const std::uint64_t key = key_crossing(fe, be);
          auto it = crossing_t_.find(key);
          if (it == crossing_t_.end()) {
            const Vec2 p = A + s * (B - A);
            double loc = j == 0 ? p.x : j == 1 ? p.y : 1 - p.y;  // from corner j to corner j+1
            if (a > b) loc = 1 - loc;                              // canonical: from the lower id
            loc = std::clamp(quantize_edge_parameter(loc), std::ldexp(1.0, -53), 1 - std::ldexp(1.0, -53));
            it = crossing_t_.emplace(key, loc).first;
          }
          piece.key[end] = key;
          piece.x[end] = edge_point(j, a < b ? it->second : 1 - it->second);
        };
        if (in_u) piece.key[0] = key_source(u), piece.x[0] = A;
        else crossing(e_in, s_in, 0);
        if (in_v) piece.key[1] = key_source(v), piece.x[1] = B;
        else crossing(e_out, s_out, 1);
        if (piece.key[0] == piece.key[1]) continue;
        piece.edge_vertex[0] = u, piece.edge_vertex[1] = v;
        piece.edge_t[0] = in_u ? 0.0 : s_in, piece.edge_t[1] = in_v ? 1.0 : s_out;
        pieces_[f].push_back(piece);
        for (int end = 0; end < 2; ++end) points_[f].push_back({piece.key[end], piece.x[end]});
      }
    }
  }
}

// Target vertices inside a region that the map puts within 1e-12 of a source vertex (meshes that
// share vertices, a mesh morphed to itself) are moved onto it exactly, when every refined triangle
// at them stays positive: the two become one metamesh vertex instead of a cloud of crossings closer
// than doubles can separate.
std::unordered_map<std::uint32_t, Vec2> Overlay::snap_targets() const {
  const auto& te = c_.target;
  constexpr double tol = 1e-12, cell = 1e-9;
  std::unordered_map<std::uint32_t, Vec2> snap;
  std::vector<std::unordered_multimap<std::uint64_t, Vec2>> grid(pieces_.size());
  auto key = [&](Vec2 x, int dx, int dy) {
    return (std::uint64_t(std::int64_t(std::floor(x.x / cell)) + dx) << 32) ^ std::uint64_t(std::int64_t(std::floor(x.y / cell)) + dy);
  };
  for (std::size_t f = 0; f < points_.size(); ++f)
    for (const auto& [k, x] : points_[f])
      if ((k >> 62) == 0) grid[f].emplace(key(x, 0, 0), x);
  // Each refined vertex strictly inside its region is looked at once (all its triangles are in
  // that region).
  std::vector<char> looked(te.position.size(), 0);
  for (std::uint32_t g = 0; g < te.faces.size(); ++g)
    for (int c = 0; c < 3; ++c) {
      const Vec3 w = te.layout[g][c];
      if (!(w.x > 0 && w.y > 0 && w.z > 0)) continue;  // on the region boundary: stays
      const Vec2 x{w.y, w.z};
      const std::uint32_t r = te.faces[g][c];
      if (looked[r]) continue;
      looked[r] = 1;
      double best = tol * tol;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) {
          const auto range = grid[te.region[g]].equal_range(key(x, dx, dy));
          for (auto it = range.first; it != range.second; ++it) {
            const Vec2 d = it->second - x;
            if (dot(d, d) <= best && (d.x != 0 || d.y != 0)) best = dot(d, d), snap[r] = it->second;
          }
        }
    }
  // The triangles at each snapped vertex, whose orientation the snap must keep.
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> faces_at;
  std::fill(looked.begin(), looked.end(), 0);
  for (const auto& [r, x] : snap) looked[r] = 1;
  for (std::uint32_t g = 0; g < te.faces.size(); ++g)
    for (int c = 0; c < 3; ++c)
      if (const std::uint32_t r = te.faces[g][c]; looked[r]) faces_at[r].push_back(g);
  auto at = [&](std::uint32_t g, int c) {
    const auto it = snap.find(te.faces[g][c]);
    return it != snap.end() ? it->second : Vec2{te.layout[g][c].y, te.layout[g][c].z};
  };
  for (auto it = snap.begin(); it != snap.end();) {
    bool ok = true;
    for (std::uint32_t g : faces_at[it->first]) ok = ok && orient2d(at(g, 0), at(g, 1), at(g, 2)) > 0;
    it = ok ? std::next(it) : snap.erase(it);
  }
  // One target vertex per source vertex (two snapped onto one point would be one vertex with three
  // identities): keep the first.
  {
    std::unordered_map<std::uint64_t, std::uint32_t> owner;
    for (auto it = snap.begin(); it != snap.end();) {
      std::uint64_t bx, by;
      std::memcpy(&bx, &it->second.x, 8), std::memcpy(&by, &it->second.y, 8);
      const bool first = owner.emplace(bx * 0x9E3779B97F4A7C15ull ^ by, it->first).second;
      it = first ? std::next(it) : snap.erase(it);
    }
  }
  // Erasing one may have made another's check stale: recheck until stable.
  for (bool changed = true; changed;) {
    changed = false;
    for (auto it = snap.begin(); it != snap.end();) {
      bool ok = true;
      for (std::uint32_t g : faces_at[it->first]) ok = ok && orient2d(at(g, 0), at(g, 1), at(g, 2)) > 0;
      if (ok) ++it;
      else it = snap.erase(it), changed = true;
    }
  }
  return snap;
}

void Overlay::target_pieces() {
  const auto& te = c_.target;
  snap_ = snap_targets();
  snapped_.assign(te.position.size(), 0);
  for (const auto& [r, x] : snap_) snapped_[r] = 1;
  auto xy = [&](std::uint32_t g, int c) { return target_xy(g, c); };
  {  // across_, through each refined vertex's outgoing edges (the first triangle of a directed edge)
    const std::size_t nr = te.position.size(), nf = te.faces.size();
    std::vector<std::uint32_t> first(nr + 1, 0), slot(3 * nf);
    for (const auto& t : te.faces)
      for (int k = 0; k < 3; ++k) ++first[t[k] + 1];
    for (std::size_t v = 0; v < nr; ++v) first[v + 1] += first[v];
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::uint32_t g = 0; g < nf; ++g)
      for (std::uint32_t k = 0; k < 3; ++k) slot[fill[te.faces[g][k]]++] = 3 * g + k;
    across_.assign(3 * nf, none);
    for (std::uint32_t g = 0; g < nf; ++g)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = te.faces[g][k], b = te.faces[g][(k + 1) % 3];
        for (std::uint32_t i = first[b]; i < first[b + 1]; ++i) {  // b -> a
          const std::uint32_t h = slot[i], o = h / 3;
          if (te.faces[o][(h % 3 + 1) % 3] == a) {
            across_[3 * g + k] = o;
            break;
          }
        }
      }
    local_of_.assign(nf, none);
  }
  // The walls are the target faces' edges, cut by the base edges: refined edges between two refined
  // triangles of one target face in one region are left out (the refinement's own splits are not
  // the target's edges; as constraints they would only add crossings). Labels are target faces.
  for (std::uint32_t g = 0; g < te.faces.size(); ++g) {
    const std::uint32_t f = te.region[g];
    region_tris_[f].push_back(g);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = te.faces[g][k], b = te.faces[g][(k + 1) % 3];
      const std::uint32_t o = across_[3 * g + k];
      std::int32_t right = -1;
      if (o != none && te.region[o] == f) {
        if (a > b) continue;  // inserted from the other face
        if (te.parent[o] == te.parent[g]) {  // inside one target face
          interior_[f].push_back({te.parent[g], Piece{1, static_cast<std::int32_t>(te.parent[g]), static_cast<std::int32_t>(te.parent[g]),
                                                      {key_refined(a), key_refined(b)}, {xy(g, k), xy(g, (k + 1) % 3)}, {g, o}}});
          continue;
        }
        right = static_cast<std::int32_t>(te.parent[o]);
      }
      const Vec2 xa = xy(g, k), xb = xy(g, (k + 1) % 3);
      pieces_[f].push_back({1, static_cast<std::int32_t>(te.parent[g]), right, {key_refined(a), key_refined(b)}, {xa, xb},
                            {g, right >= 0 ? o : none}});
      points_[f].push_back({key_refined(a), xa});
      points_[f].push_back({key_refined(b), xb});
    }
  }
  for (std::uint32_t g = 0; g < te.faces.size(); ++g) {
    const auto& pb = te.parent_bary[g];
    const int o = orient2d(Vec2{pb[0].y, pb[0].z}, Vec2{pb[1].y, pb[1].z}, Vec2{pb[2].y, pb[2].z});
    if (o != 0) {
      target_sign_ = o;
      break;
    }
  }
}

// The weights in target face `target_face` of the point x of base face f: through the refined
// triangle there that holds x best.
Vec3 Overlay::target_weights(std::uint32_t f, std::uint32_t target_face, Vec2 x) const {
  const auto& te = c_.target;
  const Locator& l = locator_;
  const std::pair cell_range{
      std::lower_bound(l.by_parent.begin(), l.by_parent.end(), target_face, [&](std::uint32_t g, std::uint32_t tf) { return te.parent[g] < tf; }),
      std::upper_bound(l.by_parent.begin(), l.by_parent.end(), target_face, [&](std::uint32_t tf, std::uint32_t g) { return tf < te.parent[g]; })};
  if (cell_range.first == cell_range.second)
    throw InvariantError("metamesh: a target face label with no refined triangle in base face " + std::to_string(f));
  BestTriangle best;
  auto consider = [&](std::uint32_t g) { best.consider(g, x, target_xy(g, 0), target_xy(g, 1), target_xy(g, 2)); };
  // Walk from the last triangle found toward x (across the edge whose weight is most negative),
  // then take the best of that triangle and its neighbours in the target face; the whole list of
  // the target face's refined triangles there when that fails.
  const auto cell = [&](double v) { return static_cast<std::uint32_t>(std::clamp(std::floor(v * l.k), 0.0, double(l.k - 1))); };
  std::uint32_t i = l.start[std::size_t(cell(x.x)) * l.k + cell(x.y)];
  if (i == none) i = l.hint < l.tri.size() ? l.hint : 0;
  for (std::size_t steps = 0; steps <= l.tri.size(); ++steps) {
    const Vec2 a = l.xy[i][0], b = l.xy[i][1], cc = l.xy[i][2];
    if (cross(b - a, cc - a) <= 0) break;
    const Vec3 w = barycentric_weights(x, a, b, cc);
    const int k = w.x <= w.y && w.x <= w.z ? 0 : w.y <= w.z ? 1 : 2;
    if (w[k] >= -1e-12) break;
    const std::uint32_t j = l.across[i][(k + 1) % 3];  // the edge opposite corner k
    if (j == none) break;
    i = j;
  }
  l.hint = i;
  auto consider_near = [&](std::uint32_t j) {  // a locator triangle, by its index there
    if (te.parent[l.tri[j]] == target_face) best.consider(l.tri[j], x, l.xy[j][0], l.xy[j][1], l.xy[j][2]);
  };
  consider_near(i);
  for (const std::uint32_t j : l.across[i])
    if (j != none) {
      consider_near(j);
      for (const std::uint32_t q : l.across[j])
        if (q != none) consider_near(q);
    }
  if (best.score < -1e-6)  // (rounded crossings lie up to about 1e-9 outside tiny triangles: that is found)
    for (auto g = cell_range.first; g != cell_range.second; ++g) consider(*g);
  const Vec3 b = clamp_normalize(best.weights);
  const auto& pb = c_.target.parent_bary[best.id != BestTriangle::none ? best.id : *cell_range.first];
  return clamp_normalize(b.x * pb[0] + b.y * pb[1] + b.z * pb[2]);
}

// The overlay of base face f: input points, crossings (every proper crossing of a source piece
// with a target piece, found through a bucket grid and decided by exact orientations of the input
// points; touching and overlapping segments need no new point, the constraint is split at the
// vertex already there), the pieces as constraints, and labels by flood fill from the oriented
// walls. Throws FastPathFailed when the rounded crossings do not give a valid overlay.
template <class O>
LocalOverlay Overlay::overlay_local(std::uint32_t f, const std::vector<Piece>& pieces,
                                    const std::vector<std::pair<std::uint64_t, Vec2>>& points, bool exact) const {
  using K = typename O::Kernel;
  using CT = typename O::CT;
  using VH = typename CT::Vertex_handle;
  using FH = typename CT::Face_handle;
  LocalOverlay out;
  CT ct;
  std::unordered_map<std::uint64_t, VH> vh;
  vh.reserve(points.size());
  FH hint;
  auto add_vertex = [&](VH v, Vec2 x) {
    if (v->info().local < 0) {
      v->info().local = static_cast<std::int32_t>(out.vertices.size());
      out.vertices.push_back({{0, 0}, 0, x});
    }
  };
  for (const auto& [key, x] : points) {
    if (vh.count(key)) continue;
    const VH v = ct.insert(typename K::Point_2(x.x, x.y), hint);
    hint = v->face();
    vh.emplace(key, v);
    add_vertex(v, x);
    auto& lv = out.vertices[static_cast<std::size_t>(v->info().local)];
    if (lv.keys == 2) throw InvariantError("metamesh: three input points coincide in base face " + std::to_string(f));
    lv.key[lv.keys++] = key;
  }

  // Crossings: per piece, the crossing vertices on it with their parameter along it.
  std::vector<std::vector<std::pair<double, VH>>> on(pieces.size());
  std::vector<std::uint32_t> source, target;
  for (std::uint32_t i = 0; i < pieces.size(); ++i) (pieces[i].side == 1 ? target : source).push_back(i);
  // The crossings of each source piece, found through the grid, then inserted in their order
  // along it (each next to the one before: short point-location walks).
  struct Hit {
    double us, up;
    std::uint32_t t;
  };
  std::vector<Hit> hits;
  auto near_pair = [&](std::uint32_t i, std::uint32_t t) {
    const Piece& s = pieces[i];
    const Piece& p = pieces[t];
    const int a = orient2d(s.x[0], s.x[1], p.x[0]), b = orient2d(s.x[0], s.x[1], p.x[1]);
    if (a * b >= 0) return;
    const int d = orient2d(p.x[0], p.x[1], s.x[0]), e2 = orient2d(p.x[0], p.x[1], s.x[1]);
    if (d * e2 >= 0) return;
    const auto [us, up] = crossing_parameters(s.x, p.x);
    hits.push_back({std::clamp(us, 0.0, 1.0), std::clamp(up, 0.0, 1.0), t});
  };
  auto insert_hits = [&](std::uint32_t i) {
    const Piece& s = pieces[i];
    std::sort(hits.begin(), hits.end(), [](const Hit& x, const Hit& y) { return x.us < y.us; });
    FH near = vh.at(s.key[0])->face();
    for (const Hit& h : hits) {
      const Piece& p = pieces[h.t];
      VH v;
      const Vec2 x = s.x[0] + h.us * (s.x[1] - s.x[0]);
      if (exact) {
        const typename K::Segment_2 ss(typename K::Point_2(s.x[0].x, s.x[0].y), typename K::Point_2(s.x[1].x, s.x[1].y));
        const typename K::Segment_2 ps(typename K::Point_2(p.x[0].x, p.x[0].y), typename K::Point_2(p.x[1].x, p.x[1].y));
        const auto r = CGAL::intersection(ss, ps);
        const typename K::Point_2* q = r ? boost::get<typename K::Point_2>(&*r) : nullptr;
        if (!q) throw InvariantError("metamesh: a proper crossing is not a point");
        v = ct.insert(*q, near);
      } else {
        v = ct.insert(typename K::Point_2(x.x, x.y), near);
        if (v->info().local >= 0) throw FastPathFailed{};  // rounded onto a vertex
      }
      near = v->face();
      add_vertex(v, x);
      auto& cv = out.vertices[static_cast<std::size_t>(v->info().local)];
      cv.target_piece = h.t, cv.target_t = h.up;
      cv.source_piece = i, cv.source_t = h.us;
      ++out.crossings;
      on[i].push_back({h.us, v});
      on[h.t].push_back({h.up, v});
    }
    hits.clear();
  };
  for_each_candidate(pieces, source, target, near_pair, insert_hits);

  // Constraints: each piece, through its crossings in order.
  struct Wall {
    VH a, b;
    std::uint8_t side;
    std::int32_t left, right;
  };
  std::vector<Wall> walls;
  walls.reserve(pieces.size() + 2 * out.crossings);
  try {
    for (std::uint32_t i = 0; i < pieces.size(); ++i) {
      const Piece& p = pieces[i];
      VH a = vh.at(p.key[0]);
      const VH b = vh.at(p.key[1]);
      if (a == b) continue;
      auto& list = on[i];
      std::sort(list.begin(), list.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      if (exact) {  // the crossings are exactly on the segment: one constraint
        ct.insert_constraint(a, b);
        walls.push_back({a, b, p.side, p.left, p.right});
        continue;
      }
      for (const auto& [u, v] : list) {
        if (v == a) throw FastPathFailed{};  // two crossings at one point
        ct.insert_constraint(a, v);
        walls.push_back({a, v, p.side, p.left, p.right});
        a = v;
      }
      if (a == b) throw FastPathFailed{};  // crossing at an end
      ct.insert_constraint(a, b);
      walls.push_back({a, b, p.side, p.left, p.right});
    }
  } catch (const FastPathFailed&) {
    throw;
  } catch (const std::exception&) {  // CGAL: constraints would cross without a vertex
    if (!exact) throw FastPathFailed{};  // constraints cross
    throw InvariantError("metamesh: two segments cross without a vertex in base face " + std::to_string(f));
  }
  for (auto v = ct.finite_vertices_begin(); v != ct.finite_vertices_end(); ++v) {
    v->info().x = {CGAL::to_double(v->point().x()), CGAL::to_double(v->point().y())};
    if (v->info().local < 0) throw InvariantError("metamesh: a vertex appeared in the overlay of base face " + std::to_string(f));
    out.vertices[static_cast<std::size_t>(v->info().local)].x = v->info().x;
  }

  // Labels from the oriented walls, then flood fill across edges that are not walls of that side.
  auto fail = [&](const std::string& why) {
    if (!exact) throw FastPathFailed{};  // labels
    return SolverError("metamesh: " + why + " in source base face " + std::to_string(f) + " (its tiling is not valid there)");
  };
  std::vector<FH> queue[2];
  auto label = [&](FH fh, int side, std::int32_t l) {
    if (ct.is_infinite(fh) || l < 0) return;
    auto& cur = fh->info().label[side];
    if (cur < 0) cur = l, queue[side].push_back(fh);
    else if (cur != l) throw fail(side == 0 ? "the source triangles overlap" : "the target triangles overlap");
  };
  // A wall a -> b runs along constrained edges through the vertices on it: from each vertex, the
  // constrained edge that points at b (the others leave at real angles; a segment overlapping this
  // one is this edge); when doubles cannot tell, exactly.
  for (const Wall& w : walls) {
    VH at = w.a;
    for (std::size_t steps = 0; at != w.b; ++steps) {
      const Vec2 dir = w.b->info().x - at->info().x;
      VH next;
      double best = -2, second = -2, best_len = 0;
      auto e = ct.incident_edges(at), done = e;
      do {
        if (ct.is_infinite(*e) || !ct.is_constrained(*e)) continue;
        const VH u = e->first->vertex(CT::ccw(e->second)), v = e->first->vertex(CT::cw(e->second));
        const VH o = u == at ? v : u;
        const Vec2 d = o->info().x - at->info().x;
        const double c = dot(d, dir) / std::max(std::sqrt(dot(d, d) * dot(dir, dir)), 1e-300);
        if (c > best) second = best, best = c, next = o, best_len = dot(d, d);
        else second = std::max(second, c);
      } while (++e != done);
      // Directions between points closer than 1e-9 are rounding noise: decide those exactly too.
      if (!(best > 1 - 1e-9 && second < 1 - 1e-6 && dot(dir, dir) > 1e-18 && best_len > 1e-18)) {
        next = VH();
        e = done;
        do {
          if (ct.is_infinite(*e) || !ct.is_constrained(*e)) continue;
          const VH u = e->first->vertex(CT::ccw(e->second)), v = e->first->vertex(CT::cw(e->second));
          const VH o = u == at ? v : u;
          if (CGAL::collinear(at->point(), o->point(), w.b->point()) &&
              CGAL::collinear_are_ordered_along_line(at->point(), o->point(), w.b->point())) {
            next = o;
            break;
          }
        } while (++e != done);
      }
      if (next == VH() || steps > ct.number_of_vertices()) {
        if (!exact) throw FastPathFailed{};  // walk
        throw InvariantError("metamesh: lost a segment in the overlay of base face " + std::to_string(f));
      }
      FH fh;
      int i;
      if (!ct.is_edge(at, next, fh, i)) throw InvariantError("metamesh: a constraint is not an edge");
      const FH nh = fh->neighbor(i);
      const int j = nh->index(fh);
      fh->info().wall[w.side] |= std::uint8_t(1u << i);
      nh->info().wall[w.side] |= std::uint8_t(1u << j);
      const bool fh_left = fh->vertex(CT::ccw(i)) == at;
      label(fh_left ? fh : nh, w.side, w.left);
      label(fh_left ? nh : fh, w.side, w.right);
      at = next;
    }
  }
  for (int side = 0; side < 2; ++side) {
    auto& q = queue[side];
    while (!q.empty()) {
      const FH fh = q.back();
      q.pop_back();
      for (int i = 0; i < 3; ++i)
        if (!(fh->info().wall[side] & (1u << i))) label(fh->neighbor(i), side, fh->info().label[side]);
    }
  }
  for (auto fh = ct.finite_faces_begin(); fh != ct.finite_faces_end(); ++fh) {
    const std::int32_t sl = fh->info().label[0], tl = fh->info().label[1];
    if (sl < 0 || tl < 0) throw fail(std::string("part of the face is covered by no ") + (sl < 0 ? "source" : "target") + " triangle");
    out.faces.push_back({static_cast<std::uint32_t>(fh->vertex(0)->info().local), static_cast<std::uint32_t>(fh->vertex(1)->info().local),
                         static_cast<std::uint32_t>(fh->vertex(2)->info().local)});
    out.labels.push_back({sl, tl});
  }
  return out;
}

// The overlay of base face f built directly as the arrangement of its pieces, without a
// triangulation data structure: every vertex's edges in their exact angular order, the faces
// (each a source triangle cut by a target face, a simple polygon) traced through them, labelled
// from their walls and triangulated by ear clipping. Decisions are exact orientations of input
// points (a crossing's edges are ordered by the orientation of the segments it joins); the rounded
// crossings are only checked: a face must turn left at every crossing, and every ear be positive
// and empty. Throws FastPathFailed for what it does not handle (a point on the other side's
// segment, overlapping segments, three points at one position, a face the rounding bends), which
// the constrained triangulation then overlays.
LocalOverlay Overlay::overlay_direct(std::uint32_t f, const std::vector<Piece>& pieces, const std::vector<std::pair<std::uint64_t, Vec2>>& points) const {
  LocalOverlay out;
  // Vertices: one per position (a source and a target point at one position are one vertex).
  std::unordered_map<std::uint64_t, std::uint32_t> of_key;
  of_key.reserve(points.size());
  {
    std::vector<std::uint32_t> order(points.size());
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      const Vec2 p = points[a].second, q = points[b].second;
      return p.x != q.x ? p.x < q.x : p.y != q.y ? p.y < q.y : points[a].first < points[b].first;
    });
    for (std::uint32_t i : order) {
      const auto& [key, x] = points[i];
      if (of_key.count(key)) continue;
      if (out.vertices.empty() || out.vertices.back().x.x != x.x || out.vertices.back().x.y != x.y) {
        out.vertices.push_back({{key, 0}, 1, x});
      } else {
        auto& v = out.vertices.back();
        if (v.keys == 2 || (v.key[0] >> 62 == 1) == (key >> 62 == 1)) throw FastPathFailed{};  // three, or two of one side
        v.key[v.keys++] = key;
      }
      of_key.emplace(key, static_cast<std::uint32_t>(out.vertices.size() - 1));
    }
  }
  const std::size_t inputs = out.vertices.size();
  auto end_vertex = [&](const Piece& p, int e) { return of_key.at(p.key[e]); };
  for (std::uint32_t i = 0; i < pieces.size(); ++i)
    if (pieces[i].side == 1)
      for (int e = 0; e < 2; ++e) {
        auto& v = out.vertices[end_vertex(pieces[i], e)];
        if (v.target_end == none) v.target_end = 2 * i + static_cast<std::uint32_t>(e);
      }

  // The face's boundary: per base edge (counter-clockwise: (0,0) -> (1,0) -> (0,1)), the vertices
  // on it in order, and which pieces lie along it.
  const Vec2 corner[3] = {{0, 0}, {1, 0}, {0, 1}};
  auto on_edge = [&](Vec2 x, int k) { return orient2d(corner[k], corner[(k + 1) % 3], x) == 0; };
  auto along = [](Vec2 x, int k) { return k == 0 ? x.x : k == 1 ? x.y : -x.y; };  // increasing counter-clockwise
  std::vector<std::uint32_t> chain[3];
  for (std::uint32_t v = 0; v < inputs; ++v)
    for (int k = 0; k < 3; ++k)
      if (on_edge(out.vertices[v].x, k)) chain[k].push_back(v);
  struct Cover {
    std::int32_t label[2] = {-2, -2};  // the inside triangle of the piece along it, per side (-2: none)
  };
  std::vector<Cover> cover[3];
  for (int k = 0; k < 3; ++k) {
    std::sort(chain[k].begin(), chain[k].end(), [&](std::uint32_t a, std::uint32_t b) { return along(out.vertices[a].x, k) < along(out.vertices[b].x, k); });
    if (chain[k].size() < 2) throw FastPathFailed{};
    cover[k].assign(chain[k].size() - 1, {});
  }
  auto chain_index = [&](int k, std::uint32_t v) {
    const auto it = std::lower_bound(chain[k].begin(), chain[k].end(), v, [&](std::uint32_t a, std::uint32_t b) {
      return along(out.vertices[a].x, k) < along(out.vertices[b].x, k);
    });
    if (it == chain[k].end() || *it != v) throw FastPathFailed{};
    return static_cast<std::size_t>(it - chain[k].begin());
  };
  std::vector<std::uint32_t> interior;
  for (std::uint32_t i = 0; i < pieces.size(); ++i) {
    const Piece& p = pieces[i];
    const std::uint32_t a = end_vertex(p, 0), b = end_vertex(p, 1);
    if (a == b) throw FastPathFailed{};
    int edge = -1;
    for (int k = 0; k < 3 && edge < 0; ++k)
      if (on_edge(p.x[0], k) && on_edge(p.x[1], k)) edge = k;
    if (edge < 0) {
      interior.push_back(i);
      continue;
    }
    std::size_t ia = chain_index(edge, a), ib = chain_index(edge, b);
    const std::int32_t inside = ia < ib ? p.left : p.right;
    if (ia > ib) std::swap(ia, ib);
    for (std::size_t j = ia; j < ib; ++j) {
      auto& l = cover[edge][j].label[p.side];
      if (l != -2 && l != inside) throw FastPathFailed{};
      l = inside;
    }
  }

  // Crossings of the interior pieces (source against target, found through a bucket grid).
  std::vector<std::vector<std::pair<double, std::uint32_t>>> on(pieces.size());
  std::vector<std::int8_t> turn;  // per crossing vertex (from `inputs` on): the orientation of its target piece's end against its source piece
  std::vector<std::array<std::uint32_t, 2>> crossing_pieces;
  {
    std::vector<std::uint32_t> source, target;
    for (std::uint32_t i : interior) (pieces[i].side == 1 ? target : source).push_back(i);
    auto near_pair = [&](std::uint32_t i, std::uint32_t t) {
      const Piece& s = pieces[i];
      const Piece& p = pieces[t];
      const int a = orient2d(s.x[0], s.x[1], p.x[0]), b = orient2d(s.x[0], s.x[1], p.x[1]);
      if (a * b > 0) return;
      const int d = orient2d(p.x[0], p.x[1], s.x[0]), e2 = orient2d(p.x[0], p.x[1], s.x[1]);
      if (d * e2 > 0) return;
      if (a * b < 0 && d * e2 < 0) {
        const auto [us, up] = crossing_parameters(s.x, p.x);
        if (!(us > 0 && us < 1 && up > 0 && up < 1)) throw FastPathFailed{};
        const auto v = static_cast<std::uint32_t>(out.vertices.size());
        LocalOverlay::Vertex cv{{0, 0}, 0, s.x[0] + us * (s.x[1] - s.x[0])};
        cv.target_piece = t, cv.target_t = up, cv.source_piece = i, cv.source_t = us;
        out.vertices.push_back(cv);
        turn.push_back(static_cast<std::int8_t>(b));
        crossing_pieces.push_back({i, t});
        on[i].push_back({us, v});
        on[t].push_back({up, v});
        ++out.crossings;
        return;
      }
      // They touch: fine at a shared end when not collinear; anything else is for the triangulation.
      const std::uint32_t s0 = end_vertex(s, 0), s1 = end_vertex(s, 1), p0 = end_vertex(p, 0), p1 = end_vertex(p, 1);
      const bool shared = s0 == p0 || s0 == p1 || s1 == p0 || s1 == p1;
      if (!shared || (a == 0 && b == 0)) throw FastPathFailed{};
    };
    for_each_candidate(pieces, source, target, near_pair, [](std::uint32_t) {});
  }

  // Half-edges in twin pairs (2i, 2i + 1); each may be a wall of either side with a triangle on its left.
  struct HalfEdge {
    std::uint32_t from, to;
    std::int32_t wall[2];  // per side: the triangle on its left (-2: not a wall of that side)
    std::uint32_t piece;   // interior: the piece it runs along (none: the boundary)
    std::uint8_t forward;  // along the piece's direction
  };
  std::vector<HalfEdge> he;
  he.reserve(2 * (pieces.size() + 2 * out.crossings) + 6);
  for (std::uint32_t i : interior) {
    const Piece& p = pieces[i];
    auto& list = on[i];
    std::sort(list.begin(), list.end());
    std::uint32_t a = end_vertex(p, 0);
    double last = 0;
    auto edge = [&](std::uint32_t b) {
      HalfEdge h{a, b, {-2, -2}, i, 1};
      h.wall[p.side] = p.left;
      he.push_back(h);
      HalfEdge r{b, a, {-2, -2}, i, 0};
      r.wall[p.side] = p.right;
      he.push_back(r);
      a = b;
    };
    for (const auto& [u, v] : list) {
      if (!(u > last)) throw FastPathFailed{};  // two crossings at one parameter
      last = u;
      edge(v);
    }
    edge(end_vertex(p, 1));
  }
  for (int k = 0; k < 3; ++k)
    for (std::size_t j = 0; j + 1 < chain[k].size(); ++j) {
      he.push_back({chain[k][j], chain[k][j + 1], {cover[k][j].label[0], cover[k][j].label[1]}, none, 1});
      he.push_back({chain[k][j + 1], chain[k][j], {-2, -2}, none, 0});  // outside
    }

  // Each vertex's outgoing half-edges, counter-clockwise.
  const std::size_t nv = out.vertices.size();
  std::vector<std::uint32_t> first(nv + 1, 0), outgoing(he.size());
  for (const auto& h : he) ++first[h.from + 1];
  for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
  {
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::uint32_t h = 0; h < he.size(); ++h) outgoing[fill[he[h].from]++] = h;
  }
  // The exact direction of a half-edge leaving an input vertex: toward the far end of its piece,
  // or of its boundary edge.
  auto toward = [&](std::uint32_t h) {
    const HalfEdge& e = he[h];
    if (e.piece == none) return out.vertices[e.to].x;
    const Piece& p = pieces[e.piece];
    return e.forward ? p.x[1] : p.x[0];
  };
  std::vector<std::uint32_t> position(he.size());
  for (std::uint32_t v = 0; v < nv; ++v) {
    auto* b = outgoing.data() + first[v];
    auto* e = outgoing.data() + first[v + 1];
    if (v >= inputs) {
      // A crossing: along s and p both ways; p's forward direction turns from s's by `turn`.
      if (e - b != 4) throw FastPathFailed{};
      const auto [si, pi] = crossing_pieces[v - inputs];
      std::uint32_t sf = none, sb = none, pf = none, pb = none;
      for (auto* q = b; q != e; ++q) {
        const HalfEdge& h = he[*q];
        (h.piece == si ? (h.forward ? sf : sb) : (h.forward ? pf : pb)) = *q;
      }
      if (sf == none || sb == none || pf == none || pb == none) throw FastPathFailed{};
      const bool ccw = turn[v - inputs] > 0;
      b[0] = sf, b[1] = ccw ? pf : pb, b[2] = sb, b[3] = ccw ? pb : pf;
    } else {
      sort_counter_clockwise(out.vertices[v].x, b, e, toward);
    }
    for (auto* q = b; q != e; ++q) position[*q] = static_cast<std::uint32_t>(q - b);
  }

  // Faces: to the left of each half-edge.
  std::vector<std::uint32_t> face_of, face_begin, face_edges;
  face_edges.reserve(he.size());
  trace_faces(
      he.size(), [&](std::uint32_t h) { return he[h].piece == none && !he[h].forward; }, [&](std::uint32_t h) { return he[h].to; }, first,
      outgoing, position, face_of, face_begin, face_edges);
  const std::size_t nf = face_begin.size() - 1;

  // Labels from the walls, then across the edges that are not walls of that side.
  std::vector<std::array<std::int32_t, 2>> label(nf, {-2, -2});
  for (std::size_t fi = 0; fi < nf; ++fi)
    for (std::uint32_t q = face_begin[fi]; q < face_begin[fi + 1]; ++q)
      for (int side = 0; side < 2; ++side) {
        const std::int32_t w = he[face_edges[q]].wall[side];
        if (w == -2) continue;
        if (w < 0 || (label[fi][side] != -2 && label[fi][side] != w)) throw FastPathFailed{};
        label[fi][side] = w;
      }
  for (int side = 0; side < 2; ++side) {
    std::vector<std::uint32_t> queue;
    for (std::uint32_t fi = 0; fi < nf; ++fi)
      if (label[fi][side] != -2) queue.push_back(fi);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const std::uint32_t fi = queue[qi];
      for (std::uint32_t q = face_begin[fi]; q < face_begin[fi + 1]; ++q) {
        const std::uint32_t h = face_edges[q];
        if (he[h].wall[side] != -2) continue;
        const std::uint32_t g = face_of[h ^ 1u];
        if (g >= nf || label[g][side] != -2) continue;
        label[g][side] = label[fi][side];
        queue.push_back(g);
      }
    }
  }

  // Each face, a simple polygon (a source triangle cut by a target face, whose edges bend at
  // refinement vertices), cut into triangles.
  out.inputs = inputs;
  EarScratch scratch;
  for (std::size_t fi = 0; fi < nf; ++fi) {
    if (label[fi][0] < 0 || label[fi][1] < 0) throw FastPathFailed{};
    scratch.poly.clear();
    for (std::uint32_t q = face_begin[fi]; q < face_begin[fi + 1]; ++q) scratch.poly.push_back(he[face_edges[q]].from);
    triangulate_polygon(f, out, label[fi], scratch);
  }
  return out;
}

// Polygon scratch.poly (counter-clockwise, in out's vertices) into out's faces by ear clipping,
// the best-shaped ear first. In the rounded coordinates: a crossing's corners (vertices from
// out.inputs on) must turn left; no other vertex may lie in an ear. When greedy ears fold in the
// target face, the triangulation with the fewest folds instead (least_folding_triangulation).
void Overlay::triangulate_polygon(std::uint32_t f, LocalOverlay& out, std::array<std::int32_t, 2> label, EarScratch& s) const {
  std::vector<std::uint32_t>& poly = s.poly;
  const std::size_t inputs = out.inputs;
  auto X = [&](std::uint32_t v) { return out.vertices[v].x; };
  if (poly.size() < 3 || poly.size() > 64) throw FastPathFailed{};
  const auto tf = static_cast<std::uint32_t>(label[1]);
  std::vector<std::uint32_t>& all_poly = s.all_poly;
  std::vector<int>& turns = s.turns;
  std::vector<Vec2>&uv = s.uv, &all_uv = s.all_uv, &xs = s.xs;  // (scratch kept across polygons)
  std::vector<std::array<std::size_t, 3>>& dp = s.dp;
  uv.clear();  // the corners' weights in the target face, for the ears' fold test
  for (std::uint32_t v : poly) uv.push_back(target_uv(f, out, v, tf));
  const std::size_t first_face = out.faces.size();
  all_poly = poly, all_uv = uv;
  std::size_t greedy = 0;  // folding ears
  while (true) {
    const std::size_t n = poly.size();
    turns.resize(n);
    bool all_left = true;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2 a = X(poly[(i + n - 1) % n]), b = X(poly[i]), c = X(poly[(i + 1) % n]);
      turns[i] = orient2d(a, b, c);
      if (turns[i] <= 0 && (poly[i] >= inputs || (turns[i] == 0 && dot(b - a, c - b) <= 0))) throw FastPathFailed{};
      all_left = all_left && turns[i] > 0;
    }
    if (n == 3) {
      if (!all_left) throw FastPathFailed{};
      out.faces.push_back({poly[0], poly[1], poly[2]});
      out.labels.push_back(label);
      out.folds.push_back(folds(uv[0], uv[1], uv[2]));
      greedy += out.folds.back();
      break;
    }
    std::size_t best = n;
    double quality = -1;
    bool best_folds = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (turns[i] <= 0) continue;
      const std::size_t ia = (i + n - 1) % n, ic = (i + 1) % n;
      const Vec2 a = X(poly[ia]), b = X(poly[i]), c = X(poly[ic]);
      bool empty = true;
      if (!all_left)
        for (std::size_t j = 0; j < n && empty; ++j) {
          if (turns[j] > 0 || j == ia || j == i || j == ic) continue;  // only corners that do not turn left can lie in an ear
          const Vec2 x = X(poly[j]);
          empty = !(orient2d(a, b, x) >= 0 && orient2d(b, c, x) >= 0 && orient2d(c, a, x) >= 0);
        }
      if (!empty) continue;
      // Better shaped first, but an ear that folds in its target face (whose map bends at
      // refinement edges inside the polygon) last: it would make the overlay be redone.
      const bool fold = folds(uv[ia], uv[i], uv[ic]);
      const double q = cross(b - a, c - a) / std::max({dot(b - a, b - a), dot(c - b, c - b), dot(a - c, a - c)}) + (fold ? 0.0 : 1.0);
      if (q > quality) quality = q, best = i, best_folds = fold;
    }
    if (best == n) throw FastPathFailed{};
    out.faces.push_back({poly[(best + n - 1) % n], poly[best], poly[(best + 1) % n]});
    out.labels.push_back(label);
    out.folds.push_back(best_folds);
    greedy += best_folds;
    poly.erase(poly.begin() + static_cast<std::ptrdiff_t>(best));
    uv.erase(uv.begin() + static_cast<std::ptrdiff_t>(best));
  }
  // Greedy ears that fold in the target face would make the overlay be redone: the triangulation
  // with the fewest folds instead, when it has fewer.
  if (greedy > 0 && all_poly.size() > 3) {
    xs.clear();
    for (std::uint32_t v : all_poly) xs.push_back(X(v));
    auto folds_at = [&](const std::array<std::size_t, 3>& t) { return folds(all_uv[t[0]], all_uv[t[1]], all_uv[t[2]]); };
    if (least_folding_triangulation(xs, all_uv, [&](Vec2 a, Vec2 b, Vec2 c) { return folds(a, b, c); }, dp) &&
        static_cast<std::size_t>(std::count_if(dp.begin(), dp.end(), folds_at)) < greedy) {
      out.faces.resize(first_face);
      out.labels.resize(first_face);
      out.folds.resize(first_face);
      for (const auto& t : dp) {
        out.faces.push_back({all_poly[t[0]], all_poly[t[1]], all_poly[t[2]]});
        out.labels.push_back(label);
        out.folds.push_back(folds_at(t));
      }
    }
  }
}

// Where the direct overlay folds in target faces `cells` (the target's map bends at refinement
// edges inside a face polygon), each such cell — the overlay's faces in that target face — is cut
// again by the cell's refinement edges, pieces[added[i].first] for added[i].second == the cell:
// the cell's boundary (target edges, base edges) and its source walls kept, their diagonals
// dropped, the refinement edges crossed with the source walls (new crossings, each on its source
// piece and refinement piece), the faces traced and labelled by flood fill from the walls, and
// triangulated as the overlay's. The rest of the base face's overlay is kept as it is. Throws
// FastPathFailed when the rounded geometry does not give a valid arrangement (the caller redoes
// the whole face then).
void Overlay::refine_cells(std::uint32_t f, const std::vector<Piece>& pieces, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& added,
                           LocalOverlay& local, const std::vector<std::uint32_t>& cells) const {
  if (local.inputs == 0 || local.folds.size() != local.faces.size()) throw FastPathFailed{};
  auto X = [&](std::uint32_t v) { return local.vertices[v].x; };
  std::unordered_map<std::uint64_t, std::uint32_t> of_key;
  for (std::uint32_t v = 0; v < local.inputs; ++v)
    for (int k = 0; k < local.vertices[v].keys; ++k) of_key.emplace(local.vertices[v].key[k], v);
  auto vertex_of = [&](std::uint64_t key) {
    const auto it = of_key.find(key);
    if (it == of_key.end()) throw FastPathFailed{};
    return it->second;
  };
  auto has_key = [&](std::uint32_t v, std::uint64_t key) {
    const auto& x = local.vertices[v];
    return (x.keys > 0 && x.key[0] == key) || (x.keys > 1 && x.key[1] == key);
  };
  std::vector<char> drop(local.faces.size(), 0);
  struct Seg {
    std::uint32_t a, b;
    std::int32_t left, right;  // source faces on either side; right -2: the cell's boundary (outside on the right)
    std::vector<std::pair<double, std::uint32_t>> cuts;
  };
  struct HalfEdge {
    std::uint32_t from, to;
    std::int32_t wall;  // the source face on its left (-2: not a source wall)
    bool outside;       // the outside of the cell is on its left
  };
  std::vector<Seg> segs;
  std::vector<HalfEdge> he;
  std::unordered_map<std::uint64_t, std::uint32_t> edge_face;
  std::vector<std::uint32_t> region, verts, first, outgoing, position, face_of, face_begin, face_edges, queue;
  std::vector<std::int32_t> label;
  std::vector<std::int8_t> turn;
  EarScratch scratch;
  auto directed = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; };
  for (const std::uint32_t tf : cells) {
    region.clear();
    for (std::uint32_t i = 0; i < local.faces.size(); ++i)
      if (local.labels[i][1] == static_cast<std::int32_t>(tf) && !drop[i]) region.push_back(i);
    if (region.empty()) throw FastPathFailed{};
    edge_face.clear();
    for (std::uint32_t i : region)
      for (int k = 0; k < 3; ++k) edge_face.emplace(directed(local.faces[i][k], local.faces[i][(k + 1) % 3]), i);
    // The cell's boundary and its source walls (an edge between two source faces); edges inside
    // one source face are the old triangulation's diagonals.
    segs.clear();
    for (std::uint32_t i : region)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = local.faces[i][k], b = local.faces[i][(k + 1) % 3];
        const auto twin = edge_face.find(directed(b, a));
        if (twin == edge_face.end()) segs.push_back({a, b, local.labels[i][0], -2, {}});
        else if (local.labels[twin->second][0] != local.labels[i][0] && a < b) segs.push_back({a, b, local.labels[i][0], local.labels[twin->second][0], {}});
      }
    // The refinement edges, crossed with the source walls.
    struct Cut {
      std::uint32_t piece, a, b;
      std::vector<std::pair<double, std::uint32_t>> cuts;
    };
    std::vector<Cut> refinement;
    // A refinement edge's end that is no point of the overlay (a refined vertex inside the target
    // face, which only refinement edges reach) becomes one: its weights are the piece's end's.
    for (const auto& [pi, cell] : added)
      for (int e = 0; e < 2 && cell == tf; ++e)
        if (!of_key.count(pieces[pi].key[e])) {
          LocalOverlay::Vertex v{{pieces[pi].key[e], 0}, 1, pieces[pi].x[e]};
          v.target_end = 2 * pi + static_cast<std::uint32_t>(e);
          of_key.emplace(pieces[pi].key[e], static_cast<std::uint32_t>(local.vertices.size()));
          local.vertices.push_back(v);
        }
    const std::size_t first_crossing = local.vertices.size();
    turn.clear();  // per new crossing: which way its refinement edge turns from its wall a -> b
    for (const auto& [pi, cell] : added) {
      if (cell != tf) continue;
      const Piece& r = pieces[pi];
      if (r.side != 1) throw FastPathFailed{};
      Cut c{pi, vertex_of(r.key[0]), vertex_of(r.key[1]), {}};
      if (c.a == c.b) throw FastPathFailed{};
      const Vec2 ra = X(c.a), rb = X(c.b);
      for (Seg& sg : segs) {
        const Vec2 a = X(sg.a), b = X(sg.b);
        if (c.a == sg.a || c.a == sg.b || c.b == sg.a || c.b == sg.b) {  // sharing an end: not along it
          const std::uint32_t shared = c.a == sg.a || c.a == sg.b ? c.a : c.b;
          const Vec2 other = shared == c.a ? rb : ra;
          if (orient2d(a, b, other) == 0) throw FastPathFailed{};
          continue;
        }
        const int o1 = orient2d(ra, rb, a), o2 = orient2d(ra, rb, b);
        if (o1 * o2 > 0) continue;
        const int o3 = orient2d(a, b, ra), o4 = orient2d(a, b, rb);
        if (o3 * o4 > 0) continue;
        if (o1 == 0 || o2 == 0 || o3 == 0 || o4 == 0 || sg.right == -2) throw FastPathFailed{};  // touching, or across the cell's boundary
        // A proper crossing of a source wall: on which source piece, and where along it.
        std::uint32_t sp = none;
        for (const std::uint32_t v : {sg.a, sg.b})
          if (const std::uint32_t q = local.vertices[v].source_piece; q != none) {
            if (sp != none && sp != q) throw FastPathFailed{};
            sp = q;
          }
        if (sp == none)
          for (std::uint32_t q = 0; q < pieces.size() && sp == none; ++q)
            if (pieces[q].side == 0 && ((has_key(sg.a, pieces[q].key[0]) && has_key(sg.b, pieces[q].key[1])) ||
                                        (has_key(sg.a, pieces[q].key[1]) && has_key(sg.b, pieces[q].key[0]))))
              sp = q;
        if (sp == none) throw FastPathFailed{};
        const Piece& s = pieces[sp];
        auto along = [&](std::uint32_t v) {
          if (local.vertices[v].source_piece == sp) return local.vertices[v].source_t;
          if (has_key(v, s.key[0])) return 0.0;
          if (has_key(v, s.key[1])) return 1.0;
          throw FastPathFailed{};
        };
        const double ta = along(sg.a), tb = along(sg.b);
        const auto [us, ur] = crossing_parameters(s.x, r.x);
        if (!(us > std::min(ta, tb) && us < std::max(ta, tb) && ur > 0 && ur < 1)) throw FastPathFailed{};
        const auto v = static_cast<std::uint32_t>(local.vertices.size());
        LocalOverlay::Vertex cv{{0, 0}, 0, s.x[0] + us * (s.x[1] - s.x[0])};
        cv.target_piece = pi, cv.target_t = ur, cv.source_piece = sp, cv.source_t = us;
        local.vertices.push_back(cv);
        ++local.crossings;
        sg.cuts.push_back({(us - ta) / (tb - ta), v});
        c.cuts.push_back({ur, v});
        turn.push_back(static_cast<std::int8_t>(o4));
      }
      refinement.push_back(std::move(c));
    }
    // Half-edges in twin pairs (2i, 2i + 1).
    he.clear();
    auto chain = [&](std::uint32_t a, std::uint32_t b, std::vector<std::pair<double, std::uint32_t>>& cuts, std::int32_t left, std::int32_t right,
                     bool boundary) {
      std::sort(cuts.begin(), cuts.end());
      std::uint32_t from = a;
      double last = 0;
      auto edge = [&](std::uint32_t to) {
        he.push_back({from, to, left, false});
        he.push_back({to, from, boundary ? -2 : right, boundary});
        from = to;
      };
      for (const auto& [u, v] : cuts) {
        if (!(u > last && u < 1)) throw FastPathFailed{};  // two crossings at one point
        last = u;
        edge(v);
      }
      edge(b);
    };
    for (Seg& sg : segs) chain(sg.a, sg.b, sg.cuts, sg.left, sg.right, sg.right == -2);
    for (Cut& c : refinement) chain(c.a, c.b, c.cuts, -2, -2, false);
    // Each vertex's outgoing half-edges, counter-clockwise.
    verts.clear();
    for (const HalfEdge& h : he) verts.push_back(h.from);
    std::sort(verts.begin(), verts.end());
    verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
    auto index_of = [&](std::uint32_t v) { return static_cast<std::uint32_t>(std::lower_bound(verts.begin(), verts.end(), v) - verts.begin()); };
    first.assign(verts.size() + 1, 0);
    for (const HalfEdge& h : he) ++first[index_of(h.from) + 1];
    for (std::size_t i = 0; i < verts.size(); ++i) first[i + 1] += first[i];
    outgoing.resize(he.size());
    {
      std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
      for (std::uint32_t h = 0; h < he.size(); ++h) outgoing[fill[index_of(he[h].from)]++] = h;
    }
    position.resize(he.size());
    for (std::uint32_t i = 0; i < verts.size(); ++i) {
      auto* b = outgoing.data() + first[i];
      auto* e = outgoing.data() + first[i + 1];
      const std::uint32_t v = verts[i];
      if (v >= first_crossing) {
        // A new crossing: along its wall both ways and its refinement edge both ways.
        if (e - b != 4) throw FastPathFailed{};
        std::uint32_t wf = none, wb = none, rf = none, rb = none;
        for (auto* q = b; q != e; ++q) {  // even: along a -> b (see chain)
          const bool wall = he[*q].wall != -2;
          ((*q & 1u) == 0 ? (wall ? wf : rf) : (wall ? wb : rb)) = *q;
        }
        if (wf == none || wb == none || rf == none || rb == none) throw FastPathFailed{};
        const bool ccw = turn[v - first_crossing] > 0;
        b[0] = wf, b[1] = ccw ? rf : rb, b[2] = wb, b[3] = ccw ? rb : rf;
      } else {
        sort_counter_clockwise(X(v), b, e, [&](std::uint32_t h) { return X(he[h].to); });
      }
      for (auto* q = b; q != e; ++q) position[*q] = static_cast<std::uint32_t>(q - b);
    }
    // Faces to the left of each half-edge; those outside the cell are not kept.
    trace_faces(
        he.size(), [&](std::uint32_t h) { return he[h].outside; }, [&](std::uint32_t h) { return index_of(he[h].to); }, first, outgoing,
        position, face_of, face_begin, face_edges);
    const std::size_t nf = face_begin.size() - 1;
    // Source labels from the walls, then across the refinement edges.
    label.assign(nf, -2);
    queue.clear();
    for (std::uint32_t fi = 0; fi < nf; ++fi) {
      for (std::uint32_t q = face_begin[fi]; q < face_begin[fi + 1]; ++q) {
        const std::int32_t w = he[face_edges[q]].wall;
        if (w == -2) continue;
        if (w < 0 || (label[fi] != -2 && label[fi] != w)) throw FastPathFailed{};
        label[fi] = w;
      }
      if (label[fi] != -2) queue.push_back(fi);
    }
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const std::uint32_t fi = queue[qi];
      for (std::uint32_t q = face_begin[fi]; q < face_begin[fi + 1]; ++q) {
        const std::uint32_t h = face_edges[q];
        if (he[h].wall != -2) continue;
        const std::uint32_t g = face_of[h ^ 1u];
        if (g >= nf) continue;
        if (label[g] == -2) {
          label[g] = label[fi];
          queue.push_back(g);
        } else if (label[g] != label[fi]) {
          throw FastPathFailed{};
        }
      }
    }
    for (std::uint32_t i : region) drop[i] = 1;
    for (std::size_t fi = 0; fi < nf; ++fi) {
      if (label[fi] < 0) throw FastPathFailed{};
      scratch.poly.clear();
      for (std::uint32_t q = face_begin[fi]; q < face_begin[fi + 1]; ++q) scratch.poly.push_back(he[face_edges[q]].from);
      triangulate_polygon(f, local, {label[fi], static_cast<std::int32_t>(tf)}, scratch);
      drop.resize(local.faces.size(), 0);
    }
  }
  std::size_t keep = 0;
  for (std::size_t i = 0; i < local.faces.size(); ++i)
    if (!drop[i]) {
      local.faces[keep] = local.faces[i], local.labels[keep] = local.labels[i], local.folds[keep] = local.folds[i];
      ++keep;
    }
  local.faces.resize(keep), local.labels.resize(keep), local.folds.resize(keep);
}

void Overlay::build_locator(std::uint32_t f) {
  Locator& l = locator_;
  l.tri = region_tris_[f];
  l.across.assign(l.tri.size(), {none, none, none});
  l.hint = 0;
  const auto& te = c_.target;
  for (std::uint32_t i = 0; i < l.tri.size(); ++i) local_of_[l.tri[i]] = i;
  for (std::uint32_t i = 0; i < l.tri.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (const std::uint32_t o = across_[3 * l.tri[i] + k]; o != none && te.region[o] == f) l.across[i][k] = local_of_[o];
  l.by_parent = l.tri;
  std::stable_sort(l.by_parent.begin(), l.by_parent.end(), [&](std::uint32_t a, std::uint32_t b) { return te.parent[a] < te.parent[b]; });
  // The grid: per cell, the smallest triangle that covers it (a crowded cell starts in its crowd).
  l.k = std::clamp<std::uint32_t>(static_cast<std::uint32_t>(std::sqrt(double(l.tri.size()))), 1, 1024);
  l.start.assign(std::size_t(l.k) * l.k, none);
  l.xy.resize(l.tri.size());
  std::vector<double> area(l.start.size(), HUGE_VAL);
  for (std::uint32_t i = 0; i < l.tri.size(); ++i) {
    const Vec2 p[3] = {target_xy(l.tri[i], 0), target_xy(l.tri[i], 1), target_xy(l.tri[i], 2)};
    l.xy[i] = {p[0], p[1], p[2]};
    const double a = std::abs(cross(p[1] - p[0], p[2] - p[0]));
    for_each_covered_cell(std::span<const Vec2>(p, 3), l.k, 0.0, [&](std::uint32_t ci, std::uint32_t cj) {
      const std::size_t c = std::size_t(ci) * l.k + cj;
      if (a < area[c]) area[c] = a, l.start[c] = i;
    });
  }
}

// The overlay of base face f with the target faces' edges as walls; where the target's piecewise
// linear map folds a metamesh face in its target face (it bends at refinement edges the face
// spans), those target faces' refinement edges are added as constraints and the face is redone;
// after three rounds, all of them (every face then lies in one refined triangle).
void Overlay::overlay_face(std::uint32_t f, Metamesh& m) {
  build_locator(f);
  std::vector<Piece> pieces = pieces_[f];
  local_pieces_ = &pieces;
  std::vector<std::pair<std::uint64_t, Vec2>> points = points_[f];
  std::vector<char> added(interior_[f].size(), 0);
  auto overlay = [&] {
    if (options_.direct) try {
        return overlay_direct(f, pieces, points);
      } catch (const FastPathFailed&) {
      }
    ++triangulated_overlays_;
    try {
      return overlay_local<Fast>(f, pieces, points, false);
    } catch (const FastPathFailed&) {
      ++exact_faces_;
      return overlay_local<Exact>(f, pieces, points, true);
    }
  };
  auto add_cells = [&](auto&& wanted) {
    bool any = false;
    for (std::size_t i = 0; i < interior_[f].size(); ++i)
      if (!added[i] && wanted(interior_[f][i].first)) {
        const Piece& p = interior_[f][i].second;
        pieces.push_back(p);
        points.push_back({p.key[0], p.x[0]});
        points.push_back({p.key[1], p.x[1]});
        added[i] = 1, any = true;
      }
    return any;
  };
  LocalOverlay local = overlay();
  std::vector<std::uint32_t> folded;
  // Folded cells of the direct overlay: cut by their refinement edges in place (refine_cells), the
  // rest of the overlay kept; else, or when that fails, the whole face again with them.
  if (local.inputs > 0 && folds_in_target(f, local, folded)) {
    std::sort(folded.begin(), folded.end());
    folded.erase(std::unique(folded.begin(), folded.end()), folded.end());
    std::vector<std::pair<std::uint32_t, std::uint32_t>> added_pieces;  // (piece, its cell)
    add_cells([&](std::uint32_t c) {
      if (!std::binary_search(folded.begin(), folded.end(), c)) return false;
      added_pieces.push_back({static_cast<std::uint32_t>(pieces.size()), c});  // (pushed next)
      return true;
    });
    if (!added_pieces.empty()) {
      try {
        LocalOverlay refined = local;
        refine_cells(f, pieces, added_pieces, refined, folded);
        std::vector<std::uint32_t> still;
        if (folds_in_target(f, refined, still)) throw FastPathFailed{};
        local = std::move(refined);
        refined_cells_ += folded.size();
      } catch (const FastPathFailed&) {
        local = overlay();
        ++redone_;
      }
    }
  }
  for (int round = 0; folds_in_target(f, local, folded); ++round) {
    std::sort(folded.begin(), folded.end());
    const bool any = round < 3 ? add_cells([&](std::uint32_t c) { return std::binary_search(folded.begin(), folded.end(), c); })
                               : add_cells([](std::uint32_t) { return true; });
    if (!any) break;  // nothing left to add: the certificate will tell
    local = overlay();
    ++redone_;
  }
  commit(f, local, m);
}

Vec3 Overlay::local_target_weights(std::uint32_t f, const LocalOverlay& local, std::size_t i, std::uint32_t tf) const {
  const auto& v = local.vertices[i];
  if (v.weights_face != tf) {
    const Vec3* w = nullptr;
    if (v.target_piece != none) w = crossing_target_weights((*local_pieces_)[v.target_piece], v.target_t, tf, v.weights);
    else if (v.target_end != none) w = crossing_target_weights((*local_pieces_)[v.target_end / 2], double(v.target_end % 2), tf, v.weights);
    if (!w) v.weights = target_weights(f, tf, v.x);
    v.weights_face = tf;
  }
  return v.weights;
}

// A point at parameter t along a target piece (a refined edge a -> b), in target face tf (a face
// on either side): its corners' weights there, interpolated. nullptr when tf is on neither side.
const Vec3* Overlay::crossing_target_weights(const Piece& p, double t, std::uint32_t tf, Vec3& out) const {
  const auto& te = c_.target;
  const std::uint32_t a = static_cast<std::uint32_t>(p.key[0] & ((std::uint64_t(1) << 62) - 1)),
                      b = static_cast<std::uint32_t>(p.key[1] & ((std::uint64_t(1) << 62) - 1));
  for (const std::uint32_t g : p.refined) {
    if (g == none || te.parent[g] != tf) continue;
    const auto& r = te.faces[g];
    const int ca = r[0] == a ? 0 : r[1] == a ? 1 : r[2] == a ? 2 : -1, cb = r[0] == b ? 0 : r[1] == b ? 1 : r[2] == b ? 2 : -1;
    if (ca < 0 || cb < 0) continue;
    out = clamp_normalize((1 - t) * te.parent_bary[g][ca] + t * te.parent_bary[g][cb]);
    return &out;
  }
  return nullptr;
}

// The weights (w1, w2) in target face tf of vertex i of a local overlay.
Vec2 Overlay::target_uv(std::uint32_t f, const LocalOverlay& local, std::uint32_t i, std::uint32_t tf) const {
  const auto& v = local.vertices[i];
  for (int j = 0; j < v.keys; ++j) {
    const std::uint64_t kind = v.key[j] >> 62, idx = v.key[j] & ((std::uint64_t(1) << 62) - 1);
    if (kind == 1 && idx < t_.positions.size()) {  // a target vertex: a corner of tf
      const auto& tv = target_fv_[tf];
      return {tv[1].idx == idx ? 1.0 : 0.0, tv[2].idx == idx ? 1.0 : 0.0};
    }
  }
  const Vec3 b = local_target_weights(f, local, i, tf);
  return {b.y, b.z};
}

// Folded, or flat: all three on one target edge where its polyline bends in the base face (a
// refinement vertex on the edge), which rounds either way in 3D.
bool Overlay::folds(Vec2 a, Vec2 b, Vec2 c) const {
  return target_sign_ * orient2d(a, b, c) <= 0 || target_sign_ * cross(b - a, c - a) <= 1e-13;
}

// Whether a face of the local overlay is folded (or flat) in its target face at the target points
// its vertices will get; `cells` gets those target faces.
bool Overlay::folds_in_target(std::uint32_t f, const LocalOverlay& local, std::vector<std::uint32_t>& cells) const {
  cells.clear();
  if (local.folds.size() == local.faces.size()) {  // tested by the overlay already
    for (std::size_t i = 0; i < local.faces.size(); ++i)
      if (local.folds[i]) cells.push_back(static_cast<std::uint32_t>(local.labels[i][1]));
    return !cells.empty();
  }
  for (std::size_t i = 0; i < local.faces.size(); ++i) {
    const auto tf = static_cast<std::uint32_t>(local.labels[i][1]);
    const auto& c = local.faces[i];
    if (folds(target_uv(f, local, c[0], tf), target_uv(f, local, c[1], tf), target_uv(f, local, c[2], tf))) cells.push_back(tf);
  }
  return !cells.empty();
}

// Metamesh ids for the vertices of one face's overlay (input points keep the id they got in a
// neighbouring face), their points on both inputs, and the faces.
void Overlay::commit(std::uint32_t f, const LocalOverlay& local, Metamesh& m) {
  std::vector<std::uint32_t> id(local.vertices.size());
  for (std::size_t i = 0; i < local.vertices.size(); ++i) {
    const auto& v = local.vertices[i];
    std::int32_t known = -1;
    for (int k = 0; k < v.keys; ++k) {
      const std::int32_t x = id_of(v.key[k]);
      if (x >= 0 && known >= 0 && x != known) throw InvariantError("metamesh: one point has two identities in base face " + std::to_string(f));
      if (x >= 0) known = x;
    }
    if (known < 0) {
      known = static_cast<std::int32_t>(m.source_position.size());
      m.source_position.emplace_back(), m.target_position.emplace_back(), m.source_point.emplace_back(), m.target_point.emplace_back();
      m.source_vertex.push_back(-1), m.target_vertex.push_back(-1);
      done_.push_back(0);
      if (v.keys == 0) ++intersections_;
    }
    id[i] = static_cast<std::uint32_t>(known);
    for (int k = 0; k < v.keys; ++k) {
      set_id(v.key[k], known);
      const std::uint64_t kind = v.key[k] >> 62, idx = v.key[k] & ((std::uint64_t(1) << 62) - 1);
      if (kind == 0) m.source_vertex[id[i]] = static_cast<std::int32_t>(idx);
      if (kind == 1 && idx < t_.positions.size()) m.target_vertex[id[i]] = static_cast<std::int32_t>(idx);
    }
  }
  for (std::size_t fi = 0; fi < local.faces.size(); ++fi) {
    const std::int32_t sl = local.labels[fi][0], tl = local.labels[fi][1];
    std::array<std::uint32_t, 3> tri;
    for (int k = 0; k < 3; ++k) tri[k] = id[local.faces[fi][k]];
    m.faces.push_back(tri);
    m.source_face.push_back(static_cast<std::uint32_t>(sl));
    m.target_face.push_back(static_cast<std::uint32_t>(tl));
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = tri[k];
      if (done_[v]) continue;
      done_[v] = 1;
      const Vec2 x = local.vertices[local.faces[fi][k]].x;
      // Source side.
      const Face sf(static_cast<std::uint32_t>(sl));
      const auto& sv = source_fv_[sf.idx];
      if (m.source_vertex[v] >= 0) {
        const auto u = static_cast<std::uint32_t>(m.source_vertex[v]);
        m.source_point[v] = {sf.idx, {sv[0].idx == u ? 1.0 : 0.0, sv[1].idx == u ? 1.0 : 0.0, sv[2].idx == u ? 1.0 : 0.0}};
        m.source_position[v] = s_.positions[u];
      } else if (const auto& lv = local.vertices[local.faces[fi][k]]; lv.source_piece != none && on_edge_weights((*local_pieces_)[lv.source_piece], lv.source_t, sv, m.source_point[v].bary)) {
        // A crossing: on its fine edge, at the parameter along it.
        const Vec3 w = m.source_point[v].bary;
        m.source_point[v].face = sf.idx;
        m.source_position[v] = weighted_point(s_.positions[sv[0].idx], s_.positions[sv[1].idx], s_.positions[sv[2].idx], w, source_thin_[sf.idx], across_points(s_, source_across_[sf.idx]));
      } else {
        Vec2 corner[3];
        bool found = false;
        for (const auto& e : index_.charts(sf.idx))
          if (e.base_face == f) {
            for (int j = 0; j < 3; ++j) corner[j] = belongs(loc_[sv[j].idx], f) ? coords(loc_[sv[j].idx], f) : e.corner[j];
            found = true;
          }
        if (!found) throw InvariantError("metamesh: a source triangle has no chart in its base face");
        const Vec3 w = clamp_normalize(barycentric_weights(x, corner[0], corner[1], corner[2]));
        m.source_point[v] = {sf.idx, w};
        m.source_position[v] = weighted_point(s_.positions[sv[0].idx], s_.positions[sv[1].idx], s_.positions[sv[2].idx], w, source_thin_[sf.idx], across_points(s_, source_across_[sf.idx]));
      }
      // Target side.
      const Face pf(static_cast<std::uint32_t>(tl));
      const auto& tv = target_fv_[pf.idx];
      Vec3 w;
      if (m.target_vertex[v] >= 0) {
        const auto r = static_cast<std::uint32_t>(m.target_vertex[v]);
        w = {tv[0].idx == r ? 1.0 : 0.0, tv[1].idx == r ? 1.0 : 0.0, tv[2].idx == r ? 1.0 : 0.0};
        m.target_position[v] = t_.positions[r];
      } else {
        w = local_target_weights(f, local, local.faces[fi][k], pf.idx);
        m.target_position[v] = weighted_point(t_.positions[tv[0].idx], t_.positions[tv[1].idx], t_.positions[tv[2].idx], w, target_thin_[pf.idx], across_points(t_, target_across_[pf.idx]));
      }
      m.target_point[v] = {pf.idx, w};
      if (m.source_vertex[v] >= 0 && m.target_vertex[v] >= 0) ++coincident_;
    }
  }
}

Metamesh Overlay::run(MetameshStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& base = param_.base;
  const std::size_t nb = base.faces.size();
  for (const auto& bf : base.faces)
    for (int k = 0; k < 3; ++k) base_edge_.emplace(edge_key(bf[k], bf[(k + 1) % 3]), static_cast<std::uint32_t>(base_edge_.size()));
  if (base_edge_.size() >= (1u << 24) || s_.topology.n_edges() >= (std::size_t(1) << 38))
    throw InputError("metamesh: the base domain is too large");
  source_id_.assign(s_.positions.size(), -1);
  refined_id_.assign(c_.target.position.size(), -1);
  for (const auto& [mesh, fv] : {std::pair{&s_, &source_fv_}, std::pair{&t_, &target_fv_}}) {
    fv->resize(mesh->topology.n_faces());
    for (Face f : mesh->topology.faces()) (*fv)[f.idx] = mesh->topology.face_vertices(f);
  }
  for (const auto& [mesh, thin, across] : {std::tuple{&s_, &source_thin_, &source_across_}, std::tuple{&t_, &target_thin_, &target_across_}}) {
    const auto& topo = mesh->topology;
    std::vector<char> sliver(topo.n_faces());
    for (Face f : topo.faces()) {
      const auto v = topo.face_vertices(f);
      const Vec3 a = mesh->positions[v[0].idx], b = mesh->positions[v[1].idx], c = mesh->positions[v[2].idx];
      sliver[f.idx] = is_sliver(a, b, c);
    }
    thin->assign(topo.n_faces(), {0, 0, 0});
    across->assign(topo.n_faces(), {-1, -1, -1});
    for (Face f : topo.faces()) {
      const auto v = topo.face_vertices(f);
      Halfedge h = topo.halfedge(f);
      for (int k = 0; k < 3; ++k, h = topo.next(h)) {
        const Halfedge oh = HalfedgeMesh::opposite(h);
        const Face o = topo.face(oh);
        const bool t = sliver[f.idx] || (o.valid() && sliver[o.idx]);
        for (int i = 0; i < 3; ++i)  // (the corner opposite h)
          if (v[i] != topo.from_vertex(h) && v[i] != topo.to_vertex(h)) {
            (*thin)[f.idx][i] = t;
            if (o.valid()) (*across)[f.idx][i] = static_cast<std::int32_t>(topo.to_vertex(topo.next(oh)).idx);
          }
      }
    }
  }
  pieces_.assign(nb, {});
  interior_.assign(nb, {});
  region_tris_.assign(nb, {});
  points_.assign(nb, {});
  locate_sources();
  source_pieces();
  target_pieces();
  Metamesh m;
  // Room for the size the crossing estimate predicts and a margin (similar pairs come within 1.12
  // of it): growing these arrays by doubling touched twice the memory, and fresh pages cost their
  // zeroing.
  const std::size_t estimate = crossing_estimate_faces(s_.topology.n_faces(), t_.topology.n_faces());
  const std::size_t faces = estimate + estimate / 4, vertices = faces / 2 + 64;
  m.faces.reserve(faces), m.source_face.reserve(faces), m.target_face.reserve(faces);
  m.source_position.reserve(vertices), m.target_position.reserve(vertices), m.source_point.reserve(vertices);
  m.target_point.reserve(vertices), m.source_vertex.reserve(vertices), m.target_vertex.reserve(vertices);
  done_.reserve(vertices);
  for (std::uint32_t f = 0; f < nb; ++f) {
    overlay_face(f, m);
    pieces_[f] = {}, points_[f] = {}, interior_[f] = {}, region_tris_[f] = {};
    if (options_.max_faces && m.faces.size() > options_.max_faces)
      throw MetameshTooLarge("metamesh: past " + std::to_string(options_.max_faces) + " faces after " + std::to_string(f + 1) + " of " +
                             std::to_string(nb) + " base faces (the estimate " + std::to_string(estimate) + ")");
    if (options_.on_progress && (f % 64 == 0 || f + 1 == nb)) options_.on_progress(double(f + 1) / double(nb));
  }
  for (std::size_t v = 0; v < s_.positions.size(); ++v)
    if (source_id_[v] < 0) throw SolverError("metamesh: source vertex " + std::to_string(v) + " was lost in the overlay");
  for (std::size_t v = 0; v < t_.positions.size(); ++v)
    if (refined_id_[v] < 0) throw SolverError("metamesh: target vertex " + std::to_string(v) + " was lost in the overlay");
  if (stats) {
    stats->intersections = intersections_;
    stats->coincident = coincident_;
    stats->exact_faces = exact_faces_;
    stats->triangulated_overlays = triangulated_overlays_;
    stats->redone_faces = redone_;
    stats->refined_cells = refined_cells_;
    stats->reused_source_index = !own_index_;
    stats->estimate_faces = estimate;
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return m;
}

// Keeps the faces i for which corners(i, f) is true, with the corners f it sets (in order; it may
// read m.faces[i], which is not yet overwritten).
template <class Fn>
void keep_faces(Metamesh& m, Fn&& corners) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    std::array<std::uint32_t, 3> f;
    if (!corners(i, f)) continue;
    m.faces[out] = f, m.source_face[out] = m.source_face[i], m.target_face[out] = m.target_face[i];
    ++out;
  }
  m.faces.resize(out), m.source_face.resize(out), m.target_face.resize(out);
}

// Moves vertex v's data to id[v] (the kept vertices, numbered in order; -1: dropped), `count` kept.
void keep_vertices(Metamesh& m, const std::vector<std::int32_t>& id, std::uint32_t count) {
  for (std::uint32_t v = 0; v < id.size(); ++v) {
    if (id[v] < 0) continue;
    const auto j = static_cast<std::size_t>(id[v]);
    m.source_position[j] = m.source_position[v], m.target_position[j] = m.target_position[v];
    m.source_point[j] = m.source_point[v], m.target_point[j] = m.target_point[v];
    m.source_vertex[j] = m.source_vertex[v], m.target_vertex[j] = m.target_vertex[v];
  }
  m.source_position.resize(count), m.target_position.resize(count), m.source_point.resize(count), m.target_point.resize(count);
  m.source_vertex.resize(count), m.target_vertex.resize(count);
}

// Welds the edges `weld(i, k, ls, lt)` picks — face i's edge from corner k, of length ls at P_s
// and lt at P_t: a class keeps its source vertex's P_s and its target vertex's P_t (at most one of
// each), faces that collapse are dropped. Returns the vertices joined.
template <class Weld>
std::size_t weld_edges(Metamesh& m, Weld&& weld) {
  const std::size_t n = m.source_position.size();
  std::vector<std::uint32_t> parent(n);
  for (std::uint32_t v = 0; v < n; ++v) parent[v] = v;
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  std::size_t welded = 0;
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const auto& f = m.faces[i];
    double ls[3], lt[3];
    for (int k = 0; k < 3; ++k) {
      ls[k] = norm(m.source_position[f[k]] - m.source_position[f[(k + 1) % 3]]);
      lt[k] = norm(m.target_position[f[k]] - m.target_position[f[(k + 1) % 3]]);
    }
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = find(f[k]), b = find(f[(k + 1) % 3]);
      if (a == b || !weld(i, k, ls, lt)) continue;
      if ((m.source_vertex[a] >= 0 && m.source_vertex[b] >= 0) || (m.target_vertex[a] >= 0 && m.target_vertex[b] >= 0)) continue;
      // b joins a; a takes b's input identities and their exact positions.
      if (m.source_vertex[b] >= 0)
        m.source_vertex[a] = m.source_vertex[b], m.source_position[a] = m.source_position[b], m.source_point[a] = m.source_point[b];
      if (m.target_vertex[b] >= 0)
        m.target_vertex[a] = m.target_vertex[b], m.target_position[a] = m.target_position[b], m.target_point[a] = m.target_point[b];
      parent[b] = a;
      ++welded;
    }
  }
  if (!welded) return 0;
  // Compact: faces on the representatives, collapsed faces dropped, vertices renumbered.
  std::vector<std::int32_t> id(n, -1);
  std::uint32_t next = 0;
  for (std::uint32_t v = 0; v < n; ++v)
    if (find(v) == v) id[v] = static_cast<std::int32_t>(next++);
  keep_faces(m, [&](std::size_t i, std::array<std::uint32_t, 3>& f) {
    for (int k = 0; k < 3; ++k) f[k] = static_cast<std::uint32_t>(id[find(m.faces[i][k])]);
    return f[0] != f[1] && f[1] != f[2] && f[2] != f[0];
  });
  keep_vertices(m, id, next);
  return welded;
}

// Vertices of the exact overlay can be closer than double precision can tell apart (a target
// vertex the map puts within 1e-16 of a source vertex or edge: common when the two meshes share
// vertices). Their faces are exact but round to zero or negative area. Weld every edge shorter than
// `rel` times the longest edge of a face it bounds (a needle's short edge) or `abs` times the
// bounding box diagonal (below the precision of the coordinates), on both sides.
std::size_t weld_short_edges(const Mesh& s, const Mesh& t, Metamesh& m, double rel, double abs) {
  const auto bs = s.bounding_box(), bt = t.bounding_box();
  const double ds = abs * norm(bs.max - bs.min), dt = abs * norm(bt.max - bt.min);
  return weld_edges(m, [&](std::size_t, int k, const double (&ls)[3], const double (&lt)[3]) {
    const double ms = std::max({ls[0], ls[1], ls[2]}), mt = std::max({lt[0], lt[1], lt[2]});
    return ls[k] <= std::max(rel * ms, ds) && lt[k] <= std::max(rel * mt, dt);
  });
}

// Whether each face `among` those marked is not positive in its input face on one side, judged as
// the certificate judges it: its corners in the input face's frame, the sign of their exact
// orientation against the side's (`want`: -1 on a target oriented opposite to the source).
std::vector<char> not_positive(const Mesh& in, const std::vector<Vec3>& pos, const Metamesh& m, const std::vector<std::uint32_t>& face_of,
                               const std::vector<char>& among, int want) {
  std::vector<char> bad(m.faces.size(), 0);
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    if (!among[i]) continue;
    const auto v = in.topology.face_vertices(Face(face_of[i]));
    const InputFaceFrame frame = input_face_frame(in.positions[v[0].idx], in.positions[v[1].idx], in.positions[v[2].idx]);
    if (frame.degenerate) continue;  // not this repair's to judge
    const auto& f = m.faces[i];
    bad[i] = orient2d(frame.project(pos[f[0]]), frame.project(pos[f[1]]), frame.project(pos[f[2]])) != want;
  }
  return bad;
}

// The exact overlay can hold faces whose corners are distinct but closer than their doubles can
// orient: crossings 2.5e-14 apart on one side and 3e-12 on the other, where the map passes that
// close to a vertex. The global weld leaves them (such edges are not below rounding on both
// sides), and they are thin on both sides, so no needle flip turns them. Weld the shortest edge of
// each face that is not positive on a side when on both sides that edge is below a quarter of the
// certificate's tolerance relative to its input face's longest edge: moving a corner that far
// keeps the faces at it inside their input faces (the certificate checks that, and the areas,
// independently).
std::size_t weld_unorientable(const Mesh& s, const Mesh& t, Metamesh& m, int target_sign) {
  constexpr double kWeldable = kCertificateTolerance / 4;
  // Only faces with an edge that short on both sides can be welded (an input face's longest edge
  // is at most the bounding box's diagonal): the orientations are judged for them alone.
  const double ls_max = kWeldable * s.bounding_box().diagonal(), lt_max = kWeldable * t.bounding_box().diagonal();
  std::vector<char> candidate(m.faces.size(), 0);
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const auto& f = m.faces[i];
    for (int k = 0; k < 3 && !candidate[i]; ++k)
      candidate[i] = squared_norm(m.source_position[f[k]] - m.source_position[f[(k + 1) % 3]]) <= ls_max * ls_max &&
                     squared_norm(m.target_position[f[k]] - m.target_position[f[(k + 1) % 3]]) <= lt_max * lt_max;
  }
  const std::vector<char> bad_s = not_positive(s, m.source_position, m, m.source_face, candidate, 1),
                          bad_t = not_positive(t, m.target_position, m, m.target_face, candidate, target_sign);
  if (std::find(bad_s.begin(), bad_s.end(), 1) == bad_s.end() && std::find(bad_t.begin(), bad_t.end(), 1) == bad_t.end()) return 0;
  auto scale = [](const Mesh& in, std::uint32_t f) {
    const auto v = in.topology.face_vertices(Face(f));
    const Vec3 a = in.positions[v[0].idx], b = in.positions[v[1].idx], c = in.positions[v[2].idx];
    return std::max({norm(b - a), norm(c - b), norm(a - c)});
  };
  return weld_edges(m, [&](std::size_t i, int k, const double (&ls)[3], const double (&lt)[3]) {
    if (!bad_s[i] && !bad_t[i]) return false;
    // The shortest edge by the larger of its two relative lengths.
    const double ss = scale(s, m.source_face[i]), st = scale(t, m.target_face[i]);
    double rel[3];
    for (int j = 0; j < 3; ++j) rel[j] = std::max(ls[j] / ss, lt[j] / st);
    const int shortest = int(std::min_element(rel, rel + 3) - rel);
    return k == shortest && rel[k] <= kWeldable;
  });
}

// Welding can fold a sliver strip onto itself: two faces on the same three vertices with opposite
// orientations (a flap, both of area below rounding), glued into the surface along an edge that
// then has four faces. Remove both when that leaves no input vertex out of every face; vertices
// left in no face (crossings only) are dropped. Returns the flaps removed. The certificate checks
// the result independently.
std::size_t remove_flaps(Metamesh& m) {
  // A flap's faces are thin at P_s: only those are candidates.
  auto thin = [&](const std::array<std::uint32_t, 3>& f) {
    const Vec3 a = m.source_position[f[0]], b = m.source_position[f[1]], c = m.source_position[f[2]];
    const double l2 = std::max({dot(b - a, b - a), dot(c - b, c - b), dot(a - c, a - c)});
    return norm(cross(b - a, c - a)) <= 1e-12 * l2;
  };
  auto sorted = [](std::array<std::uint32_t, 3> f) {
    std::sort(f.begin(), f.end());
    return f;
  };
  struct TripleHash {
    std::size_t operator()(const std::array<std::uint32_t, 3>& f) const {
      return std::hash<std::uint64_t>{}((std::uint64_t(f[0]) << 32 | f[1]) * 0x9E3779B97F4A7C15ull ^ f[2]);
    }
  };
  std::unordered_map<std::array<std::uint32_t, 3>, std::uint32_t, TripleHash> first;  // sorted corners -> face
  std::vector<std::uint32_t> uses(m.source_position.size(), 0);
  for (const auto& f : m.faces)
    for (std::uint32_t v : f) ++uses[v];
  std::vector<char> drop(m.faces.size(), 0);
  std::size_t flaps = 0;
  for (std::uint32_t i = 0; i < m.faces.size(); ++i) {
    if (!thin(m.faces[i])) continue;
    const auto [it, fresh] = first.emplace(sorted(m.faces[i]), i);
    if (fresh) continue;
    const std::uint32_t j = it->second;
    if (drop[j]) continue;
    // Opposite orientation: g is f with two corners swapped.
    const auto& f = m.faces[i];
    const auto& g = m.faces[j];
    const int k = int(std::find(g.begin(), g.end(), f[0]) - g.begin());
    if (g[(k + 1) % 3] == f[1]) continue;  // the same orientation: not a flap
    bool keeps_inputs = true;
    for (std::uint32_t v : f)
      if (uses[v] == 2 && (m.source_vertex[v] >= 0 || m.target_vertex[v] >= 0)) keeps_inputs = false;
    if (!keeps_inputs) continue;
    drop[i] = drop[j] = 1;
    for (std::uint32_t v : f) uses[v] -= 2;
    ++flaps;
  }
  if (!flaps) return 0;
  std::vector<std::int32_t> id(uses.size(), -1);
  std::uint32_t next = 0;
  for (std::uint32_t v = 0; v < uses.size(); ++v)
    if (uses[v]) id[v] = static_cast<std::int32_t>(next++);
  keep_faces(m, [&](std::size_t i, std::array<std::uint32_t, 3>& f) {
    for (int k = 0; k < 3; ++k) f[k] = static_cast<std::uint32_t>(id[m.faces[i][k]]);
    return !drop[i];
  });
  keep_vertices(m, id, next);
  return flaps;
}

// A needle (a, b, x) whose apex x lies within rounding of its long edge ab on one side (height
// below 1e-12 of |ab|, x between a and b) is exact but its doubles can have either orientation.
// Flip ab: (a, b, x) + (b, a, y) become (x, a, y) + (x, y, b). On a side where it is a needle both
// new faces lie in the neighbour's input face (ab is an edge of it and x is within rounding of
// ab); on a side where it is not, the two old faces must share their input face and both new faces
// must be positive in it (against the side's orientation: `target_sign`). Returns the flips made.
std::size_t flip_needles(const Mesh& source, const Mesh& target, Metamesh& m, int target_sign) {
  auto key = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; };
  auto needle = [](Vec3 a, Vec3 b, Vec3 x) {
    const Vec3 ab = b - a, ax = x - a;
    const double l2 = dot(ab, ab), along = dot(ax, ab);
    return l2 > 0 && along > 0 && along < l2 && norm(cross(ab, ax)) <= 1e-12 * l2;
  };
  const std::vector<Vec3>* pos[2] = {&m.source_position, &m.target_position};
  std::vector<std::uint32_t>* face_in[2] = {&m.source_face, &m.target_face};
  const Mesh* in[2] = {&source, &target};
  auto is_needle = [&](int side, const std::array<std::uint32_t, 3>& f, int k) {
    const auto& p = *pos[side];
    return needle(p[f[k]], p[f[(k + 1) % 3]], p[f[(k + 2) % 3]]);
  };
  auto positive = [&](int side, std::uint32_t input_face, const std::array<std::uint32_t, 3>& f) {
    const auto v = in[side]->topology.face_vertices(Face(input_face));
    const auto& q = in[side]->positions;
    const Vec3 n = cross(q[v[1].idx] - q[v[0].idx], q[v[2].idx] - q[v[0].idx]);
    const auto& p = *pos[side];
    return (side == 0 ? 1 : target_sign) * dot(cross(p[f[1]] - p[f[0]], p[f[2]] - p[f[0]]), n) > 0;
  };
  // Needles are rare: the edge map covers only the faces at their vertices.
  std::vector<std::uint32_t> candidates;
  std::vector<char> near(m.source_position.size(), 0);
  for (std::uint32_t i = 0; i < m.faces.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (is_needle(0, m.faces[i], k) || is_needle(1, m.faces[i], k)) {
        candidates.push_back(i);
        for (std::uint32_t v : m.faces[i]) near[v] = 1;
        break;
      }
  if (candidates.empty()) return 0;
  std::unordered_map<std::uint64_t, std::uint32_t> face_of;  // directed edge -> face, near the needles
  for (std::uint32_t i = 0; i < m.faces.size(); ++i)
    if (near[m.faces[i][0]] || near[m.faces[i][1]] || near[m.faces[i][2]])
      for (int k = 0; k < 3; ++k) face_of[key(m.faces[i][k], m.faces[i][(k + 1) % 3])] = i;
  std::size_t flips = 0;
  for (std::uint32_t i : candidates)
    for (int k = 0; k < 3; ++k) {
      const auto f = m.faces[i];
      const std::uint32_t a = f[k], b = f[(k + 1) % 3], x = f[(k + 2) % 3];
      const bool thin[2] = {is_needle(0, f, k), is_needle(1, f, k)};
      if (!thin[0] && !thin[1]) continue;
      const auto it = face_of.find(key(b, a));
      if (it == face_of.end()) continue;
      const std::uint32_t j = it->second;
      const std::uint32_t y = m.faces[j][0] + m.faces[j][1] + m.faces[j][2] - a - b;
      if (y == x || face_of.count(key(x, y)) || face_of.count(key(y, x))) continue;
      const std::array<std::uint32_t, 3> fi{x, a, y}, fj{x, y, b};
      std::uint32_t take[2];
      bool ok = true;
      for (int side = 0; side < 2 && ok; ++side) {
        take[side] = (*face_in[side])[j];
        if (!thin[side]) ok = (*face_in[side])[i] == take[side];
        ok = ok && positive(side, take[side], fi) && positive(side, take[side], fj);
      }
      if (!ok) continue;
      for (const auto& g : {m.faces[i], m.faces[j]})
        for (int c = 0; c < 3; ++c) face_of.erase(key(g[c], g[(c + 1) % 3]));
      m.faces[i] = fi;
      m.faces[j] = fj;
      m.source_face[i] = m.source_face[j] = take[0];
      m.target_face[i] = m.target_face[j] = take[1];
      for (const std::uint32_t g : {i, j})
        for (int c = 0; c < 3; ++c) face_of[key(m.faces[g][c], m.faces[g][(c + 1) % 3])] = g;
      ++flips;
      break;
    }
  return flips;
}

}  // namespace

std::size_t crossing_estimate_faces(std::size_t source_faces, std::size_t target_faces) {
  const double ns = double(source_faces), nt = double(target_faces);
  return static_cast<std::size_t>(ns + nt + 2 * 3.3 * std::sqrt(ns * nt));
}

Metamesh build_metamesh(const Mesh& source, const Mesh& target, const Correspondence& c, MetameshStats* stats,
                        const MetameshOptions& options) {
  Overlay overlay(source, target, c, options);
  Metamesh m = overlay.run(stats);
  const std::size_t welded = weld_short_edges(source, target, m, 1e-10, 1e-13);
  const std::size_t flaps = welded ? remove_flaps(m) : 0;
  std::size_t flips = 0;
  auto flip_all = [&] {
    for (int pass = 0; pass < 8; ++pass) {  // a flip can leave a needle next to it
      const std::size_t made = flip_needles(source, target, m, overlay.target_sign());
      flips += made;
      if (!made) break;
    }
  };
  flip_all();
  const std::size_t unorientable = weld_unorientable(source, target, m, overlay.target_sign());
  const std::size_t more_flaps = unorientable ? remove_flaps(m) : 0;
  if (unorientable) flip_all();
  if (stats)
    stats->welded = welded + unorientable, stats->flaps_removed = flaps + more_flaps, stats->needles_flipped = flips,
    stats->unorientable_welded = unorientable;
  return m;
}

Metamesh swap_sides(Metamesh m) {
  std::swap(m.source_position, m.target_position);
  std::swap(m.source_point, m.target_point);
  std::swap(m.source_vertex, m.target_vertex);
  std::swap(m.source_face, m.target_face);
  return m;
}

}  // namespace meshmorph
