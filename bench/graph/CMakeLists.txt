# Pose-graph I/O, splitting and outlier injection (run by bench/graph/run).
chorus_add_bench(bench_graph SOURCES bench_graph.cpp DEPS chorus::graph)
