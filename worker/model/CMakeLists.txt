# The perching model: parameters, force laws, limit surfaces, effects. Pure: no I/O.
add_library(perch_model STATIC
  compiled_model.cc
  effects.cc
  forces.cc
  limit_surface.cc
  paper_parameters.cc
)
target_include_directories(perch_model PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_model PUBLIC perch_proto perch_common Eigen3::Eigen)
