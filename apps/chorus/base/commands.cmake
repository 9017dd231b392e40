# Subcommand of the centralized baseline: `chorus base --config base.yaml` (the base station).
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_base.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/base_config.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/base_outputs.cpp)
list(APPEND CHORUS_APP_LIBS chorus::robot chorus::frontend chorus::vision)
