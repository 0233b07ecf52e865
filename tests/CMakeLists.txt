find_package(GTest REQUIRED)
include(GoogleTest)

set(MESHMORPH_TEST_DATA ${PROJECT_SOURCE_DIR}/data/meshes)

function(meshmorph_test name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE meshmorph GTest::gtest GTest::gtest_main meshmorph_allocator)
  target_compile_definitions(${name} PRIVATE
    MESHMORPH_TEST_DATA="${MESHMORPH_TEST_DATA}"
    MESHMORPH_CLI="$<TARGET_FILE:meshmorph_cli>")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  meshmorph_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

meshmorph_test(mesh_test)
meshmorph_test(io_test)
target_link_libraries(io_test PRIVATE TinyGLTF::TinyGLTF)
meshmorph_test(cli_test)
add_dependencies(cli_test meshmorph_cli)
meshmorph_test(geometry_test)
meshmorph_test(maps_test)
meshmorph_test(maps_hierarchy_test)

# Test-support tool: remeshed copies with a known truth (CGAL isotropic remeshing).
add_executable(remesh tools/remesh.cpp)
target_link_libraries(remesh PRIVATE CGAL::CGAL)
meshmorph_test(correspond_test)
add_dependencies(correspond_test remesh meshmorph_cli)
target_compile_definitions(correspond_test PRIVATE MESHMORPH_REMESH="$<TARGET_FILE:remesh>" MESHMORPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
meshmorph_test(metamesh_test)
add_dependencies(metamesh_test remesh)
target_compile_definitions(metamesh_test PRIVATE MESHMORPH_REMESH="$<TARGET_FILE:remesh>" MESHMORPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
meshmorph_test(morph_test)
add_dependencies(morph_test remesh meshmorph_cli)
target_compile_definitions(morph_test PRIVATE MESHMORPH_REMESH="$<TARGET_FILE:remesh>" MESHMORPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_definitions(morph_test PRIVATE MESHMORPH_GLTF_VALIDATE="${CMAKE_SOURCE_DIR}/tools/gltf-validate/validate.js")
meshmorph_test(serve_test)
add_dependencies(serve_test remesh meshmorph_cli)
target_link_libraries(serve_test PRIVATE meshmorph_serve PkgConfig::HTTPLIB Threads::Threads)
target_compile_definitions(serve_test PRIVATE MESHMORPH_REMESH="$<TARGET_FILE:remesh>" MESHMORPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The editor end to end in headless chromium (playwright-core from web/node_modules, Debian's chromium;
# both installed by scripts/setup).
find_program(NODE_EXECUTABLE node REQUIRED)
add_test(NAME Editor.BrowserEndToEnd
  COMMAND ${NODE_EXECUTABLE} ${PROJECT_SOURCE_DIR}/web/test/editor.test.mjs
    --meshmorph $<TARGET_FILE:meshmorph_cli>
    --source ${MESHMORPH_TEST_DATA}/sphere.off --target ${MESHMORPH_TEST_DATA}/cow.off
    --features ${PROJECT_SOURCE_DIR}/examples/sphere-cow.features.json
    --validator ${PROJECT_SOURCE_DIR}/tools/gltf-validate/validate.js
    --out ${CMAKE_BINARY_DIR}/editor-test --screenshot ${CMAKE_BINARY_DIR}/editor-test/editor.png)
set_tests_properties(Editor.BrowserEndToEnd PROPERTIES TIMEOUT 300)

meshmorph_test(attributes_test)
add_dependencies(attributes_test meshmorph_cli)
target_compile_definitions(attributes_test PRIVATE MESHMORPH_REMESH="$<TARGET_FILE:remesh>" MESHMORPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MESHMORPH_GLTF_VALIDATE="${CMAKE_SOURCE_DIR}/tools/gltf-validate/validate.js")

# Blender import of the morph (only where Blender is installed; scripts/setup does not install it).
find_program(BLENDER_EXECUTABLE blender)
if(BLENDER_EXECUTABLE)
  add_test(NAME Blender.ImportsTheMorphAsShapeKeys
    COMMAND ${PROJECT_SOURCE_DIR}/tests/blender_test.sh $<TARGET_FILE:meshmorph_cli> ${MESHMORPH_TEST_DATA} ${PROJECT_SOURCE_DIR})
  set_tests_properties(Blender.ImportsTheMorphAsShapeKeys PROPERTIES TIMEOUT 300)
endif()
meshmorph_test(sphere_chart_test)
target_include_directories(sphere_chart_test PRIVATE ${PROJECT_SOURCE_DIR}/src/correspond)
meshmorph_test(disk_test)
target_include_directories(disk_test PRIVATE ${PROJECT_SOURCE_DIR}/src/correspond)
meshmorph_test(geodesic_test)
target_include_directories(geodesic_test PRIVATE ${PROJECT_SOURCE_DIR}/src/correspond)
meshmorph_test(closest_point_test)
target_include_directories(closest_point_test PRIVATE ${PROJECT_SOURCE_DIR}/src/correspond)
