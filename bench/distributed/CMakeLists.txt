# Measurement driver of bench/distributed/run (plain executable, prints JSON; see
# frame_init_bench.cpp): stage 1 before / after and the centralized solve on simulated missions.
add_executable(frame_init_bench frame_init_bench.cpp)
target_compile_options(frame_init_bench PRIVATE ${CHORUS_WARNINGS})
target_link_libraries(frame_init_bench PRIVATE chorus::distributed chorus::solver chorus::eval
                      chorus::graph nlohmann_json::nlohmann_json)
set_target_properties(frame_init_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                      ${PROJECT_BINARY_DIR}/bench)
