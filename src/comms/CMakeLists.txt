# Module comms: topics over ENet/UDP and in memory, authenticated frames, fault injection,
# connectivity scenarios, routing, reliable streams and statistics (see transport.h).
chorus_add_library(comms
  SOURCES types.cpp auth.cpp frame.cpp faults.cpp scenario.cpp roster.cpp stats.cpp
          routing.cpp state_store.cpp wire_check.cpp core.cpp core_send.cpp core_receive.cpp
          memory_transport.cpp
  DEPS chorus::graph chorus::common
  PRIVATE_DEPS PkgConfig::SODIUM yaml-cpp nlohmann_json::nlohmann_json)
chorus_add_proto(chorus_comms FILES ${CMAKE_CURRENT_SOURCE_DIR}/proto/chorus/comms/wire.proto)
