# Keyframe-level simulator: place recognition with the real vision code on simulated keyframes.
add_executable(simkf_pr simkf_pr.cpp)
target_compile_options(simkf_pr PRIVATE ${CHORUS_WARNINGS})
target_link_libraries(simkf_pr PRIVATE chorus::sim chorus::vision CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(simkf_pr PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
