#include "meshmorph/io/json.h"

#include <nlohmann/json.hpp>

namespace meshmorph {

nlohmann::json to_json(const Diagnosis& d) {
  using nlohmann::json;
  auto optional_int = [](const std::optional<int>& g) { return g ? json(*g) : json(nullptr); };
  json components = json::array();
  for (const auto& c : d.components)
    components.push_back({{"vertices", c.vertices}, {"edges", c.edges}, {"faces", c.faces},
                          {"boundary_loops", c.boundary_loops}, {"euler_characteristic", c.euler_characteristic},
                          {"genus", optional_int(c.genus)}});
  json bbox = nullptr;
  if (!d.bounding_box.empty())
    bbox = {{"min", {d.bounding_box.min.x, d.bounding_box.min.y, d.bounding_box.min.z}},
            {"max", {d.bounding_box.max.x, d.bounding_box.max.y, d.bounding_box.max.z}},
            {"diagonal", d.bounding_box.diagonal()}};
  json nm_edges = json::array();
  for (const auto& e : d.non_manifold_edges) nm_edges.push_back({e[0], e[1]});
  return {
      {"file", d.path},
      {"format", d.format},
      {"vertices", d.vertices},
      {"file_vertices", d.file_vertices},
      {"edges", d.edges},
      {"faces", d.faces},
      {"polygons_triangulated", d.polygons_triangulated},
      {"components", d.components.size()},
      {"component_details", components},
      {"boundary_loops", d.boundary_loop_lengths.size()},
      {"boundary_loop_lengths", d.boundary_loop_lengths},
      {"euler_characteristic", d.euler_characteristic},
      {"genus", optional_int(d.genus)},
      {"orientable", d.orientable},
      {"faces_reoriented", d.faces_reoriented},
      {"manifold", d.manifold()},
      {"non_manifold_edges", {{"count", d.non_manifold_edge_count}, {"first", nm_edges}}},
      {"non_manifold_vertices", {{"count", d.non_manifold_vertex_count}, {"first", d.non_manifold_vertices}}},
      {"degenerate_faces", {{"count", d.degenerate_face_count}, {"first", d.degenerate_faces}}},
      {"duplicate_vertices", d.duplicate_vertices},
      {"unreferenced_vertices", d.unreferenced_vertices},
      {"bounding_box", bbox},
      {"attributes", {{"uv", d.has_uvs}, {"normals", d.has_normals}, {"colors", d.has_colors}}},
      {"usable", d.usable()},
      {"problem", d.usability_problem()},
  };
}

}  // namespace meshmorph
