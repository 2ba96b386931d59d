# Tests of deploy/ (containers, compose, Kubernetes, systemd, install, backup): see
# tests/deploy/*.py. Processes run on loopback only; DDS domains 50-59, metrics 19050-19059.
set(PERCH_DEPLOY_ENV "PERCH_BIN=${CMAKE_BINARY_DIR}/bin;PERCH_SRC=${CMAKE_SOURCE_DIR}")
# Real processes (coordinator, workers, clients): serial, like tests/service.
foreach(t entrypoint backup k8s_netns)
  add_test(NAME deploy_${t}_test COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(deploy_${t}_test PROPERTIES ENVIRONMENT "${PERCH_DEPLOY_ENV}"
                       TIMEOUT 600 RUN_SERIAL TRUE)
endforeach()
# Static checks and scripts in temporary roots: no DDS, can run alongside anything.
foreach(t docker_files compose k8s_manifests systemd_install)
  add_test(NAME deploy_${t}_test COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(deploy_${t}_test PROPERTIES ENVIRONMENT "${PERCH_DEPLOY_ENV}" TIMEOUT 300)
endforeach()
