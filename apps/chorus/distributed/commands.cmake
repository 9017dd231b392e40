# Subcommands over the distributed back-end.
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_dpgo.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/backend_config.cpp)
list(APPEND CHORUS_APP_LIBS chorus::distributed chorus::eval chorus::solver)
