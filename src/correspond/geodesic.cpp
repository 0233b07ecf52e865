#include "geodesic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "meshmorph/errors.h"

namespace meshmorph::detail {
namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// The corner of face f (face_vertices order) at vertex v, or -1.
int corner_of(const std::array<Vertex, 3>& c, Vertex v) { return c[0] == v ? 0 : c[1] == v ? 1 : c[2] == v ? 2 : -1; }

}  // namespace

SteinerGraph::SteinerGraph(const Mesh& mesh, int steiner) : mesh_(mesh), steiner_(std::clamp(steiner, 1, kMaxSteiner)) {
  const HalfedgeMesh& t = mesh.topology;
  position_ = mesh.positions;
  position_.reserve(mesh.positions.size() + t.n_edges() * static_cast<std::size_t>(steiner_));
  for (Edge e : t.edges()) {
    const Halfedge h = HalfedgeMesh::halfedge(e, 0);
    const Vec3 a = mesh.positions[t.from_vertex(h).idx], b = mesh.positions[t.to_vertex(h).idx];
    for (int i = 1; i <= steiner_; ++i) {
      const double s = double(i) / double(steiner_ + 1);
      position_.push_back((1 - s) * a + s * b);
    }
  }
  dist_.assign(position_.size(), 0);
  prev_.assign(position_.size(), kNone);
  stamp_.assign(position_.size(), 0);
  target_stamp_.assign(position_.size(), 0);
  eps_ = 1e-12 * mesh.bounding_box().diagonal();
}

Vec3 SteinerGraph::point(SurfacePoint p) const {
  const auto c = mesh_.topology.face_vertices(Face(p.face));
  return p.bary.x * mesh_.positions[c[0].idx] + p.bary.y * mesh_.positions[c[1].idx] + p.bary.z * mesh_.positions[c[2].idx];
}

std::size_t SteinerGraph::face_nodes(std::uint32_t f, std::uint32_t (&out)[kMaxFaceNodes]) const {
  const HalfedgeMesh& t = mesh_.topology;
  std::size_t n = 0;
  Halfedge h = t.halfedge(Face(f));
  const std::uint32_t nv = static_cast<std::uint32_t>(mesh_.positions.size());
  for (int k = 0; k < 3; ++k, h = t.next(h)) {
    out[n++] = t.from_vertex(h).idx;
    const std::uint32_t first = nv + HalfedgeMesh::edge(h).idx * static_cast<std::uint32_t>(steiner_);
    for (int i = 0; i < steiner_; ++i) out[n++] = first + static_cast<std::uint32_t>(i);
  }
  return n;
}

bool SteinerGraph::log_map(SurfacePoint from, std::span<const SurfacePoint> to, double max_length, std::vector<Vec3>& out) {
  const HalfedgeMesh& t = mesh_.topology;
  const std::uint32_t nv = static_cast<std::uint32_t>(mesh_.positions.size());
  if (++round_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0);
    std::fill(target_stamp_.begin(), target_stamp_.end(), 0);
    round_ = 1;
  }
  const Vec3 p = point(from);
  const double eps = eps_;
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  std::uint32_t nodes[kMaxFaceNodes];
  auto relax_to = [&](std::uint32_t w, double d, std::uint32_t via) {
    if (stamp_[w] == round_ && dist_[w] <= d) return;
    stamp_[w] = round_, dist_[w] = d, prev_[w] = via;
    heap.push({d, w});
  };
  for (std::size_t i = 0, n = face_nodes(from.face, nodes); i < n; ++i) relax_to(nodes[i], norm(position_[nodes[i]] - p), kNone);

  // The targets: reached directly in from's face, else through a point of their face.
  const std::size_t nt = to.size();
  std::vector<Vec3> q(nt);
  std::vector<double> best(nt, HUGE_VAL);
  std::vector<std::uint32_t> via(nt, kNone);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> entry;  // (graph node, target)
  for (std::size_t j = 0; j < nt; ++j) {
    q[j] = point(to[j]);
    if (to[j].face == from.face) {
      best[j] = norm(q[j] - p);
      continue;
    }
    for (std::size_t i = 0, n = face_nodes(to[j].face, nodes); i < n; ++i) {
      entry.push_back({nodes[i], static_cast<std::uint32_t>(j)});
      target_stamp_[nodes[i]] = round_;
    }
  }
  double farthest = 0;
  std::size_t open = 0;
  for (double b : best) open += b == HUGE_VAL;
  for (double b : best) farthest = std::max(farthest, b == HUGE_VAL ? 0.0 : b);
  while (!heap.empty()) {
    const auto [d, u] = heap.top();
    heap.pop();
    if (d > dist_[u]) continue;
    if (open == 0 && d >= farthest) break;  // every target's best path is final
    if (d > max_length) break;
    if (target_stamp_[u] == round_)
      for (const auto& [node, j] : entry) {
        if (node != u) continue;
        const double c = d + norm(q[j] - position_[u]);
        if (c < best[j]) {
          if (best[j] == HUGE_VAL) --open;
          best[j] = c, via[j] = u;
          farthest = 0;
          for (double b : best) farthest = std::max(farthest, b == HUGE_VAL ? 0.0 : b);
        }
      }
    auto expand = [&](Face g) {
      if (!g.valid()) return;
      for (std::size_t i = 0, n = face_nodes(g.idx, nodes); i < n; ++i)
        if (nodes[i] != u) relax_to(nodes[i], d + norm(position_[nodes[i]] - position_[u]), u);
    };
    if (u < nv) {
      t.for_each_outgoing(Vertex(u), [&](Halfedge h) { expand(t.face(h)); });
    } else {
      const Edge e((u - nv) / static_cast<std::uint32_t>(steiner_));
      expand(t.face(HalfedgeMesh::halfedge(e, 0)));
      expand(t.face(HalfedgeMesh::halfedge(e, 1)));
    }
  }
  if (open > 0) return false;

  // Each path's first segment leaves p inside from's face (a graph point of it not at p).
  const auto c = t.face_vertices(Face(from.face));
  Vec3 normal = cross(mesh_.positions[c[1].idx] - mesh_.positions[c[0].idx], mesh_.positions[c[2].idx] - mesh_.positions[c[0].idx]);
  normal = normal / std::max(norm(normal), 1e-300);
  out.assign(nt, Vec3{});
  for (std::size_t j = 0; j < nt; ++j) {
    // The direction toward the path's point halfway along it.
    Vec3 dir = q[j] - p;
    if (via[j] != kNone) {
      std::uint32_t hop = kNone;
      for (std::uint32_t n = via[j]; n != kNone; n = prev_[n])
        if (norm(position_[n] - p) > eps && dist_[n] >= 0.5 * best[j]) hop = n;
      if (hop != kNone) dir = position_[hop] - p;
    }
    dir = dir - dot(dir, normal) * normal;
    const double len = norm(dir);
    if (len > 0) out[j] = (best[j] / len) * dir;
  }
  return true;
}

SurfacePoint walk_on_surface(const Mesh& mesh, SurfacePoint p, Vec3 v) {
  const HalfedgeMesh& t = mesh.topology;
  auto corners = [&](std::uint32_t f) { return t.face_vertices(Face(f)); };
  double left = norm(v);
  if (!(left > 0)) return p;
  Vec3 d = v / left;
  SurfacePoint cur = p;
  int stalls = 0;
  for (int step = 0; step < 100000; ++step) {
    const auto c = corners(cur.face);
    const Vec3 a = mesh.positions[c[0].idx], b = mesh.positions[c[1].idx], cc = mesh.positions[c[2].idx];
    const Vec3 n = cross(b - a, cc - a);
    const double n2 = dot(n, n);
    if (!(n2 > 0)) return cur;  // a degenerate face: stay
    // The direction in this face's plane, unit.
    d = d - (dot(d, n) / n2) * n;
    const double dl = norm(d);
    if (!(dl > 0)) return cur;
    d = d / dl;
    // Barycentric change per unit of length along d.
    const Vec3 db{dot(cross(cc - b, d), n) / n2, dot(cross(a - cc, d), n) / n2, dot(cross(b - a, d), n) / n2};
    double exit = HUGE_VAL;
    int k = -1;
    for (int i = 0; i < 3; ++i)
      if (db[i] < 0) {
        const double s = std::max(0.0, cur.bary[i]) / -db[i];
        if (s < exit) exit = s, k = i;
      }
    if (left <= exit) {
      Vec3 w = cur.bary + left * db;
      w = {std::max(0.0, w.x), std::max(0.0, w.y), std::max(0.0, w.z)};
      cur.bary = w / (w.x + w.y + w.z);
      return cur;
    }
    Vec3 w = cur.bary + exit * db;
    w[k] = 0;
    w = {std::max(0.0, w.x), std::max(0.0, w.y), std::max(0.0, w.z)};
    w = w / (w.x + w.y + w.z);
    left -= exit;
    stalls = exit > 0 ? 0 : stalls + 1;
    if (stalls > 8) return {cur.face, w};  // turning at a vertex: stop there
    // Cross the edge opposite corner k into the neighbouring face.
    const Halfedge h0 = t.halfedge(Face(cur.face));
    const Halfedge h = k == 0 ? t.next(h0) : k == 1 ? t.next(t.next(h0)) : h0;
    const Halfedge o = HalfedgeMesh::opposite(h);
    if (t.is_boundary(o)) return {cur.face, w};
    const Vertex v0 = t.from_vertex(h), v1 = t.to_vertex(h);
    const std::uint32_t g = t.face(o).idx;
    const auto cg = corners(g);
    Vec3 wg;
    wg[corner_of(cg, v0)] = w[corner_of(c, v0)];
    wg[corner_of(cg, v1)] = w[corner_of(c, v1)];
    // Unfold: the direction keeps its component along the edge and turns the rest into g's plane.
    const Vec3 e = normalized(mesh.positions[v1.idx] - mesh.positions[v0.idx]);
    const double along = dot(d, e);
    const double across = norm(d - along * e);
    const Vertex x = cg[0] != v0 && cg[0] != v1 ? cg[0] : cg[1] != v0 && cg[1] != v1 ? cg[1] : cg[2];
    Vec3 into = mesh.positions[x.idx] - mesh.positions[v0.idx];
    into = into - dot(into, e) * e;
    const double il = norm(into);
    if (!(il > 0)) return {cur.face, w};
    d = along * e + (across / il) * into;
    cur = {g, wg};
  }
  return cur;
}

}  // namespace meshmorph::detail
