# Subcommands over the graph module.
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_info.cpp
     ${CMAKE_CURRENT_LIST_DIR}/cmd_convert.cpp ${CMAKE_CURRENT_LIST_DIR}/cmd_corrupt.cpp
     ${CMAKE_CURRENT_LIST_DIR}/cmd_split.cpp)
list(APPEND CHORUS_APP_LIBS chorus::graph)
