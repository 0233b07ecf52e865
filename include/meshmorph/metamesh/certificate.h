// The certificate that a metamesh is a common refinement of the source and the target
// (../shared/DESIGN.md, "The certificate"; docs/morph.md). It reads only what the metamesh PLY holds
// (positions on both sides, input vertex and face ids), so it checks a metamesh however it was made.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

/// Tolerances: a corner may lie this far from its input face (3D distance, relative to the face's
/// longest edge), and the metamesh faces inside an input face must sum to its area within this
/// relative error.
inline constexpr double kCertificateTolerance = 1e-9;

/// The plane frame the certificate judges an input face's metamesh faces in: the origin at its
/// first corner, e1 along its first edge, e2 in its plane (a right-handed pair about its normal).
/// `degenerate` for a face of no length or area. A metamesh face is positive in its input face when
/// the exact orientation of its corners' `project`ions is.
struct InputFaceFrame {
  Vec3 origin, e1, e2, n;
  bool degenerate = true;
  Vec2 project(Vec3 x) const {
    const Vec3 d = x - origin;
    return {dot(d, e1), dot(d, e2)};
  }
};
InputFaceFrame input_face_frame(Vec3 a, Vec3 b, Vec3 c);

struct CertificateSide {
  std::size_t faces_outside = 0;       // a corner outside its input face or off its plane
  std::size_t faces_not_positive = 0;  // zero or negative area in the input face's plane
  std::size_t faces_bad_area = 0;      // input faces whose metamesh faces do not add up to their area
  double max_area_error = 0;           // relative, over input faces
  double max_outside = 0;              // largest distance of a corner from its input face / the face's longest edge
  std::size_t vertices_missing = 0;    // input vertices that are not exactly one metamesh vertex
  std::size_t vertices_moved = 0;      // input vertices whose metamesh vertex is not at their position
  bool reversed = false;               // every face is negative: the input's orientation is the opposite
};

struct Certificate {
  CertificateSide source, target;
  bool manifold = false;
  long euler_characteristic = 0, expected_euler_characteristic = 0;
  std::size_t boundary_loops = 0, expected_boundary_loops = 0;
  std::size_t components = 0;
  std::size_t unreferenced_vertices = 0;
  std::size_t feature_mismatches = 0;  // feature point pairs whose vertices are not one metamesh vertex
  std::vector<std::string> failures;   // one sentence per property that does not hold
  bool holds() const { return failures.empty(); }
};

/// Checks every property of the certificate; never throws for a metamesh that fails them (they are
/// reported), only for arrays of the wrong sizes or ids out of range (InputError).
Certificate certify(const Mesh& source, const Mesh& target, const Metamesh& m, const FeaturePairs* features = nullptr);

}  // namespace meshmorph
