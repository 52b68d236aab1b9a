# Runs a command and checks both its exit status and its output (ctest's PASS_REGULAR_EXPRESSION alone
# ignores the exit status). Used through facet_add_expect_test() (cmake/FacetExpect.cmake):
#
#   cmake -DEXPECT_EXIT=<status> -DEXPECT_OUTPUT=<regex> [-DREQUIRES=<file>] -P expect_run.cmake -- <command> <args>...
#
# EXPECT_EXIT is the exact exit status (facet's CLI: 0 done, 1 refused input or failed check, 2 an
# unexpected exception). Any other status fails, and so does a command killed by a signal (execute_process
# then gives a text such as "Child aborted", not a number) and any sanitizer report in the output, whatever
# the status: a crash or a memory error never passes for a clean refusal.
#
# With REQUIRES naming a file that is absent, prints "facet-test-skipped: ..." (the test's
# SKIP_REGULAR_EXPRESSION) unless FACET_REQUIRE_SHARED_DATA is set, which makes it a failure.
set(command)
set(after_dashes FALSE)
math(EXPR last "${CMAKE_ARGC} - 1")
foreach(i RANGE ${last})
  if(after_dashes)
    list(APPEND command "${CMAKE_ARGV${i}}")
  elseif("${CMAKE_ARGV${i}}" STREQUAL "--")
    set(after_dashes TRUE)
  endif()
endforeach()
if(NOT command)
  message(FATAL_ERROR "expect_run.cmake: no command after --")
endif()

if(REQUIRES AND NOT EXISTS "${REQUIRES}")
  if("$ENV{FACET_REQUIRE_SHARED_DATA}" STREQUAL "" OR "$ENV{FACET_REQUIRE_SHARED_DATA}" STREQUAL "0")
    message("facet-test-skipped: ${REQUIRES} not found (../shared/data/)")
    return()
  endif()
  message(FATAL_ERROR "shared data required (FACET_REQUIRE_SHARED_DATA) but not found: ${REQUIRES}")
endif()

if(NOT EXPECT_EXIT MATCHES "^[0-9]+$")
  message(FATAL_ERROR "expect_run.cmake: EXPECT_EXIT must be an exit status (a number), not '${EXPECT_EXIT}'")
endif()

execute_process(COMMAND ${command} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
message("${out}")
if(NOT "${rc}" MATCHES "^[0-9]+$")
  message(FATAL_ERROR "the command did not exit, it ended with: ${rc} (expected exit status ${EXPECT_EXIT})")
endif()
foreach(report "ERROR: AddressSanitizer" "ERROR: LeakSanitizer" "runtime error: " "WARNING: ThreadSanitizer")
  string(FIND "${out}" "${report}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "the output holds a sanitizer report ('${report}'): see above")
  endif()
endforeach()
if(NOT rc EQUAL EXPECT_EXIT)
  message(FATAL_ERROR "expected exit status ${EXPECT_EXIT}, got ${rc}")
endif()
if(DEFINED EXPECT_OUTPUT AND NOT "${out}" MATCHES "${EXPECT_OUTPUT}")
  message(FATAL_ERROR "the output does not match: ${EXPECT_OUTPUT}")
endif()
