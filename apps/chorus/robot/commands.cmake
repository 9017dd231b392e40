# Subcommand of the robot module: `chorus robot --config robot.yaml` (one robot process).
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_robot.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/robot_config.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/robot_comms.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/robot_outputs.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/robot_summary.cpp)
list(APPEND CHORUS_APP_LIBS chorus::robot chorus::frontend)
