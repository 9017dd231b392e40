# Subcommands over the comms module: comms-bench (N robot processes), comms-node (one of them),
# comms-keygen (team key file).
list(APPEND CHORUS_APP_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/cmd_comms_bench.cpp ${CMAKE_CURRENT_LIST_DIR}/cmd_comms_node.cpp
  ${CMAKE_CURRENT_LIST_DIR}/cmd_comms_keygen.cpp ${CMAKE_CURRENT_LIST_DIR}/bench_common.cpp
  ${CMAKE_CURRENT_LIST_DIR}/bench_report.cpp ${CMAKE_CURRENT_LIST_DIR}/bench_delay.cpp ${CMAKE_CURRENT_LIST_DIR}/capture.cpp)
list(APPEND CHORUS_APP_LIBS chorus::comms)
