# Developer tools and benchmarks.
add_executable(perch-grid grid_tool.cc)
target_link_libraries(perch-grid PRIVATE perch_cli_lib)
add_executable(perch-convergence convergence_study.cc)
target_link_libraries(perch-convergence PRIVATE perch_cli_lib)
add_executable(perch-bench-trajectory trajectory_bench.cc)
target_link_libraries(perch-bench-trajectory PRIVATE perch_cli_lib benchmark::benchmark)
