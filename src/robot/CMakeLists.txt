# Module robot: one robot's process wiring the modules together (durable store, back-end over
# comms, mission replay).
chorus_add_library(robot
  SOURCES records.cpp store.cpp backend_link.cpp mission.cpp node_common.cpp node.cpp
          keyframe_mission.cpp keyframe_records.cpp keyframe_node.cpp keyframe_node_base.cpp
  DEPS chorus::frontend chorus::distributed chorus::comms chorus::graph chorus::common
  PRIVATE_DEPS chorus::sim)

chorus_add_test(test_robot
  SOURCES tests/store_test.cpp tests/backend_link_test.cpp tests/node_test.cpp
          tests/multiprocess_test.cpp
  DEPS chorus::robot chorus::sim nlohmann_json::nlohmann_json
  LABELS robot)
target_include_directories(test_robot PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# Keyframe-level nodes on a simulated keyframe mission (the real front-end and back-end).
chorus_add_test(test_robot_keyframe
  SOURCES tests/keyframe_node_test.cpp
  DEPS chorus::robot chorus::sim
  LABELS robot)
target_include_directories(test_robot_keyframe PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The team-done protocol: state messages, goodbyes, teams where a robot leaves with work pending.
chorus_add_test(test_robot_team_done SOURCES tests/team_done_test.cpp tests/chain_pose_test.cpp
  DEPS chorus::robot chorus::sim LABELS robot)
target_include_directories(test_robot_team_done PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# `chorus robot` processes on a keyframe mission (helper G2; needs the chorus binary).
chorus_add_test(test_robot_keyframe_multiprocess SOURCES tests/keyframe_multiprocess_test.cpp
  DEPS chorus::robot nlohmann_json::nlohmann_json LABELS robot)

# Centralized base station (helper G4): robot -> base messages, the BaseStation state machine.
target_sources(chorus_robot PRIVATE base_messages.cpp base_station.cpp base_station_graph.cpp)
target_link_libraries(chorus_robot PUBLIC chorus::frontend chorus::vision chorus::solver
                                   PRIVATE ZLIB::ZLIB)
chorus_add_test(test_robot_base
  SOURCES tests/base_messages_test.cpp tests/base_station_test.cpp
  DEPS chorus::robot chorus::sim ZLIB::ZLIB
  LABELS robot)
# Robots wait for the base station's acknowledgements when done (capped link, dead base).
chorus_add_test(test_robot_base_drain SOURCES tests/base_drain_test.cpp
  DEPS chorus::robot chorus::sim LABELS robot)
