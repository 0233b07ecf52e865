#include "sphere.h"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "meshmorph/mesh/halfedge_mesh.h"

namespace meshmorph::detail {
namespace {

// Möbius addition in the unit ball: a ⊕ x. x ↦ (−a) ⊕ x maps the sphere onto itself, a to the
// centre; y ↦ a ⊕ y undoes it.
Vec3 mobius_add(Vec3 a, Vec3 x) {
  const double ax = dot(a, x), aa = dot(a, a), xx = dot(x, x);
  return ((1 + 2 * ax + xx) * a + (1 - aa) * x) / (1 + 2 * ax + aa * xx);
}

double cross2(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }

constexpr double kFar = 1e150;  // |z| beyond this: the pole

}  // namespace

std::optional<SphereChart> SphereChart::build(std::size_t n, std::span<const std::array<std::uint32_t, 3>> faces) {
  if (n < 4 || 2 * n != faces.size() + 4) return std::nullopt;  // closed genus 0: F = 2V − 4
  HalfedgeMesh hm;
  try {
    hm = HalfedgeMesh::from_triangles(n, faces);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  for (Vertex v : hm.vertices())
    if (hm.is_boundary(v)) return std::nullopt;
  SphereChart c;
  c.faces_.assign(faces.begin(), faces.end());
  // The pole: the highest valence (its star, outside the ring, is the one curved region).
  for (Vertex v : hm.vertices())
    if (hm.valence(v) > hm.valence(Vertex(c.pole_))) c.pole_ = v.idx;
  std::vector<Vertex> ring;
  hm.ring(Vertex(c.pole_), ring);
  for (Vertex r : ring) c.ring_.push_back(r.idx);
  const std::size_t k = c.ring_.size();
  c.ring_face_.assign(k, 0);
  for (std::uint32_t f = 0; f < faces.size(); ++f)
    for (int s = 0; s < 3; ++s)
      if (faces[f][s] == c.pole_)
        for (std::size_t i = 0; i < k; ++i)
          if (faces[f][(s + 1) % 3] == c.ring_[i] && faces[f][(s + 2) % 3] == c.ring_[(i + 1) % k]) c.ring_face_[i] = f;
  // Tutte with uniform weights: the ring evenly on the unit circle, every other vertex the mean of
  // its neighbours. (Mean value weights of the 3D base domain were tried: they are near conformal,
  // and a conformal map squeezes a protrusion exponentially — the base vertices of a cow's leg
  // landed within 1e-15 of each other, below what doubles can orient.)
  std::vector<std::vector<std::uint32_t>> nb(n);
  for (Vertex v : hm.vertices()) {
    std::vector<Vertex> r;
    hm.ring(v, r);
    for (Vertex w : r) nb[v.idx].push_back(w.idx);
  }
  std::vector<int> index(n, -1);
  c.z_.assign(n, Vec2{0, 0});
  std::vector<char> fixed(n, 0);
  fixed[c.pole_] = 1;
  for (std::size_t i = 0; i < k; ++i) {
    const double a = 2 * std::numbers::pi * double(i) / double(k);
    c.z_[c.ring_[i]] = {std::cos(a), std::sin(a)};
    fixed[c.ring_[i]] = 1;
  }
  for (std::uint32_t r : c.ring_) c.centre_ = c.centre_ + (1.0 / double(k)) * c.z_[r];
  int unknowns = 0;
  for (std::size_t v = 0; v < n; ++v)
    if (!fixed[v]) index[v] = unknowns++;
  if (unknowns > 0) {
    std::vector<Eigen::Triplet<double>> trip;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(unknowns, 2);
    for (std::size_t v = 0; v < n; ++v) {
      if (index[v] < 0) continue;
      trip.emplace_back(index[v], index[v], double(nb[v].size()));
      for (const std::uint32_t w : nb[v]) {
        if (index[w] >= 0) trip.emplace_back(index[v], index[w], -1.0);
        else rhs.row(index[v]) += Eigen::RowVector2d(c.z_[w].x, c.z_[w].y);  // a ring vertex: interior vertices never touch the pole
      }
    }
    Eigen::SparseMatrix<double> a(unknowns, unknowns);
    a.setFromTriplets(trip.begin(), trip.end());
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(a);
    if (lu.info() != Eigen::Success) return std::nullopt;
    const Eigen::MatrixXd sol = lu.solve(rhs);
    for (std::size_t v = 0; v < n; ++v)
      if (index[v] >= 0) c.z_[v] = {sol(index[v], 0), sol(index[v], 1)};
  }
  // The lift, then Möbius maps that move the vertices' centroid to the centre (Tutte crowds the
  // inner vertices together; a Möbius map is a homeomorphism of the sphere, so nothing folds).
  c.vertex_.resize(n);
  for (std::size_t v = 0; v < n; ++v) c.vertex_[v] = v == c.pole_ ? Vec3{0, 0, 1} : c.lift(c.z_[v]);
  for (int it = 0; it < 200; ++it) {
    Vec3 m;
    for (const Vec3& p : c.vertex_) m += p;
    m = m / double(n);
    if (norm(m) < 1e-6) break;
    const Vec3 a = 0.5 * m;
    for (Vec3& p : c.vertex_) p = normalized(mobius_add(-1.0 * a, p));
    c.centring_.push_back(a);
  }
  return c;
}

Vec3 SphereChart::lift(Vec2 z) const {
  Vec3 u;
  const double s = z.x * z.x + z.y * z.y;
  if (!(s < kFar * kFar)) {
    u = {0, 0, 1};
  } else {
    u = Vec3{2 * z.x, 2 * z.y, s - 1} / (s + 1);
  }
  for (const Vec3& a : centring_) u = normalized(mobius_add(-1.0 * a, u));
  return u;
}

Vec2 SphereChart::unlift(Vec3 y) const {
  Vec3 u = normalized(y);
  for (auto it = centring_.rbegin(); it != centring_.rend(); ++it) u = normalized(mobius_add(*it, u));
  const double d = 1 - u.z;
  if (d < 1e-300) return {kFar, 0};
  // Stereographic projection from the north pole, written to lose no precision near it.
  return {u.x / d, u.y / d};
}

Vec3 SphereChart::direction(const BasePoint& p) const {
  const auto& f = faces_[p.face];
  int sp = -1;
  for (int s = 0; s < 3; ++s)
    if (f[s] == pole_) sp = s;
  if (sp < 0) return lift(p.bary.x * z_[f[0]] + p.bary.y * z_[f[1]] + p.bary.z * z_[f[2]]);
  // A pole face: the ray through the point of the ring edge, out to infinity at the pole.
  const double wp = p.bary[sp], w1 = p.bary[(sp + 1) % 3], w2 = p.bary[(sp + 2) % 3];
  if (!(w1 + w2 > 1e-15)) return lift({kFar, 0});
  const Vec2 e = (1 / (w1 + w2)) * (w1 * z_[f[(sp + 1) % 3]] + w2 * z_[f[(sp + 2) % 3]]);
  return lift(centre_ + (1 / std::max(1 - wp, 1e-150)) * (e - centre_));
}

BasePoint SphereChart::locate(Vec3 y) const {
  const Vec2 z = unlift(y);
  const std::size_t k = ring_.size();
  auto pole_point = [&](std::uint32_t f, double wp, std::uint32_t a, double wa, std::uint32_t b, double wb) {
    BasePoint out{f, {}};
    for (int s = 0; s < 3; ++s) out.bary[s] = faces_[f][s] == pole_ ? wp : faces_[f][s] == a ? wa : faces_[f][s] == b ? wb : 0.0;
    return out;
  };
  if (!(std::abs(z.x) < kFar)) return pole_point(ring_face_[0], 1, ring_[0], 0, ring_[1 % k], 0);
  // Inside the ring: the planar triangle holding z.
  double best = -1e300;
  BasePoint in;
  for (std::uint32_t f = 0; f < faces_.size(); ++f) {
    const auto& t = faces_[f];
    if (t[0] == pole_ || t[1] == pole_ || t[2] == pole_) continue;
    const Vec2 a = z_[t[0]], b = z_[t[1]], c = z_[t[2]];
    const double d = cross2(b - a, c - a);
    if (d == 0) continue;
    const Vec3 w{cross2(b - z, c - z) / d, cross2(c - z, a - z) / d, cross2(a - z, b - z) / d};
    const double m = std::min({w.x, w.y, w.z});
    if (m > best) best = m, in = {f, w};
  }
  if (best >= -1e-12) {
    Vec3 w{std::max(in.bary.x, 0.0), std::max(in.bary.y, 0.0), std::max(in.bary.z, 0.0)};
    in.bary = w / (w.x + w.y + w.z);
    return in;
  }
  // Outside: the ring edge the ray from the ring's centroid through z crosses (the ring is a convex
  // polygon, so exactly one); the pole weight grows with the distance beyond it.
  const Vec2 d = z - centre_;
  std::size_t best_edge = 0;
  double best_miss = 1e300, best_t = 0, best_s = 1;
  for (std::size_t i = 0; i < k; ++i) {
    const Vec2 a = z_[ring_[i]] - centre_, b = z_[ring_[(i + 1) % k]] - centre_;
    // (1 − t) a + t b = s d
    const double det = cross2(b - a, -1.0 * d);
    if (det == 0) continue;
    const double t = cross2(-1.0 * a, -1.0 * d) / det, s = cross2(b - a, -1.0 * a) / det;
    if (s <= 0) continue;
    const double miss = std::max({0.0, -t, t - 1});
    if (miss < best_miss) best_miss = miss, best_edge = i, best_t = t, best_s = s;
  }
  const double tc = std::clamp(best_t, 0.0, 1.0), wp = std::clamp(1 - best_s, 0.0, 1.0);
  return pole_point(ring_face_[best_edge], wp, ring_[best_edge], (1 - wp) * (1 - tc), ring_[(best_edge + 1) % k], (1 - wp) * tc);
}

std::array<double, 9> best_rotation(std::span<const Vec3> a, std::span<const Vec3> b, std::span<const double> w) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) h += w[i] * Eigen::Vector3d(b[i].x, b[i].y, b[i].z) * Eigen::Vector3d(a[i].x, a[i].y, a[i].z).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
  return {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
}

Vec3 rotate(const std::array<double, 9>& r, Vec3 v) {
  return {r[0] * v.x + r[1] * v.y + r[2] * v.z, r[3] * v.x + r[4] * v.y + r[5] * v.z, r[6] * v.x + r[7] * v.y + r[8] * v.z};
}


Vec3 SphereMobius::operator()(Vec3 x) const { return normalized(rotate(r, mobius_add(a, x))); }

namespace {

// The rotation by the rotation vector w (Rodrigues), row-major.
std::array<double, 9> rotation_of(const Eigen::Vector3d& w) {
  const Eigen::Matrix3d m = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
  return {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
}

// Parameters: the boost (3) and the rotation vector (3).
SphereMobius mobius_of(const Eigen::Matrix<double, 6, 1>& p, double max_boost) {
  SphereMobius t;
  Vec3 a{p(0), p(1), p(2)};
  const double n = norm(a);
  if (n > max_boost) a = (max_boost / n) * a;
  t.a = a;
  t.r = rotation_of(p.tail<3>());
  return t;
}

}  // namespace

SphereMobius fit_mobius(std::span<const Vec3> a, std::span<const Vec3> b, std::span<const double> w, double max_boost) {
  using P = Eigen::Matrix<double, 6, 1>;
  const std::size_t n = a.size();
  auto residual = [&](const P& p, Eigen::VectorXd& r) {
    const SphereMobius t = mobius_of(p, max_boost);
    r.resize(3 * Eigen::Index(n));
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = std::sqrt(w[i]) * (t(a[i]) - b[i]);
      r(3 * i) = d.x, r(3 * i + 1) = d.y, r(3 * i + 2) = d.z;
    }
    return r.squaredNorm();
  };
  P p = P::Zero();
  Eigen::VectorXd r, rp, rm;
  double e = residual(p, r), lambda = 1e-3;
  Eigen::MatrixXd jac(3 * Eigen::Index(n), 6);
  for (int it = 0; it < 100 && e > 1e-28; ++it) {
    constexpr double h = 1e-7;
    for (int k = 0; k < 6; ++k) {
      P q = p;
      q(k) += h;
      residual(q, rp);
      q(k) -= 2 * h;
      residual(q, rm);
      jac.col(k) = (rp - rm) / (2 * h);
    }
    const Eigen::Matrix<double, 6, 6> jtj = jac.transpose() * jac;
    const P g = jac.transpose() * r;
    bool improved = false, converged = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> m = jtj;
      m.diagonal() += lambda * (jtj.diagonal().array() + 1e-12).matrix();
      const P q = p - m.ldlt().solve(g);
      Eigen::VectorXd rq;
      const double eq = residual(q, rq);
      if (eq < e) {
        converged = e - eq <= 1e-12 * e;
        p = q, r = rq, e = eq, improved = true;
        lambda = std::max(lambda / 3, 1e-9);
      } else {
        lambda *= 4;
      }
    }
    if (!improved || converged) break;
  }
  return mobius_of(p, max_boost);
}

}  // namespace meshmorph::detail
