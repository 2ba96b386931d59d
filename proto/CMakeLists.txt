# Protobuf schemas (perch/v1). Generated headers are included as "perch/v1/x.pb.h".
set(PERCH_PROTOS
  perch/v1/options.proto
  perch/v1/effects.proto
  perch/v1/model.proto
  perch/v1/sweep.proto
)
add_library(perch_proto STATIC)
target_sources(perch_proto PRIVATE ${PERCH_PROTOS})
protobuf_generate(TARGET perch_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(perch_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(perch_proto PUBLIC protobuf::libprotobuf)
set_target_properties(perch_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Generated code is not ours to warn about.
target_compile_options(perch_proto PRIVATE -w)
