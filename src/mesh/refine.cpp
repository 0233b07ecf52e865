#include "meshmorph/mesh/refine.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <cmath>
#include <numeric>
#include <queue>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace meshmorph {

namespace {

Refinement finished(std::vector<Vec3> positions, const std::vector<std::array<std::uint32_t, 3>>& faces, Refinement r) {
  r.mesh.topology = HalfedgeMesh::from_triangles(positions.size(), faces);
  r.mesh.positions = std::move(positions);
  r.mesh.input_vertex.resize(r.mesh.positions.size());
  std::iota(r.mesh.input_vertex.begin(), r.mesh.input_vertex.end(), 0u);
  return r;
}

}  // namespace

Refinement refine_flat(const Mesh& m, std::size_t min_faces) {
  Refinement r;
  r.input_vertices = m.positions.size();
  std::vector<Vec3> positions = m.positions;
  std::vector<std::array<std::uint32_t, 3>> faces;
  for (Face f : m.topology.faces()) {
    const auto c = m.topology.face_vertices(f);
    faces.push_back({c[0].idx, c[1].idx, c[2].idx});
    r.parent.push_back(f.idx);
    r.corners.push_back({Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}});
  }
  while (faces.size() < min_faces) {
    std::unordered_map<std::uint64_t, std::uint32_t> middle;
    auto mid = [&](std::uint32_t a, std::uint32_t b) {
      const auto [it, fresh] = middle.try_emplace(edge_key(a, b), static_cast<std::uint32_t>(positions.size()));
      if (fresh) positions.push_back(0.5 * (positions[a] + positions[b]));
      return it->second;
    };
    std::vector<std::array<std::uint32_t, 3>> finer;
    std::vector<std::uint32_t> parent;
    std::vector<std::array<Vec3, 3>> corners;
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const auto [a, b, c] = faces[i];
      const std::uint32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      const auto& [wa, wb, wc] = r.corners[i];
      const Vec3 wab = 0.5 * (wa + wb), wbc = 0.5 * (wb + wc), wca = 0.5 * (wc + wa);
      finer.insert(finer.end(), {{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}});
      corners.insert(corners.end(), {{wa, wab, wca}, {wab, wb, wbc}, {wca, wbc, wc}, {wab, wbc, wca}});
      parent.insert(parent.end(), 4, r.parent[i]);
    }
    faces = std::move(finer);
    r.parent = std::move(parent);
    r.corners = std::move(corners);
  }
  return finished(std::move(positions), faces, std::move(r));
}

Refinement refine_within_faces(const Mesh& m, std::size_t target_faces) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Vb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, K>;  // the point's place in the face's list
  using Fb = CGAL::Constrained_triangulation_face_base_2<K>;
  using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
  using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::No_constraint_intersection_tag>;

  const HalfedgeMesh& topo = m.topology;
  double area = 0;
  for (Face f : topo.faces()) area += norm(m.face_vector_area(f));
  const double h = std::sqrt(4 * area / (std::sqrt(3.0) * double(std::max<std::size_t>(target_faces, 1))));

  Refinement r;
  r.input_vertices = m.positions.size();
  std::vector<Vec3> positions = m.positions;
  std::vector<std::array<std::uint32_t, 3>> faces;

  // Each edge's inner points, from its lower vertex to its higher: ids first .. first + pieces - 2.
  struct Cut {
    std::uint32_t first = 0;
    std::uint32_t pieces = 1;
  };
  std::unordered_map<std::uint64_t, Cut> cuts;
  for (Edge e : topo.edges()) {
    const Halfedge he = HalfedgeMesh::halfedge(e, 0);
    std::uint32_t a = topo.from_vertex(he).idx, b = topo.to_vertex(he).idx;
    if (a > b) std::swap(a, b);
    Cut c;
    c.pieces = static_cast<std::uint32_t>(std::max(1.0, std::ceil(norm(m.positions[b] - m.positions[a]) / h - 1e-9)));
    c.first = static_cast<std::uint32_t>(positions.size());
    for (std::uint32_t i = 1; i < c.pieces; ++i) {
      const double t = double(i) / c.pieces;
      positions.push_back((1 - t) * m.positions[a] + t * m.positions[b]);
    }
    cuts.emplace(edge_key(a, b), c);
  }

  struct Point {
    std::uint32_t id;
    Vec3 weights;  // in the face's corners
    K::Point_2 at;
  };
  std::vector<Point> points;
  for (Face f : topo.faces()) {
    const auto corner = topo.face_vertices(f);
    const Vec3 p0 = m.positions[corner[0].idx], p1 = m.positions[corner[1].idx], p2 = m.positions[corner[2].idx];
    const Vec3 e1 = normalized(p1 - p0), normal = cross(p1 - p0, p2 - p0);
    const Vec3 e2 = normalized(cross(normal, e1));
    if (!(norm(normal) > 0) || !std::isfinite(norm(e2)))
      throw std::invalid_argument("face " + std::to_string(f.idx) + " has no area");
    const std::array<K::Point_2, 3> q = {K::Point_2(0, 0), K::Point_2(norm(p1 - p0), 0), K::Point_2(dot(p2 - p0, e1), dot(p2 - p0, e2))};
    auto plane_point = [&](Vec3 w) { return K::Point_2(w.y * q[1].x() + w.z * q[2].x(), w.y * q[1].y() + w.z * q[2].y()); };
    points.clear();
    const std::array<Vec3, 3> unit = {Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}};
    for (int j = 0; j < 3; ++j) {
      points.push_back({corner[j].idx, unit[j], q[j]});
      const std::uint32_t a = corner[j].idx, b = corner[(j + 1) % 3].idx;
      const Cut& c = cuts.at(edge_key(a, b));
      for (std::uint32_t i = 1; i < c.pieces; ++i) {
        const std::uint32_t id = a < b ? c.first + i - 1 : c.first + c.pieces - 1 - i;
        const double s = double(i) / c.pieces;  // from a
        const Vec3 w = (1 - s) * unit[j] + s * unit[(j + 1) % 3];
        points.push_back({id, w, plane_point(w)});
      }
    }
    const std::size_t boundary = points.size();
    // The lattice points at least h/2 inside every edge.
    const double x_min = std::min({0.0, q[2].x()}), x_max = std::max(q[1].x(), q[2].x()), y_max = q[2].y();
    const double dy = h * std::sqrt(3.0) / 2;
    const double twice_area = q[1].x() * q[2].y();
    const std::array<double, 3> edge_length = {norm(p1 - p0), norm(p2 - p1), norm(p0 - p2)};
    for (int row = 1; row * dy < y_max; ++row) {
      const double y = row * dy;
      for (double x = std::floor(x_min / h) * h + (row % 2 ? h / 2 : 0); x < x_max; x += h) {
        // Barycentric weights from the plane: w1 by the height over edge 2-0, w2 = y / y2.
        const double w2 = y / q[2].y();
        const double w1 = (x * q[2].y() - y * q[2].x()) / twice_area;
        const double w0 = 1 - w1 - w2;
        // Distance to the edge opposite corner j: w_j times twice the area over that edge's length.
        if (w0 * twice_area / edge_length[1] < h / 2 || w1 * twice_area / edge_length[2] < h / 2 || w2 * twice_area / edge_length[0] < h / 2) continue;
        const Vec3 w{w0, w1, w2};
        points.push_back({static_cast<std::uint32_t>(positions.size()), w, plane_point(w)});
        positions.push_back(w0 * p0 + w1 * p1 + w2 * p2);
      }
    }

    Cdt cdt;
    std::vector<Cdt::Vertex_handle> handle(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      handle[i] = cdt.insert(points[i].at);
      handle[i]->info() = static_cast<std::uint32_t>(i);
    }
    if (cdt.number_of_vertices() != points.size())
      throw std::invalid_argument("face " + std::to_string(f.idx) + " is too thin to be refined within");
    try {
      for (std::size_t i = 0; i < boundary; ++i) cdt.insert_constraint(handle[i], handle[(i + 1) % boundary]);
    } catch (const Cdt::Intersection_of_constraints_exception&) {
      throw std::invalid_argument("face " + std::to_string(f.idx) + " is too thin to be refined within");
    }
    if (cdt.number_of_vertices() != points.size())
      throw std::invalid_argument("face " + std::to_string(f.idx) + " is too thin to be refined within");
    // The faces inside the boundary: those not reached from the infinite face without crossing it.
    std::unordered_set<Cdt::Face_handle> outside;
    std::queue<Cdt::Face_handle> todo;
    todo.push(cdt.infinite_face());
    outside.insert(cdt.infinite_face());
    for (auto fc = cdt.incident_faces(cdt.infinite_vertex()), end = fc; ;) {
      if (outside.insert(fc).second) todo.push(fc);
      if (++fc == end) break;
    }
    while (!todo.empty()) {
      const Cdt::Face_handle g = todo.front();
      todo.pop();
      for (int i = 0; i < 3; ++i) {
        const Cdt::Face_handle n = g->neighbor(i);
        if (!g->is_constrained(i) && outside.insert(n).second) todo.push(n);
      }
    }
    for (auto g = cdt.finite_faces_begin(); g != cdt.finite_faces_end(); ++g) {
      if (outside.count(g)) continue;
      const Point &a = points[g->vertex(0)->info()], &b = points[g->vertex(1)->info()], &c = points[g->vertex(2)->info()];
      faces.push_back({a.id, b.id, c.id});
      r.parent.push_back(f.idx);
      r.corners.push_back({a.weights, b.weights, c.weights});
    }
  }
  return finished(std::move(positions), faces, std::move(r));
}

}  // namespace meshmorph
