# Distributed front-end: BoW exchange with gap recovery, place recognition, geometric
# verification with peers' keyframes, exactly-once loop closures; pose-graph coarsening.
chorus_add_library(frontend
  SOURCES coarsening.cpp coarsening_chain.cpp codec.cpp options.cpp agent.cpp agent_verify.cpp
  DEPS chorus::vision chorus::graph chorus::geometry chorus::common
  PRIVATE_DEPS ZLIB::ZLIB)

chorus_add_test(test_frontend
  SOURCES tests/codec_test.cpp tests/coarsening_test.cpp tests/coarsening_chain_test.cpp
          tests/agent_test.cpp
  DEPS chorus::frontend chorus::geometry ZLIB::ZLIB)
target_include_directories(test_frontend PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# On the keyframe-level simulator (built when the sim module is).
if(TARGET chorus::sim)
  chorus_add_test(test_frontend_sim
    SOURCES tests/sim_mission_test.cpp
    DEPS chorus::frontend chorus::sim ZLIB::ZLIB)
  target_include_directories(test_frontend_sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endif()
