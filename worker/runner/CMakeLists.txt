# Sampling and job execution shared by `perch run` and `perch-worker`.
add_library(perch_runner STATIC
  job_runner.cc
  local_run.cc
  planner.cc
  refined_lattice.cc
  sampler.cc
  sweep.cc
)
target_include_directories(perch_runner PUBLIC ${CMAKE_SOURCE_DIR} ${R123_INCLUDE_DIR})
target_link_libraries(perch_runner PUBLIC perch_sim perch_common Boost::headers Threads::Threads)
