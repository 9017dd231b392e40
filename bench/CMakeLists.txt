# Benchmarks (Google Benchmark executables and measurement drivers), built into build/bench.
# Each area lives in bench/<area>/ with its own CMakeLists.txt and an executable `run` script
# that writes docs/benchmarks/<area>.md; scripts/bench assembles docs/benchmarks.md.
file(GLOB _chorus_bench_areas LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} *)
foreach(area ${_chorus_bench_areas})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${area} AND
     EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
