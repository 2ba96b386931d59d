cmake_minimum_required(VERSION 3.25)
# C is enabled because Cyclone DDS's idlc generates C sources: without it the generated .c
# files are silently not compiled.
project(perch VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(-Wall -Wextra)
# GCC 12 warns -Wrestrict inside std::string's operator+ when inlined at -O2 (GCC bug
# 105329, a false positive in libstdc++'s char_traits); nothing in our code is involved.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wno-restrict>)
endif()

# The Python package (client/python, `import perch`) links Perch's static libraries into a
# shared extension module, so they are compiled position-independent (SUNDIALS already is).
# -fno-semantic-interposition keeps GCC inlining and calling functions within a library as
# it does without -fPIC (nothing is interposed: the libraries are static).
option(PERCH_PYTHON "Build the Python package (pybind11 extension perch._perch)" ON)
if(PERCH_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fno-semantic-interposition>)
  endif()
endif()

# ---------------------------------------------------------------------------------------
# SUNDIALS: by default the -O2 build that deploy/setup.sh makes from Debian's own source
# package (Debian's binary package is compiled without optimisation, ~2.7x slower);
# -DPERCH_SUNDIALS=system links Debian's libsundials instead.
set(PERCH_SUNDIALS "local" CACHE STRING "local (-O2 build from deploy/setup.sh) or system")
set(PERCH_DEPS "/opt/perch-deps" CACHE PATH "Where deploy/setup.sh installs built dependencies")
if(PERCH_SUNDIALS STREQUAL "local")
  find_package(SUNDIALS 6.4 CONFIG REQUIRED NO_DEFAULT_PATH
               PATHS ${PERCH_DEPS}/sundials-6.4.1-O2)
  set(PERCH_SUNDIALS_TARGETS SUNDIALS::cvode_static SUNDIALS::arkode_static
                             SUNDIALS::nvecserial_static)
  set(PERCH_SUNDIALS_BUILD "SUNDIALS ${SUNDIALS_VERSION} built -O2 from Debian source (${PERCH_DEPS}/sundials-6.4.1-O2)")
elseif(PERCH_SUNDIALS STREQUAL "system")
  find_package(SUNDIALS 6.4 CONFIG REQUIRED)
  set(PERCH_SUNDIALS_TARGETS SUNDIALS::cvode_shared SUNDIALS::arkode_shared
                             SUNDIALS::nvecserial_shared)
  set(PERCH_SUNDIALS_BUILD "SUNDIALS ${SUNDIALS_VERSION} Debian system library (unoptimised)")
else()
  message(FATAL_ERROR "PERCH_SUNDIALS must be 'local' or 'system', got '${PERCH_SUNDIALS}'")
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(Protobuf 3.21 REQUIRED)
find_package(spdlog 1.10 CONFIG REQUIRED)
find_package(CLI11 2.1 CONFIG REQUIRED)
find_package(yaml-cpp 0.7 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(GTest 1.12 CONFIG REQUIRED)
find_package(benchmark 1.7 CONFIG REQUIRED)
find_package(Boost 1.74 CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(CycloneDDS 0.10 CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo cairo-png cairo-svg)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
if(PERCH_PYTHON)
  # Debian's interpreter, which has python3-numpy/pandas/matplotlib (a pyenv shim earlier on
  # PATH would not): override with -DPython_EXECUTABLE=...
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 CONFIG REQUIRED)
endif()
# Random123 is header-only without a CMake config.
find_path(R123_INCLUDE_DIR Random123/philox.h REQUIRED)
include(GoogleTest)

# Provenance compiled into every binary (perch --version).
execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} rev-parse --short=12 HEAD
                OUTPUT_VARIABLE PERCH_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE _git_rc)
if(NOT _git_rc EQUAL 0 OR PERCH_GIT_COMMIT STREQUAL "")
  set(PERCH_GIT_COMMIT "unknown")
endif()
configure_file(common/util/build_info.h.in ${CMAKE_BINARY_DIR}/generated/build_info.h @ONLY)

enable_testing()

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(worker)
add_subdirectory(service)
add_subdirectory(client)
add_subdirectory(tests)
add_subdirectory(bench)
