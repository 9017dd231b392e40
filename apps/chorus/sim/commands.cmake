# Subcommands over the sim module.
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_simulate.cpp)
list(APPEND CHORUS_APP_LIBS chorus::sim)
