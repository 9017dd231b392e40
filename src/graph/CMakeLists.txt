chorus_add_library(graph
  SOURCES ids.cpp pose_graph.cpp text_parse.cpp chaining.cpp compare.cpp merge.cpp g2o.cpp
          g2o_dir.cpp toro.cpp kimera_csv.cpp vertigo.cpp io.cpp split.cpp outliers.cpp
          trajectory.cpp
  DEPS chorus::geometry chorus::common)

chorus_add_test(test_graph
  SOURCES tests/g2o_test.cpp
  DEPS chorus::graph)
