#include "closest_point.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <limits>
#include <vector>

namespace meshmorph::detail {

// A bounding volume hierarchy over the triangles: a box is split at the median centroid along the
// longest side of its centroids' box, down to leaves of at most kLeaf triangles, stored depth first
// (an inner node's first child follows it). A query visits the nearer child first and skips every
// box no nearer than the best point so far. Between equally near faces the lower face id wins,
// whatever the layout. (It replaced CGAL's AABB tree: with its generic point-triangle projection the
// closest-point queries were a fifth of the correspondence's time.)
struct ClosestPoint::Tree {
  static constexpr std::uint32_t kLeaf = 4;
  struct Node {
    Vec3 lo, hi;
    std::uint32_t second = 0;  // inner node: the second child's index
    std::uint32_t first = 0;   // leaf: its first triangle slot
    std::uint32_t count = 0;   // leaf: its number of triangles; 0 for an inner node
  };
  std::vector<Node> nodes;
  std::vector<std::uint32_t> face;          // triangle slot -> mesh face
  std::vector<std::uint32_t> slot;          // mesh face -> triangle slot
  std::vector<std::array<Vec3, 3>> corner;  // triangle slot -> its corners
  std::vector<Vec3> normal;                 // triangle slot -> its vector area (for the facing test)

  static double box_distance2(const Node& n, Vec3 q) {
    double d = 0;
    for (int k = 0; k < 3; ++k) {
      const double e = q[k] < n.lo[k] ? n.lo[k] - q[k] : q[k] > n.hi[k] ? q[k] - n.hi[k] : 0.0;
      d += e * e;
    }
    return d;
  }
  static bool box_overlaps(const Node& n, Vec3 lo, Vec3 hi) {
    for (int k = 0; k < 3; ++k)
      if (n.hi[k] < lo[k] || n.lo[k] > hi[k]) return false;
    return true;
  }
  // A triangle while the tree is built: its box, centroid and mesh face, together (the partitions
  // move them; reading them through the face ids was a cache miss per comparison).
  struct Item {
    Vec3 lo, hi, centroid;
    std::uint32_t face;
  };
  // The subtree over items [begin, end).
  std::uint32_t build(std::vector<Item>& items, std::uint32_t begin, std::uint32_t end);
};

namespace {

Vec3 min3(Vec3 a, Vec3 b) { return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)}; }
Vec3 max3(Vec3 a, Vec3 b) { return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)}; }

}  // namespace

std::uint32_t ClosestPoint::Tree::build(std::vector<Item>& items, std::uint32_t begin, std::uint32_t end) {
  const auto id = static_cast<std::uint32_t>(nodes.size());
  nodes.emplace_back();
  Vec3 lo = items[begin].lo, hi = items[begin].hi, clo = items[begin].centroid, chi = clo;
  for (std::uint32_t i = begin; i < end; ++i) {
    lo = min3(lo, items[i].lo), hi = max3(hi, items[i].hi);
    clo = min3(clo, items[i].centroid), chi = max3(chi, items[i].centroid);
  }
  nodes[id].lo = lo, nodes[id].hi = hi;
  if (end - begin <= kLeaf) {
    nodes[id].first = begin, nodes[id].count = end - begin;
    return id;
  }
  const Vec3 e = chi - clo;
  const int axis = e.x >= e.y && e.x >= e.z ? 0 : e.y >= e.z ? 1 : 2;
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(items.begin() + begin, items.begin() + mid, items.begin() + end, [&](const Item& a, const Item& b) {
    return a.centroid[axis] != b.centroid[axis] ? a.centroid[axis] < b.centroid[axis] : a.face < b.face;
  });
  build(items, begin, mid);
  const std::uint32_t second = build(items, mid, end);
  nodes[id].second = second;
  return id;
}

ClosestPoint::ClosestPoint(const Mesh& mesh) : mesh_(mesh), tree_(std::make_unique<Tree>()) {
  const std::size_t nf = mesh.topology.n_faces();
  std::vector<Tree::Item> items(nf);
  for (Face f : mesh.topology.faces()) {
    const auto c = mesh.topology.face_vertices(f);
    const Vec3 a = mesh.positions[c[0].idx], b = mesh.positions[c[1].idx], d = mesh.positions[c[2].idx];
    items[f.idx] = {min3(min3(a, b), d), max3(max3(a, b), d), (a + b + d) / 3.0, f.idx};
  }
  Tree& t = *tree_;
  t.nodes.reserve(2 * (nf / Tree::kLeaf + 1));
  if (nf > 0) t.build(items, 0, static_cast<std::uint32_t>(nf));
  t.face.resize(nf), t.corner.resize(nf), t.slot.resize(nf), t.normal.resize(nf);
  for (std::size_t i = 0; i < nf; ++i) {
    const Face f(items[i].face);
    const auto c = mesh.topology.face_vertices(f);
    t.face[i] = f.idx;
    t.corner[i] = {mesh.positions[c[0].idx], mesh.positions[c[1].idx], mesh.positions[c[2].idx]};
    t.slot[f.idx] = static_cast<std::uint32_t>(i);
    t.normal[i] = mesh.face_vector_area(f);
  }
  size_ = mesh.bounding_box().diagonal();
}

ClosestPoint::~ClosestPoint() = default;

SurfacePoint ClosestPoint::closest(Vec3 q, Vec3* position, std::uint32_t hint) const {
  const Tree& t = *tree_;
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t best_face = ~0u;
  Vec3 best_w{1, 0, 0}, best_x = q;
  if (hint < t.slot.size()) {  // a bound to prune with from the start; every box within it is still visited
    const auto& c = t.corner[t.slot[hint]];
    best_w = closest_weights(q, c[0], c[1], c[2]);
    best_x = best_w.x * c[0] + best_w.y * c[1] + best_w.z * c[2];
    best = squared_norm(best_x - q), best_face = hint;
  }
  std::uint32_t stack[64];
  double stack_d[64];
  int top = 0;
  if (!t.nodes.empty()) stack[top] = 0, stack_d[top++] = Tree::box_distance2(t.nodes[0], q);
  while (top > 0) {
    --top;
    if (stack_d[top] > best) continue;
    const std::uint32_t id = stack[top];
    const Tree::Node& n = t.nodes[id];
    if (n.count > 0) {
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
        const auto& c = t.corner[i];
        const Vec3 w = closest_weights(q, c[0], c[1], c[2]);
        const Vec3 x = w.x * c[0] + w.y * c[1] + w.z * c[2];
        const double d = squared_norm(x - q);
        if (d < best || (d == best && t.face[i] < best_face)) best = d, best_face = t.face[i], best_w = w, best_x = x;
      }
      continue;
    }
    const std::uint32_t a = id + 1, b = n.second;
    const double da = Tree::box_distance2(t.nodes[a], q), db = Tree::box_distance2(t.nodes[b], q);
    // The nearer child on top of the stack (visited first); a child farther than the best is left.
    if (da <= db) {
      if (db <= best) stack[top] = b, stack_d[top++] = db;
      if (da <= best) stack[top] = a, stack_d[top++] = da;
    } else {
      if (da <= best) stack[top] = a, stack_d[top++] = da;
      if (db <= best) stack[top] = b, stack_d[top++] = db;
    }
  }
  if (position) *position = best_x;
  return {best_face, best_w};
}

SurfacePoint ClosestPoint::closest_facing(Vec3 q, Vec3 normal, Vec3* position, std::uint32_t hint) const {
  Vec3 x;
  const SurfacePoint p = closest(q, &x, hint);
  const Tree& t = *tree_;
  auto facing = [&](std::uint32_t slot) { return dot(t.normal[slot], normal) > 0; };
  if (facing(t.slot[p.face]) || !(squared_norm(normal) > 0)) {
    if (position) *position = x;
    return p;
  }
  // Within a box of half size r every point nearer than r is found: grow r until one faces, up to
  // 2% of the mesh's size (a thin part's thickness; beyond, a facing point is not the same part:
  // on mannequin-devil ↔ remesh an unbounded search made the map worse, 0.61% -> 0.78% mean error).
  std::vector<std::uint32_t> stack;
  for (double r = std::max(2 * norm(x - q), 1e-3 * size_); r <= 0.02 * size_; r *= 2) {
    const Vec3 lo = q - Vec3{r, r, r}, hi = q + Vec3{r, r, r};
    double best = r;
    SurfacePoint found{~0u, {}};
    Vec3 at;
    // Every triangle whose box meets the cube of half size r: a superset of those nearer than r.
    stack.assign(1, 0);
    while (!stack.empty() && !t.nodes.empty()) {
      const std::uint32_t id = stack.back();
      stack.pop_back();
      const Tree::Node& n = t.nodes[id];
      if (!Tree::box_overlaps(n, lo, hi)) continue;
      if (n.count == 0) {
        stack.push_back(n.second);
        stack.push_back(id + 1);
        continue;
      }
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
        const std::uint32_t f = t.face[i];
        if (!facing(i)) continue;
        const auto& c = t.corner[i];
        const Vec3 w = closest_weights(q, c[0], c[1], c[2]);
        const Vec3 y = w.x * c[0] + w.y * c[1] + w.z * c[2];
        const double dist = norm(y - q);
        if (dist < best || (dist == best && f < found.face)) best = dist, found = {f, w}, at = y;
      }
    }
    if (found.face != ~0u) {
      if (position) *position = at;
      return found;
    }
  }
  if (position) *position = x;
  return p;
}
Vec3 closest_weights(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  // Ericson, Real-Time Collision Detection, 5.1.5: Voronoi regions of the triangle.
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) { const double v = d1 / (d1 - d3); return {1 - v, v, 0}; }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) { const double w = d2 / (d2 - d6); return {1 - w, 0, w}; }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) { const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6)); return {0, 1 - w, w}; }
  const double denom = 1 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

}  // namespace meshmorph::detail
