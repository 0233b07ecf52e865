#pragma once

#include <array>
#include <span>
#include <vector>

#include "closest_point.h"
#include "meshmorph/correspond/correspond.h"

namespace meshmorph::detail {

/// The inverse of apply_similarity: x -> R^T (x - t) / scale.
Vec3 apply_inverse(const Similarity& s, Vec3 x);

/// Least-squares similarity taking from[i] to to[i] (Umeyama 1991); needs 3 or more non-collinear pairs.
Similarity procrustes(std::span<const Vec3> from, std::span<const Vec3> to);

/// Centroid and principal axes of both meshes' vertices; of the four proper rotations matching the
/// axes, the one whose mapped sample lies closest to the target.
Similarity pca_alignment(const Mesh& source, const Mesh& target, const ClosestPoint& closest, bool by_area = false);

struct IcpResult {
  Similarity transform;
  int iterations = 0;
  double rms = 0;  // root mean square point-to-plane residual of the kept pairs, at the end
};

/// Chen–Medioni point-to-plane ICP from `start`: rigid (the scale of `start` is kept), or with
/// `fit_scale` a similarity; pairs farther than 3 median distances are dropped each step; feature
/// pairs, if any, are added with weight 10.
IcpResult icp(const Mesh& source, const Mesh& target, const ClosestPoint& closest, Similarity start,
              std::span<const Vec3> feature_from, std::span<const Vec3> feature_to, int max_iterations,
              bool fit_scale = false);

}  // namespace meshmorph::detail
