# Integration of the model with SUNDIALS (CVODE Adams/BDF, ARKODE ERK) and outcomes.
add_library(perch_sim STATIC
  outcome.cc
  simulator.cc
  fixed_nvector.cc
)
target_include_directories(perch_sim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_sim PUBLIC perch_model ${PERCH_SUNDIALS_TARGETS})
# Bit-identical to nvector_serial only without fused multiply-adds (fixed_nvector.h).
set_source_files_properties(fixed_nvector.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# GCC's SLP vectoriser pairs the scalar Eigen 2-vector arithmetic of the inlined forces by
# storing two doubles to the stack and reloading them as one 16-byte value, a failed
# store-to-load forwarding each time (measured: half the right-hand side's time). Scalar
# code is the same IEEE operations, so the same bits.
set_source_files_properties(simulator.cc PROPERTIES COMPILE_OPTIONS -fno-tree-slp-vectorize)
