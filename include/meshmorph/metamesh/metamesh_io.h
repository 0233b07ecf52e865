// The metamesh PLY exchange format (docs/formats.md, "The metamesh PLY"): binary PLY with vertex
// properties double x y z (P_s), double tx ty tz (P_t), int source_vertex, int target_vertex (-1
// where none), and face properties list uchar int vertex_indices, int source_face, int target_face.
#pragma once

#include <filesystem>

#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

/// Writes M.ply atomically, vertex ids as file ids of the inputs (Mesh::input_vertex). Throws IoError.
void write_metamesh_ply(const Metamesh& m, const Mesh& source, const Mesh& target, const std::filesystem::path& path);

/// Reads M.ply (any PLY encoding), file vertex ids mapped to Mesh ids of `source` and `target`.
/// source_point and target_point stay empty. Throws InputError naming the file and what is missing
/// or wrong (a property, a non-triangle face, an id below -1 or not a vertex of its input).
Metamesh read_metamesh_ply(const std::filesystem::path& path, const Mesh& source, const Mesh& target);

}  // namespace meshmorph
