chorus_add_library(sim
  SOURCES world.cpp motion.cpp odometry.cpp loop_closures.cpp simulator.cpp mission_io.cpp
    landmarks.cpp keyframes.cpp keyframe_stream.cpp keyframe_pr.cpp
  DEPS chorus::eval chorus::graph chorus::geometry chorus::common chorus::vision
    nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB)

chorus_add_test(test_sim
  SOURCES tests/world_test.cpp tests/simulator_test.cpp tests/mission_io_test.cpp
  DEPS chorus::sim chorus::eval)

chorus_add_test(test_sim_keyframes
  SOURCES tests/keyframe_sim_test.cpp tests/keyframe_stream_test.cpp tests/keyframe_pr_test.cpp
  DEPS chorus::sim chorus::vision)
