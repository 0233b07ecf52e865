#include "meshmorph/io/mesh_io.h"

#include <algorithm>
#include <fstream>

#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"

namespace meshmorph {

MeshFormat format_from_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".obj") return MeshFormat::obj;
  if (ext == ".off") return MeshFormat::off;
  if (ext == ".ply") return MeshFormat::ply;
  if (ext == ".stl") return MeshFormat::stl;
  throw InputError(path.string(), 0,
                   (ext.empty() ? std::string("no file extension") : "unknown extension '" + path.extension().string() + "'") +
                       " (meshmorph reads and writes .obj, .off, .ply and .stl)");
}

const char* format_name(MeshFormat f) {
  switch (f) {
    case MeshFormat::obj: return "obj";
    case MeshFormat::off: return "off";
    case MeshFormat::ply: return "ply";
    case MeshFormat::stl: return "stl";
  }
  return "?";
}

PolygonSoup read_soup(const std::filesystem::path& path) {
  const MeshFormat format = format_from_path(path);
  const MappedFile file(path);
  switch (format) {
    case MeshFormat::obj: return read_obj(file.data(), file.path());
    case MeshFormat::off: return read_off(file.data(), file.path());
    case MeshFormat::ply: return read_ply_mesh(file.data(), file.path());
    case MeshFormat::stl: return read_stl(file.data(), file.path());
  }
  throw InputError(path.string(), 0, "unknown format");
}

LoadedMesh load_mesh(const std::filesystem::path& path) {
  PolygonSoup soup = read_soup(path);
  LoadedMesh out;
  out.diagnosis = diagnose(soup);
  if (!out.diagnosis.usable()) throw InputError(soup.path, 0, out.diagnosis.usability_problem());
  if (out.diagnosis.faces_reoriented)
    out.warnings.push_back(soup.path + ": repaired inconsistent orientation by flipping " +
                           std::to_string(out.diagnosis.faces_reoriented) + " face" + (out.diagnosis.faces_reoriented > 1 ? "s" : ""));
  if (out.diagnosis.unreferenced_vertices)
    out.warnings.push_back(soup.path + ": ignoring " + std::to_string(out.diagnosis.unreferenced_vertices) +
                           " vertices used by no face");
  out.mesh = build_mesh(soup);
  return out;
}

void write_soup(const PolygonSoup& soup, const std::filesystem::path& path) {
  const MeshFormat format = format_from_path(path);
  write_atomically(path, [&](std::ostream& out) {
    switch (format) {
      case MeshFormat::obj: return write_obj(soup, out);
      case MeshFormat::off: return write_off(soup, out);
      case MeshFormat::ply: return write_ply_mesh(soup, out);
      case MeshFormat::stl: return write_stl(soup, out);
    }
  });
}

void write_mesh(const Mesh& mesh, const std::filesystem::path& path) { write_soup(to_soup(mesh), path); }

}  // namespace meshmorph
