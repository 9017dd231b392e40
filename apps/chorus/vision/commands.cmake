# Subcommands over the vision module.
list(APPEND CHORUS_APP_SOURCES ${CMAKE_CURRENT_LIST_DIR}/cmd_vocab.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/cmd_vision.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/cmd_vision_pr.cpp
                               ${CMAKE_CURRENT_LIST_DIR}/cmd_vision_verify.cpp)
list(APPEND CHORUS_APP_LIBS chorus::vision)
