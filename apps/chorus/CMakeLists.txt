# The `chorus` binary. Subcommands live in apps/chorus/<module>/cmd_<name>.cpp, one per file,
# thin over the libraries; each <module>/commands.cmake appends its sources and libraries.
set(CHORUS_APP_SOURCES main.cpp)
set(CHORUS_APP_LIBS)
file(GLOB _chorus_cmd_lists ${CMAKE_CURRENT_SOURCE_DIR}/*/commands.cmake)
list(SORT _chorus_cmd_lists)
foreach(f ${_chorus_cmd_lists})
  include(${f})
endforeach()

add_executable(chorus ${CHORUS_APP_SOURCES})
target_compile_options(chorus PRIVATE ${CHORUS_WARNINGS})
target_include_directories(chorus PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(chorus PRIVATE ${CHORUS_APP_LIBS} chorus::common CLI11::CLI11
                                     nlohmann_json::nlohmann_json yaml-cpp)
