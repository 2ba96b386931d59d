# The `perch` command line.
add_library(perch_cli_lib STATIC
  cli/model_loading.cc
  cli/simulate_command.cc
  cli/trace_csv.cc
)
target_include_directories(perch_cli_lib PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_cli_lib PUBLIC perch_sim perch_common CLI11::CLI11
                      nlohmann_json::nlohmann_json)

add_executable(perch cli/main.cc)
target_link_libraries(perch PRIVATE perch_cli_lib)
