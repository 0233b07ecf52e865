#pragma once

// What a correspond() with CorrespondOptions::keep_state leaves for a later re-solve of the same
// meshes: the search structures (built once per pair) and the solver's state at the end.

#include <cstdint>
#include <memory>
#include <optional>
#include <unordered_set>
#include <utility>
#include <vector>

#include "closest_point.h"
#include "meshmorph/maps/inverse.h"
#include "meshmorph/maps/maps.h"
#include "refined_mesh.h"
#include "sphere.h"

namespace meshmorph::detail {

/// The target's MAPS and its spherical chart (closed genus 0 shapes that ICP cannot align).
struct TargetSphere {
  Features features;  // the target features its MAPS keeps
  Parameterization param;
  std::unique_ptr<ParameterizationIndex> index;  // over `param`: the struct must not move once built
  std::optional<SphereChart> chart;
};

struct CorrespondState {
  const Mesh* source = nullptr;  // the meshes it was built from (the structures below refer to them)
  const Mesh* target = nullptr;
  // Per pair of meshes, features and MAPS options.
  std::shared_ptr<const Parameterization> source_param;
  std::shared_ptr<const ParameterizationIndex> source_index;  // over *source_param
  std::shared_ptr<const ClosestPoint> closest;         // on the target
  std::shared_ptr<const ClosestPoint> source_closest;  // on the source
  std::shared_ptr<const TargetSphere> target_sphere;   // or null
  // The solve.
  bool sphere = false;
  std::vector<Vec3> sphere_image;  // per base vertex, sphere mode
  bool chord_guides = false;  // M0 placed by geodesic coordinates or in a disk: a re-solve's guides are chords between the images
  std::unique_ptr<RefinedMesh> refined;
  std::vector<char> blocked, near;
  std::unordered_set<std::uint64_t> path_edges;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> first_steps;
  std::vector<char> fixed;   // per base vertex: placed by a feature, a chain or a features-file pin (not an editor pin)
  std::vector<char> guided;  // per region: embedded toward the closest-point guide
  std::vector<std::vector<double>> edge_t;  // per base edge: its path vertices' parameters along it
  FeaturePairs features;  // what it was solved for (a re-solve compares)
};

}  // namespace meshmorph::detail
