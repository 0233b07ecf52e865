// Known-truth pairs: a libcgal-demo mesh and a remeshed copy of it (CGAL isotropic remeshing: new
// connectivity, the same surface), made at test time by tests/tools/remesh.cpp and cached per
// test process. Needs MESHMORPH_REMESH (the tool's path) defined for the test target.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "test_meshes.h"

namespace meshmorph::test {

inline std::filesystem::path temp_dir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d = std::filesystem::temp_directory_path() / ("meshmorph_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// The remeshed copy of a libcgal-demo mesh with about `faces` faces (0: as many as the original).
inline std::filesystem::path remeshed(const std::string& name, int faces = 0) {
  const std::filesystem::path out = temp_dir() / ("remeshed_" + std::to_string(faces) + "_" + name);
  if (!std::filesystem::exists(out)) {
    std::string cmd = std::string(MESHMORPH_REMESH) + " " + data_mesh(name).string() + " " + out.string();
    if (faces) cmd += " " + std::to_string(faces);
    cmd += " 2>/dev/null";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("remesh failed: " + cmd);
  }
  return out;
}

}  // namespace meshmorph::test
