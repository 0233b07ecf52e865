// The correspondence from source to target, or its inverse from target to source where that maps
// these shapes (docs/morph.md, "Turning round").
#include <chrono>
#include <string>

#include "meshmorph/correspond/correspond.h"
#include "meshmorph/errors.h"

namespace meshmorph {

Correspondence correspond_turned_round(const Mesh& source, const Mesh& target, const FeaturePairs& features, const CorrespondOptions& options) {
  CorrespondOptions back = options;
  back.maps.base_size = 0;  // the size asked for is the source's
  return correspond(target, source, turned_round(features), {}, back);
}

EitherWay correspond_either_way(const Mesh& source, const Mesh& target, const FeaturePairs& features, const CorrespondOptions& options) {
  if (!features.pins.empty() || options.reuse || options.keep_state || options.incremental)
    throw InvariantError("correspond_either_way: pins and reused state belong to the source's base domain");
  const auto t0 = std::chrono::steady_clock::now();
  EitherWay out;
  std::string failure;
  bool made = false;
  try {
    out.correspondence = correspond(source, target, features, {}, options);
    made = true;
    require_bijection(out.correspondence);
  } catch (const SolverError& e) {
    failure = e.what();
  }
  out.seconds_first = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const CorrespondStats& st = out.correspondence.stats;
  const std::size_t inputs = source.topology.n_faces() + target.topology.n_faces();
  const bool distorted = failure.empty() && st.refined_faces > kDistortedRefinement * inputs;
  if (failure.empty() && !distorted) return out;

  // The other way round. After a distorted map it only has to do better: its traced paths may
  // refine the source to as many vertices as the first refined the target.
  CorrespondOptions back_options = options;
  if (distorted) back_options.max_refined_vertices = st.refined_vertices;
  try {
    Correspondence back = correspond_turned_round(source, target, features, back_options);
    require_bijection(back);
    if (distorted && back.stats.refined_faces >= st.refined_faces) return out;
    out.why = distorted ? "the map is far more distorted that way (the traced paths refined the target to " + std::to_string(st.refined_faces) +
                              " faces, the other way round the source to " + std::to_string(back.stats.refined_faces) + ")"
                        : failure;
    if (distorted) out.first_way = std::move(out.correspondence);
    out.correspondence = std::move(back);
    out.reversed = true;
    return out;
  } catch (const SolverError& e) {
    if (distorted || made) return out;  // the first way's map stands (one that folds: require_bijection says where)
    throw SolverError(failure + " (from target to source as well: " + e.what() + ")");
  } catch (const InputError& e) {
    // Features that the target's side cannot keep as the source of a map (its chains): the first
    // way's map stands, or its failure.
    if (distorted || made) return out;
    throw SolverError(failure + " (and from target to source the features do not fit: " + e.what() + ")");
  }
}

}  // namespace meshmorph
