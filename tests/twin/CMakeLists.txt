# perch-twin: an independent implementation of the paper's model (TWIN.md). It links none of
# Perch's model, simulator, runner or calibration libraries: only yaml-cpp, CLI11 and
# Random123 (header-only), and is built as C++17.
add_library(perch_twin_lib STATIC model.cc simulate.cc effects.cc campaign.cc)
target_include_directories(perch_twin_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${R123_INCLUDE_DIR})
target_link_libraries(perch_twin_lib PUBLIC yaml-cpp)
set_target_properties(perch_twin_lib PROPERTIES CXX_STANDARD 17)

add_executable(perch-twin main.cc)
target_link_libraries(perch-twin PRIVATE perch_twin_lib CLI11::CLI11)
set_target_properties(perch-twin PROPERTIES CXX_STANDARD 17)

# Tests (`ctest -R twin`): the paper's claims, effects, determinism and convergence on the twin
# itself; the command line against the real perch binary.
add_executable(twin_test twin_test.cc)
target_link_libraries(twin_test PRIVATE perch_twin_lib GTest::gtest_main)
target_compile_definitions(twin_test PRIVATE PERCH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(twin_test PROPERTIES CXX_STANDARD 17)
gtest_discover_tests(twin_test TEST_PREFIX "twin." DISCOVERY_TIMEOUT 60)
add_test(NAME twin_cli_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/twin_cli_test.sh $<TARGET_FILE:perch-twin>
                 $<TARGET_FILE:perch> ${CMAKE_SOURCE_DIR})
