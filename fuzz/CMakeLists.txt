# Fuzz targets. Each <target>.cpp defines LLVMFuzzerTestOneInput; its kept corpus is fuzz/corpus/<target>,
# the inputs that once crashed it are fuzz/regressions/<target>, and fuzz/<target>.dict, where there is one,
# is its libFuzzer dictionary.
#
# Every build replays corpus + regressions through <target>_replay (replay_main.cpp, no libFuzzer), so the
# crashes stay fixed under gcc too, and under ASan + UBSan + LeakSanitizer in the sanitize preset. With
# FACET_FUZZ=ON (clang; the 'fuzz' preset: the sanitizers plus libFuzzer's coverage in every library) the
# libFuzzer binaries are built as well, and ctest runs each over its corpus plus FACET_FUZZ_SECONDS of new
# inputs (new corpus entries go to the build folder). Long campaigns: make fuzz (fuzz/run.sh).
#
# The coverage is not in the sanitize preset that CI runs: its comparison tracing and edge counters made
# every instrumented line about 2.5 times slower (`facet explore` on explore_arm.json: 84 s with, 33 s
# without), which put the whole .ci/run over its 30 minutes; CI replays every corpus and regression
# under the sanitizers instead, and the campaigns find new inputs.
set(FACET_FUZZ_SECONDS 15 CACHE STRING "Seconds of new inputs per fuzz target in ctest")
set(FACET_FUZZ_TARGETS fuzz_brep_json fuzz_brep_builder fuzz_scenario fuzz_observations fuzz_depth_png fuzz_pcd
  fuzz_loaders)

foreach(name ${FACET_FUZZ_TARGETS})
  set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()

  add_executable(${name}_replay ${name}.cpp replay_main.cpp)
  target_link_libraries(${name}_replay PRIVATE facet facet_warnings)
  # Passes only with exit status 0 and the summary line (a crash after the line must not pass).
  facet_add_expect_test(${name}_replay EXIT 0 OUTPUT "without a failure" COMMAND ${name}_replay ${dirs})
  set_tests_properties(${name}_replay PROPERTIES LABELS fuzz_replay)
  if(FACET_SANITIZE)
    set_tests_properties(${name}_replay PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1")
  endif()

  if(FACET_FUZZ)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE facet facet_warnings)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(${name} PRIVATE FACET_LIBFUZZER=1)  # e.g. a custom mutator, not in the replay
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set(dict)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.dict)  # field names and numbers the mutator cannot guess quickly
      set(dict -dict=${CMAKE_CURRENT_SOURCE_DIR}/${name}.dict)
    endif()
    set(new_dir ${CMAKE_CURRENT_BINARY_DIR}/new/${name})
    add_test(NAME ${name}_folders COMMAND ${CMAKE_COMMAND} -E make_directory ${new_dir} ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
    set_tests_properties(${name}_folders PROPERTIES FIXTURES_SETUP ${name}_folders LABELS fuzz)
    add_test(NAME ${name}
      COMMAND ${name} -max_total_time=${FACET_FUZZ_SECONDS} -rss_limit_mb=2048 -timeout=20 -print_final_stats=1 ${dict}
              -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}- ${new_dir} ${dirs})
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 600 FIXTURES_REQUIRED ${name}_folders
      ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  endif()
endforeach()

# fuzz_loaders edits JSON documents itself (its mutator and checks).
target_link_libraries(fuzz_loaders_replay PRIVATE nlohmann_json::nlohmann_json)
if(FACET_FUZZ)
  target_link_libraries(fuzz_loaders PRIVATE nlohmann_json::nlohmann_json)
endif()
