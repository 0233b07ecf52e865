// remesh IN.off OUT.off [TARGET_FACES]: a copy of IN with new connectivity (CGAL's isotropic
// remeshing, 5 iterations, boundaries kept in place), for correspondence tests with a known truth:
// every vertex of OUT lies on the surface of IN. Test-support tool, not part of the product.
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: remesh IN.off OUT.off [TARGET_FACES]\n";
    return 2;
  }
  SurfaceMesh mesh;
  std::ifstream in(argv[1]);
  if (!in || !(in >> mesh)) {
    std::cerr << argv[1] << ": cannot read as OFF\n";
    return 2;
  }
  const double faces = argc > 3 ? std::atof(argv[3]) : double(mesh.number_of_faces());
  const double area = PMP::area(mesh);
  // An equilateral triangle of edge l has area sqrt(3)/4 l^2.
  const double length = std::sqrt(4 * area / (std::sqrt(3.0) * faces));
  PMP::isotropic_remeshing(mesh.faces(), length, mesh, CGAL::parameters::number_of_iterations(5).protect_constraints(false).relax_constraints(false));
  mesh.collect_garbage();
  std::ofstream out(argv[2]);
  out.precision(17);
  out << mesh;
  std::cerr << "remesh: " << mesh.number_of_vertices() << " vertices, " << mesh.number_of_faces() << " faces\n";
  return out ? 0 : 1;
}
