# Helpers shared by every module's CMakeLists.txt.

# Warning flags for Chorus's own targets (never global).
set(CHORUS_WARNINGS -Wall -Wextra -Wpedantic -Wno-sign-compare)

# Where the shared test data lives (see ../shared/data/README.md); tests skip when it is absent.
set(CHORUS_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test/benchmark data")

# chorus_add_library(<module> SOURCES ... [DEPS ...] [PRIVATE_DEPS ...])
# Creates chorus_<module> with alias chorus::<module>; public headers in <dir>/include.
function(chorus_add_library module)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(chorus_${module} ${ARG_SOURCES})
  add_library(chorus::${module} ALIAS chorus_${module})
  target_include_directories(chorus_${module} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                              PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_features(chorus_${module} PUBLIC cxx_std_20)
  target_compile_options(chorus_${module} PRIVATE ${CHORUS_WARNINGS})
  target_link_libraries(chorus_${module} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(chorus_${module} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# chorus_add_test(<name> SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s])
# A GoogleTest executable registered with CTest (one CTest entry per TEST via gtest_discover_tests).
function(chorus_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${CHORUS_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} chorus::testing GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE CHORUS_DATA_DIR="${CHORUS_DATA_DIR}"
                                             CHORUS_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()

# chorus_add_bench(<name> SOURCES ... DEPS ...): a Google Benchmark executable in build/bench.
function(chorus_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${CHORUS_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE CHORUS_DATA_DIR="${CHORUS_DATA_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()
