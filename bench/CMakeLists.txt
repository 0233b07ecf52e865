find_package(benchmark REQUIRED)

add_executable(io_bench io_bench.cpp)
target_link_libraries(io_bench PRIVATE meshmorph benchmark::benchmark meshmorph_allocator)
target_compile_definitions(io_bench PRIVATE MESHMORPH_TEST_DATA="${PROJECT_SOURCE_DIR}/data/meshes")
meshmorph_warnings(io_bench)

add_executable(maps_bench maps_bench.cpp)
target_link_libraries(maps_bench PRIVATE meshmorph benchmark::benchmark meshmorph_allocator)
target_compile_definitions(maps_bench PRIVATE MESHMORPH_TEST_DATA="${PROJECT_SOURCE_DIR}/data/meshes")
meshmorph_warnings(maps_bench)

if(TARGET remesh)  # the test-support remesh tool makes the pairs
add_executable(morph_bench morph_bench.cpp)
target_link_libraries(morph_bench PRIVATE meshmorph benchmark::benchmark meshmorph_allocator)
target_compile_definitions(morph_bench PRIVATE MESHMORPH_TEST_DATA="${PROJECT_SOURCE_DIR}/data/meshes" MESHMORPH_REMESH="$<TARGET_FILE:remesh>")
add_dependencies(morph_bench remesh)
target_include_directories(morph_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/include)  # (line_edits.h)
meshmorph_warnings(morph_bench)
endif()
