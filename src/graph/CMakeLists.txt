chorus_add_library(graph
  SOURCES ids.cpp pose_graph.cpp text_parse.cpp chaining.cpp compare.cpp merge.cpp g2o.cpp
          g2o_dir.cpp toro.cpp kimera_csv.cpp vertigo.cpp io.cpp split.cpp outliers.cpp
          trajectory.cpp
  DEPS chorus::geometry chorus::common)

chorus_add_test(test_graph
  SOURCES tests/g2o_test.cpp tests/toro_test.cpp tests/kimera_csv_test.cpp
          tests/g2o_dir_test.cpp tests/io_test.cpp tests/split_test.cpp tests/outliers_test.cpp
          tests/shared_data_test.cpp
  DEPS chorus::graph)

# Every reader against malformed input (its own binary so that it can also run under sanitizers).
chorus_add_test(test_graph_malformed
  SOURCES tests/malformed_test.cpp
  DEPS chorus::graph)
