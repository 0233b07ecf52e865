// The metamesh (paper §4.3): the common refinement of the source and the target mesh, whose
// vertices are the source vertices, the target vertices and the crossings of their edges, each
// with its position on both surfaces. See docs/morph.md.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"

namespace meshmorph {

/// A triangle mesh every face of which lies inside one source face at the source positions and
/// inside one target face at the target positions. Faces are oriented as the source's.
struct Metamesh {
  std::vector<Vec3> source_position, target_position;      // #M: P_s, P_t
  std::vector<SurfacePoint> source_point, target_point;    // #M: where it is on each input (face + weights)
  std::vector<std::int32_t> source_vertex, target_vertex;  // #M: the input vertex it is, or -1
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<std::uint32_t> source_face, target_face;     // #MF: the input faces containing it
};

/// The same metamesh with the roles of source and target exchanged (P_s and P_t, the points, the
/// input vertices and faces): the metamesh of the pair the other way round. Its faces stay as they
/// are: a certified metamesh is positive at both positions.
Metamesh swap_sides(Metamesh m);

struct MetameshStats {
  std::size_t intersections = 0;  // vertices where a source edge crosses a target edge
  std::size_t coincident = 0;     // vertices that are a source and a target vertex at once
  std::size_t triangulated_overlays = 0;  // base-face overlays (first and redone) made by a constrained triangulation (the rest: the arrangement directly; docs/morph.md)
  std::size_t exact_faces = 0;    // of them, those whose overlay needed exact crossings (the rest: rounded, checked)
  std::size_t redone_faces = 0;   // overlays redone with refinement edges where the target's map folded a face (docs/morph.md)
  std::size_t refined_cells = 0;  // target faces whose cell of an overlay was cut by its refinement edges in place of a redone overlay (docs/morph.md)
  std::size_t welded = 0;         // vertices joined across a sub-precision edge (see docs/morph.md, "Weld")
  std::size_t flaps_removed = 0;  // pairs of opposite faces on the same three vertices the weld left (docs/morph.md)
  std::size_t unorientable_welded = 0;  // of `welded`: short edges of faces their doubles cannot orient (docs/morph.md, "Weld")
  std::size_t needles_flipped = 0;  // faces thinner than rounding turned by an edge flip (see docs/morph.md)
  std::size_t estimate_faces = 0;  // the size the crossing estimate predicts (../shared/DESIGN.md)
  bool reused_source_index = false;  // the correspondence's Π_s⁻¹ served (Correspondence::source_index), not one of its own
  double seconds = 0;
};

struct MetameshOptions {
  std::function<void(double fraction)> on_progress;  // called now and then with the share done
  /// Each base face's overlay as the arrangement of its segments, traced and ear-clipped directly,
  /// where that is exact (docs/morph.md); false: every base face by a constrained triangulation,
  /// the reference the direct overlay is tested against.
  bool direct = true;
  /// When positive, the overlay stops (MetameshTooLarge) as soon as it has made more than this many
  /// faces: for a caller with another map to try, or a smaller metamesh already.
  std::size_t max_faces = 0;
};

/// The crossing estimate of a metamesh's faces (../shared/DESIGN.md, "Numbers to keep in view"):
/// F_s + F_t + 2 * 3.3 * sqrt(F_s F_t), which pairs of similar shapes come within 1.2 of.
std::size_t crossing_estimate_faces(std::size_t source_faces, std::size_t target_faces);

/// Thrown by build_metamesh past MetameshOptions::max_faces.
class MetameshTooLarge : public SolverError {
 public:
  using SolverError::SolverError;
};

/// Overlays the source (by Π_s) and the target (by its embedding in the source base faces) face by
/// face of the source base domain, with exact predicates and constructions (CGAL), and gives every
/// vertex its point on both inputs. `c` must come from correspond(source, target, ...). Throws
/// SolverError when the two tilings of a base face are not valid (they overlap or leave gaps).
Metamesh build_metamesh(const Mesh& source, const Mesh& target, const Correspondence& c, MetameshStats* stats = nullptr,
                        const MetameshOptions& options = {});

}  // namespace meshmorph

namespace meshmorph {

/// How far the map M (source to target, linear on each metamesh face from P_s to P_t) is from an
/// isometry up to the global scale, over the metamesh faces weighted by their source area: per face
/// the linear map J has singular values σ1 >= σ2; angle distortion σ1/σ2 (1: conformal), area
/// distortion |log(det J / s)| with s the target's total area over the source's (0: area-preserving
/// up to scale). Faces degenerate on either side are left out.
Distortion map_distortion(const Metamesh& m);

}  // namespace meshmorph
