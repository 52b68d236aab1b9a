find_package(benchmark REQUIRED)

# facet_add_bench(name sources...): Google Benchmark binaries; run with --benchmark_format=json.
function(facet_add_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE facet facet_warnings benchmark::benchmark fmt::fmt)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()

facet_add_bench(bench_brep bench_brep.cpp)
# calib bench
facet_add_bench(bench_handeye bench_handeye.cpp)
find_package(OpenCV QUIET COMPONENTS core calib3d)
if(OpenCV_FOUND)
  target_link_libraries(bench_handeye PRIVATE opencv_core opencv_calib3d)
  target_include_directories(bench_handeye SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_definitions(bench_handeye PRIVATE FACET_HAVE_OPENCV=1)
else()
  message(STATUS "bench_handeye: OpenCV calib3d not found, OpenCV rows left out")
endif()
