# The Python package `perch`: the pure-Python modules in perch/ and the pybind11 extension
# perch._perch (perch_module.cc), which calls the same libraries as the `perch` command line.
# Both land in ${CMAKE_BINARY_DIR}/python/perch, so `PYTHONPATH=build/python` is all an
# interpreter needs (README, "Python").
set(PERCH_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "")

pybind11_add_module(_perch MODULE NO_EXTRAS perch_module.cc)
target_link_libraries(_perch PRIVATE perch_cli_lib perch_calibration)
set_target_properties(_perch PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${PERCH_PYTHON_DIR}/perch
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)

# The pure-Python files, copied next to the extension whenever they change.
file(GLOB PERCH_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/perch/*.py)
set(_copied)
foreach(src ${PERCH_PY_SOURCES})
  get_filename_component(name ${src} NAME)
  set(dst ${PERCH_PYTHON_DIR}/perch/${name})
  add_custom_command(OUTPUT ${dst} COMMAND ${CMAKE_COMMAND} -E copy ${src} ${dst}
                     DEPENDS ${src} COMMENT "perch Python: ${name}" VERBATIM)
  list(APPEND _copied ${dst})
endforeach()
add_custom_target(perch_python ALL DEPENDS ${_copied} _perch)
