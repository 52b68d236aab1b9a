# The Python module: the package python/facet/ (__init__.py, brep.py, the stubs _facet.pyi and
# py.typed) around the extension facet._facet (pybind11) built from python/*.cpp. In the build tree
# the package is assembled in <build>/python/facet, so PYTHONPATH=<build>/python imports it;
# `cmake --install` puts it in <prefix>/lib/python3.X/dist-packages/facet (Debian's place for a
# prefix's packages), its RPATH pointing at the prefix's libraries. Built for Debian's python3 (its
# NumPy and pytest are the packages make deps installs).
set(FACET_HAVE_PYTHON OFF PARENT_SCOPE)
if(FACET_PYTHON STREQUAL "OFF")
  return()
endif()
set(PYTHON_EXECUTABLE ${FACET_DEBIAN_PYTHON3})
if(FACET_PYTHON STREQUAL "ON")
  find_package(pybind11 CONFIG REQUIRED)
else()
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT pybind11_FOUND OR NOT FACET_DEBIAN_PYTHON3)
  message(STATUS "facet: pybind11 or Debian's python3 not found, no Python module (FACET_PYTHON=${FACET_PYTHON})")
  return()
endif()
set(FACET_HAVE_PYTHON ON PARENT_SCOPE)
message(STATUS "facet: the Python module for ${FACET_DEBIAN_PYTHON3} (pybind11 ${pybind11_VERSION})")

set(package_dir ${PROJECT_BINARY_DIR}/python/facet)
# NO_EXTRAS: no link-time optimisation (it doubles the link on 2 cores for nothing measurable: the
# module's work is in facet's libraries); the symbols stay hidden but the module's init.
pybind11_add_module(facet_python MODULE NO_EXTRAS module.cpp convert.cpp bind_brep.cpp bind_tracker.cpp bind_tools.cpp)
set_target_properties(facet_python PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(facet_python PRIVATE facet::facet facet_warnings fmt::fmt nlohmann_json::nlohmann_json)
target_include_directories(facet_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

set(FACET_PYTHON_INSTALL_DIR lib/python${PYTHON_VERSION_MAJOR}.${PYTHON_VERSION_MINOR}/dist-packages CACHE STRING
  "where cmake --install puts the package facet, relative to the prefix")
file(RELATIVE_PATH to_libdir ${CMAKE_INSTALL_PREFIX}/${FACET_PYTHON_INSTALL_DIR}/facet
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR})
set_target_properties(facet_python PROPERTIES OUTPUT_NAME _facet LIBRARY_OUTPUT_DIRECTORY ${package_dir}
  INSTALL_RPATH "$ORIGIN/${to_libdir}")

set(package_files __init__.py brep.py _facet.pyi py.typed)
foreach(f IN LISTS package_files)
  add_custom_command(TARGET facet_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/facet/${f} ${package_dir}/${f}
    VERBATIM)
  list(APPEND installed ${CMAKE_CURRENT_SOURCE_DIR}/facet/${f})
endforeach()
install(TARGETS facet_python LIBRARY DESTINATION ${FACET_PYTHON_INSTALL_DIR}/facet)
install(FILES ${installed} DESTINATION ${FACET_PYTHON_INSTALL_DIR}/facet)
