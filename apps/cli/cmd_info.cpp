// meshmorph info MESH [--json]: the topology diagnosis of a mesh file.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "meshmorph/io/json.h"
#include "meshmorph/io/mesh_io.h"

namespace meshmorph::cli {
namespace {

std::string list(const std::vector<std::size_t>& v, std::size_t max = 12) {
  std::string s;
  for (std::size_t i = 0; i < v.size() && i < max; ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  if (v.size() > max) s += ", ...";
  return s;
}

}  // namespace

void print_diagnosis(const Diagnosis& d, std::ostream& out) {
  auto yes = [](bool b) { return b ? "yes" : "no"; };
  char buf[256];
  out << d.path << " (" << d.format << "): " << d.vertices << " vertices, " << d.edges << " edges, " << d.faces << " faces\n";
  auto row = [&](const char* name, const std::string& value) { out << "  " << name << std::string(22 - std::string(name).size(), ' ') << value << '\n'; };
  row("components", std::to_string(d.components.size()));
  row("boundary loops", std::to_string(d.boundary_loop_lengths.size()) +
                            (d.boundary_loop_lengths.empty() ? "" : " (edges: " + list(d.boundary_loop_lengths) + ")"));
  row("Euler characteristic", std::to_string(d.euler_characteristic));
  if (d.genus) {
    row("genus", std::to_string(*d.genus));
  } else if (d.components.size() > 1 && d.manifold() && d.orientable) {
    std::vector<std::size_t> g;
    for (const auto& c : d.components) g.push_back(static_cast<std::size_t>(*c.genus));
    row("genus", "per component: " + list(g));
  } else {
    row("genus", "undefined (not a manifold orientable surface)");
  }
  row("orientable", std::string(yes(d.orientable)) + (d.faces_reoriented ? " (" + std::to_string(d.faces_reoriented) + " faces reoriented)" : ""));
  row("manifold", yes(d.manifold()));
  if (d.non_manifold_edge_count) row("non-manifold edges", std::to_string(d.non_manifold_edge_count));
  if (d.non_manifold_vertex_count) row("non-manifold vertices", std::to_string(d.non_manifold_vertex_count));
  row("degenerate faces", std::to_string(d.degenerate_face_count));
  row("duplicate vertices", std::to_string(d.duplicate_vertices));
  row("unreferenced vertices", std::to_string(d.unreferenced_vertices));
  if (d.polygons_triangulated) row("polygons triangulated", std::to_string(d.polygons_triangulated));
  if (!d.bounding_box.empty()) {
    const auto& b = d.bounding_box;
    std::snprintf(buf, sizeof buf, "[%.6g %.6g %.6g] .. [%.6g %.6g %.6g], diagonal %.6g", b.min.x, b.min.y, b.min.z, b.max.x,
                  b.max.y, b.max.z, b.diagonal());
    row("bounding box", buf);
  }
  std::string attrs;
  if (d.has_uvs) attrs += "uv ";
  if (d.has_normals) attrs += "normals ";
  if (d.has_colors) attrs += "colours ";
  row("attributes", attrs.empty() ? "none" : attrs.substr(0, attrs.size() - 1));
  row("usable by meshmorph", !d.usable() ? "no: " + d.usability_problem()
                             : d.degenerate_face_count ? "yes, but not for a morph (its degenerate faces: a morph's faces over them would have no area)"
                                                       : "yes");
}

Command add_info(CLI::App& app, const GlobalOptions& global) {
  struct Opts {
    std::string mesh;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("info", "Diagnose a mesh: counts, components, boundary loops, genus, manifoldness, defects");
  sub->add_option("MESH", o->mesh, "Mesh file (.obj, .off, .ply, .stl)")->required();
  sub->add_flag("--json", o->json, "Print the diagnosis as JSON");
  return {sub, [o, &global] {
            PolygonSoup soup = read_soup(o->mesh);
            const Diagnosis d = diagnose(soup);
            if (o->json) std::cout << to_json(d).dump(2) << '\n';
            else print_diagnosis(d, std::cout);
            if (d.faces_reoriented) warn(global, d.path + ": orientation was inconsistent; " + std::to_string(d.faces_reoriented) + " faces would be flipped on loading");
            if (!d.usable()) {
              std::cerr << "meshmorph: error: " << d.path << ": " << d.usability_problem() << '\n';
              return 2;
            }
            return 0;
          }};
}

}  // namespace meshmorph::cli
