# `chorus run` (one multi-process experiment and its report), `chorus report` (render a run's
# report again) and `chorus sweep` (repeated runs, mean +- std tables).
set(_chorus_run_sources
  ${CMAKE_CURRENT_LIST_DIR}/cmd_run.cpp ${CMAKE_CURRENT_LIST_DIR}/cmd_sweep.cpp
  ${CMAKE_CURRENT_LIST_DIR}/experiment.cpp ${CMAKE_CURRENT_LIST_DIR}/process.cpp
  ${CMAKE_CURRENT_LIST_DIR}/team.cpp ${CMAKE_CURRENT_LIST_DIR}/cent.cpp
  ${CMAKE_CURRENT_LIST_DIR}/evaluate.cpp ${CMAKE_CURRENT_LIST_DIR}/render.cpp
  ${CMAKE_CURRENT_LIST_DIR}/base_eval.cpp ${CMAKE_CURRENT_LIST_DIR}/base_reach.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cent_base.cpp ${CMAKE_CURRENT_LIST_DIR}/cmd_cent_base.cpp)
list(APPEND CHORUS_APP_SOURCES ${_chorus_run_sources})
# The plot script of the source tree (overridable with $CHORUS_PLOT_SCRIPT or --plot-script).
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/render.cpp PROPERTIES COMPILE_DEFINITIONS
  "CHORUS_PLOT_SCRIPT=\"${PROJECT_SOURCE_DIR}/scripts/plot_run.py\"")
list(APPEND CHORUS_APP_LIBS chorus::eval chorus::solver chorus::comms chorus::graph)
# End to end: `chorus run --keyframes --base` (2 robot processes + the base station; skips when
# bin/chorus is not built).
chorus_add_test(test_run_base SOURCES ${CMAKE_CURRENT_LIST_DIR}/tests/run_base_test.cpp
                ${CMAKE_CURRENT_LIST_DIR}/tests/base_report_test.cpp
                DEPS chorus::eval nlohmann_json::nlohmann_json LABELS robot TIMEOUT 240)
# What a base station at the origin receives under a scenario (pure: scenario + graph).
chorus_add_test(test_base_reach SOURCES ${CMAKE_CURRENT_LIST_DIR}/tests/base_reach_test.cpp
                ${CMAKE_CURRENT_LIST_DIR}/base_reach.cpp DEPS chorus::comms chorus::graph
                LABELS robot)
target_include_directories(test_base_reach PRIVATE ${CMAKE_CURRENT_LIST_DIR}/..)
