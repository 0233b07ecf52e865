#include "meshmorph/mesh/diagnosis.h"

#include <algorithm>
#include <numeric>
#include <string>

namespace meshmorph {
namespace {

constexpr std::size_t kFirstFew = 10;
constexpr std::uint32_t kNone = 0xffffffffu;
constexpr std::int64_t kBoundary = -1;     // partner of a corner whose edge has one face
constexpr std::int64_t kNonManifold = -2;  // partner of a corner whose edge has three or more faces

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Corner c = 3f + k is the directed edge triangles[f][k] -> triangles[f][(k+1)%3].
struct Corners {
  const std::vector<std::array<std::uint32_t, 3>>& t;
  std::uint32_t from(std::size_t c) const { return t[c / 3][c % 3]; }
  std::uint32_t to(std::size_t c) const { return t[c / 3][(c % 3 + 1) % 3]; }
  // The corner of c's face located at vertex v (v must be from(c) or to(c)).
  std::size_t at(std::size_t c, std::uint32_t v) const { return from(c) == v ? c : 3 * (c / 3) + (c % 3 + 1) % 3; }
};

// Undirected edges with their corners: edges[i] is corners[edge_begin[i] .. edge_begin[i+1]).
struct EdgeTable {
  std::vector<std::uint32_t> corners;
  std::vector<std::uint32_t> edge_begin;
  std::size_t size() const { return edge_begin.size() - 1; }
};

EdgeTable build_edges(const PolygonSoup& soup) {
  const Corners cs{soup.triangles};
  const std::size_t nc = 3 * soup.triangles.size();
  const std::size_t nv = soup.positions.size();
  std::vector<std::uint32_t> row(nv + 1, 0);
  for (std::size_t c = 0; c < nc; ++c) ++row[std::min(cs.from(c), cs.to(c)) + 1];
  for (std::size_t v = 0; v < nv; ++v) row[v + 1] += row[v];
  EdgeTable e;
  e.corners.resize(nc);
  {
    std::vector<std::uint32_t> fill(row.begin(), row.end() - 1);
    for (std::size_t c = 0; c < nc; ++c) e.corners[fill[std::min(cs.from(c), cs.to(c))]++] = static_cast<std::uint32_t>(c);
  }
  auto other = [&](std::uint32_t c) { return std::max(cs.from(c), cs.to(c)); };
  e.edge_begin.reserve(nc / 2 + 2);
  for (std::size_t v = 0; v < nv; ++v) {
    auto b = e.corners.begin() + row[v], en = e.corners.begin() + row[v + 1];
    std::sort(b, en, [&](std::uint32_t x, std::uint32_t y) { return other(x) != other(y) ? other(x) < other(y) : x < y; });
    for (auto i = b; i != en; ++i)
      if (i == b || other(*i) != other(*(i - 1))) e.edge_begin.push_back(static_cast<std::uint32_t>(i - e.corners.begin()));
  }
  e.edge_begin.push_back(static_cast<std::uint32_t>(nc));
  return e;
}

}  // namespace

Diagnosis diagnose(PolygonSoup& soup) {
  Diagnosis d;
  d.path = soup.path;
  d.format = soup.format;
  d.file_vertices = soup.positions.size();
  d.faces = soup.triangles.size();
  d.polygons_triangulated = soup.polygons_triangulated;
  d.has_uvs = soup.has_uvs();
  d.has_normals = soup.has_normals();
  d.has_colors = soup.has_colors();
  const std::size_t nv = soup.positions.size(), nf = soup.triangles.size(), nc = 3 * nf;
  const Corners cs{soup.triangles};

  std::vector<char> used(nv, 0);
  for (const auto& t : soup.triangles)
    for (auto v : t) used[v] = 1;
  for (std::size_t v = 0; v < nv; ++v) {
    if (used[v]) {
      ++d.vertices;
      d.bounding_box.add(soup.positions[v]);
    }
  }
  d.unreferenced_vertices = nv - d.vertices;
  {
    std::vector<std::uint32_t> order;
    order.reserve(d.vertices);
    for (std::uint32_t v = 0; v < nv; ++v)
      if (used[v]) order.push_back(v);
    auto key = [&](std::uint32_t v) {
      const Vec3 p = soup.positions[v];
      return std::array<double, 3>{p.x + 0.0, p.y + 0.0, p.z + 0.0};  // + 0.0 folds -0 into 0
    };
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return key(a) < key(b); });
    for (std::size_t i = 1; i < order.size(); ++i)
      if (key(order[i]) == key(order[i - 1])) ++d.duplicate_vertices;
  }
  for (std::uint32_t f = 0; f < nf; ++f) {
    const auto& t = soup.triangles[f];
    const Vec3 a = soup.positions[t[0]], b = soup.positions[t[1]], c = soup.positions[t[2]];
    const double longest = std::max({squared_norm(b - a), squared_norm(c - b), squared_norm(a - c)});
    if (norm(cross(b - a, c - a)) <= 1e-12 * longest) {
      if (d.degenerate_faces.size() < kFirstFew) {
        d.degenerate_faces.push_back(f);
        d.degenerate_face_lines.push_back(f < soup.face_line.size() ? soup.face_line[f] : 0);
      }
      ++d.degenerate_face_count;
    }
  }

  // Edges, their manifoldness and each corner's partner across its edge.
  const EdgeTable edges = build_edges(soup);
  d.edges = edges.size();
  std::vector<std::int64_t> partner(nc, kBoundary);
  UnionFind fans(nc);  // corners at one vertex joined across manifold edges
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const std::uint32_t b = edges.edge_begin[e], n = edges.edge_begin[e + 1] - b;
    if (n == 2) {
      const std::uint32_t c1 = edges.corners[b], c2 = edges.corners[b + 1];
      partner[c1] = c2;
      partner[c2] = c1;
      for (std::uint32_t v : {cs.from(c1), cs.to(c1)})
        fans.unite(static_cast<std::uint32_t>(cs.at(c1, v)), static_cast<std::uint32_t>(cs.at(c2, v)));
    } else if (n > 2) {
      const std::uint32_t c = edges.corners[b];
      if (d.non_manifold_edges.size() < kFirstFew)
        d.non_manifold_edges.push_back({std::min(cs.from(c), cs.to(c)), std::max(cs.from(c), cs.to(c))});
      ++d.non_manifold_edge_count;
      for (std::uint32_t i = 0; i < n; ++i) partner[edges.corners[b + i]] = kNonManifold;
    }
  }
  {
    std::vector<std::uint32_t> fan_count(nv, 0);
    for (std::uint32_t c = 0; c < nc; ++c)
      if (fans.find(c) == c) ++fan_count[cs.from(c)];
    for (std::uint32_t v = 0; v < nv; ++v)
      if (fan_count[v] > 1) {
        if (d.non_manifold_vertices.size() < kFirstFew) d.non_manifold_vertices.push_back(v);
        ++d.non_manifold_vertex_count;
      }
  }

  // Components: faces joined through shared vertices.
  UnionFind comp(nv);
  for (const auto& t : soup.triangles) comp.unite(t[0], t[1]), comp.unite(t[1], t[2]);
  std::vector<std::int32_t> comp_id(nv, -1);
  std::vector<std::int32_t> face_comp(nf);
  for (std::uint32_t f = 0; f < nf; ++f) {
    const std::uint32_t r = comp.find(soup.triangles[f][0]);
    if (comp_id[r] < 0) {
      comp_id[r] = static_cast<std::int32_t>(d.components.size());
      d.components.emplace_back();
    }
    face_comp[f] = comp_id[r];
    ++d.components[comp_id[r]].faces;
  }
  for (std::uint32_t v = 0; v < nv; ++v)
    if (used[v]) ++d.components[comp_id[comp.find(v)]].vertices;
  for (std::size_t e = 0; e < edges.size(); ++e) ++d.components[face_comp[edges.corners[edges.edge_begin[e]] / 3]].edges;

  // Orientation: breadth first over manifold edges; flip[g] = flip[f] xor (same direction).
  std::vector<std::int8_t> flip(nf, -1);
  std::vector<std::uint32_t> queue;
  for (std::uint32_t seed = 0; seed < nf; ++seed) {
    if (flip[seed] >= 0) continue;
    flip[seed] = 0;
    queue.assign(1, seed);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const std::uint32_t f = queue[qi];
      for (int k = 0; k < 3; ++k) {
        const std::int64_t p = partner[3 * f + k];
        if (p < 0) continue;
        const auto g = static_cast<std::uint32_t>(p / 3);
        const bool same = cs.from(3 * f + k) == cs.from(static_cast<std::size_t>(p));
        const std::int8_t want = static_cast<std::int8_t>(flip[f] ^ (same ? 1 : 0));
        if (flip[g] < 0) {
          flip[g] = want;
          queue.push_back(g);
        } else if (flip[g] != want && d.orientable) {
          d.orientable = false;
          d.orientation_conflict = {f, g};
        }
      }
    }
    // Flip the smaller side of this orientation class.
    std::size_t flipped = 0;
    for (auto f : queue) flipped += static_cast<std::size_t>(flip[f]);
    if (2 * flipped > queue.size()) {
      for (auto f : queue) flip[f] ^= 1;
      flipped = queue.size() - flipped;
    }
  }
  // Boundary loops, Euler characteristic and genus, where the surface is a manifold. Computed on
  // the corners before flipping: a boundary corner a -> b of a face that gets flipped runs b -> a.
  for (auto& c : d.components)
    c.euler_characteristic = static_cast<long>(c.vertices) - static_cast<long>(c.edges) + static_cast<long>(c.faces);
  d.euler_characteristic = static_cast<long>(d.vertices) - static_cast<long>(d.edges) + static_cast<long>(d.faces);
  if (d.manifold() && d.orientable) {
    // The hole beside face edge a -> b is walked b -> a: next_boundary[b] = a.
    std::vector<std::uint32_t> next_boundary(nv, kNone);
    for (std::uint32_t c = 0; c < nc; ++c) {
      if (partner[c] != kBoundary) continue;
      const std::uint32_t a = cs.from(c), b = cs.to(c);
      if (flip[c / 3]) next_boundary[a] = b;
      else next_boundary[b] = a;
    }
    std::vector<char> seen(nv, 0);
    for (std::uint32_t v = 0; v < nv; ++v) {
      if (next_boundary[v] == kNone || seen[v]) continue;
      std::size_t length = 0;
      for (std::uint32_t w = v; w != kNone && !seen[w]; w = next_boundary[w]) seen[w] = 1, ++length;
      d.boundary_loop_lengths.push_back(length);
      ++d.components[comp_id[comp.find(v)]].boundary_loops;
    }
    for (auto& c : d.components) c.genus = static_cast<int>((2 - c.euler_characteristic - static_cast<long>(c.boundary_loops)) / 2);
  }
  if (d.orientable) {
    for (std::uint32_t f = 0; f < nf; ++f) {
      if (!flip[f]) continue;
      auto& t = soup.triangles[f];
      std::swap(t[1], t[2]);
      // Corner k of the flipped face keeps vertex t[k]: swap the attributes of corners 1 and 2.
      if (soup.has_uvs()) std::swap(soup.corner_uv[3 * f + 1], soup.corner_uv[3 * f + 2]);
      if (soup.has_normals()) std::swap(soup.corner_normal[3 * f + 1], soup.corner_normal[3 * f + 2]);
      ++d.faces_reoriented;
    }
  }

  if (d.components.size() == 1) d.genus = d.components[0].genus;
  return d;
}

namespace {

// The first few ids of a list (pairs as a-b), ", ..." when there are more than listed.
template <class List>
std::string ids(const List& list, std::size_t total) {
  std::string s;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (i) s += ", ";
    if constexpr (std::is_same_v<std::decay_t<decltype(list[i])>, std::array<std::uint32_t, 2>>)
      s += std::to_string(list[i][0]) + "-" + std::to_string(list[i][1]);
    else
      s += std::to_string(list[i]);
  }
  if (total > list.size()) s += ", ...";
  return s;
}

}  // namespace

std::string Diagnosis::usability_problem() const {
  if (faces == 0) return "the file has no faces";
  if (non_manifold_edge_count)
    return std::to_string(non_manifold_edge_count) + " non-manifold edge" + (non_manifold_edge_count > 1 ? "s" : "") +
           " (shared by more than two faces; vertex ids " + ids(non_manifold_edges, non_manifold_edge_count) + ")";
  if (non_manifold_vertex_count)
    return std::to_string(non_manifold_vertex_count) + " non-manifold " + std::string(non_manifold_vertex_count > 1 ? "vertices" : "vertex") +
           " (faces around it form more than one fan; vertex ids " + ids(non_manifold_vertices, non_manifold_vertex_count) + ")";
  if (!orientable)
    return "the surface is not orientable (faces " + std::to_string(orientation_conflict[0]) + " and " +
           std::to_string(orientation_conflict[1]) + " cannot be oriented consistently)";
  return {};
}

std::string morph_incompatibility(const Diagnosis& s, const Diagnosis& t) {
  for (const auto* d : {&s, &t}) {
    const char* side = d == &s ? "source" : "target";
    if (!d->usable()) return std::string(side) + " (" + d->path + ") cannot be used: " + d->usability_problem();
  }
  // (The metamesh faces over a face of no area would have none either: the certificate, every
  // metamesh face positive inside its input faces, cannot hold.)
  for (const auto* d : {&s, &t})
    if (d->degenerate_face_count) {
      std::string where = d->path;
      if (!d->degenerate_face_lines.empty() && d->degenerate_face_lines[0] > 0) where += ", line " + std::to_string(d->degenerate_face_lines[0]);
      return std::string(d == &s ? "source" : "target") + " (" + where + ") has " + std::to_string(d->degenerate_face_count) + " degenerate face" +
             (d->degenerate_face_count > 1 ? "s" : "") + " (no area: face " + ids(d->degenerate_faces, d->degenerate_face_count) +
             "): a morph's faces over them would be degenerate too; remove or repair them";
    }
  if (s.components.size() != 1 || t.components.size() != 1) {
    auto desc = [](const Diagnosis& d) {
      return std::to_string(d.components.size()) + " connected component" + (d.components.size() == 1 ? "" : "s");
    };
    return "source has " + desc(s) + ", target has " + desc(t) + ": a morph needs one component on each side";
  }
  if (s.genus != t.genus)
    return "source has genus " + std::to_string(*s.genus) + ", target has genus " + std::to_string(*t.genus) +
           ": a morph needs the same genus";
  if (s.boundary_loop_lengths.size() != t.boundary_loop_lengths.size())
    return "source has " + std::to_string(s.boundary_loop_lengths.size()) + " boundary loops, target has " +
           std::to_string(t.boundary_loop_lengths.size()) + ": a morph needs the same number of boundary loops";
  return {};
}

}  // namespace meshmorph
