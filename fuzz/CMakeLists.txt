# libFuzzer target for the comms receive path. A separate CMake project, built only with clang
# (fuzz/run configures it): cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14
cmake_minimum_required(VERSION 3.22)
project(chorus_fuzz LANGUAGES CXX C)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer); use fuzz/run")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(root ${CMAKE_CURRENT_SOURCE_DIR}/..)
list(APPEND CMAKE_MODULE_PATH ${root}/cmake)
find_package(Protobuf 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

set(comms ${root}/src/comms)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen})
add_custom_command(OUTPUT ${gen}/chorus/comms/wire.pb.cc ${gen}/chorus/comms/wire.pb.h
  COMMAND protobuf::protoc --cpp_out=${gen} -I ${comms}/proto ${comms}/proto/chorus/comms/wire.proto
  DEPENDS ${comms}/proto/chorus/comms/wire.proto)
add_executable(comms_frame_fuzzer
  frame_fuzzer.cpp ${gen}/chorus/comms/wire.pb.cc
  ${comms}/types.cpp ${comms}/auth.cpp ${comms}/frame.cpp ${comms}/faults.cpp ${comms}/scenario.cpp
  ${comms}/roster.cpp ${comms}/stats.cpp ${comms}/routing.cpp ${comms}/state_store.cpp
  ${comms}/wire_check.cpp ${comms}/path_control.cpp ${comms}/link_rate.cpp ${comms}/core.cpp ${comms}/core_send.cpp
  ${comms}/core_reliable.cpp ${comms}/core_receive.cpp ${comms}/core_state.cpp
  ${root}/src/common/status.cpp ${root}/src/common/log.cpp)
target_include_directories(comms_frame_fuzzer SYSTEM PRIVATE ${gen})
target_include_directories(comms_frame_fuzzer PRIVATE ${comms} ${comms}/include ${root}/src/common/include
                                                      ${root}/src/graph/include ${root}/src/geometry/include)
target_compile_options(comms_frame_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
target_link_options(comms_frame_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(comms_frame_fuzzer PRIVATE PkgConfig::SODIUM spdlog::spdlog fmt::fmt yaml-cpp
                                                 nlohmann_json::nlohmann_json protobuf::libprotobuf)
