# Subcommands over the solver module.
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_optimize.cpp)
list(APPEND CHORUS_APP_LIBS chorus::solver chorus::graph)
