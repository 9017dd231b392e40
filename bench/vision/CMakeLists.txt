# Vision measurements (see bench/vision/run).
add_executable(vision_verify_euroc verify_euroc.cpp)
target_compile_options(vision_verify_euroc PRIVATE ${CHORUS_WARNINGS})
target_link_libraries(vision_verify_euroc PRIVATE chorus::vision)
set_target_properties(vision_verify_euroc PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

# chorus_add_bench links benchmark::benchmark; BENCHMARK_MAIN() provides main.
chorus_add_bench(vision_bench SOURCES vision_bench.cpp DEPS chorus::vision)
