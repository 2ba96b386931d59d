# Tests of DDS Security (deploy/security/) with real processes.
# A probe that tries to read and publish on a secured service without the right to.
add_executable(perch-sec-probe sec_probe.cc)
target_link_libraries(perch-sec-probe PRIVATE perch_transport perch_store CLI11::CLI11)

# Each test has a DDS domain id of its own (60-63, 68) and metrics port 190xx of the same
# number (19066-19067 for second coordinators); bench/distributed_bench.py --security uses
# domains 64-65. Every process has a loopback-only config (deploy/security/*.xml.in).
foreach(t secure_sweep intruders least_privilege expired worker_partitions)
  add_test(NAME security_${t}_test
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(security_${t}_test PROPERTIES
    ENVIRONMENT "PERCH_BIN=${CMAKE_BINARY_DIR}/bin;PERCH_SRC=${CMAKE_SOURCE_DIR}"
    TIMEOUT 300 RUN_SERIAL TRUE LABELS security)
endforeach()
