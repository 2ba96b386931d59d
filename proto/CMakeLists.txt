# Protobuf schemas (perch/v1). Generated headers are included as "perch/v1/x.pb.h".
set(PERCH_PROTOS
  perch/v1/options.proto
  perch/v1/effects.proto
  perch/v1/model.proto
  perch/v1/sweep.proto
  perch/v1/service.proto
  perch/v1/calibration.proto
  perch/v1/optimize.proto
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

# The DDS frame: idlc generates C (hence project(... C CXX)); compiled once into a static
# library so consumers link it instead of each compiling the generated .c.
idlc_generate(TARGET perch_dds_idl FILES dds/perch_frame.idl DEFAULT_EXTENSIBILITY final)
add_library(perch_dds_types STATIC ${CMAKE_CURRENT_BINARY_DIR}/perch_frame.c)
target_include_directories(perch_dds_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(perch_dds_types PUBLIC CycloneDDS::ddsc)
add_dependencies(perch_dds_types perch_dds_idl)
set_target_properties(perch_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
