chorus_add_library(common
  SOURCES status.cpp log.cpp
  DEPS spdlog::spdlog fmt::fmt Threads::Threads)
