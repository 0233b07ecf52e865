// Reading and writing mesh files: OBJ, OFF, PLY, STL, chosen by extension (case-insensitive).
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "meshmorph/mesh/diagnosis.h"
#include "meshmorph/mesh/mesh.h"
#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph {

enum class MeshFormat { obj, off, ply, stl };

/// The format named by a path's extension. Throws InputError for an unknown or missing extension.
MeshFormat format_from_path(const std::filesystem::path& path);
const char* format_name(MeshFormat f);

/// Reads a mesh file into a soup (positions, triangles, attributes in file order). Polygons are
/// triangulated. Throws InputError naming the file, the line (text formats) and what is wrong.
PolygonSoup read_soup(const std::filesystem::path& path);

// The per-format readers, on a file's bytes; `path` is for messages.
PolygonSoup read_obj(std::string_view data, const std::string& path);
PolygonSoup read_off(std::string_view data, const std::string& path);
PolygonSoup read_ply_mesh(std::string_view data, const std::string& path);
PolygonSoup read_stl(std::string_view data, const std::string& path);

/// A mesh read, diagnosed and built: the input to every pipeline stage.
struct LoadedMesh {
  Mesh mesh;
  Diagnosis diagnosis;
  std::vector<std::string> warnings;  // e.g. "repaired the orientation of 12 faces"
};

/// Reads, diagnoses (repairing orientation where the surface is orientable) and builds a mesh.
/// Throws InputError when the file is malformed or its surface is not manifold and orientable.
LoadedMesh load_mesh(const std::filesystem::path& path);

/// Writes a soup atomically in the format of the path's extension: OBJ (UVs, normals, vertex
/// colours), OFF (COFF with colours), PLY (binary little endian; colours, per-corner UVs as the face
/// property texcoord), STL (binary). Throws InputError for an unknown extension, IoError on failure.
void write_soup(const PolygonSoup& soup, const std::filesystem::path& path);
void write_mesh(const Mesh& mesh, const std::filesystem::path& path);

// The per-format writers, to a stream.
void write_obj(const PolygonSoup& soup, std::ostream& out);
void write_off(const PolygonSoup& soup, std::ostream& out);
void write_ply_mesh(const PolygonSoup& soup, std::ostream& out);
void write_stl(const PolygonSoup& soup, std::ostream& out);

}  // namespace meshmorph
