chorus_add_library(geometry
  SOURCES pose.cpp align.cpp random.cpp
  DEPS chorus::common Eigen3::Eigen)

chorus_add_test(test_geometry
  SOURCES tests/pose_test.cpp tests/align_test.cpp
  DEPS chorus::geometry)
