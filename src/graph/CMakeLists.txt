chorus_add_library(graph
  SOURCES ids.cpp pose_graph.cpp text_parse.cpp g2o.cpp trajectory.cpp
  DEPS chorus::geometry chorus::common)

chorus_add_test(test_graph
  SOURCES tests/g2o_test.cpp
  DEPS chorus::graph)
