#include "disk.h"

#include <Eigen/Sparse>
#include <Eigen/SparseLU>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_set>

#include "meshmorph/geometry/predicates.h"
#include "meshmorph/mesh/halfedge_mesh.h"

namespace meshmorph::detail {

std::uint32_t CutGraphDisk::ring_index(std::uint32_t v, std::uint32_t w) const {
  for (std::uint32_t j = ring_start_[v]; j < ring_start_[v + 1]; ++j)
    if (ring_[j] == w) return j;
  return ~0u;
}

std::uint32_t CutGraphDisk::wedge(std::uint32_t v, std::uint32_t i, bool sector) const {
  const std::uint32_t b = ring_start_[v], k = ring_start_[v + 1] - b;
  std::uint32_t j = i - b;
  if (!sector) j = (j + k - 1) % k;
  for (std::uint32_t n = 0; n < k; ++n, j = (j + k - 1) % k)
    if (tree_edge_[b + j]) return b + j;
  return ~0u;
}

Vec2 CutGraphDisk::seen_from(std::uint32_t v, std::uint32_t w) const {
  if (!on_tree_[v]) return xy_[v];
  return wedge_xy_[wedge(v, ring_index(v, w), false)];
}

Vec2 CutGraphDisk::corner(std::uint32_t f, int k) const {
  const std::uint32_t v = faces_[f][k];
  if (!on_tree_[v]) return xy_[v];
  return wedge_xy_[wedge(v, ring_index(v, faces_[f][(k + 1) % 3]), true)];
}

std::optional<CutGraphDisk> CutGraphDisk::build(std::span<const std::array<std::uint32_t, 3>> faces, std::span<const Vec3> positions,
                                              std::span<const std::array<std::uint32_t, 2>> tree, Step start,
                                              const std::function<double(std::uint32_t, std::uint32_t)>& step, double start_arc) {
  const std::size_t n = positions.size();
  CutGraphDisk d;
  d.faces_.assign(faces.begin(), faces.end());
  const HalfedgeMesh hm = HalfedgeMesh::from_triangles(n, faces);
  std::vector<Vertex> ring;
  d.ring_start_.assign(n + 1, 0);
  for (Vertex v : hm.vertices()) {
    if (hm.is_isolated(v)) return std::nullopt;
    hm.ring(v, ring);  // (a boundary vertex's from one boundary neighbour to the other: the hole last)
    for (Vertex w : ring) d.ring_.push_back(w.idx);
    d.ring_start_[v.idx + 1] = static_cast<std::uint32_t>(d.ring_.size());
  }
  // The graph: every edge a mesh edge, the boundary's among them; cut along it the mesh is a disk
  // (Euler characteristic 1) when its nodes are edges + chi - 1 (a tree on a sphere) and the tour
  // round it is one: 2 steps per edge, 1 per boundary edge (its inner side).
  std::unordered_set<std::uint64_t> edges;
  d.on_tree_.assign(n, 0);
  for (const auto& e : tree) {
    if (e[0] >= n || e[1] >= n || !edges.insert(edge_key(e[0], e[1])).second) return std::nullopt;
    d.on_tree_[e[0]] = d.on_tree_[e[1]] = 1;
  }
  std::size_t boundary_edges = 0;
  for (Halfedge h : hm.halfedges())
    if (hm.is_boundary(h)) {
      const std::uint32_t a = hm.from_vertex(h).idx, b = hm.to_vertex(h).idx;
      edges.insert(edge_key(a, b));
      d.on_tree_[a] = d.on_tree_[b] = 1;
      ++boundary_edges;
    }
  std::size_t nodes = 0;
  for (char c : d.on_tree_) nodes += c ? 1 : 0;
  const std::int64_t chi = std::int64_t(n) - std::int64_t(hm.n_edges()) + std::int64_t(faces.size());
  if (edges.empty() || std::int64_t(nodes) != std::int64_t(edges.size()) + chi - 1) return std::nullopt;
  const std::size_t tour_length = 2 * (edges.size() - boundary_edges) + boundary_edges;
  d.tree_edge_.assign(d.ring_.size(), 0);
  std::size_t marked = 0;
  for (std::uint32_t v = 0; v < n; ++v)
    for (std::uint32_t j = d.ring_start_[v]; j < d.ring_start_[v + 1]; ++j)
      if (edges.count(edge_key(v, d.ring_[j]))) d.tree_edge_[j] = 1, ++marked;
  if (marked != 2 * edges.size()) return std::nullopt;  // a tree edge that is no mesh edge
  // The tour: leaving c toward p (p starts the wedge), then at p the wedge that ends at c. (Along
  // the boundary it runs with the faces on its left: at a boundary vertex, entering from the last
  // ring neighbour, it leaves by an edge before the hole.)
  d.wedge_xy_.assign(d.ring_.size(), Vec2{});
  std::vector<std::uint32_t> corner_of_step;
  std::uint32_t c = start.from, j = d.ring_index(start.from, start.to);
  if (j == ~0u || !d.tree_edge_[j]) return std::nullopt;
  if (hm.is_boundary(Vertex(c)) && j + 1 == d.ring_start_[c + 1]) return std::nullopt;  // (along the boundary into the hole)
  const std::uint32_t first = j;
  do {
    const std::uint32_t p = d.ring_[j];
    d.tour_.push_back({c, p});
    corner_of_step.push_back(j);
    if (d.tour_.size() > tour_length) return std::nullopt;
    j = d.wedge(p, d.ring_index(p, c), false);
    c = p;
  } while (j != first);
  if (d.tour_.size() != tour_length) return std::nullopt;  // (more than one face, or two components)
  // Angles by the steps' lengths, counter-clockwise.
  std::vector<double> len(d.tour_.size());
  double total = 0;
  for (std::size_t i = 0; i < d.tour_.size(); ++i) total += len[i] = std::max(step(d.tour_[i].from, d.tour_[i].to), 0.0);
  if (!(total > 0)) return std::nullopt;
  double run = start_arc;
  for (std::size_t i = 0; i < d.tour_.size(); ++i) {
    const double a = 2 * std::numbers::pi * run / total;
    d.wedge_xy_[corner_of_step[i]] = {std::cos(a), std::sin(a)};
    run += len[i];
  }
  // Off the tree: Floater's mean value coordinates, the tree's wedges fixed.
  std::vector<std::int32_t> unknown(n, -1);
  std::int32_t m = 0;
  for (std::uint32_t v = 0; v < n; ++v)
    if (!d.on_tree_[v]) unknown[v] = m++;
  d.xy_.assign(n, Vec2{});
  if (m > 0) {
    std::vector<Eigen::Triplet<double>> entries;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 2);
    std::vector<double> w;
    for (std::uint32_t v = 0; v < n; ++v) {
      if (d.on_tree_[v]) continue;
      const std::uint32_t b = d.ring_start_[v], k = d.ring_start_[v + 1] - b;
      w.assign(k, 0.0);
      double sum = 0;
      for (std::uint32_t i = 0; i < k; ++i) {
        const Vec3 p = positions[d.ring_[b + i]] - positions[v], q = positions[d.ring_[b + (i + 1) % k]] - positions[v];
        const double lp = norm(p), lq = norm(q);
        const double half_tan = norm(cross(p, q)) / (lp * lq + dot(p, q));  // tan(angle / 2)
        w[i] += half_tan / lp;
        w[(i + 1) % k] += half_tan / lq;
      }
      for (double x : w) sum += x;
      if (!(sum > 0) || !std::isfinite(sum) || std::any_of(w.begin(), w.end(), [](double x) { return !(x > 0) || !std::isfinite(x); }))
        w.assign(k, 1.0), sum = double(k);
      const std::int32_t r = unknown[v];
      entries.push_back({r, r, sum});
      for (std::uint32_t i = 0; i < k; ++i) {
        const std::uint32_t u = d.ring_[b + i];
        if (unknown[u] >= 0) {
          entries.push_back({r, unknown[u], -w[i]});
        } else {
          const Vec2 x = d.wedge_xy_[d.wedge(u, d.ring_index(u, v), false)];
          rhs(r, 0) += w[i] * x.x, rhs(r, 1) += w[i] * x.y;
        }
      }
    }
    Eigen::SparseMatrix<double> a(m, m);
    a.setFromTriplets(entries.begin(), entries.end());
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(a);
    if (lu.info() != Eigen::Success) return std::nullopt;
    const Eigen::MatrixXd x = lu.solve(rhs);
    if (lu.info() != Eigen::Success) return std::nullopt;
    for (std::uint32_t v = 0; v < n; ++v)
      if (unknown[v] >= 0) d.xy_[v] = {x(unknown[v], 0), x(unknown[v], 1)};
  }
  for (std::uint32_t f = 0; f < d.faces_.size(); ++f)
    if (!(orient2d(d.corner(f, 0), d.corner(f, 1), d.corner(f, 2)) > 0)) ++d.inverted_;
  return d;
}

}  // namespace meshmorph::detail
