cmake_minimum_required(VERSION 3.25)
project(meshmorph VERSION 0.1.0 LANGUAGES CXX)

option(MESHMORPH_BUILD_TESTS "Build the tests" ON)
option(MESHMORPH_BUILD_BENCH "Build the benchmarks" ON)
option(MESHMORPH_JEMALLOC "Link the programs with jemalloc (off under sanitizers)" ON)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(cmake/warnings.cmake)

find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(CGAL REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TinyGLTF REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

# The library: one folder per pipeline stage (see docs/design.md).
add_library(meshmorph
  src/errors.cpp
  src/geometry/predicates.cpp
  src/geometry/polygon.cpp
  src/maps/one_ring.cpp
  src/maps/priority.cpp
  src/maps/level_mesh.cpp
  src/maps/maps.cpp
  src/maps/maps_checks.cpp
  src/maps/inverse.cpp
  src/maps/feature_file.cpp
  src/correspond/refined_mesh.cpp
  src/correspond/closest_point.cpp
  src/correspond/align.cpp
  src/correspond/sphere.cpp
  src/correspond/disk.cpp
  src/correspond/geodesic.cpp
  src/correspond/correspond.cpp
  src/correspond/either_way.cpp
  src/correspond/join.cpp
  src/metamesh/metamesh.cpp
  src/metamesh/certificate.cpp
  src/metamesh/metamesh_io.cpp
  src/metamesh/distortion.cpp
  src/morph/morph.cpp
  src/morph/pipeline.cpp
  src/morph/attributes.cpp
  src/mesh/halfedge_mesh.cpp
  src/mesh/mesh.cpp
  src/mesh/edge_paths.cpp
  src/mesh/polygon_soup.cpp
  src/mesh/diagnosis.cpp
  src/mesh/refine.cpp
  src/io/file.cpp
  src/io/mesh_io.cpp
  src/io/obj.cpp
  src/io/off.cpp
  src/io/ply.cpp
  src/io/ply_mesh.cpp
  src/io/stl.cpp
  src/io/json.cpp
  src/io/render.cpp
  src/io/gltf.cpp
)
add_library(meshmorph::meshmorph ALIAS meshmorph)
target_include_directories(meshmorph PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(meshmorph PUBLIC cxx_std_20)
target_link_libraries(meshmorph PUBLIC nlohmann_json::nlohmann_json PRIVATE CGAL::CGAL Eigen3::Eigen PkgConfig::STB TinyGLTF::TinyGLTF)
meshmorph_warnings(meshmorph)

# The programs' allocator: jemalloc with transparent huge pages (apps/allocator), linked into the
# command, the benchmarks and the tests; the library itself leaves the choice to its users.
add_library(meshmorph_allocator INTERFACE)
if(MESHMORPH_JEMALLOC AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  pkg_check_modules(JEMALLOC REQUIRED IMPORTED_TARGET jemalloc)
  add_library(meshmorph_jemalloc_conf OBJECT apps/allocator/jemalloc_conf.cpp)
  meshmorph_warnings(meshmorph_jemalloc_conf)
  target_sources(meshmorph_allocator INTERFACE $<TARGET_OBJECTS:meshmorph_jemalloc_conf>)
  target_link_libraries(meshmorph_allocator INTERFACE PkgConfig::JEMALLOC)
endif()

# The editor's server (apps/serve) with its page embedded (cmake/web_assets.cmake).
enable_language(ASM)
include(cmake/web_assets.cmake)
meshmorph_web_assets(web_asset_sources)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(Threads REQUIRED)
add_library(meshmorph_serve STATIC apps/serve/server.cpp ${web_asset_sources})
target_include_directories(meshmorph_serve PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps/serve)
target_link_libraries(meshmorph_serve PUBLIC meshmorph PRIVATE PkgConfig::HTTPLIB Threads::Threads)
meshmorph_warnings(meshmorph_serve)

add_executable(meshmorph_cli
  apps/cli/main.cpp
  apps/cli/cmd_info.cpp
  apps/cli/cmd_check.cpp
  apps/cli/cmd_maps.cpp
  apps/cli/cmd_correspond.cpp
  apps/cli/cmd_morph.cpp
  apps/cli/cmd_render.cpp
  apps/cli/cmd_serve.cpp
)
set_target_properties(meshmorph_cli PROPERTIES OUTPUT_NAME meshmorph)
target_link_libraries(meshmorph_cli PRIVATE meshmorph meshmorph_serve CLI11::CLI11 Threads::Threads meshmorph_allocator)
target_compile_definitions(meshmorph_cli PRIVATE MESHMORPH_VERSION="${PROJECT_VERSION}")
meshmorph_warnings(meshmorph_cli)

if(MESHMORPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MESHMORPH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
