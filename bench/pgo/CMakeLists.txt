# Measurement driver of bench/pgo/run (plain executable, prints JSON; see pgo_bench.cpp).
add_executable(pgo_bench pgo_bench.cpp)
target_compile_options(pgo_bench PRIVATE ${CHORUS_WARNINGS})
target_link_libraries(pgo_bench PRIVATE chorus::solver chorus::graph nlohmann_json::nlohmann_json)
set_target_properties(pgo_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

# Robust PGO on simulated multi-robot missions, scored against ground truth (see mission_bench.cpp).
add_executable(pgo_mission mission_bench.cpp)
target_compile_options(pgo_mission PRIVATE ${CHORUS_WARNINGS})
target_link_libraries(pgo_mission PRIVATE chorus::solver chorus::sim chorus::eval
                      nlohmann_json::nlohmann_json)
set_target_properties(pgo_mission PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
