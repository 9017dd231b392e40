# Coarse odometry information (frontend::CoarseInformation): the previous crossing-step model and
# the composed keyframe chain side by side on one simulated keyframe mission (base station GNC,
# chi2 of the true loop closures). bench/coarsening/run writes the section of
# docs/benchmarks/robot.md.
if(TARGET chorus_robot AND TARGET chorus_sim AND TARGET CLI11::CLI11)
  add_executable(coarse_info_bench coarse_info_bench.cpp)
  target_compile_options(coarse_info_bench PRIVATE ${CHORUS_WARNINGS})
  target_link_libraries(coarse_info_bench PRIVATE chorus::robot chorus::sim chorus::solver
                                                  chorus::geometry CLI11::CLI11)
  set_target_properties(coarse_info_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                     ${PROJECT_BINARY_DIR}/bench)
endif()
