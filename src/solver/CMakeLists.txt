# Centralized robust pose-graph optimization (Ceres, chordal initialization, GNC, averaging).
chorus_add_library(solver
  SOURCES robust_kernel.cpp between_residual.cpp gauge.cpp ceres_problem.cpp chordal_system.cpp
          chordal.cpp
          gnc_loop.cpp robust_init.cpp team_frames.cpp team_solve.cpp frame_candidate.cpp frame_consensus.cpp pose_graph_solver.cpp pose_averaging.cpp
          joined_robots.cpp
  DEPS chorus::graph chorus::geometry chorus::common Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)

chorus_add_test(test_solver
  SOURCES tests/jacobian_test.cpp tests/solver_test.cpp tests/gnc_test.cpp
          tests/averaging_test.cpp tests/frame_consensus_test.cpp tests/data_test.cpp
          tests/cli_test.cpp tests/joined_robots_test.cpp tests/team_frames_test.cpp
          tests/team_solve_test.cpp
  DEPS chorus::solver chorus::graph nlohmann_json::nlohmann_json)
target_include_directories(test_solver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
