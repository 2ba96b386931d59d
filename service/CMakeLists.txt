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

# OpenSSL (libcrypto): the common name of a DDS Security identity (transport/dds_identity.cc).
find_package(OpenSSL REQUIRED)
add_library(perch_transport STATIC transport/dds_bus.cc transport/dds_identity.cc)
target_include_directories(perch_transport PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(perch_transport PUBLIC perch_proto perch_common perch_dds_types
                      CycloneDDS::ddsc Threads::Threads OpenSSL::Crypto)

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

# The REST API, its live events and the dashboard page (service/api/API.md), shared by the
# coordinator (--api-port) and `perch serve DIR...`. The page and the OpenAPI document are
# compiled in (no files to install, no JavaScript build).
set(PERCH_API_ASSETS ${CMAKE_SOURCE_DIR}/service/api/dashboard.html
                     ${CMAKE_SOURCE_DIR}/service/api/openapi.yaml)
file(READ ${CMAKE_SOURCE_DIR}/service/api/dashboard.html PERCH_DASHBOARD_HTML)
file(READ ${CMAKE_SOURCE_DIR}/service/api/openapi.yaml PERCH_OPENAPI_YAML)
file(WRITE ${CMAKE_BINARY_DIR}/generated/api_assets.h.in
  "// Generated from service/api/dashboard.html and openapi.yaml.\n#pragma once\n"
  "inline constexpr const char* kDashboardHtml = R\"perchweb(@PERCH_DASHBOARD_HTML@)perchweb\";\n"
  "inline constexpr const char* kOpenApiYaml = R\"perchweb(@PERCH_OPENAPI_YAML@)perchweb\";\n")
configure_file(${CMAKE_BINARY_DIR}/generated/api_assets.h.in
               ${CMAKE_BINARY_DIR}/generated/api_assets.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PERCH_API_ASSETS})

add_library(perch_api STATIC api/rest_api.cc api/api_token.cc api/envelope_files.cc
            api/directory_source.cc)
target_include_directories(perch_api PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
# envelope/outputs.cc (the files `perch run` writes) lives in the CLI library.
target_link_libraries(perch_api PUBLIC perch_envelope perch_plot perch_proto perch_cli_lib
                      PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)

add_library(perch_api_coordinator STATIC api/coordinator_source.cc api/coordinator_api.cc)
target_link_libraries(perch_api_coordinator PUBLIC perch_api perch_coordinator perch_cli_lib
                      CLI11::CLI11 spdlog::spdlog)
target_link_libraries(perch-coordinator PRIVATE perch_api_coordinator)
