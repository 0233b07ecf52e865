#include "meshmorph/maps/inverse.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "level_mesh.h"
#include "meshmorph/geometry/barycentric.h"
#include "meshmorph/geometry/grid_cover.h"
#include "meshmorph/errors.h"

namespace meshmorph {

namespace {

// Whether triangle q (in a base face's frame (w1, w2)) reaches across the face's edge opposite
// corner k: a corner strictly beyond the edge's line, and the triangle meeting the edge itself
// along more than rounding.
bool reaches_across(const Vec2 (&q)[3], int k) {
  auto weight = [](Vec2 x, int j) { return j == 0 ? 1 - x.x - x.y : j == 1 ? x.x : x.y; };
  constexpr double eps = 1e-9;
  bool beyond = false;
  for (const Vec2& x : q) beyond = beyond || weight(x, k) < -eps;
  if (!beyond) return false;
  // Where the triangle meets the edge's line, as the weight of the edge's next corner.
  const int j = (k + 1) % 3;
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  for (int i = 0; i < 3; ++i) {
    const Vec2 a = q[i], b = q[(i + 1) % 3];
    const double la = weight(a, k), lb = weight(b, k);
    if (la == 0) lo = std::min(lo, weight(a, j)), hi = std::max(hi, weight(a, j));
    if ((la < 0 && lb > 0) || (la > 0 && lb < 0)) {
      const double u = la / (la - lb);
      const double at = (1 - u) * weight(a, j) + u * weight(b, j);
      lo = std::min(lo, at), hi = std::max(hi, at);
    }
  }
  return std::min(hi, 1.0) - std::max(lo, 0.0) > eps;
}

}  // namespace

ParameterizationIndex::ParameterizationIndex(const Mesh& mesh, const Parameterization& param) : mesh_(mesh), param_(param) {
  const std::size_t nf = mesh.topology.n_faces(), nb = param.base.faces.size();
  const auto& base = param.base;
  // Level face ids of the rebuilt base level are the base face ids (added in order).
  detail::LevelMesh level = detail::LevelMesh::from_parameterization(mesh, param);
  detail::LevelMesh::Chart chart;
  // The base face across each face's edge opposite corner k (none on the boundary).
  constexpr std::uint32_t none = 0xffffffffu;
  std::vector<std::array<std::uint32_t, 3>> across(nb, {none, none, none});
  {
    std::unordered_map<std::uint64_t, std::pair<std::uint32_t, int>> open;
    open.reserve(2 * nb);
    for (std::uint32_t f = 0; f < nb; ++f)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = base.faces[f][(k + 1) % 3], b = base.faces[f][(k + 2) % 3];
        const std::uint64_t key = edge_key(a, b);
        if (const auto it = open.find(key); it != open.end()) {
          across[f][k] = it->second.first, across[it->second.first][it->second.second] = f;
          open.erase(it);
        } else {
          open.emplace(key, std::pair{f, k});
        }
      }
  }
  // A point of face f's frame in face g's frame, g across f's edge opposite corner k: the two
  // faces unfolded isometrically about that edge.
  auto carried = [&](std::uint32_t f, int k, std::uint32_t g, const Vec2 (&q)[3], Vec2 (&out)[3]) {
    const auto& ff = base.faces[f];
    const std::uint32_t a = ff[(k + 1) % 3], b = ff[(k + 2) % 3];
    int d = 0;
    while (base.faces[g][d] == a || base.faces[g][d] == b) ++d;
    const Vec3 pa = base.at(mesh.positions, a), pb = base.at(mesh.positions, b);
    const Vec3 pc = base.at(mesh.positions, ff[k]), pd = base.at(mesh.positions, base.faces[g][d]);
    // The edge a -> b on the x axis, f's corner above it, g's below.
    const double l = norm(pb - pa);
    auto place = [&](Vec3 p, double side) {
      const double x = dot(pb - pa, p - pa) / l;
      return Vec2{x, side * norm(cross(pb - pa, p - pa)) / l};
    };
    Vec2 at[3];  // f's corners in the unfolding
    at[k] = place(pc, 1), at[(k + 1) % 3] = {0, 0}, at[(k + 2) % 3] = {l, 0};
    const Vec2 dd = place(pd, -1);
    Vec2 gat[3];
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t v = base.faces[g][i];
      gat[i] = v == a ? Vec2{0, 0} : v == b ? Vec2{l, 0} : dd;
    }
    for (int i = 0; i < 3; ++i) {
      const Vec2 x = (1 - q[i].x - q[i].y) * at[0] + q[i].x * at[1] + q[i].y * at[2];
      const Vec3 w = barycentric_weights(x, gat[0], gat[1], gat[2]);
      out[i] = {w.y, w.z};
    }
  };
  fine_begin_.assign(nf + 1, 0);
  entries_.reserve(nf + nf / 8);
  for (Face t : mesh.topology.faces()) {
    fine_begin_[t.idx] = static_cast<std::uint32_t>(entries_.size());
    if (level.chart(t, chart, true) <= 0) throw InvariantError("Π⁻¹ index: fine face " + std::to_string(t.idx) + " has no valid chart");
    for (std::size_t i = 0; i < chart.faces.size(); ++i) {
      const auto& c = chart.face_corners[i];
      Entry e{t.idx, chart.faces[i], {}};
      // The chart point x is c0 + w1 (c1 - c0) + w2 (c2 - c0) in the base face's frame.
      for (int k = 0; k < 3; ++k) {
        const Vec3 w = barycentric_weights(chart.corner[k], c[0], c[1], c[2]);
        e.corner[k] = {w.y, w.z};
      }
      entries_.push_back(e);
    }
    // A fan chart is the isometric unfolding of the faces round its centre: a triangle there may
    // reach past the fan's outer edges (a corner at a ray whose vertex is flat, the faces beyond
    // that vertex out of the fan), over faces the chart does not name. Those get it too, carried
    // across the edge it crosses, face by face, so that every base point has its fine triangle.
    for (std::size_t i = fine_begin_[t.idx]; i < entries_.size(); ++i) {
      const Entry e = entries_[i];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t g = across[e.base_face][k];
        if (g == none || !reaches_across(e.corner, k)) continue;
        bool known = false;
        for (std::size_t j = fine_begin_[t.idx]; j < entries_.size() && !known; ++j) known = entries_[j].base_face == g;
        if (known) continue;
        Entry n{t.idx, g, {}};
        carried(e.base_face, k, g, e.corner, n.corner);
        entries_.push_back(n);
      }
    }
  }
  fine_begin_[nf] = static_cast<std::uint32_t>(entries_.size());

  // Bucket grids: about two entries per cell.
  std::vector<std::uint32_t> per_face(nb, 0);
  for (const auto& e : entries_) ++per_face[e.base_face];
  grid_size_.resize(nb);
  grid_first_cell_.assign(nb + 1, 0);
  for (std::size_t b = 0; b < nb; ++b) {
    grid_size_[b] = std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::ceil(std::sqrt(per_face[b] / 2.0))));
    grid_first_cell_[b + 1] = grid_first_cell_[b] + grid_size_[b] * grid_size_[b];
  }
  auto cells_of = [&](const Entry& e, auto&& fn) {
    const std::uint32_t k = grid_size_[e.base_face];
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (const Vec2& c : e.corner) {
      lo[0] = std::min(lo[0], c.x), hi[0] = std::max(hi[0], c.x);
      lo[1] = std::min(lo[1], c.y), hi[1] = std::max(hi[1], c.y);
    }
    constexpr double eps = 1e-9;  // a triangle touching the face at a corner or edge, up to rounding
    if (hi[0] < -eps || hi[1] < -eps || lo[0] > 1 + eps || lo[1] > 1 + eps) return;
    for_each_covered_cell(std::span<const Vec2>(e.corner, 3), k, eps,
                          [&](std::uint32_t i, std::uint32_t j) { fn(grid_first_cell_[e.base_face] + j * k + i); });
  };
  cell_begin_.assign(grid_first_cell_[nb] + 1, 0);
  for (const auto& e : entries_) cells_of(e, [&](std::uint32_t c) { ++cell_begin_[c + 1]; });
  for (std::size_t c = 0; c + 1 < cell_begin_.size(); ++c) cell_begin_[c + 1] += cell_begin_[c];
  cell_entries_.resize(cell_begin_.back());
  std::vector<std::uint32_t> fill(cell_begin_.begin(), cell_begin_.end() - 1);
  for (std::uint32_t i = 0; i < entries_.size(); ++i) cells_of(entries_[i], [&](std::uint32_t c) { cell_entries_[fill[c]++] = i; });
}

BasePoint ParameterizationIndex::to_base(SurfacePoint p) const {
  double best = -1e300;
  BasePoint out;
  for (std::uint32_t i = fine_begin_[p.face]; i < fine_begin_[p.face + 1]; ++i) {
    const Entry& e = entries_[i];
    const Vec2 x = p.bary.x * e.corner[0] + p.bary.y * e.corner[1] + p.bary.z * e.corner[2];
    const Vec3 w{1 - x.x - x.y, x.x, x.y};
    if (min_weight(w) > best) best = min_weight(w), out = {e.base_face, w};
  }
  out.bary = clamp_normalize(out.bary);
  return out;
}

SurfacePoint ParameterizationIndex::to_surface(BasePoint b) const {
  const Vec2 x{b.bary.y, b.bary.z};
  const std::uint32_t k = grid_size_[b.face];
  const auto ci = std::min<std::uint32_t>(k - 1, static_cast<std::uint32_t>(std::clamp(x.x, 0.0, 1.0) * k));
  const auto cj = std::min<std::uint32_t>(k - 1, static_cast<std::uint32_t>(std::clamp(x.y, 0.0, 1.0) * k));
  const std::uint32_t cell = grid_first_cell_[b.face] + cj * k + ci;
  double best = -1e300;
  SurfacePoint out;
  for (std::uint32_t i = cell_begin_[cell]; i < cell_begin_[cell + 1]; ++i) {
    const Entry& e = entries_[cell_entries_[i]];
    const Vec3 w = barycentric_weights(x, e.corner[0], e.corner[1], e.corner[2]);
    if (min_weight(w) > best) best = min_weight(w), out = {e.fine_face, w};
    if (best >= 0) break;
  }
  MM_ASSERT(best > -1e-6, "Π⁻¹: no fine triangle over base point");
  out.bary = clamp_normalize(out.bary);
  return out;
}

Vec3 ParameterizationIndex::position(SurfacePoint p) const {
  const auto v = mesh_.topology.face_vertices(Face(p.face));
  return p.bary.x * mesh_.positions[v[0].idx] + p.bary.y * mesh_.positions[v[1].idx] + p.bary.z * mesh_.positions[v[2].idx];
}

Vec3 ParameterizationIndex::base_position(BasePoint b) const {
  const auto& f = param_.base.faces[b.face];
  const auto& base = param_.base;
  return b.bary.x * base.at(mesh_.positions, f[0]) + b.bary.y * base.at(mesh_.positions, f[1]) + b.bary.z * base.at(mesh_.positions, f[2]);
}

}  // namespace meshmorph
