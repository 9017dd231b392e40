# Module robot: one robot's process wiring the modules together (durable store, back-end over
# comms, mission replay).
chorus_add_library(robot
  SOURCES records.cpp store.cpp backend_link.cpp mission.cpp node.cpp
  DEPS chorus::distributed chorus::comms chorus::graph chorus::common)

chorus_add_test(test_robot
  SOURCES tests/store_test.cpp tests/backend_link_test.cpp tests/node_test.cpp
          tests/multiprocess_test.cpp
  DEPS chorus::robot chorus::sim nlohmann_json::nlohmann_json
  LABELS robot)
target_include_directories(test_robot PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
