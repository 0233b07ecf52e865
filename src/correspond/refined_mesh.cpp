#include "refined_mesh.h"

#include <algorithm>
#include <unordered_map>

#include "meshmorph/errors.h"

namespace meshmorph::detail {
namespace {
std::uint64_t key(std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; }
}  // namespace

RefinedMesh::RefinedMesh(const Mesh& mesh, bool reverse) {
  const auto& topo = mesh.topology;
  position_ = mesh.positions;
  vertex_halfedge_.assign(position_.size(), none);
  face_.reserve(topo.n_faces() * 2);
  children_.resize(topo.n_faces());
  for (Face f : topo.faces()) {
    auto c = topo.face_vertices(f);
    std::array<Vec3, 3> w{Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}};
    if (reverse) std::swap(c[1], c[2]), std::swap(w[1], w[2]);
    face_.push_back({c[0].idx, c[1].idx, c[2].idx});
    parent_.push_back(f.idx);
    parent_bary_.push_back(w);
    children_[f.idx].push_back(f.idx);  // generation 0
  }
  generation_.assign(face_.size(), 0);
  opposite_.assign(3 * face_.size(), none);
  std::unordered_map<std::uint64_t, std::uint32_t> half;
  half.reserve(3 * face_.size());
  for (std::uint32_t h = 0; h < 3 * face_.size(); ++h) half.emplace(key(from(h), to(h)), h);
  for (std::uint32_t h = 0; h < 3 * face_.size(); ++h) {
    const auto it = half.find(key(to(h), from(h)));
    if (it != half.end()) opposite_[h] = it->second;
    vertex_halfedge_[from(h)] = h;
  }
}

std::uint32_t RefinedMesh::add_vertex(Vec3 p) {
  position_.push_back(p);
  vertex_halfedge_.push_back(none);
  return static_cast<std::uint32_t>(position_.size() - 1);
}

bool RefinedMesh::ring(std::uint32_t v, std::vector<std::uint32_t>& out) const {
  out.clear();
  const std::uint32_t h0 = vertex_halfedge_[v];
  // Rotate clockwise to the first outgoing halfedge of a boundary fan (none: the ring is closed).
  std::uint32_t h = h0;
  bool closed = true;
  while (true) {
    const std::uint32_t o = opposite_[h];
    if (o == none) { closed = false; break; }
    h = next(o);
    if (h == h0) break;
  }
  const std::uint32_t start = h;
  while (true) {
    out.push_back(to(h));
    const std::uint32_t in = prev(h);  // ends at v
    const std::uint32_t o = opposite_[in];
    if (o == none) { out.push_back(from(in)); return false; }
    h = o;
    if (h == start) return closed;
  }
}

std::uint32_t RefinedMesh::find_halfedge(std::uint32_t a, std::uint32_t b) const {
  const std::uint32_t h0 = vertex_halfedge_[a];
  std::uint32_t h = h0;
  // Counter-clockwise from h0, then clockwise from h0 if the fan is open.
  while (true) {
    if (to(h) == b) return h;
    const std::uint32_t o = opposite_[prev(h)];
    if (o == none) break;
    h = o;
    if (h == h0) return none;
  }
  h = h0;
  while (true) {
    const std::uint32_t o = opposite_[h];
    if (o == none) {
      // the incoming boundary edge ends the fan: a -> b along it has no halfedge of a's faces
      return none;
    }
    h = next(o);
    if (h == h0) return none;
    if (to(h) == b) return h;
  }
}

const std::vector<std::uint32_t>& RefinedMesh::children(std::uint32_t parent) {
  auto& list = children_[parent];
  std::size_t keep = 0;
  children_out_.clear();
  for (const std::uint64_t e : list) {
    const auto f = static_cast<std::uint32_t>(e);
    if (e >> 32 != generation_[f]) continue;
    list[keep++] = e;
    children_out_.push_back(f);
  }
  list.resize(keep);
  return children_out_;
}

void RefinedMesh::replace(const std::vector<std::uint32_t>& old, const std::vector<NewFace>& fresh,
                          const std::vector<std::uint64_t>& new_boundary) {
  // The patch's outer halfedges keep their opposites: remember them by (from, to).
  std::unordered_map<std::uint64_t, std::uint32_t> outer;
  for (std::uint32_t f : old) {
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t h = 3 * f + i, o = opposite_[h];
      const bool inner = o != none && std::find(old.begin(), old.end(), o / 3) != old.end();
      if (!inner) outer.emplace(key(from(h), to(h)), o);
    }
  }
  for (std::uint64_t k : new_boundary) outer.emplace(k, none);
  std::vector<std::uint32_t> slot = old;
  while (slot.size() < fresh.size()) {
    const auto f = static_cast<std::uint32_t>(face_.size());
    face_.push_back({});
    generation_.push_back(0);
    parent_.push_back(0);
    parent_bary_.push_back({});
    opposite_.insert(opposite_.end(), 3, none);
    slot.push_back(f);
  }
  MM_ASSERT(slot.size() == fresh.size(), "face count");
  for (std::uint32_t f : old) ++generation_[f];  // their entries in children_ are stale now
  for (std::size_t k = 0; k < fresh.size(); ++k) {
    face_[slot[k]] = fresh[k].v;
    parent_[slot[k]] = fresh[k].parent;
    parent_bary_[slot[k]] = fresh[k].bary;
    children_[fresh[k].parent].push_back(std::uint64_t(generation_[slot[k]]) << 32 | slot[k]);
  }
  std::unordered_map<std::uint64_t, std::uint32_t> inner;
  for (std::uint32_t f : slot)
    for (int i = 0; i < 3; ++i) inner.emplace(key(from(3 * f + i), to(3 * f + i)), 3 * f + i);
  for (std::uint32_t f : slot)
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t h = 3 * f + i;
      vertex_halfedge_[from(h)] = h;
      if (auto it = inner.find(key(to(h), from(h))); it != inner.end()) {
        opposite_[h] = it->second;
      } else {
        const auto ot = outer.find(key(from(h), to(h)));
        MM_ASSERT(ot != outer.end(), "split patch boundary");
        opposite_[h] = ot->second;
        if (ot->second != none) opposite_[ot->second] = h;
      }
    }
}

std::uint32_t RefinedMesh::split_face(std::uint32_t f, Vec3 w) {
  const auto c = face_[f];
  const auto b = parent_bary_[f];
  const std::uint32_t m = add_vertex(w.x * position_[c[0]] + w.y * position_[c[1]] + w.z * position_[c[2]]);
  const Vec3 bm = w.x * b[0] + w.y * b[1] + w.z * b[2];
  const std::uint32_t p = parent_[f];
  replace({f}, {NewFace{{c[0], c[1], m}, p, {b[0], b[1], bm}}, NewFace{{c[1], c[2], m}, p, {b[1], b[2], bm}},
                NewFace{{c[2], c[0], m}, p, {b[2], b[0], bm}}});
  return m;
}

std::uint32_t RefinedMesh::split_edge(std::uint32_t h, double t) {
  const std::uint32_t f = h / 3, i = h % 3, o = opposite_[h];
  const std::uint32_t a = face_[f][i], b = face_[f][(i + 1) % 3], c = face_[f][(i + 2) % 3];
  const auto& bf = parent_bary_[f];
  const Vec3 ba = bf[i], bb = bf[(i + 1) % 3], bc = bf[(i + 2) % 3];
  const std::uint32_t m = add_vertex((1 - t) * position_[a] + t * position_[b]);
  std::vector<std::uint32_t> old{f};
  std::vector<NewFace> fresh{NewFace{{a, m, c}, parent_[f], {ba, (1 - t) * ba + t * bb, bc}},
                             NewFace{{m, b, c}, parent_[f], {(1 - t) * ba + t * bb, bb, bc}}};
  if (o != none) {
    const std::uint32_t g = o / 3, j = o % 3;  // o runs b -> a
    const std::uint32_t d = face_[g][(j + 2) % 3];
    const auto& bg = parent_bary_[g];
    const Vec3 gb = bg[j], ga = bg[(j + 1) % 3], gd = bg[(j + 2) % 3];
    const Vec3 gm = (1 - t) * ga + t * gb;
    old.push_back(g);
    fresh.push_back(NewFace{{b, m, d}, parent_[g], {gb, gm, gd}});
    fresh.push_back(NewFace{{m, a, d}, parent_[g], {gm, ga, gd}});
  }
  if (o == none) replace(old, fresh, {key(a, m), key(m, b)});
  else replace(old, fresh);
  return m;
}

std::uint32_t RefinedMesh::split_edge_between(std::uint32_t a, std::uint32_t b, double t) {
  if (const std::uint32_t h = find_halfedge(a, b); h != none) return split_edge(h, t);
  if (const std::uint32_t h = find_halfedge(b, a); h != none) return split_edge(h, 1 - t);
  return none;
}

}  // namespace meshmorph::detail
