# The distributed service: DDS transport, SQLite store, coordinator, client library.

# Perch's default Cyclone configuration compiled in (deploy/cyclonedds/loopback.xml).
file(READ ${CMAKE_SOURCE_DIR}/deploy/cyclonedds/loopback.xml PERCH_LOOPBACK_XML)
file(WRITE ${CMAKE_BINARY_DIR}/generated/service_default_config.h.in
  "// Generated from deploy/cyclonedds/loopback.xml.\n#pragma once\n"
  "inline constexpr const char* kDefaultDdsConfigXml = R\"perchxml(@PERCH_LOOPBACK_XML@)perchxml\";\n")
configure_file(${CMAKE_BINARY_DIR}/generated/service_default_config.h.in
               ${CMAKE_BINARY_DIR}/generated/service_default_config.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_SOURCE_DIR}/deploy/cyclonedds/loopback.xml)

add_library(perch_transport STATIC transport/dds_bus.cc)
target_include_directories(perch_transport PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(perch_transport PUBLIC perch_proto perch_common perch_dds_types
                      CycloneDDS::ddsc Threads::Threads)

add_library(perch_store STATIC store/store.cc)
target_include_directories(perch_store PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_store PUBLIC perch_runner perch_proto SQLite::SQLite3)

add_library(perch_coordinator STATIC coordinator/coordinator.cc coordinator/coordinator_scheduling.cc
            coordinator/coordinator_results.cc coordinator/coordinator_requests.cc
            coordinator/metrics.cc)
target_include_directories(perch_coordinator PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_coordinator PUBLIC perch_store perch_transport perch_runner
                      spdlog::spdlog)

add_library(perch_service_client STATIC client/service_client.cc)
target_include_directories(perch_service_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_service_client PUBLIC perch_transport perch_store)

add_executable(perch-coordinator coordinator/coordinator_main.cc)
target_link_libraries(perch-coordinator PRIVATE perch_coordinator CLI11::CLI11 PkgConfig::HTTPLIB)
