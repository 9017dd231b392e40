chorus_add_library(sim
  SOURCES world.cpp motion.cpp odometry.cpp loop_closures.cpp simulator.cpp mission_io.cpp
  DEPS chorus::eval chorus::graph chorus::geometry chorus::common nlohmann_json::nlohmann_json)

chorus_add_test(test_sim
  SOURCES tests/world_test.cpp tests/simulator_test.cpp tests/mission_io_test.cpp
  DEPS chorus::sim chorus::eval)
