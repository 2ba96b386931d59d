# Envelope statistics (shared by `perch run`, `perch envelope`, `perch compare`).
add_library(perch_envelope STATIC
  envelope/adaptive_envelope.cc
  envelope/adaptive_plan.cc
  envelope/adaptive_run.cc
  envelope/adaptive_sequence.cc
  envelope/adaptive_study.cc
  envelope/build_envelope.cc
  envelope/envelope.cc
  envelope/envelope_io.cc
  envelope/summary.cc
  trials/trials.cc
)
target_include_directories(perch_envelope PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_envelope PUBLIC perch_runner Boost::headers nlohmann_json::nlohmann_json)

# Envelope figures drawn with cairo (SVG and PNG).
add_library(perch_plot STATIC
  plot/envelope_plot.cc
  plot/label_placement.cc
)
target_include_directories(perch_plot PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_plot PUBLIC perch_envelope perch_common PkgConfig::CAIRO)

# The model-discrepancy workflow: designs, synthetic trials, prediction, fits, reports.
find_package(NLopt 2.7 CONFIG REQUIRED HINTS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx)
add_library(perch_calibration STATIC
  calibration/base_shifts.cc
  calibration/calibrate.cc
  calibration/campaign.cc
  calibration/held_out.cc
  calibration/posterior.cc
  calibration/selection.cc
  calibration/separating_trials.cc
  calibration/statistics.cc
  calibration/trace_analysis.cc
  calibration/design.cc
  calibration/fit.cc
  calibration/likelihood.cc
  calibration/predictor.cc
  calibration/report.cc
  calibration/stop.cc
  calibration/synth.cc
  calibration/traces.cc
)
target_include_directories(perch_calibration PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_calibration PUBLIC perch_sim perch_runner perch_envelope perch_plot
                      perch_common NLopt::nlopt_cxx nlohmann_json::nlohmann_json)

# The `perch` command line.
add_library(perch_cli_lib STATIC
  cli/calibration_commands.cc
  cli/envelope_commands.cc
  cli/help_export.cc
  cli/model_loading.cc
  cli/params_command.cc
  cli/progress.cc
  cli/run_command.cc
  cli/resume_check.cc
  cli/run_state.cc
  cli/samples_csv.cc
  cli/serve_command.cc
  cli/service_commands.cc
  cli/simulate_command.cc
  cli/trace_csv.cc
  envelope/outputs.cc
  sweep/sweep_loader.cc
)
target_include_directories(perch_cli_lib PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_cli_lib PUBLIC perch_sim perch_runner perch_envelope perch_plot
                      perch_common perch_service_client CLI11::CLI11 nlohmann_json::nlohmann_json)
# The calibration library uses the CLI's model and sweep loading; the CLI uses calibration.
target_link_libraries(perch_calibration PUBLIC perch_cli_lib)
target_link_libraries(perch_cli_lib PUBLIC perch_calibration)
# `perch serve` uses the REST API (service/api), which uses the CLI's outputs and loader.
target_link_libraries(perch_cli_lib PUBLIC perch_api)

# Design optimisation (`perch optimize`, client/optimize/OPTIMIZE_FORMAT.md).
add_library(perch_optimize STATIC
  optimize/design_overlay.cc
  optimize/evaluator.cc
  optimize/optimize.cc
  optimize/optimize_command.cc
  optimize/pareto.cc
  optimize/plots.cc
  optimize/search.cc
  optimize/sensitivity.cc
  optimize/spec_loader.cc
  optimize/study_state.cc
)
target_include_directories(perch_optimize PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_optimize PUBLIC perch_cli_lib perch_runner perch_envelope
                      PkgConfig::CAIRO NLopt::nlopt_cxx nlohmann_json::nlohmann_json)
# `perch run --model` applies a model overlay as perch optimize does.
target_link_libraries(perch_cli_lib PUBLIC perch_optimize)

add_executable(perch cli/main.cc)
target_link_libraries(perch PRIVATE perch_cli_lib)

# The Python package `perch` (PYTHONPATH=build/python).
if(PERCH_PYTHON)
  add_subdirectory(python)
endif()
