#include "meshmorph/maps/maps.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "level_mesh.h"
#include "meshmorph/errors.h"
#include "meshmorph/geometry/polygon.h"
#include "meshmorph/geometry/predicates.h"
#include "meshmorph/maps/one_ring.h"
#include "meshmorph/maps/priority.h"

namespace meshmorph {
namespace {

using detail::kNone;
using detail::LevelMesh;

enum class Role : std::uint8_t { free, line, boundary, fixed };

// A removal is refused whose new faces include one of a shape quality (4√3·area / the sum of the
// squared edges: 1 equilateral, 0 flat) below this in space, and below the worst of the faces it
// replaces. (plane's square corner, removed: 1.3e-5; at 1e-4 horizons kept faces whose fine
// triangles were charted at 5.6e-5 of their shape.)
constexpr double kSliverQuality = 1e-3;

class Hierarchy {
 public:
  // `mesh` is the local copy (see LocalOrder), `input_id` its vertices' ids in the input mesh.
  Hierarchy(const Mesh& mesh, const Features& features, const MapsOptions& options, const std::vector<std::uint32_t>& input_id)
      : mesh_(mesh), options_(options), input_id_(input_id), level_(mesh, &input_id), role_(mesh.positions.size(), Role::free),
        line_prev_(mesh.positions.size(), kNone), line_next_(mesh.positions.size(), kNone),
        centered_(mesh.positions.size()),
        fine_faces_(mesh.topology.n_faces()),
        face_(mesh.topology.n_faces()), winding_(mesh.positions.size()), face_hot_(mesh.topology.n_faces()),
        move_mark_(mesh.positions.size()), refused_(mesh.positions.size(), 0),
        measure_(mesh.positions.size()), measure_version_(mesh.positions.size(), kNone) {
    const HalfedgeMesh& t = mesh.topology;
    local_id_.resize(input_id.size());
    for (std::uint32_t v = 0; v < input_id.size(); ++v) local_id_[input_id[v]] = v;
    for (Vertex v : t.vertices())
      if (t.is_boundary(v)) role_[v.idx] = Role::boundary;
    // The fine faces at each fine vertex, with the vertex's corner, in contiguous rows.
    vf_begin_.assign(mesh.positions.size() + 1, 0);
    for (Face f : t.faces()) {
      const auto v = t.face_vertices(f);
      fine_faces_[f.idx] = {v[0].idx, v[1].idx, v[2].idx};
      for (Vertex x : v) ++vf_begin_[x.idx + 1];
    }
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) vf_begin_[v + 1] += vf_begin_[v];
    vf_face_.resize(vf_begin_.back());
    vf_corner_.resize(vf_begin_.back());
    {
      std::vector<std::uint32_t> fill(vf_begin_.begin(), vf_begin_.end() - 1);
      for (Face f : t.faces())
        for (std::uint8_t k = 0; k < 3; ++k) {
          const std::uint32_t x = fine_faces_[f.idx][k];
          vf_face_[fill[x]] = f.idx;
          vf_corner_[fill[x]++] = k;
        }
    }
    // Every fine triangle's angles at the finest level (its own face) and their sums at its corners.
    for (Face f : t.faces()) {
      if (level_.chart(f, chart_, false) <= 0) continue;  // (a degenerate input triangle: its windings never hold)
      face_[f.idx].angle = {chart_.angle[0], chart_.angle[1], chart_.angle[2]};
      for (int k = 0; k < 3; ++k) winding_[fine_faces_[f.idx][k]].sum += chart_.angle[k];
    }
    for (auto p : features.points) role_[p] = Role::fixed;
    for (const auto& line : features.lines) {
      const auto& l = line.vertices;
      const bool closed = l.size() > 2 && l.front() == l.back();
      for (std::size_t i = 0; i < l.size(); ++i) {
        const std::uint32_t v = l[i];
        const bool end = !closed && (i == 0 || i + 1 == l.size());
        if (end || (closed && i == 0) || role_[v] != Role::free) {
          role_[v] = Role::fixed;  // ends, junctions, lines on the boundary
          continue;
        }
        if (closed && i + 1 == l.size()) continue;
        role_[v] = Role::line;
        line_prev_[v] = l[i - 1];
        line_next_[v] = l[i + 1];
      }
    }
  }

  void run() {
    stats_.level_vertices.push_back(level_.alive_count());
    std::vector<std::uint32_t> candidates;
    std::vector<double> priority(mesh_.positions.size());
    std::vector<std::uint32_t> blocked(mesh_.positions.size(), 0);
    std::uint32_t level = 0;
    while (!done()) {
      ++level;
      candidates.clear();
      std::vector<RingMeasures> measures;
      double max_area = 0, max_curvature = 0;
      for (std::uint32_t v = 0; v < mesh_.positions.size(); ++v) {
        if (!level_.alive(v) || role_[v] == Role::fixed) continue;
        // A vertex's measures depend on its faces only: reuse them while those did not change.
        if (measure_version_[v] != level_.version(v)) {
          bool boundary = false;
          if (!level_.ring(v, ring_, ring_faces_, boundary)) continue;
          positions_.clear();
          for (auto r : ring_) positions_.push_back(mesh_.positions[r]);
          measure_[v] = ring_measures(mesh_.positions[v], positions_, boundary);
          measure_version_[v] = level_.version(v);
        }
        const RingMeasures m = measure_[v];
        max_area = std::max(max_area, m.area);
        max_curvature = std::max(max_curvature, m.curvature);
        candidates.push_back(v);
        measures.push_back(m);
      }
      for (std::size_t i = 0; i < candidates.size(); ++i)
        priority[candidates[i]] = removal_priority(measures[i], max_area, max_curvature, options_.lambda);
      // Ties go to the lower input id: the hierarchy does not depend on the local order.
      std::sort(candidates.begin(), candidates.end(), [&](auto a, auto b) {
        return priority[a] != priority[b] ? priority[a] < priority[b] : input_id_[a] < input_id_[b];
      });
      std::size_t removed = 0;
      for (std::uint32_t v : candidates) {
        if (blocked[v] == level) continue;
        if (done()) break;
        if (!try_remove(v)) continue;
        ++removed;
        for (auto r : ring_) blocked[r] = level;  // the removed set stays independent
      }
      if (removed == 0) break;
      stats_.level_vertices.push_back(level_.alive_count());
      if (options_.on_level) options_.on_level(level, level_.alive_count());
    }
  }

  // MAPS' smoothing of the parameterization, where it is safe and lowers distortion: every free
  // fine vertex moves to the mean-value combination of its neighbours' parameter points (weights
  // from the 3D ring, so that an affinely flattened ring would reproduce it). A vertex whose whole
  // 1-ring lies in its own base face moves in the face's barycentric frame, and the move is kept
  // only when every triangle at the vertex stays positive there: orientation is linear along the
  // move, so nothing folds on the way and every winding is kept. Any other vertex moves across
  // base edges (see move_across). Returns the number of moves made.
  std::size_t smooth(int iterations, std::vector<std::uint32_t>* moved = nullptr) {
    const HalfedgeMesh& t = mesh_.topology;
    std::size_t moves = 0;
    std::vector<Vertex> ring;
    std::vector<Vec3> coords;
    std::vector<double> weight;
    auto unit = [](int sl) { return Vec3{sl == 0 ? 1.0 : 0.0, sl == 1 ? 1.0 : 0.0, sl == 2 ? 1.0 : 0.0}; };
    smooth_face_.assign(fine_faces_.size(), SmoothFace{});
    std::vector<std::uint8_t> dirty(mesh_.positions.size(), 1);
    auto moved_point = [&](std::uint32_t p) {
      for (Vertex q : ring) dirty[q.idx] = 1;
      if (moved) moved->push_back(p);
      ++moves;
    };
    for (int it = 0; it < iterations; ++it)
      for (std::uint32_t input = 0; input < mesh_.positions.size(); ++input) {  // in input order, as Gauss-Seidel goes
        const std::uint32_t p = local_id_[input];
        if (level_.alive(p) || role_[p] != Role::free) continue;
        // A vertex is looked at again only when a neighbour moved: its target and checks depend
        // on its ring's points only.
        if (!dirty[p]) continue;
        dirty[p] = 0;
        t.ring(Vertex(p), ring);
        // Mean value weights of p in its 3D ring: (tan(α_{j-1}/2) + tan(α_j/2)) / |q_j - p|.
        const std::size_t k = ring.size();
        const Vec3 x = mesh_.positions[p];
        weight.assign(k, 0.0);
        double total = 0;
        for (std::size_t j = 0; j < k; ++j) {
          const Vec3 a = mesh_.positions[ring[j].idx] - x, b = mesh_.positions[ring[(j + 1) % k].idx] - x;
          const double half_tan = norm(cross(a, b)) / (norm(a) * norm(b) + dot(a, b));  // tan(θ/2)
          weight[j] += half_tan / norm(a);
          weight[(j + 1) % k] += half_tan / norm(b);
        }
        for (std::size_t j = 0; j < k; ++j) total += weight[j];
        if (!(total > 0)) continue;
        const std::uint32_t face = level_.point_face(p);
        const auto& tri = level_.face(face);
        coords.clear();
        bool inside = true;
        for (Vertex q : ring) {
          if (level_.alive(q.idx)) {
            const int sl = tri[0] == q.idx ? 0 : tri[1] == q.idx ? 1 : tri[2] == q.idx ? 2 : -1;
            if (sl < 0) inside = false;
            else coords.push_back(unit(sl));
          } else if (level_.point_face(q.idx) == face) {
            coords.push_back(level_.point_bary(q.idx));
          } else {
            inside = false;
          }
          if (!inside) break;
        }
        if (!inside) {
          if (options_.smooth_across_base_edges && move_across(p, ring, weight, total)) moved_point(p);
          continue;
        }
        Vec3 target;
        for (std::size_t j = 0; j < k; ++j) target += weight[j] * coords[j];
        target = target / total;
        if (!(std::min({target.x, target.y, target.z}) > 0)) continue;
        bool positive = true;
        for (std::size_t j = 0; j < k && positive; ++j) positive = orient_barycentric(target, coords[j], coords[(j + 1) % k]) > 0;
        if (!positive) continue;
        level_.restore_point(p, face, target);
        for (std::uint32_t i = vf_begin_[p]; i < vf_begin_[p + 1]; ++i) smooth_face_[vf_face_[i]].valid = false;
        moved_point(p);
      }
    return moves;
  }

  // The smoothing of a vertex whose ring spans several base faces: the ring is laid out in the
  // unfolding of the fan of a base vertex common to all of them (the corners of p's face in the
  // fan charts' order), p goes to the mean-value combination there and into the base face that
  // holds it. The move is kept only when the checks of the proof still hold at p (see move_checked).
  bool move_across(std::uint32_t p, const std::vector<Vertex>& ring, const std::vector<double>& weight, double total) {
    unfold_points_.clear();
    for (Vertex q : ring) unfold_points_.push_back(q.idx);
    std::array<std::uint32_t, 3> cand = level_.face(level_.point_face(p));
    std::sort(cand.begin(), cand.end(), [&](std::uint32_t a, std::uint32_t b) { return input_id_[a] < input_id_[b]; });
    const std::size_t k = ring.size();
    for (std::uint32_t w : cand) {
      if (!level_.unfold(w, unfold_points_, unfolding_, unfold_xy_)) continue;
      Vec2 z{0, 0};
      for (std::size_t j = 0; j < k; ++j) z = z + (weight[j] / total) * unfold_xy_[j];
      for (std::size_t j = 0; j < k; ++j)
        if (orient2d(z, unfold_xy_[j], unfold_xy_[(j + 1) % k]) <= 0) return false;
      std::uint32_t face = kNone;
      Vec3 bary;
      if (!level_.locate(unfolding_, z, face, bary)) return false;
      return move_checked(p, face, bary);
    }
    return false;
  }

  // Moves p and keeps the move only when the proof's checks hold for what changed: every fine
  // triangle at p is positive in its own chart (which then holds no base vertex), the angles at p
  // add up to the base domain's angle there, and at each neighbour of p they add up to what they
  // did (only the triangles at p changed there).
  static constexpr double kWorstAngleDistortion = 1.5;
  bool move_checked(std::uint32_t p, std::uint32_t face, Vec3 bary) {
    const std::uint32_t old_face = level_.point_face(p);
    const Vec3 old_bary = level_.point_bary(p);
    // The triangles' angles and distortion before the move: kept from an earlier look while no
    // corner moved.
    double worst_before = 1;
    for (std::uint32_t i = vf_begin_[p]; i < vf_begin_[p + 1]; ++i) {
      const std::uint32_t f = vf_face_[i];
      if (!smooth_face_[f].valid) {
        if (level_.chart(Face(f), chart_, false) <= 0) return false;
        smooth_face_[f] = {{chart_.angle[0], chart_.angle[1], chart_.angle[2]},
                           detail::angle_distortion(detail::chart_distortion(mesh_, fine_faces_[f], chart_)), true};
      }
      worst_before = std::max(worst_before, smooth_face_[f].worst);
    }
    level_.move_point(p, face, bary);
    angle_change_.clear();
    after_.clear();
    double at_p = 0, worst_after = 1;
    bool ok = true;
    for (std::uint32_t i = vf_begin_[p]; i < vf_begin_[p + 1] && ok; ++i) {
      const std::uint32_t f = vf_face_[i];
      if (level_.chart(Face(f), chart_, false) <= 0) {
        ok = false;
        break;
      }
      after_.push_back({{chart_.angle[0], chart_.angle[1], chart_.angle[2]},
                        detail::angle_distortion(detail::chart_distortion(mesh_, fine_faces_[f], chart_)), true});
      worst_after = std::max(worst_after, after_.back().worst);
      const auto& before = smooth_face_[f].angle;
      for (int c = 0; c < 3; ++c) {
        if (c == vf_corner_[i]) {
          at_p += chart_.angle[c];
          continue;
        }
        const std::uint32_t x = fine_faces_[f][c];
        const double d = chart_.angle[c] - before[c];
        auto it = std::find_if(angle_change_.begin(), angle_change_.end(), [&](const auto& e) { return e.first == x; });
        if (it == angle_change_.end()) angle_change_.push_back({x, d});
        else it->second += d;
      }
    }
    if (ok) ok = std::abs(at_p - level_.expected_angle(p)) <= 1e-6 && worst_after <= std::max(worst_before, kWorstAngleDistortion);
    for (const auto& [x, d] : angle_change_) ok = ok && std::abs(d) <= 1e-6;
    if (!ok) {
      level_.move_point(p, old_face, old_bary);
      return false;
    }
    for (std::uint32_t i = vf_begin_[p]; i < vf_begin_[p + 1]; ++i) smooth_face_[vf_face_[i]] = after_[i - vf_begin_[p]];
    return true;
  }

  // The parameter points of the removed vertices, to undo a smoothing that did not help.
  std::vector<BasePoint> parameter_points() const {
    std::vector<BasePoint> b(mesh_.positions.size());
    for (std::uint32_t p = 0; p < b.size(); ++p)
      if (!level_.alive(p)) b[p] = {level_.point_face(p), level_.point_bary(p)};
    return b;
  }
  void restore_parameter_points(const std::vector<BasePoint>& b) {
    for (std::uint32_t p = 0; p < b.size(); ++p)
      if (!level_.alive(p)) level_.move_point(p, b[p].face, b[p].bary);
  }

  // Π in the input mesh's numbering: base vertices in input order, point and base_vertex_of
  // indexed by input vertex.
  Parameterization result() const {
    Parameterization out;
    const std::size_t nv = mesh_.positions.size();
    std::vector<std::int32_t> base_of_local(nv, -1);
    out.base_vertex_of.assign(nv, -1);
    for (std::uint32_t input = 0; input < nv; ++input) {
      const std::uint32_t v = local_id_[input];
      if (!level_.alive(v)) continue;
      base_of_local[v] = out.base_vertex_of[input] = static_cast<std::int32_t>(out.base.vertex.size());
      out.base.vertex.push_back(input);
    }
    std::vector<std::uint32_t> face_id(level_.face_slots(), kNone);
    for (std::uint32_t f = 0; f < level_.face_slots(); ++f) {
      if (!level_.face_alive(f)) continue;
      face_id[f] = static_cast<std::uint32_t>(out.base.faces.size());
      const auto& t = level_.face(f);
      out.base.faces.push_back({static_cast<std::uint32_t>(base_of_local[t[0]]), static_cast<std::uint32_t>(base_of_local[t[1]]),
                                static_cast<std::uint32_t>(base_of_local[t[2]])});
    }
    out.point.resize(nv);
    for (std::uint32_t v = 0; v < nv; ++v) {
      BasePoint& b = out.point[input_id_[v]];
      if (level_.alive(v)) {
        const std::uint32_t f = level_.vertex_faces(v).front();
        const auto& t = level_.face(f);
        b = {face_id[f], {t[0] == v ? 1.0 : 0.0, t[1] == v ? 1.0 : 0.0, t[2] == v ? 1.0 : 0.0}};
      } else {
        b = {face_id[level_.point_face(v)], level_.point_bary(v)};
      }
    }
    out.stats = stats_;
    return out;
  }

  // The distortion sample of every fine face in its chart at the current level (weight 0 when it
  // has no positive chart, which a finished hierarchy never leaves), as measure_distortion would
  // compute it from result(); `only`: just the faces at these vertices.
  void distortion_samples(std::vector<DistortionSample>& samples, const std::vector<std::uint32_t>* only = nullptr) {
    const std::size_t nf = fine_faces_.size();
    samples.resize(nf);
    auto sample = [&](std::uint32_t f) {
      samples[f] = level_.chart(Face(f), chart_, false) > 0 ? detail::chart_distortion(mesh_, fine_faces_[f], chart_) : DistortionSample{};
    };
    if (!only) {
      for (std::uint32_t f = 0; f < nf; ++f) sample(f);
      return;
    }
    ++stamp_value_;
    for (std::uint32_t p : *only)
      for (std::uint32_t i = vf_begin_[p]; i < vf_begin_[p + 1]; ++i) {
        const std::uint32_t f = vf_face_[i];
        if (face_hot_[f].stamp == stamp_value_) continue;
        face_hot_[f].stamp = stamp_value_;
        sample(f);
      }
  }

 private:
  bool done() const { return options_.base_size > 0 && level_.alive_count() <= options_.base_size; }

  // A fingerprint of everything a removal of v depends on: the versions of v and its ring
  // vertices (bumped whenever their faces change). A refused removal is not retried until it changes.
  std::uint64_t fingerprint(std::uint32_t v) const {
    std::uint64_t h = level_.version(v) * 0x9E3779B97F4A7C15ull;
    for (auto r : ring_) h = (h ^ (level_.version(r) + r)) * 0xBF58476D1CE4E5B9ull;
    return h;
  }

  // Removes v if every check passes; leaves ring_ holding v's ring either way.
  bool try_remove(std::uint32_t v) {
    bool boundary = false;
    if (!level_.ring(v, ring_, ring_faces_, boundary)) return false;
    const std::uint64_t fp = fingerprint(v);
    if (refused_[v] == fp) return false;  // nothing changed since the last refusal
    if (!remove(v, boundary)) {
      refused_[v] = fingerprint(v);
      return false;
    }
    return true;
  }

  bool remove(std::uint32_t v, bool boundary) {
    const std::size_t k = ring_.size();
    if (k > options_.max_valence) return ++stats_.refused_valence, false;
    if (role_[v] == Role::boundary && !boundary) return false;  // cannot happen in a valid level

    // Flatten: a disk, a half disk at the boundary, two half disks on a feature line.
    std::size_t split = 0;
    if (role_[v] == Role::line) {
      const auto it = std::find(ring_.begin(), ring_.end(), line_prev_[v]);
      if (it == ring_.end()) return false;
      const auto r = it - ring_.begin();
      std::rotate(ring_.begin(), ring_.begin() + r, ring_.end());
      std::rotate(ring_faces_.begin(), ring_faces_.begin() + r, ring_faces_.end());
      split = static_cast<std::size_t>(std::find(ring_.begin(), ring_.end(), line_next_[v]) - ring_.begin());
      if (split < 2 || split + 2 > k) return ++stats_.refused_retriangulation, false;  // one face on a side
    }
    if (boundary && k < 3) return ++stats_.refused_retriangulation, false;  // a boundary ear
    positions_.clear();
    for (auto r : ring_) positions_.push_back(mesh_.positions[r]);
    const FlattenedRing flat = split ? flatten_one_ring_split(mesh_.positions[v], positions_, split)
                                     : flatten_one_ring(mesh_.positions[v], positions_, boundary);
    if (!flat.valid) return ++stats_.refused_flatten, false;

    // Retriangulate the hole in the flattening (constrained Delaunay; a line's two sides apart).
    tris_.clear();
    if (split) {
      std::vector<Vec2> side;
      std::vector<std::uint32_t> index;
      for (int s = 0; s < 2; ++s) {
        side.clear();
        index.clear();
        for (std::size_t i = s == 0 ? 0 : split; i != (s == 0 ? split + 1 : k + 1); ++i) {
          index.push_back(static_cast<std::uint32_t>(i % k));
          side.push_back(flat.points[i % k]);
        }
        const std::size_t first = tris_.size();
        if (!constrained_delaunay_polygon(side, tris_)) return ++stats_.refused_retriangulation, false;
        for (std::size_t t = first; t < tris_.size(); ++t)
          for (auto& c : tris_[t]) c = index[c];
      }
    } else if (!constrained_delaunay_polygon(flat.points, tris_)) {
      return ++stats_.refused_retriangulation, false;
    }

    // Link condition: an edge of the retriangulation that is not a ring edge must be new.
    for (const auto& t : tris_)
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = t[e], b = t[(e + 1) % 3];
        const bool ring_edge = detail::wrap(a + 1, k) == b || detail::wrap(b + 1, k) == a;
        const bool closing = boundary && ((a == k - 1 && b == 0) || (a == 0 && b == k - 1));
        if ((!ring_edge || closing) && level_.has_edge(ring_[a], ring_[b])) return ++stats_.refused_link, false;
      }
    if (k == 3 && !boundary && level_.has_face(ring_[0], ring_[1], ring_[2])) return ++stats_.refused_link, false;
    // No new face flat in space where the flattening is not: a face of nearly collinear corners
    // (plane's square corner, whose two triangles' far corners and diagonal neighbour are
    // collinear, flattened with its angle doubled) charts its points along a line, and the rounding
    // there squeezes later levels' fine triangles to nothing (plane <-> mushroom: two crossings of
    // the map on one target point). Unless one of the old faces was as flat.
    {
      auto quality = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        const Vec3 pa = mesh_.positions[a], pb = mesh_.positions[b], pc = mesh_.positions[c];
        const double l = squared_norm(pb - pa) + squared_norm(pc - pb) + squared_norm(pa - pc);
        return l > 0 ? 4 * std::sqrt(3.0) * 0.5 * norm(cross(pb - pa, pc - pa)) / l : 0.0;
      };
      double worst_new = 1;
      for (const auto& t : tris_) worst_new = std::min(worst_new, quality(ring_[t[0]], ring_[t[1]], ring_[t[2]]));
      if (worst_new < kSliverQuality) {
        double worst_old = 1;
        for (auto f : ring_faces_) {
          const auto& t = level_.face(f);
          worst_old = std::min(worst_old, quality(t[0], t[1], t[2]));
        }
        if (worst_new < worst_old) return ++stats_.refused_sliver, false;
      }
    }
    removed_ = v;
    removed_boundary_ = boundary;

    // Where the points of the old faces (and v itself) land: flattened linearly in their old face,
    // located in the new triangles.
    moved_.clear();
    auto mu = [&](std::uint32_t x) -> Vec2 {
      if (x == v) return {0, 0};
      return flat.points[static_cast<std::size_t>(std::find(ring_.begin(), ring_.end(), x) - ring_.begin())];
    };
    auto locate = [&](Vec2 z, std::uint32_t p) {
      double best = -1e300;
      std::size_t best_t = 0;
      Vec3 best_w;
      for (std::size_t t = 0; t < tris_.size(); ++t) {
        const Vec2 a = flat.points[tris_[t][0]], b = flat.points[tris_[t][1]], c = flat.points[tris_[t][2]];
        const double d = cross(b - a, c - a);
        const Vec3 w{cross(b - z, c - z) / d, cross(c - z, a - z) / d, cross(a - z, b - z) / d};
        const double m = std::min({w.x, w.y, w.z});
        if (m > best) best = m, best_t = t, best_w = w;
      }
      if (best < -1e-9) return false;
      best_w = {std::max(best_w.x, 0.0), std::max(best_w.y, 0.0), std::max(best_w.z, 0.0)};
      moved_.push_back({p, static_cast<std::uint32_t>(best_t), best_w / (best_w.x + best_w.y + best_w.z), level_.point_face(p),
                        level_.point_bary(p)});
      return true;
    };
    // A point on a ring edge (weight 0 at v) stays on that edge, which the new triangulation keeps:
    // its edge parameter is carried over exactly, so that lines and boundaries stay base chains.
    auto keep_on_edge = [&](std::uint32_t p, std::uint32_t x, double wx, std::uint32_t y, double wy) {
      for (std::size_t t = 0; t < tris_.size(); ++t) {
        Vec3 w;
        int found = 0;
        for (int c = 0; c < 3; ++c) {
          const std::uint32_t r = ring_[tris_[t][c]];
          if (r == x) w[c] = wx, ++found;
          if (r == y) w[c] = wy, ++found;
        }
        if (found == 2) {
          moved_.push_back({p, static_cast<std::uint32_t>(t), w, level_.point_face(p), level_.point_bary(p)});
          return true;
        }
      }
      return false;
    };
    if (!locate({0, 0}, v)) return ++stats_.refused_fold, false;
    for (auto f : ring_faces_) {
      const auto& t = level_.face(f);
      const Vec2 m0 = mu(t[0]), m1 = mu(t[1]), m2 = mu(t[2]);
      const int sv = t[0] == v ? 0 : t[1] == v ? 1 : 2;
      for (auto p : level_.face_points(f)) {
        const Vec3 b = level_.point_bary(p);
        if (b[sv] == 0) {
          if (!keep_on_edge(p, t[(sv + 1) % 3], b[(sv + 1) % 3], t[(sv + 2) % 3], b[(sv + 2) % 3])) return ++stats_.refused_fold, false;
        } else if (!locate(b.x * m0 + b.y * m1 + b.z * m2, p)) {
          return ++stats_.refused_fold, false;
        }
      }
    }

    // Apply, check every fine triangle whose chart may have changed, then keep or undo.
    for (auto f : ring_faces_) level_.kill_face(f);
    new_faces_.clear();
    for (const auto& t : tris_) new_faces_.push_back(level_.add_face({ring_[t[0]], ring_[t[1]], ring_[t[2]]}));
    level_.set_alive(v, false);
    for (const auto& m : moved_) level_.set_point(m.point, new_faces_[m.local_face], m.bary);
    if (!charts_valid()) {
      for (auto f : new_faces_) {
        level_.kill_face(f);
        level_.release_face(f);
      }
      for (auto f : ring_faces_) level_.revive_face(f);
      level_.set_alive(v, true);
      for (const auto& m : moved_)
        if (m.point != v) level_.restore_point(m.point, m.old_face, m.old_bary);
      return ++stats_.refused_fold, false;
    }
    commit_charts();
    for (auto f : ring_faces_) {
      level_.release_face(f);
      if (f < face_arcs_.size()) face_arcs_[f].clear();
    }
    if (role_[v] == Role::line) {
      const std::uint32_t a = line_prev_[v], b = line_next_[v];
      if (role_[a] == Role::line) line_next_[a] = b;
      if (role_[b] == Role::line) line_prev_[b] = a;
    }
    ++stats_.removed;
    return true;
  }

  // Every fine triangle whose chart may have changed is positive in it: those with a corner that
  // moved (v and the points of its old faces), those unfolded around a ring vertex (whose fan
  // changed), and fan-charted ones at a ring vertex. Any other chart lies in faces that did not change. A triangle whose
  // three corners moved from one old face into one new face moved affinely (orientation and
  // windings kept): it is charted for its new angles only, and its corners' windings are not
  // checked for it. The charts' new centres and angles are kept in pending_ and pending_angles_
  // until the removal is committed.
  bool charts_valid() {
    ++stamp_value_;
    pending_.clear();
    pending_angles_.clear();
    pending_arcs_.clear();
    changed_.clear();
    for (std::uint32_t i = 0; i < moved_.size(); ++i) {
      move_mark_[moved_[i].point].stamp = stamp_value_;
      move_mark_[moved_[i].point].index = i;
    }
    // One affine map carries a whole old face into the flattening and a new face back: a triangle
    // all of whose corners follow the same (old face, new face) map keeps its orientation. Corners
    // that do: points moved from that old face into that new face; v, which is a corner of every
    // old face, when it landed in that new face; a level vertex of both faces (mapped to itself).
    auto affine_move = [&](Face f) {
      std::uint32_t old_face = kNone, new_face = kNone;
      const auto& c = fine_faces_[f.idx];
      for (std::uint32_t x : c) {
        if (move_mark_[x].stamp != stamp_value_ || x == removed_) continue;
        const Move& m = moved_[move_mark_[x].index];
        if (old_face != kNone && (m.old_face != old_face || m.local_face != new_face)) return false;
        old_face = m.old_face, new_face = m.local_face;
      }
      if (old_face == kNone) return false;
      const auto& of = level_.face(old_face);
      const auto& nt = tris_[new_face];
      for (std::uint32_t x : c) {
        if (x == removed_) {
          if (moved_[move_mark_[x].index].local_face != new_face) return false;
        } else if (move_mark_[x].stamp != stamp_value_) {
          if (!level_.alive(x)) return false;
          const bool in_old = of[0] == x || of[1] == x || of[2] == x;
          const bool in_new = ring_[nt[0]] == x || ring_[nt[1]] == x || ring_[nt[2]] == x;
          if (!in_old || !in_new) return false;
        }
      }
      return true;
    };
    // The angles a re-charted triangle will have: kept for the commit, and their change added up at
    // its corners for the windings.
    auto record_angles = [&](std::uint32_t f) {
      const std::array<double, 3> angles = {chart_.angle[0], chart_.angle[1], chart_.angle[2]};
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t x = fine_faces_[f][k];
        Winding& w = winding_[x];
        if (w.delta_stamp != stamp_value_) w.delta_stamp = stamp_value_, w.delta = 0;
        w.delta += angles[k] - face_[f].angle[k];
      }
      pending_angles_.push_back({f, angles});
      return angles;
    };
    auto check = [&](Face f) {
      if (face_hot_[f.idx].stamp == stamp_value_) return true;
      face_hot_[f.idx].stamp = stamp_value_;
      if (affine_move(f)) {
        // An affine move of a whole fan keeps every winding: charted for its new angles (the sums at
        // its corners), its centre and arc left as they were.
        if (level_.chart(f, chart_, false) <= 0) return false;
        record_angles(f.idx);
        return true;
      }
      if (level_.chart(f, chart_, false) <= 0) return false;
      if (chart_.center != face_hot_[f.idx].center) pending_.push_back({f.idx, chart_.center});
      if (chart_.center != kNone) {
        Arc a;
        a.size = static_cast<std::uint8_t>(std::min<std::size_t>(chart_.arc_size, 255));
        for (std::size_t d = 0; d < chart_.arc_size && d < Arc::kMax; ++d) a.face[d] = chart_.arc[d];
        pending_arcs_.push_back({f.idx, a});
      }
      const std::array<double, 3> old = face_[f.idx].angle;
      const std::array<double, 3> angles = record_angles(f.idx);
      // Only triangles whose angles changed can change a vertex's winding.
      const bool same = std::abs(old[0] - angles[0]) < 1e-12 && std::abs(old[1] - angles[1]) < 1e-12 && std::abs(old[2] - angles[2]) < 1e-12;
      if (!same) changed_.push_back(f.idx);
      return true;
    };
    auto check_around = [&](std::uint32_t p) {
      for (std::uint32_t i = vf_begin_[p]; i < vf_begin_[p + 1]; ++i)
        if (!check(Face(vf_face_[i]))) return false;
      return true;
    };
    // Folds show first next to the hole's boundary, at v.
    if (!check_around(removed_)) return false;
    for (const auto& m : moved_)
      if (!check_around(m.point)) return false;
    // A fan-charted triangle at a ring vertex may have a new centre: new edges between ring
    // vertices let a lower-numbered vertex qualify. (A single-face chart whose corners did not
    // move keeps its face.)
    diagonal_.clear();
    for (const auto& tri : tris_)
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
        const std::size_t k = ring_.size();
        // (A boundary vertex's ring is open: the edge closing it, its last vertex to its first, is
        // new too — the boundary edge that replaces v's two.)
        const bool closing = removed_boundary_ && ((a == k - 1 && b == 0) || (a == 0 && b == k - 1));
        if ((detail::wrap(a + 1, k) != b && detail::wrap(b + 1, k) != a) || closing) diagonal_.push_back({ring_[a], ring_[b]});
      }
    for (auto w : ring_) {
      bool has_diagonal = false;
      for (const auto& [x, y] : diagonal_) has_diagonal = has_diagonal || x == w || y == w;
      if (!has_diagonal) continue;
      for (std::uint32_t i = vf_begin_[w]; i < vf_begin_[w + 1]; ++i) {
        const std::uint32_t f = vf_face_[i];
        if (face_hot_[f].stamp == stamp_value_ || face_hot_[f].center == kNone) continue;  // checked already, or one face
        // Recheck when a new edge joins w to a vertex of one of the triangle's corner faces.
        bool affected = false;
        for (const auto& [x, y] : diagonal_) {
          const std::uint32_t other = x == w ? y : y == w ? x : kNone;
          if (other == kNone) continue;
          for (std::uint32_t c : fine_faces_[f])
            if (!level_.alive(c)) {
              const auto& face = level_.face(level_.point_face(c));
              affected = affected || face[0] == other || face[1] == other || face[2] == other;
            }
        }
        if (affected && !check(Face(f))) return false;
      }
    }
    // A fan chart is the unfolding of its arc's faces: it changes when one of them is removed
    // (the triangles listed under the killed faces), or when the fan around its centre shrinks
    // so that the other way round becomes shorter (arcs of at least half the fan). Boundary fans
    // have one way only.
    for (auto g : ring_faces_)
      for (auto f : g < face_arcs_.size() ? face_arcs_[g] : no_arcs_) {
        // Almost all of them were checked above already (their corners moved): skip those before
        // reading their arcs.
        if (face_hot_[f].stamp == stamp_value_ || face_hot_[f].center == kNone) continue;
        const Arc& a = face_[f].arc;
        bool listed = false;
        for (std::size_t d = 0; d < a.size && d < Arc::kMax; ++d) listed = listed || a.face[d] == g;
        if (listed && !check(Face(f))) return false;
      }
    for (auto w : ring_) {
      const std::size_t fan_faces = level_.vertex_faces(w).size();
      const bool boundary = level_.is_boundary_vertex(w);
      for (std::size_t b = 0; b < kArcBuckets; ++b) {
        const std::size_t size = b + 1;  // the last bucket holds every longer arc
        if (boundary && b + 1 < kArcBuckets) continue;
        if (b + 1 < kArcBuckets && 2 * size + 1 <= fan_faces) continue;
        auto& list = centered_[w][b];
        std::size_t keep = 0;
        for (auto f : list) {
          if (face_hot_[f].stamp == stamp_value_) {  // checked already (kept: stale or not, a later pass sorts it out)
            list[keep++] = f;
            continue;
          }
          if (face_hot_[f].center != w || bucket(face_[f].arc.size) != b) continue;  // stale
          list[keep++] = f;
          if (!check(Face(f))) return false;  // the list keeps every live entry (some twice: harmless)
        }
        list.resize(keep);
      }
    }
    // Winding: at every corner of a re-charted triangle, the angles of the fine triangles around it
    // add up to the base domain's angle there. With every triangle positive this makes Π a local
    // homeomorphism: no two fine triangles overlap.
    // v and the ring vertices always: their stars are carried by several affine maps, and the
    // ring vertices' cone angles changed.
    winding_vertices_.assign(ring_.begin(), ring_.end());
    winding_vertices_.push_back(removed_);
    for (auto f : changed_) winding_vertices_.insert(winding_vertices_.end(), fine_faces_[f].begin(), fine_faces_[f].end());
    // The sum at a vertex: the committed one and the change of its re-charted triangles.
    for (std::uint32_t v : winding_vertices_) {
      Winding& w = winding_[v];
      if (w.stamp == stamp_value_) continue;
      w.stamp = stamp_value_;
      const double sum = w.sum + (w.delta_stamp == stamp_value_ ? w.delta : 0.0);
      if (std::abs(sum - level_.expected_angle(v)) > 1e-6) return false;
    }
    return true;
  }

  static std::size_t bucket(std::size_t arc_size) { return std::min(arc_size, kArcBuckets) - 1; }

  // Keeps what the checks of a committed removal found: charts' centres and arcs (indexed by
  // centre and by face), angles.
  void commit_charts() {
    for (const auto& [f, c] : pending_) face_hot_[f].center = c;
    for (const auto& [f, a] : pending_arcs_) {
      const Arc& old = face_[f].arc;
      bool same = old.size == a.size && old.size <= Arc::kMax;
      for (std::size_t d = 0; same && d < a.size; ++d) same = old.face[d] == a.face[d];
      face_[f].arc = a;
      if (same && !arc_new_centre(f)) continue;
      centered_[face_hot_[f].center][bucket(a.size)].push_back(f);
      for (std::size_t d = 0; d < a.size && d < Arc::kMax; ++d) {
        if (face_arcs_.size() <= a.face[d]) face_arcs_.resize(a.face[d] + 1);
        face_arcs_[a.face[d]].push_back(f);
      }
    }
    for (const auto& [f, a] : pending_angles_) {
      for (int k = 0; k < 3; ++k) winding_[fine_faces_[f][k]].sum += a[k] - face_[f].angle[k];
      face_[f].angle = a;
    }
  }
  bool arc_new_centre(std::uint32_t f) const {
    for (const auto& [g, c] : pending_)
      if (g == f) return true;
    return false;
  }

  struct Move {
    std::uint32_t point, local_face;
    Vec3 bary;
    std::uint32_t old_face;
    Vec3 old_bary;
  };

  const Mesh& mesh_;
  MapsOptions options_;
  const std::vector<std::uint32_t>& input_id_;  // #V local: the input vertex id
  std::vector<std::uint32_t> local_id_;         // #V input: the local vertex id
  LevelMesh level_;
  std::vector<Role> role_;
  std::vector<std::uint32_t> line_prev_, line_next_;
  std::uint32_t stamp_value_ = 0;
  static constexpr std::size_t kArcBuckets = 5;  // arcs of 1, 2, 3, 4 and more faces
  std::vector<std::array<std::vector<std::uint32_t>, kArcBuckets>> centered_;  // #V: fine faces charted in its fan, by arc size (may hold stale ones)
  const std::vector<std::uint32_t> no_arcs_;
  std::vector<std::vector<std::uint32_t>> face_arcs_;  // level face: fine faces whose fan chart unfolds it (may hold stale ones)
  std::vector<std::array<std::uint32_t, 3>> fine_faces_;  // #F fine: its corners
  std::vector<std::uint32_t> vf_begin_, vf_face_;         // fine faces at each fine vertex
  std::vector<std::uint8_t> vf_corner_;                   // the vertex's corner in each
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pending_;
  std::vector<std::pair<std::uint32_t, std::array<double, 3>>> pending_angles_;
  struct Arc {
    static constexpr std::size_t kMax = detail::LevelMesh::Chart::kArc;
    std::uint8_t size = 0;
    std::uint32_t face[kMax];
  };
  std::vector<std::pair<std::uint32_t, Arc>> pending_arcs_;
  std::vector<std::uint32_t> changed_, winding_vertices_;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> diagonal_;
  // What the checks keep per fine face, together: the chart's arc and angles.
  struct FaceState {
    Arc arc;
    std::array<double, 3> angle{};  // at its corners, in its chart at the current level
  };
  std::vector<FaceState> face_;  // #F fine
  // Per fine vertex: the sum of its triangles' angles (face_[].angle), a removal's change of it
  // (valid where delta_stamp is the removal's stamp), and the stamp of its last winding check.
  struct Winding {
    double sum = 0, delta = 0;
    std::uint32_t delta_stamp = 0, stamp = 0;
  };
  std::vector<Winding> winding_;
  // The hottest per-face state apart: the stamp of the last check, the fan its chart unfolds
  // (kNone for a single face).
  struct FaceHot {
    std::uint32_t stamp = 0, center = kNone;
  };
  std::vector<FaceHot> face_hot_;  // #F fine
  struct MoveMark {  // per fine vertex: moved by the removal stamped, as moved_[index]
    std::uint32_t stamp = 0, index = 0;
  };
  std::vector<MoveMark> move_mark_;
  std::uint32_t removed_ = kNone;  // the vertex being removed
  bool removed_boundary_ = false;  // ... and whether it is on the boundary (its ring open)
  std::vector<std::uint64_t> refused_;  // #V: fingerprint at the last refusal
  std::vector<RingMeasures> measure_;     // #V: removal priority inputs, valid at measure_version_
  std::vector<std::uint32_t> measure_version_;
  detail::LevelMesh::Chart chart_;
  MapsStats stats_;
  // Scratch reused across removals.
  std::vector<std::uint32_t> ring_, ring_faces_, new_faces_;
  std::vector<Vec3> positions_;
  std::vector<LocalTriangle> tris_;
  std::vector<Move> moved_;
  std::vector<std::uint32_t> unfold_points_;  // smoothing scratch
  detail::LevelMesh::Unfolding unfolding_;
  std::vector<Vec2> unfold_xy_;
  struct SmoothFace {
    std::array<double, 3> angle{};  // at its corners, in its chart
    double worst = 1;              // its angle distortion
    bool valid = false;
  };
  std::vector<SmoothFace> smooth_face_, after_;  // #F fine: the smoothing's look at each triangle
  std::vector<std::pair<std::uint32_t, double>> angle_change_;
};

}  // namespace

std::size_t default_base_size(std::size_t vertices) { return std::clamp<std::size_t>(vertices / 64, 100, 2000); }

namespace {

// The hierarchy's working copy of a mesh: vertices in Morton order of their positions, so that
// what one removal touches lies close together in memory (files often list vertices in no spatial
// order: in bunny00.off a face's corners lie half the vertex array apart). Faces keep their order
// and their corners' order, and every tie the hierarchy breaks by vertex id it breaks by input id:
// the result is the one the input order gives, bit for bit. (The correspondence is sensitive to
// the smallest change of the parameterization, so it must not depend on how memory is laid out.)
struct LocalOrder {
  Mesh mesh;                            // positions and topology only
  std::vector<std::uint32_t> input_id;  // #V: the input vertex of each local vertex
};

std::uint64_t morton_key(Vec3 p, Vec3 lo, Vec3 scale) {
  auto spread = [](std::uint64_t x) {  // 21 bits to every third bit
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffull;
    x = (x | x << 16) & 0x1f0000ff0000ffull;
    x = (x | x << 8) & 0x100f00f00f00f00full;
    x = (x | x << 4) & 0x10c30c30c30c30c3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
  };
  auto q = [](double t) { return static_cast<std::uint64_t>(std::clamp(t, 0.0, 1.0) * 2097151.0); };
  return spread(q((p.x - lo.x) * scale.x)) | spread(q((p.y - lo.y) * scale.y)) << 1 | spread(q((p.z - lo.z) * scale.z)) << 2;
}

LocalOrder local_order(const Mesh& input) {
  const std::size_t nv = input.positions.size();
  Vec3 lo = input.positions.empty() ? Vec3{} : input.positions[0], hi = lo;
  for (const Vec3& p : input.positions)
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)}, hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  auto inv = [](double extent) { return extent > 0 ? 1 / extent : 0.0; };
  const Vec3 scale{inv(hi.x - lo.x), inv(hi.y - lo.y), inv(hi.z - lo.z)};
  std::vector<std::pair<std::uint64_t, std::uint32_t>> key(nv);
  for (std::uint32_t v = 0; v < nv; ++v) key[v] = {morton_key(input.positions[v], lo, scale), v};
  std::sort(key.begin(), key.end());
  LocalOrder out;
  out.input_id.resize(nv);
  std::vector<std::uint32_t> local(nv);
  out.mesh.positions.resize(nv);
  for (std::uint32_t v = 0; v < nv; ++v) {
    out.input_id[v] = key[v].second;
    local[key[v].second] = v;
    out.mesh.positions[v] = input.positions[key[v].second];
  }
  const HalfedgeMesh& t = input.topology;
  std::vector<std::array<std::uint32_t, 3>> faces;
  faces.reserve(t.n_faces());
  for (Face f : t.faces()) {
    const auto c = t.face_vertices(f);
    faces.push_back({local[c[0].idx], local[c[1].idx], local[c[2].idx]});
  }
  // Faces in the order of their lowest vertex, so that a fine face's neighbours sit near it in
  // memory as the vertices' do. Each face keeps its corner order: the charts' conventions follow it.
  auto lowest = [](const std::array<std::uint32_t, 3>& f) { return std::min({f[0], f[1], f[2]}); };
  std::stable_sort(faces.begin(), faces.end(), [&](const auto& a, const auto& b) { return lowest(a) < lowest(b); });
  out.mesh.topology = HalfedgeMesh::from_triangles(nv, faces);
  return out;
}

double mean_distortion(const std::vector<DistortionSample>& samples) {
  std::vector<DistortionSample> valid;
  valid.reserve(samples.size());
  for (const auto& s : samples)
    if (s.weight > 0) valid.push_back(s);
  const Distortion d = summarize_distortion(valid, false);
  return d.angle_mean + d.area_mean;
}

}  // namespace

Parameterization build_maps(const Mesh& mesh, const Features& features, const MapsOptions& options) {
  validate_features(mesh, features);
  MapsOptions o = options;
  if (o.base_size == 0) o.base_size = default_base_size(mesh.positions.size());
  const LocalOrder local = local_order(mesh);
  std::vector<std::uint32_t> local_id(mesh.positions.size());
  for (std::uint32_t v = 0; v < local_id.size(); ++v) local_id[local.input_id[v]] = v;
  Features lf = features;
  for (auto& p : lf.points) p = local_id[p];
  for (auto& l : lf.lines)
    for (auto& v : l.vertices) v = local_id[v];
  Hierarchy h(local.mesh, lf, o, local.input_id);
  h.run();
  if (o.smoothing_iterations > 0) {
    // Kept only when it lowers the distortion: only the faces at moved points change.
    std::vector<DistortionSample> samples;
    h.distortion_samples(samples);
    const double before = mean_distortion(samples);
    const std::vector<BasePoint> saved = h.parameter_points();
    std::vector<std::uint32_t> moved;
    const std::size_t moves = h.smooth(o.smoothing_iterations, &moved);
    h.distortion_samples(samples, &moved);
    if (moves > 0 && mean_distortion(samples) < before) {
      Parameterization p = h.result();
      p.stats.smoothing_moves = moves;
      return p;
    }
    h.restore_parameter_points(saved);
  }
  return h.result();
}

}  // namespace meshmorph
