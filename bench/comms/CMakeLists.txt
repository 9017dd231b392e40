# Comms benchmarks: a Google Benchmark of the frame path (seal, open, decode); the multi-process
# measurements are driven by `run` with the `chorus comms-bench` binary.
chorus_add_bench(bench_comms_frames SOURCES frames_bench.cpp DEPS chorus::comms)
# benchmark_main is not needed: the file has its own BENCHMARK_MAIN.
target_include_directories(bench_comms_frames PRIVATE ${PROJECT_SOURCE_DIR}/src/comms)
