# Simulator and evaluation benchmarks; bench/eval/run writes docs/benchmarks/eval.md.
chorus_add_bench(bench_eval SOURCES bench_eval.cpp DEPS chorus::sim chorus::eval)
