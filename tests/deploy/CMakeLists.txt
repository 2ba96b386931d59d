# Tests of deploy/ (containers, compose, Kubernetes, systemd, install, backup): see
# tests/deploy/*.py. Processes run on loopback only; DDS domains 50-59, metrics 19050-19059
# (the image test: 225, 19225).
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
# The image built and run by a real Docker engine (tests/deploy/dockerlib.py): DDS domain
# 225, metrics port 19225. Not serial (its domain and port are its own); a first build of the
# image takes most of its time, so ctest starts it first (COST) and lets it run long.
add_test(NAME deploy_docker_image_test
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_docker_image.py)
set_tests_properties(deploy_docker_image_test PROPERTIES ENVIRONMENT "${PERCH_DEPLOY_ENV}"
                     TIMEOUT 3000 COST 100000)
