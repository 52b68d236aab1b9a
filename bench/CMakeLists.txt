find_package(benchmark REQUIRED)

# facet_add_bench(name sources...): Google Benchmark binaries; run with --benchmark_format=json.
function(facet_add_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE facet facet_warnings benchmark::benchmark fmt::fmt)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()

facet_add_bench(bench_brep bench_brep.cpp)

# Projection: Vulkan vs CPU reference vs Embree 3 (bench only; libembree-dev). The Embree peer of φ is
# one library that bench_projection and bench_nbv share.
find_package(embree 3 REQUIRED)
add_library(facet_bench_embree STATIC embree_projection.cpp)
target_link_libraries(facet_bench_embree PUBLIC facet embree PRIVATE facet_warnings fmt::fmt)
target_include_directories(facet_bench_embree PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PROJECT_SOURCE_DIR}/src)
facet_add_bench(bench_projection bench_projection.cpp)
target_include_directories(bench_projection PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_projection PRIVATE facet_bench_embree)
# nbv: candidate views scored per second, Vulkan vs CPU reference vs the Embree peer.
if(TARGET facet_nbv)
  facet_add_bench(bench_nbv bench_nbv.cpp)
  target_include_directories(bench_nbv PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(bench_nbv PRIVATE facet_bench_embree)
endif()

facet_add_bench(bench_change bench_change.cpp)
target_include_directories(bench_change PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# calib bench: our closed form and refinement beside OpenCV's five calibrateHandEye methods.
facet_add_bench(bench_handeye bench_handeye.cpp)
include(${PROJECT_SOURCE_DIR}/cmake/FacetOpenCV.cmake)
facet_find_opencv_calib3d()
target_link_libraries(bench_handeye PRIVATE facet::opencv_calib3d)
# recon bench: facet vs PCL's organized plane segmentation (PCL only here and in src/recon/pcd_io.cpp)
facet_add_bench(bench_recon bench_recon.cpp)
find_package(PCL REQUIRED COMPONENTS common features segmentation)
target_include_directories(bench_recon SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(bench_recon PRIVATE ${PCL_LIBRARIES})
target_compile_definitions(bench_recon PRIVATE FACET_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
# registration: a view registered to a world of 50 / 200 / 800 faces
facet_add_bench(bench_register bench_register.cpp)
target_include_directories(bench_register PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# sim: a whole view through the pipeline
facet_add_bench(bench_pipeline bench_pipeline.cpp ${PROJECT_SOURCE_DIR}/tests/alloc_count.cpp)
target_include_directories(bench_pipeline PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# recog bench: facet's B-Rep recogniser vs PCL's point-pair-feature recogniser (PCL only in bench_recog.cpp)
facet_add_bench(bench_recog bench_recog.cpp)
find_package(PCL REQUIRED COMPONENTS common features filters registration search kdtree)
target_include_directories(bench_recog SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(bench_recog PRIVATE ${PCL_LIBRARIES})
# GCC 12 reports a false -Warray-bounds in Eigen::umeyama (float, SSE loads), which PCL's registration
# templates instantiate in this file; -Werror (ci preset) would stop the build on it.
target_compile_options(bench_recog PRIVATE -Wno-array-bounds)

# One short run of every benchmark binary as a test (label "bench"; bench/smoke.py): each selected row
# runs once at a tiny minimum time, no row may stop with an error (the peers' disagreement with their
# reference ends a row so), and the named agreement counters must be reported and within bounds. So a
# backend or peer that stops agreeing fails `make test` and CI, not only a benchmark run by hand.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
function(facet_bench_smoke name filter)
  add_test(NAME bench_smoke_${name}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/smoke.py $<TARGET_FILE:${name}> "${filter}"
            ${CMAKE_CURRENT_BINARY_DIR}/smoke_${name}.json ${ARGN})
  set_tests_properties(bench_smoke_${name} PROPERTIES LABELS bench TIMEOUT 300 ENVIRONMENT FACET_VK_VALIDATION=fatal)
endfunction()
facet_bench_smoke(bench_brep "brep/(build|validate)/6$")
facet_bench_smoke(bench_projection "projectPair/.*/20faces/" "face_id_agree>=0.999" "flags_agree>=0.999")
if(TARGET bench_nbv)
  facet_bench_smoke(bench_nbv "nbv/score/16candidates/188x120/" "same_best==1" "total_diff_max<=0.25" "face_id_agree_min>=0.999")
endif()
facet_bench_smoke(bench_change "classify/200faces/")
facet_bench_smoke(bench_handeye "handeye/(park_martin_closed_form|ceres_refined_no_cov|opencv_park)$")
facet_bench_smoke(bench_recon "recon/(facet|pcl)/table_752x480")
facet_bench_smoke(bench_register "register/50$")
facet_bench_smoke(bench_pipeline "BM_(Reconstruct|Classify)")
facet_bench_smoke(bench_recog "recog/facet/single/" "recall>=0.9" "precision>=0.95")

# The Python path's overhead per view over the C++ path on the APC shelf sequence (python_overhead.py;
# make bench runs 5 passes): one pass here, to keep the script working.
if(FACET_HAVE_PYTHON)
  add_test(NAME bench_smoke_python_overhead
    COMMAND ${FACET_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python_overhead.py --reps 1)
  set_tests_properties(bench_smoke_python_overhead PROPERTIES LABELS bench TIMEOUT 300
    PASS_REGULAR_EXPRESSION "python_overhead: 15 views.*overhead [0-9]+ us"
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;FACET_VK_VALIDATION=fatal")
endif()
