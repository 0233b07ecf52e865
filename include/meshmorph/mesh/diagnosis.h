// Topology diagnosis of a mesh file: what it is, whether meshmorph can use it, whether two can be
// morphed into each other.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph {

struct ComponentDiagnosis {
  std::size_t vertices = 0, edges = 0, faces = 0;
  std::size_t boundary_loops = 0;
  long euler_characteristic = 0;
  std::optional<int> genus;  // when the component is a manifold, orientable surface
};

struct Diagnosis {
  std::string path, format;
  std::size_t file_vertices = 0;  // vertices in the file
  std::size_t vertices = 0;       // vertices used by a face
  std::size_t edges = 0, faces = 0;
  std::size_t polygons_triangulated = 0;

  std::vector<ComponentDiagnosis> components;   // by first face
  std::vector<std::size_t> boundary_loop_lengths;  // edges per loop, all components; empty if not manifold
  long euler_characteristic = 0;                // V - E + F over used vertices
  std::optional<int> genus;                     // of the surface, when it is one manifold orientable component

  bool orientable = true;
  std::size_t faces_reoriented = 0;  // faces diagnose() flipped to make the orientation consistent
  std::array<std::uint32_t, 2> orientation_conflict{0, 0};  // two faces that cannot agree, if not orientable

  std::size_t non_manifold_edge_count = 0;
  std::vector<std::array<std::uint32_t, 2>> non_manifold_edges;  // first few, as file vertex ids
  std::size_t non_manifold_vertex_count = 0;
  std::vector<std::uint32_t> non_manifold_vertices;  // first few, file ids
  std::size_t degenerate_face_count = 0;
  std::vector<std::uint32_t> degenerate_faces;  // first few face ids
  std::vector<std::uint32_t> degenerate_face_lines;  // their lines in the file (0 where unknown)
  std::size_t duplicate_vertices = 0;            // used vertices at the position of another used vertex
  std::size_t unreferenced_vertices = 0;

  BoundingBox bounding_box;  // of the used vertices
  bool has_uvs = false, has_normals = false, has_colors = false;

  bool manifold() const { return non_manifold_edge_count == 0 && non_manifold_vertex_count == 0; }
  /// Whether meshmorph can build a halfedge mesh from the file (manifold and orientable).
  bool usable() const { return manifold() && orientable && faces > 0; }
  /// Why the file is not usable, in one sentence ("" when usable()).
  std::string usability_problem() const;
};

/// Diagnoses a soup and, where the surface is orientable, makes its orientation consistent by
/// flipping the fewest faces per component (reported as faces_reoriented). Never throws for bad
/// topology: everything is reported.
Diagnosis diagnose(PolygonSoup& soup);

/// Whether a source and a target can be morphed: both usable, one component each, the same genus
/// and number of boundary loops. Returns "" when they can, else one sentence naming both values,
/// e.g. "source has genus 0, target has genus 1: a morph needs the same genus".
std::string morph_incompatibility(const Diagnosis& source, const Diagnosis& target);

}  // namespace meshmorph
