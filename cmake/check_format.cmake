# cmake -DROOT=<tree> -DCLANG_FORMAT=<clang-format> -P check_format.cmake
#
# Fails when a C++ file of the tree is not formatted as .clang-format says: runs
# `clang-format --dry-run --Werror` over every .cpp/.hpp/.h under src/, include/, tests/, bench/, ros/, python/ and
# fuzz/ of ROOT (tests/data/ holds inputs, not code, and is left out) and prints clang-format's
# complaints, one per line it would change. Reformat with `make format`.
if(NOT DEFINED ROOT OR NOT DEFINED CLANG_FORMAT)
  message(FATAL_ERROR "usage: cmake -DROOT=<tree> -DCLANG_FORMAT=<clang-format> -P check_format.cmake")
endif()
set(files)
foreach(dir src include tests bench fuzz ros python)
  file(GLOB_RECURSE found RELATIVE ${ROOT} ${ROOT}/${dir}/*.cpp ${ROOT}/${dir}/*.hpp ${ROOT}/${dir}/*.h)
  list(APPEND files ${found})
endforeach()
list(FILTER files EXCLUDE REGEX "^tests/data/")
list(LENGTH files count)
if(count EQUAL 0)
  message(FATAL_ERROR "check_format: no C++ files under ${ROOT}")
endif()
execute_process(COMMAND ${CLANG_FORMAT} --style=file --dry-run --Werror ${files}
  WORKING_DIRECTORY ${ROOT} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  string(REGEX MATCHALL "[^\n]*: error: code should be clang-formatted[^\n]*" lines "${err}")
  list(LENGTH lines n)
  list(REMOVE_DUPLICATES lines)
  string(JOIN "\n" shown ${lines})
  message(FATAL_ERROR "${shown}\n${n} place(s) not formatted as .clang-format says (run: make format)")
endif()
message(STATUS "${count} C++ files formatted as .clang-format says")
