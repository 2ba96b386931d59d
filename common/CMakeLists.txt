# Shared by every binary: Status, build provenance, YAML <-> Protobuf configuration.
add_library(perch_common STATIC
  config/yaml_proto.cc
  util/atomic_file.cc
)
target_include_directories(perch_common PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(perch_common PUBLIC perch_proto yaml-cpp)
