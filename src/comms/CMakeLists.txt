# Module comms: topics over ENet/UDP and in memory, authenticated frames, fault injection,
# connectivity scenarios, routing, reliable streams (selective acks, RTT-based retransmission,
# delay-based windows) and statistics (see transport.h).
chorus_add_library(comms
  SOURCES types.cpp auth.cpp frame.cpp faults.cpp scenario.cpp roster.cpp stats.cpp
          routing.cpp state_store.cpp wire_check.cpp path_control.cpp link_rate.cpp core.cpp core_send.cpp
          core_reliable.cpp core_receive.cpp core_state.cpp memory_transport.cpp enet_transport.cpp
          net_util.cpp
  DEPS chorus::graph chorus::common
  PRIVATE_DEPS PkgConfig::ENET PkgConfig::SODIUM yaml-cpp nlohmann_json::nlohmann_json)
chorus_add_proto(chorus_comms FILES ${CMAKE_CURRENT_SOURCE_DIR}/proto/chorus/comms/wire.proto)

chorus_add_test(test_comms
  SOURCES tests/memory_transport_test.cpp tests/enet_transport_test.cpp tests/units_test.cpp
          tests/multiprocess_test.cpp tests/path_control_test.cpp tests/link_rate_test.cpp
  DEPS chorus::comms nlohmann_json::nlohmann_json
  LABELS comms)
target_include_directories(test_comms PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# A short libFuzzer run of the receive path (builds fuzz/ with clang-14 in its own directory).
find_program(CHORUS_CLANGXX_14 clang++-14)
if(CHORUS_CLANGXX_14)
  add_test(NAME comms_fuzz_smoke
           COMMAND ${PROJECT_SOURCE_DIR}/fuzz/run --smoke --build-dir ${PROJECT_BINARY_DIR}/fuzz-build)
  set_tests_properties(comms_fuzz_smoke PROPERTIES TIMEOUT 1200 LABELS "comms;fuzz")
endif()

# The ENet driver's tests under valgrind: ENet reads past short datagrams handed to it by the
# fault injector unless they sit in its own MTU-sized receive buffer, which crashed only now
# and then without valgrind; with it, the read is reported on every run.
find_program(CHORUS_VALGRIND valgrind)
if(CHORUS_VALGRIND)
  add_test(NAME comms_enet_memcheck
           COMMAND ${CHORUS_VALGRIND} --error-exitcode=9 --quiet $<TARGET_FILE:test_comms>
                   --gtest_filter=EnetTransport.*)
  set_tests_properties(comms_enet_memcheck PROPERTIES TIMEOUT 600 LABELS "comms;memcheck")
endif()
