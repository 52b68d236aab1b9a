# facet_add_expect_test(<name> EXIT <status> [OUTPUT <regex>] [REQUIRES <file>] [ENV <VAR=value>...]
#                       COMMAND <cmd> <args>...)
#
# A ctest test that passes only when the command exits with exactly that status, ends without a
# signal or a sanitizer report, AND its output (stdout + stderr)
# matches the regex; see expect_run.cmake. COMMAND may name a target ($<TARGET_FILE:...> is used for it).
# ENV sets variables for the command (e.g. FACET_FAULT=update:2, an injected fault: facet/core/fault.hpp).
# With REQUIRES, a missing file skips the test with a message (or fails it under FACET_REQUIRE_SHARED_DATA).
set(FACET_EXPECT_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/expect_run.cmake)

function(facet_add_expect_test name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "EXIT;OUTPUT;REQUIRES" "COMMAND;ENV")
  if(NOT DEFINED ARG_EXIT OR NOT ARG_COMMAND)
    message(FATAL_ERROR "facet_add_expect_test(${name}): EXIT and COMMAND are required")
  endif()
  list(POP_FRONT ARG_COMMAND program)
  if(TARGET ${program})
    set(program $<TARGET_FILE:${program}>)
  endif()
  set(defs -DEXPECT_EXIT=${ARG_EXIT})
  if(DEFINED ARG_OUTPUT)
    list(APPEND defs "-DEXPECT_OUTPUT=${ARG_OUTPUT}")
  endif()
  if(DEFINED ARG_REQUIRES)
    list(APPEND defs "-DREQUIRES=${ARG_REQUIRES}")
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} ${defs} -P ${FACET_EXPECT_SCRIPT} -- ${program} ${ARG_COMMAND})
  set_tests_properties(${name} PROPERTIES SKIP_REGULAR_EXPRESSION "facet-test-skipped:")
  if(ARG_ENV)
    set_property(TEST ${name} APPEND PROPERTY ENVIRONMENT ${ARG_ENV})
  endif()
endfunction()
