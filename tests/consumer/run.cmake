# Installs the build tree into a temporary prefix, then configures, builds and runs the consumer, which
# must exit 0 and print EXPECT_OUTPUT (a regex).
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
# The Python package from the prefix (where the build has one): importable with the prefix's site
# folder on PYTHONPATH, loading the prefix's libraries (its RPATH), and it integrates a view.
if(PYTHON)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${WORK_DIR}/prefix/${PYTHON_SITE}
                          ${PYTHON} ${CMAKE_CURRENT_LIST_DIR}/python_import.py ${WORK_DIR}/prefix
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message("${out}${err}")
  if(rc OR NOT out MATCHES "python: ${WORK_DIR}/prefix/.*facet/__init__.py with [1-9][0-9]* facet libraries")
    message(FATAL_ERROR "the installed Python package did not import from the prefix or integrate a view (${rc})")
  endif()
endif()
# A sanitized facet needs a sanitized consumer (the runtime must come first).
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix
                "-DCMAKE_CXX_FLAGS=${CONSUMER_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${CONSUMER_FLAGS}"
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer configure failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer build failed: ${rc}")
endif()
execute_process(COMMAND ${WORK_DIR}/build/consumer RESULT_VARIABLE rc OUTPUT_VARIABLE out)
message("${out}")
if(rc)
  message(FATAL_ERROR "consumer run failed: ${rc}")
endif()
if(NOT out MATCHES "${EXPECT_OUTPUT}")
  message(FATAL_ERROR "consumer output does not say: ${EXPECT_OUTPUT}")
endif()

# The controller links facet::tracker only: it runs, and neither the simulation, the calibration nor
# Ceres is among the libraries it loads.
execute_process(COMMAND ${WORK_DIR}/build/controller RESULT_VARIABLE rc OUTPUT_VARIABLE out)
message("${out}")
if(rc OR NOT out MATCHES "controller: [1-9][0-9]* faces added")
  message(FATAL_ERROR "controller run failed (${rc}) or added no face")
endif()
file(GET_RUNTIME_DEPENDENCIES EXECUTABLES ${WORK_DIR}/build/controller
     RESOLVED_DEPENDENCIES_VAR loaded UNRESOLVED_DEPENDENCIES_VAR missing
     DIRECTORIES ${WORK_DIR}/prefix/lib ${WORK_DIR}/prefix/lib64)
if(missing)
  message(FATAL_ERROR "controller: unresolved libraries: ${missing}")
endif()
set(tracker_seen FALSE)
foreach(lib IN LISTS loaded)
  get_filename_component(name ${lib} NAME)
  if(name MATCHES "^libfacet_(sim|calib)\\.|^libceres")
    message(FATAL_ERROR "controller links only facet::tracker but loads ${name}")
  endif()
  if(name MATCHES "^libfacet_tracker\\.")
    set(tracker_seen TRUE)
  endif()
endforeach()
if(NOT tracker_seen)
  message(FATAL_ERROR "controller does not load libfacet_tracker: ${loaded}")
endif()
message("controller loads: ${loaded}")
