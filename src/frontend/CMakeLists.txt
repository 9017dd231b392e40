# Distributed front-end: BoW exchange with gap recovery, place recognition, geometric
# verification with peers' keyframes, exactly-once loop closures; pose-graph coarsening.
chorus_add_library(frontend
  SOURCES coarsening.cpp codec.cpp options.cpp agent.cpp agent_verify.cpp
  DEPS chorus::vision chorus::graph chorus::geometry chorus::common
  PRIVATE_DEPS ZLIB::ZLIB)
