# Subcommands over the eval module.
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_eval.cpp)
list(APPEND CHORUS_APP_LIBS chorus::eval)
