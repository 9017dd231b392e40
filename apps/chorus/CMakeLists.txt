# The `chorus` binary. Each subcommand lives in its own cmd_*.cpp (thin over the libraries).
add_executable(chorus
  main.cpp
  cmd_info.cpp
)
target_compile_options(chorus PRIVATE ${CHORUS_WARNINGS})
target_include_directories(chorus PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(chorus PRIVATE chorus::graph CLI11::CLI11 nlohmann_json::nlohmann_json)
