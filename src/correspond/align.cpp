#include "align.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace meshmorph::detail {
namespace {

Eigen::Vector3d ev(Vec3 v) { return {v.x, v.y, v.z}; }
Vec3 vv(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Matrix3d to_eigen(const std::array<double, 9>& r) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = r[3 * i + j];
  return m;
}
std::array<double, 9> from_eigen(const Eigen::Matrix3d& m) {
  std::array<double, 9> r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[3 * i + j] = m(i, j);
  return r;
}

// Every k-th vertex, about n of them.
std::vector<Vec3> sample(const Mesh& mesh, std::size_t n) {
  const std::size_t nv = mesh.positions.size(), step = std::max<std::size_t>(1, nv / n);
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < nv; i += step) out.push_back(mesh.positions[i]);
  return out;
}

// The unit normal of face f.
Vec3 face_normal(const Mesh& mesh, std::uint32_t f) { return normalized(mesh.face_vector_area(Face(f))); }

}  // namespace

Vec3 apply_inverse(const Similarity& s, Vec3 x) {
  const auto& r = s.rotation;
  const Vec3 d = (x - s.translation) / s.scale;
  return {r[0] * d.x + r[3] * d.y + r[6] * d.z, r[1] * d.x + r[4] * d.y + r[7] * d.z, r[2] * d.x + r[5] * d.y + r[8] * d.z};
}

Similarity procrustes(std::span<const Vec3> from, std::span<const Vec3> to) {
  const std::size_t n = from.size();
  Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mf += ev(from[i]), mt += ev(to[i]);
  mf /= double(n), mt /= double(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = ev(from[i]) - mf, b = ev(to[i]) - mt;
    cov += b * a.transpose();
    var += a.squaredNorm();
  }
  cov /= double(n), var /= double(n);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
  const double scale = var > 0 ? (svd.singularValues().asDiagonal() * d).trace() / var : 1.0;
  Similarity s;
  s.rotation = from_eigen(r);
  s.scale = scale;
  s.translation = vv(mt - scale * r * mf);
  return s;
}

Similarity pca_alignment(const Mesh& source, const Mesh& target, const ClosestPoint& closest, bool by_area) {
  // Vertex averages, or the surface's own moments (area-weighted: the same for a mesh and any
  // remesh of it, where vertex averages follow the vertex density): ∫x dA and
  // ∫x xᵀ dA = A/12 (Σ v vᵀ + s sᵀ), s = Σ v, per triangle.
  auto frame = [by_area](const Mesh& m, Eigen::Vector3d& mean, Eigen::Matrix3d& axes, double& spread) {
    mean.setZero();
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    if (by_area) {
      Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
      double area = 0;
      for (Face f : m.topology.faces()) {
        const auto v = m.topology.face_vertices(f);
        const Eigen::Vector3d a = ev(m.positions[v[0].idx]), b = ev(m.positions[v[1].idx]), d = ev(m.positions[v[2].idx]);
        const double fa = 0.5 * (b - a).cross(d - a).norm();
        const Eigen::Vector3d sum = a + b + d;
        area += fa;
        mean += fa / 3 * sum;
        second += fa / 12 * (a * a.transpose() + b * b.transpose() + d * d.transpose() + sum * sum.transpose());
      }
      if (!(area > 0)) area = 1;
      mean /= area;
      c = second / area - mean * mean.transpose();
    } else {
      for (const Vec3& p : m.positions) mean += ev(p);
      mean /= double(m.positions.size());
      for (const Vec3& p : m.positions) c += (ev(p) - mean) * (ev(p) - mean).transpose();
      c /= double(m.positions.size());
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
    axes = es.eigenvectors();
    if (axes.determinant() < 0) axes.col(0) *= -1;
    spread = std::sqrt(std::max(c.trace(), 1e-300));
  };
  Eigen::Vector3d ms, mt;
  Eigen::Matrix3d as, at;
  double ss, st;
  frame(source, ms, as, ss);
  frame(target, mt, at, st);
  const std::vector<Vec3> pts = sample(source, 500);
  Similarity best;
  double best_cost = 1e300;
  for (int flip = 0; flip < 4; ++flip) {
    Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
    if (flip & 1) f(0, 0) = -1, f(2, 2) = -1;
    if (flip & 2) f(1, 1) = -1, f(2, 2) *= -1;
    const Eigen::Matrix3d r = at * f * as.transpose();
    Similarity s;
    s.rotation = from_eigen(r);
    s.scale = st / ss;
    s.translation = vv(mt - s.scale * r * ms);
    double cost = 0;
    for (const Vec3& p : pts) {
      Vec3 q;
      const Vec3 x = apply_similarity(s, p);
      closest.closest(x, &q);
      cost += squared_norm(q - x);
    }
    if (cost < best_cost) best_cost = cost, best = s;
  }
  return best;
}

IcpResult icp(const Mesh& source, const Mesh& target, const ClosestPoint& closest, Similarity start,
              std::span<const Vec3> feature_from, std::span<const Vec3> feature_to, int max_iterations, bool fit_scale) {
  const std::vector<Vec3> pts = sample(source, 3000);
  IcpResult out{start, 0, 0};
  Vec3 lo = pts.front(), hi = pts.front();
  for (const Vec3& p : pts)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  const double size = start.scale * norm(hi - lo);  // of the sample, in the target frame
  Eigen::Matrix3d r = to_eigen(start.rotation);
  Eigen::Vector3d t = ev(start.translation);
  double s = start.scale;
  std::vector<double> dist(pts.size());
  std::vector<Vec3> q(pts.size()), n(pts.size()), x(pts.size());
  std::vector<std::uint32_t> last(pts.size(), ~0u);  // each sample's last closest face: a hint, the same answers faster
  for (int it = 0; it < max_iterations; ++it) {
    for (std::size_t i = 0; i < pts.size(); ++i) {
      x[i] = vv(s * r * ev(pts[i]) + t);
      const SurfacePoint sp = closest.closest(x[i], &q[i], last[i]);
      last[i] = sp.face;
      n[i] = face_normal(target, sp.face);
      dist[i] = norm(q[i] - x[i]);
    }
    std::vector<double> sorted = dist;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double cut = 3 * sorted[sorted.size() / 2] + 1e-300;
    // Linearised: minimise sum ((x + omega × x + sigma x + dt - q) . n)^2 over small (omega, dt,
    // sigma), sigma (the relative change of scale) held at 0 for a rigid fit.
    Eigen::Matrix<double, 7, 7> a = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
    double residual = 0;
    std::size_t kept = 0;
    auto add = [&](Vec3 xi, Vec3 qi, Vec3 ni, double w) {
      const Eigen::Vector3d xe = ev(xi), ne = ev(ni);
      Eigen::Matrix<double, 7, 1> row;
      row << xe.cross(ne), ne, fit_scale ? xe.dot(ne) : 0.0;
      const double d = (ev(qi) - xe).dot(ne);
      a += w * row * row.transpose();
      b += w * row * d;
    };
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (dist[i] > cut) continue;
      add(x[i], q[i], n[i], 1.0);
      residual += std::pow(dot(q[i] - x[i], n[i]), 2);
      ++kept;
    }
    for (std::size_t i = 0; i < feature_from.size(); ++i) {
      const Vec3 xi = vv(s * r * ev(feature_from[i]) + t);
      for (int k = 0; k < 3; ++k) {  // point-to-point: three planes
        Vec3 e{};
        e[k] = 1;
        add(xi, feature_to[i], e, 10.0);
      }
    }
    out.rms = kept ? std::sqrt(residual / double(kept)) : 0;
    out.iterations = it + 1;
    if (!fit_scale) a(6, 6) = 1;  // sigma = 0
    Eigen::Matrix<double, 7, 1> step = a.ldlt().solve(b);
    if (!step.allFinite()) break;
    // A trust region: a flat source (a plate, a blade) leaves its in-plane motions unconstrained by
    // point-to-plane distances, and the solve then steps far off, where every closest-point query
    // sees the whole mesh (blade -> ChineseDragon diverged to 10^9 and took minutes). A step moves
    // the sample at most its size and changes the scale at most by half: enough to stop the
    // run-away, and never reached by the fits between the shapes tried. (Rotations are not cut: a
    // cut at a radian, or a quarter of each, changed the alignments of bull -> camel, cactus -> dino
    // and hand -> cow, whose early steps turn that far.)
    step /= std::max({step.segment<3>(3).norm() / size, 2 * std::abs(step(6)), 1.0});
    const Eigen::Vector3d omega = step.head<3>(), dt = step.segment<3>(3);
    const double sigma = step(6);
    const double angle = omega.norm();
    const Eigen::Matrix3d dr = angle > 0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    // y = (1 + sigma) dR (s R p + t) + dt
    r = dr * r;
    s *= 1 + sigma;
    t = (1 + sigma) * (dr * t) + dt;
    // Converged: the step is below what the changing set of kept pairs makes it jitter by (about
    // 1e-6 of the size once the residual stops falling).
    if (angle < 1e-5 && std::abs(sigma) < 1e-5 && dt.norm() < 1e-5 * size) break;
  }
  out.transform.rotation = from_eigen(r);
  out.transform.translation = vv(t);
  out.transform.scale = s;
  return out;
}

}  // namespace meshmorph::detail

namespace meshmorph {

Vec3 apply_similarity(const Similarity& s, Vec3 x) {
  const auto& r = s.rotation;
  return s.scale * Vec3{r[0] * x.x + r[1] * x.y + r[2] * x.z, r[3] * x.x + r[4] * x.y + r[5] * x.z,
                        r[6] * x.x + r[7] * x.y + r[8] * x.z} +
         s.translation;
}

Similarity inverse_similarity(const Similarity& s) {
  Similarity out;
  const auto& r = s.rotation;
  out.rotation = {r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]};  // a rotation's inverse is its transpose
  out.scale = 1 / s.scale;
  out.translation = Vec3{} - apply_similarity(out, s.translation);
  return out;
}

}  // namespace meshmorph
