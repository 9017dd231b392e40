# Protocol Buffers support for every module (Debian: libprotobuf-dev, protobuf-compiler).
#
# chorus_add_proto(<target> FILES <file.proto>... [IMPORT_DIR <dir>])
#   Runs protoc on the schema files and compiles the generated C++ into <target>. Schema files
#   should live under <module>/proto/chorus/<module>/ so that the generated headers are included
#   as "chorus/<module>/<name>.pb.h" and never collide between modules. IMPORT_DIR defaults to
#   ${CMAKE_CURRENT_SOURCE_DIR}/proto. Generated sources are compiled without Chorus's warning
#   flags (they are protoc's code, not ours); the generated headers are a SYSTEM include
#   directory of <target> (PUBLIC) and <target> links protobuf::libprotobuf publicly.
function(chorus_add_proto target)
  cmake_parse_arguments(ARG "" "IMPORT_DIR" "FILES" ${ARGN})
  if(NOT ARG_FILES)
    message(FATAL_ERROR "chorus_add_proto(${target}): no FILES given")
  endif()
  if(NOT ARG_IMPORT_DIR)
    set(ARG_IMPORT_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
  endif()
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/proto_gen)
  file(MAKE_DIRECTORY ${out_dir})
  protobuf_generate(TARGET ${target} LANGUAGE cpp PROTOS ${ARG_FILES}
                    IMPORT_DIRS ${ARG_IMPORT_DIR} PROTOC_OUT_DIR ${out_dir} OUT_VAR generated)
  set_source_files_properties(${generated} PROPERTIES COMPILE_OPTIONS "-w")
  # protoc writes <out_dir>/<IMPORT_DIR relative to this source dir>/chorus/<module>/x.pb.h.
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${ARG_IMPORT_DIR})
  target_include_directories(${target} SYSTEM PUBLIC ${out_dir} ${out_dir}/${rel})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf)
endfunction()
