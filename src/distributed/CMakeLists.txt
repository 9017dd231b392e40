# Distributed robust back-end: robust frame initialization, distributed GNC over distributed
# Gauss-Newton with local elimination, clusters, rounds; agents exchange plain messages.
chorus_add_library(distributed
  SOURCES block_system.cpp linearize.cpp local_problem.cpp reduced_solver.cpp round_solver.cpp
          frame_init.cpp agent.cpp agent_round.cpp agent_team.cpp driver.cpp codec.cpp summary.cpp team.cpp
  DEPS chorus::solver chorus::graph chorus::geometry chorus::common
  PRIVATE_DEPS SuiteSparse::CHOLMOD)
chorus_add_proto(chorus_distributed
  FILES ${CMAKE_CURRENT_SOURCE_DIR}/proto/chorus/distributed/messages.proto)

chorus_add_test(test_distributed
  SOURCES tests/block_system_test.cpp tests/agent_test.cpp tests/codec_test.cpp
          tests/frame_init_test.cpp tests/frame_chain_test.cpp tests/agent_team_test.cpp
          tests/agent_rounds_test.cpp
          tests/reduced_solver_test.cpp
  DEPS chorus::distributed)
target_include_directories(test_distributed PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
