add_subdirectory(model)
add_subdirectory(sim)
add_subdirectory(runner)

# perch-worker: the service's worker process.
add_library(perch_service_worker STATIC service/service_worker.cc)
target_include_directories(perch_service_worker PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(perch_service_worker PUBLIC perch_runner perch_transport perch_store
                      spdlog::spdlog)
add_executable(perch-worker service/worker_main.cc)
target_link_libraries(perch-worker PRIVATE perch_service_worker CLI11::CLI11)
