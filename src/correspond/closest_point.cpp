#include "closest_point.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <iterator>
#include <vector>

namespace meshmorph::detail {
namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using Triangle = Kernel::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
}  // namespace

struct ClosestPoint::Tree {
  std::vector<Triangle> triangles;
  meshmorph::detail::Tree tree;
};

ClosestPoint::ClosestPoint(const Mesh& mesh) : mesh_(mesh), tree_(std::make_unique<Tree>()) {
  auto p = [&](Vertex v) { const Vec3 x = mesh.position(v); return Kernel::Point_3(x.x, x.y, x.z); };
  tree_->triangles.reserve(mesh.topology.n_faces());
  for (Face f : mesh.topology.faces()) {
    const auto c = mesh.topology.face_vertices(f);
    tree_->triangles.emplace_back(p(c[0]), p(c[1]), p(c[2]));
  }
  tree_->tree.insert(tree_->triangles.cbegin(), tree_->triangles.cend());
  tree_->tree.accelerate_distance_queries();
  size_ = mesh.bounding_box().diagonal();
}

ClosestPoint::~ClosestPoint() = default;

SurfacePoint ClosestPoint::closest(Vec3 q, Vec3* position) const {
  const auto hit = tree_->tree.closest_point_and_primitive(Kernel::Point_3(q.x, q.y, q.z));
  const auto face = static_cast<std::uint32_t>(hit.second - tree_->triangles.cbegin());
  const auto c = mesh_.topology.face_vertices(Face(face));
  const Vec3 hp{hit.first.x(), hit.first.y(), hit.first.z()};
  const Vec3 w = closest_weights(hp, mesh_.positions[c[0].idx], mesh_.positions[c[1].idx], mesh_.positions[c[2].idx]);
  if (position) *position = w.x * mesh_.positions[c[0].idx] + w.y * mesh_.positions[c[1].idx] + w.z * mesh_.positions[c[2].idx];
  return {face, w};
}

SurfacePoint ClosestPoint::closest_facing(Vec3 q, Vec3 normal, Vec3* position) const {
  Vec3 x;
  const SurfacePoint p = closest(q, &x);
  auto facing = [&](std::uint32_t f) { return dot(mesh_.face_vector_area(Face(f)), normal) > 0; };
  if (facing(p.face) || !(squared_norm(normal) > 0)) {
    if (position) *position = x;
    return p;
  }
  // Within a box of half size r every point nearer than r is found: grow r until one faces, up to
  // 2% of the mesh's size (a thin part's thickness; beyond, a facing point is not the same part:
  // on mannequin-devil ↔ remesh an unbounded search made the map worse, 0.61% -> 0.78% mean error).
  std::vector<Primitive::Id> hits;
  for (double r = std::max(2 * norm(x - q), 1e-3 * size_); r <= 0.02 * size_; r *= 2) {
    hits.clear();
    tree_->tree.all_intersected_primitives(Kernel::Iso_cuboid_3(q.x - r, q.y - r, q.z - r, q.x + r, q.y + r, q.z + r), std::back_inserter(hits));
    double best = r;
    SurfacePoint found{~0u, {}};
    Vec3 at;
    for (const auto id : hits) {
      const auto f = static_cast<std::uint32_t>(id - tree_->triangles.cbegin());
      if (!facing(f)) continue;
      const auto c = mesh_.topology.face_vertices(Face(f));
      const Vec3 a = mesh_.positions[c[0].idx], b = mesh_.positions[c[1].idx], d = mesh_.positions[c[2].idx];
      const Vec3 w = closest_weights(q, a, b, d);
      const Vec3 y = w.x * a + w.y * b + w.z * d;
      const double dist = norm(y - q);
      if (dist < best || (dist == best && f < found.face)) best = dist, found = {f, w}, at = y;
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
