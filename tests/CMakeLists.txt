# Tests mirror the source tree: tests/<dir>/<name>_test.cc tests <dir>/<name>.{h,cc}.
function(perch_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    PERCH_SOURCE_DIR="${CMAKE_SOURCE_DIR}" PERCH_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

perch_test(yaml_proto_test SOURCES common/config/yaml_proto_test.cc LIBS perch_cli_lib)
perch_test(limit_surface_test SOURCES worker/model/limit_surface_test.cc LIBS perch_model)
perch_test(forces_test SOURCES worker/model/forces_test.cc LIBS perch_model)
perch_test(paper_claims_test SOURCES worker/model/paper_claims_test.cc LIBS perch_cli_lib)
perch_test(simulator_test SOURCES worker/sim/simulator_test.cc LIBS perch_cli_lib)
perch_test(convergence_test SOURCES worker/sim/convergence_test.cc LIBS perch_cli_lib)
perch_test(fixed_nvector_test SOURCES worker/sim/fixed_nvector_test.cc LIBS perch_sim)
perch_test(fast_path_test SOURCES worker/sim/fast_path_test.cc LIBS perch_cli_lib)
# Counts heap allocations by interposing malloc: its own executable.
perch_test(no_allocation_test SOURCES worker/sim/no_allocation_test.cc LIBS perch_cli_lib)

perch_test(sampler_test SOURCES worker/runner/sampler_test.cc LIBS perch_cli_lib)
perch_test(planner_test SOURCES worker/runner/planner_test.cc LIBS perch_runner)
perch_test(sweep_test SOURCES worker/runner/sweep_test.cc LIBS perch_cli_lib)
perch_test(local_run_test SOURCES worker/runner/local_run_test.cc LIBS perch_cli_lib)
perch_test(sweep_loader_test SOURCES client/sweep/sweep_loader_test.cc LIBS perch_cli_lib)
perch_test(envelope_test SOURCES client/envelope/envelope_test.cc LIBS perch_envelope)
perch_test(adaptive_sequence_test SOURCES client/envelope/adaptive_sequence_test.cc
           LIBS perch_envelope)
perch_test(summary_test SOURCES client/envelope/summary_test.cc LIBS perch_envelope)
perch_test(envelope_plot_test SOURCES client/plot/envelope_plot_test.cc LIBS perch_plot)
perch_test(label_placement_test SOURCES client/plot/label_placement_test.cc LIBS perch_plot)
perch_test(effects_test SOURCES worker/model/effects_test.cc LIBS perch_cli_lib)
perch_test(likelihood_test SOURCES client/calibration/likelihood_test.cc LIBS perch_calibration)
perch_test(traces_test SOURCES client/calibration/traces_test.cc LIBS perch_calibration)
perch_test(predictor_test SOURCES client/calibration/predictor_test.cc LIBS perch_calibration)
perch_test(synth_test SOURCES client/calibration/synth_test.cc LIBS perch_calibration)
perch_test(fit_test SOURCES client/calibration/fit_test.cc LIBS perch_calibration)
perch_test(base_shifts_test SOURCES client/calibration/base_shifts_test.cc LIBS perch_calibration)
perch_test(campaign_test SOURCES client/calibration/campaign_test.cc LIBS perch_calibration)
perch_test(posterior_test SOURCES client/calibration/posterior_test.cc LIBS perch_calibration)

add_test(NAME simulate_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/simulate_cli_test.sh $<TARGET_FILE:perch>)
add_test(NAME calibration_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/calibration_cli_test.sh $<TARGET_FILE:perch>
                 ${CMAKE_SOURCE_DIR})
# A deterministic slice of the calibration study (bench/calibration_study.py --slice):
# campaigns from the independent twin and from a perturbed lab on the small design, with and
# without a hidden effect, and the posterior-predictive coverage of fresh campaigns of the
# same labs (>= 85%); the full rates are a bench command (README, CALIBRATION.md).
add_test(NAME calibration_study_test
         COMMAND python3 ${CMAKE_SOURCE_DIR}/bench/calibration_study.py --slice --check --jobs 2)
set_tests_properties(calibration_study_test PROPERTIES
  ENVIRONMENT "PERCH_BIN=${CMAKE_BINARY_DIR}/bin;PERCH_SRC=${CMAKE_SOURCE_DIR}"
  TIMEOUT 3000 RUN_SERIAL TRUE)
add_test(NAME set_rule_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/set_rule_cli_test.sh $<TARGET_FILE:perch>
                 ${CMAKE_SOURCE_DIR})
add_test(NAME params_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/params_cli_test.sh $<TARGET_FILE:perch>
                 ${CMAKE_SOURCE_DIR})
add_test(NAME run_outputs_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/run_outputs_cli_test.sh $<TARGET_FILE:perch>
                 ${CMAKE_SOURCE_DIR})
add_test(NAME completion_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/completion_cli_test.sh $<TARGET_FILE:perch>)
add_test(NAME adaptive_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/adaptive_cli_test.sh $<TARGET_FILE:perch>
                 ${CMAKE_SOURCE_DIR})
add_test(NAME run_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/run_cli_test.sh $<TARGET_FILE:perch>
                 ${CMAKE_SOURCE_DIR})

# --- the Python package (client/python), with Debian's pytest --------------------------
if(PERCH_PYTHON)
  foreach(t simulate run concurrency calibration client example)
    add_test(NAME python_${t}_test
             COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/client/python/test_${t}.py)
    set_tests_properties(python_${t}_test PROPERTIES
      ENVIRONMENT "PYTHONPATH=${PERCH_PYTHON_DIR};PERCH_BIN=${CMAKE_BINARY_DIR}/bin;PERCH_SRC=${CMAKE_SOURCE_DIR}"
      TIMEOUT 1200)
  endforeach()
  set_tests_properties(python_calibration_test PROPERTIES RUN_SERIAL TRUE)
endif()

# --- the distributed service, with real processes (tests/service/*.py) -------------------
add_executable(perch-dds-inject service/dds_inject.cc)
target_link_libraries(perch-dds-inject PRIVATE perch_transport perch_store CLI11::CLI11)
foreach(t distributed worker_death coordinator_death two_hosts bad_input store_failure hung_worker
          calibrate_service forged_result bench_worker optimize_service
          coordinator_restarts loaded_machine schema_migration rest_api api_events worker_rate)
  add_test(NAME service_${t}_test
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/service/test_${t}.py)
  set_tests_properties(service_${t}_test PROPERTIES
    ENVIRONMENT "PERCH_BIN=${CMAKE_BINARY_DIR}/bin;PERCH_SRC=${CMAKE_SOURCE_DIR}"
    TIMEOUT 600 RUN_SERIAL TRUE)
endforeach()
# The dashboard in Debian's chromium (chromedriver, python3-selenium): screenshots in
# test-output/web/ of the build directory.
foreach(case live hover compare serve adaptive feed)
  add_test(NAME web_dashboard_${case}_test
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/web/test_dashboard.py ${case})
  set_tests_properties(web_dashboard_${case}_test PROPERTIES
    ENVIRONMENT "PERCH_BIN=${CMAKE_BINARY_DIR}/bin;PERCH_SRC=${CMAKE_SOURCE_DIR};PERCH_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test-output/web"
    TIMEOUT 600 RUN_SERIAL TRUE)
endforeach()
perch_test(api_token_test SOURCES service/api/api_token_test.cc LIBS perch_api)
perch_test(coordinator_test SOURCES service/coordinator_test.cc
           LIBS perch_coordinator perch_service_client perch_cli_lib)

add_subdirectory(deploy)
add_subdirectory(security)
add_subdirectory(twin)

# Design optimisation (issue 16): the search on problems with known optima, Morris, overlays;
# the CLI with real runs (bad specs, threads, --model, SIGINT).
perch_test(optimize_search_test SOURCES client/optimize/search_test.cc LIBS perch_optimize)
add_test(NAME optimize_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client/optimize/optimize_cli_test.sh
                 $<TARGET_FILE:perch> ${CMAKE_SOURCE_DIR})
