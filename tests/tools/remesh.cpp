// remesh IN.off OUT.off [TARGET_FACES [--exact]]: a copy of IN with new connectivity (CGAL's
// isotropic remeshing, 5 iterations, boundaries kept in place), for correspondence tests with a known
// truth: every vertex of OUT lies on the surface of IN. The target edge length is the equilateral one
// for TARGET_FACES, which gives about 1.2x as many faces (isotropic remeshing keeps edges within
// 4/5 and 4/3 of it, most of them shorter); --exact remeshes IN again with the length corrected by
// the count found, until it is within 1 % of TARGET_FACES (the benchmarks' sizes). Test-support
// tool, not part of the product.
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

int main(int argc, char** argv) {
  const bool exact = argc > 4 && std::string(argv[4]) == "--exact";
  if (argc < 3 || argc > 5 || (argc == 5 && !exact)) {
    std::cerr << "usage: remesh IN.off OUT.off [TARGET_FACES [--exact]]\n";
    return 2;
  }
  SurfaceMesh input;
  std::ifstream in(argv[1]);
  if (!in || !(in >> input)) {
    std::cerr << argv[1] << ": cannot read as OFF\n";
    return 2;
  }
  const double faces = argc > 3 ? std::atof(argv[3]) : double(input.number_of_faces());
  const double area = PMP::area(input);
  // An equilateral triangle of edge l has area sqrt(3)/4 l^2.
  double length = std::sqrt(4 * area / (std::sqrt(3.0) * faces));
  SurfaceMesh mesh;
  for (int pass = 0; pass < 4; ++pass) {
    mesh = input;
    PMP::isotropic_remeshing(mesh.faces(), length, mesh, CGAL::parameters::number_of_iterations(5).protect_constraints(false).relax_constraints(false));
    mesh.collect_garbage();
    const double found = double(mesh.number_of_faces());
    if (!exact || std::abs(found - faces) <= 0.01 * faces) break;
    length *= std::sqrt(found / faces);  // faces scale as 1 / length^2
  }
  std::ofstream out(argv[2]);
  out.precision(17);
  out << mesh;
  std::cerr << "remesh: " << mesh.number_of_vertices() << " vertices, " << mesh.number_of_faces() << " faces\n";
  return out ? 0 : 1;
}
