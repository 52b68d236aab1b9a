find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per module: facet_add_test(name [ONE_PROCESS] sources...). Under the sanitize preset
# every test runs with LeakSanitizer (CMakePresets.json; the Vulkan drivers are kept loaded so that their
# caches are not taken for leaks: src/gpu/pin_modules.cpp); test_leak_check*.cpp prove it is on.
#
# The environment is set on the discovered tests by a script that ctest includes after the discovery
# (TEST_INCLUDE_FILES), not through gtest_discover_tests(PROPERTIES ENVIRONMENT ...): CMake 3.25 writes
# each element of a list-valued property there as a separate argument, so ctest kept only the first
# variable.
#
# ONE_PROCESS runs the whole binary as one ctest test instead of one process per gtest test: for
# binaries whose tests share setup that is too slow to repeat per process (the view planner's
# candidates: their inverse kinematics takes 1 s in release and 80-120 s under the sanitizers).
function(facet_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "ONE_PROCESS" "" "")
  set(env FACET_VK_VALIDATION=fatal)
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE facet facet_warnings GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    FACET_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    FACET_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    $<$<BOOL:${FACET_SANITIZE}>:FACET_SANITIZED=1>)
  # Every Vulkan call in the tests runs with the validation layer; any message fails the test.
  if(ARG_ONE_PROCESS)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES TIMEOUT 900 ENVIRONMENT "${env}")
    return()
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  facet_set_discovered_environment(${name} "${env}")
endfunction()

# Sets ENVIRONMENT (a list of VAR=value) on every test that gtest_discover_tests found in `target`.
function(facet_set_discovered_environment target env)
  set(script ${CMAKE_CURRENT_BINARY_DIR}/${target}_environment.cmake)
  file(WRITE ${script} "if(${target}_TESTS)\n  set_tests_properties(\${${target}_TESTS} PROPERTIES ENVIRONMENT \"${env}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
endfunction()

facet_add_test(test_brep test_brep.cpp test_polygon.cpp test_brep_io.cpp test_brep_import.cpp test_leak_check.cpp)
facet_add_test(test_projection test_projection.cpp test_leak_check_vulkan.cpp)
target_link_libraries(test_projection PRIVATE GTest::gmock)
facet_add_test(test_change test_change.cpp)
# heap allocations per view after warm-up (a counting operator new in this binary only)
facet_add_test(test_alloc test_alloc.cpp alloc_count.cpp)
# the change rules on real sensor data (../shared/data/real/; skipped without it)
facet_add_test(test_real test_real.cpp)
target_compile_definitions(test_real PRIVATE FACET_CLI="$<TARGET_FILE:facet_cli>")  # the real pairs through facet track
add_dependencies(test_real facet_cli)
facet_add_test(test_update test_update.cpp test_update_params.cpp)
# real sequences: the tracker's state through save/load, `facet track` killed and resumed, bad sequences
facet_add_test(test_track test_track.cpp)
target_compile_definitions(test_track PRIVATE FACET_CLI="$<TARGET_FILE:facet_cli>")
add_dependencies(test_track facet_cli)
# view-to-world registration on simulated views (real-data cases in test_real)
facet_add_test(test_registration test_registration.cpp)
# calib tests
facet_add_test(test_calib test_calib.cpp test_plate_image.cpp test_leak_check.cpp)
include(${PROJECT_SOURCE_DIR}/cmake/FacetOpenCV.cmake)
facet_find_opencv_calib3d()
target_link_libraries(test_calib PRIVATE facet::opencv_calib3d)  # closed forms the refinement must beat
# recon tests
facet_add_test(test_recon test_recon.cpp test_recon_real.cpp)
# recog on real sensor data: the carton of the laptop scene (../shared/data/real/; skipped without it)
facet_add_test(test_recog_real test_recog_real.cpp)
# sim tests
facet_add_test(test_sim test_sim.cpp)
# the robot's reported pose beside the true one, the sensor's own measurability model
facet_add_test(test_sim_pose test_sim_pose.cpp)
# the round arm, touching and stacked objects, and the deletion that keeps a touching neighbour
facet_add_test(test_sim_contact test_sim_contact.cpp)
# the simulation with the facet recogniser (the tracker's stage) beside the oracle
facet_add_test(test_sim_recog test_sim_recog.cpp)
# active vision: the view planner in the scenario loop (Runner::explore), the random baseline
facet_add_test(test_sim_explore ONE_PROCESS test_sim_explore.cpp)
facet_add_test(test_recog test_recog.cpp test_params_json.cpp)
# the curved models: a surface of revolution's pose error, the can, the bowl, a mug's undecided turn
facet_add_test(test_recog_curved test_recog_curved.cpp)
# the view planner (nbv): candidates, the score's terms, exclusion, the stop, Vulkan against the CPU
facet_add_test(test_nbv ONE_PROCESS test_nbv.cpp)
target_link_libraries(test_nbv PRIVATE GTest::gmock)
# hardening: fault injection, no device, bad inputs found by the fuzzers
facet_add_test(test_hardening test_hardening.cpp)
target_link_libraries(test_hardening PRIVATE GTest::gmock)
facet_add_test(test_overlay test_overlay.cpp)
target_link_libraries(test_overlay PRIVATE PNG::PNG)  # reads the overlay back

# The command-line tool on good and broken files: each passes only with the right exit status AND the
# expected output (cmake/FacetExpect.cmake; PASS_REGULAR_EXPRESSION alone would ignore the status).
facet_add_expect_test(cli_version EXIT 0 OUTPUT "facet ${PROJECT_VERSION}" COMMAND facet_cli --version)
facet_add_expect_test(cli_demo EXIT 0 OUTPUT "no violations" COMMAND facet_cli demo --quick --out ${CMAKE_CURRENT_BINARY_DIR}/cli_demo)
facet_add_expect_test(cli_validate_good EXIT 0 OUTPUT "valid B-Rep"
  COMMAND facet_cli brep validate ${CMAKE_CURRENT_BINARY_DIR}/cli_demo/sample_scene.json)
facet_add_expect_test(cli_validate_broken EXIT 1 OUTPUT "face 7 \\(input #0\\): hole 0 lies \\(partly\\) outside"
  COMMAND facet_cli brep validate ${CMAKE_CURRENT_SOURCE_DIR}/data/broken_hole_outside.json)
facet_add_expect_test(cli_export EXIT 0 OUTPUT "export.obj"
  COMMAND facet_cli brep export ${CMAKE_CURRENT_BINARY_DIR}/cli_demo/sample_scene.json
          --ply ${CMAKE_CURRENT_BINARY_DIR}/cli_demo/export.ply --obj ${CMAKE_CURRENT_BINARY_DIR}/cli_demo/export.obj)
set_tests_properties(cli_validate_good cli_export PROPERTIES DEPENDS cli_demo)
# facet brep import: the database's cube through its STL export and back; another format refused.
facet_add_expect_test(cli_export_stl EXIT 0 OUTPUT "wrote .*cli_cube_60.stl \\(6 faces\\)"
  COMMAND facet_cli brep export ${PROJECT_SOURCE_DIR}/data/objects/cube_60.json --stl ${CMAKE_CURRENT_BINARY_DIR}/cli_cube_60.stl)
facet_add_expect_test(cli_import EXIT 0
  OUTPUT "cli_cube_60.stl: 12 triangles → 6 planar faces \\(0 holes\\), extents 0.060 × 0.060 × 0.060 m; wrote .*cli_cube_60.json.*rests on z = 0"
  COMMAND facet_cli brep import ${CMAKE_CURRENT_BINARY_DIR}/cli_cube_60.stl --out ${CMAKE_CURRENT_BINARY_DIR}/cli_cube_60.json)
set_tests_properties(cli_import PROPERTIES DEPENDS cli_export_stl)
facet_add_expect_test(cli_import_unsupported EXIT 1 OUTPUT "unsupported mesh format '.json' \\(facet imports .stl, .obj and .ply\\)"
  COMMAND facet_cli brep import ${PROJECT_SOURCE_DIR}/data/objects/cube_60.json --out ${CMAKE_CURRENT_BINARY_DIR}/never.json)

# The module chain (docs/architecture.md): the build runs cmake/check_layering.cmake on the tree before
# compiling; here it must refuse a tree with two wrong-way public includes (brep → tracker; change → gpu,
# which the projection's result no longer needs) and a wrong-way private one.
facet_add_expect_test(layering_refuses_wrong_way_includes EXIT 1
  OUTPUT "include/facet/brep/bad.hpp: .*includes module tracker, but brep may include only: brep, core.*src/change/bad.cpp: .*includes module gpu, but change may include only: change, scene, brep, core, sensor.*src/change/bad.cpp: .*includes module recon, but change.*3 wrong-way include"
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/data/layering_wrong "-DGRAPH=${FACET_MODULE_GRAPH_ARG}"
          -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
facet_add_expect_test(layering_holds_for_the_tree EXIT 0
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} "-DGRAPH=${FACET_MODULE_GRAPH_ARG}"
          -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)

# What the module graph keeps apart, on the built libraries (their DT_NEEDED): the planner does not
# link the calibration (nor Ceres), the classifier not the GPU module (nor Vulkan), the recogniser not
# the update; and the check refuses a library that does (the tracker links the update).
find_program(FACET_READELF readelf REQUIRED)
foreach(rule "nbv|libfacet_calib|libceres" "change|libfacet_gpu|libvulkan" "recog|libfacet_update|libfacet_change")
  string(REPLACE "|" ";" parts "${rule}")
  list(POP_FRONT parts module)
  list(JOIN parts "|" forbidden)
  facet_add_expect_test(${module}_links_only_what_its_module_uses EXIT 0 OUTPUT "none matches"
    COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:facet_${module}> -DREADELF=${FACET_READELF} "-DFORBIDDEN=^(${forbidden})\\."
            -P ${PROJECT_SOURCE_DIR}/cmake/check_needed.cmake)
endforeach()
facet_add_expect_test(links_check_refuses_a_forbidden_library EXIT 1 OUTPUT "libfacet_tracker.so.* links libfacet_update"
  COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:facet_tracker> -DREADELF=${FACET_READELF} "-DFORBIDDEN=^libfacet_update\\."
          -P ${PROJECT_SOURCE_DIR}/cmake/check_needed.cmake)

# docs/architecture.md's module table is the graph src/CMakeLists.txt builds (a row per module, the same
# dependencies); and every re-throw of a caught facet::Error keeps its code and where() (withContext or
# throw;), checked on the tree and refused on a small tree with two re-wraps that lose them.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
facet_add_expect_test(architecture_doc_matches_the_build EXIT 0 OUTPUT "15 modules, each with the dependencies"
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_architecture_doc.py
          ${PROJECT_SOURCE_DIR}/docs/architecture.md "${FACET_MODULE_GRAPH_ARG}")
# ... and refuses the old graph (change on gpu, recog on update, nbv on calib) against today's document.
facet_add_expect_test(architecture_doc_refuses_another_graph EXIT 1
  OUTPUT "module change: the document says it depends on scene, the build on gpu.*module nbv: .*the build on calib, recog.*3 difference"
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_architecture_doc.py ${PROJECT_SOURCE_DIR}/docs/architecture.md
          "core=|brep=core|sensor=core|scene=brep,sensor|robot=sensor|gpu=scene|recon=brep,sensor|change=gpu|update=change|recog=update|registration=brep,sensor|tracker=recon,update,recog,registration,gpu|calib=robot|nbv=recog,calib|sim=tracker,calib,nbv")
facet_add_expect_test(error_rewraps_keep_their_code EXIT 0 OUTPUT "every re-wrap keeps its error's code and location"
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_rewraps.py ${PROJECT_SOURCE_DIR})
facet_add_expect_test(error_rewraps_refuses_a_lost_code EXIT 1
  OUTPUT "src/x/bad.cpp:6: a caught facet::Error.*src/x/bad.cpp:12: a caught facet::Error.*2 re-wrap\\(s\\) lose"
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_rewraps.py ${CMAKE_CURRENT_SOURCE_DIR}/data/rewrap_wrong)

# The tree is formatted as .clang-format says (clang-format --dry-run --Werror; `make format` fixes it),
# and the check refuses a file that is not.
find_program(FACET_CLANG_FORMAT NAMES clang-format clang-format-14 REQUIRED)
facet_add_expect_test(format_clean EXIT 0 OUTPUT "C\\+\\+ files formatted as .clang-format says"
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DCLANG_FORMAT=${FACET_CLANG_FORMAT}
          -P ${PROJECT_SOURCE_DIR}/cmake/check_format.cmake)
facet_add_expect_test(format_refuses_an_unformatted_file EXIT 1 OUTPUT "src/bad.cpp:2:.*place\\(s\\) not formatted"
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/data/format_wrong -DCLANG_FORMAT=${FACET_CLANG_FORMAT}
          -P ${PROJECT_SOURCE_DIR}/cmake/check_format.cmake)

# No source file over 800 lines and no function over 100 (tools/function_lengths.py), and the tool
# refuses a 102-line function.
facet_add_expect_test(source_sizes_within_limits EXIT 0 OUTPUT "none over 100 lines, no file over 800"
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/function_lengths.py
          ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/tests
          ${PROJECT_SOURCE_DIR}/bench ${PROJECT_SOURCE_DIR}/fuzz ${PROJECT_SOURCE_DIR}/ros ${PROJECT_SOURCE_DIR}/python)
facet_add_expect_test(source_sizes_refuse_a_long_function EXIT 1 OUTPUT "long.cpp:2: tooLong is 102 lines \\(at most 100\\)"
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/function_lengths.py ${CMAKE_CURRENT_SOURCE_DIR}/data/long_function)

# A controller's project builds against the installed package (run.cmake checks the status and the line).
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
          "-DCONSUMER_FLAGS=$<$<BOOL:${FACET_SANITIZE}>:-fsanitize=address,undefined>"
          "-DEXPECT_OUTPUT=box has 6 faces, valid"
          "-DPYTHON=$<$<BOOL:${FACET_HAVE_PYTHON}>:${FACET_DEBIAN_PYTHON3}>" "-DPYTHON_SITE=${FACET_PYTHON_INSTALL_DIR}"
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 600)

# recon: the reconstruct command on a real cloud (skipped with a message where the shared data is absent,
# a failure in CI, which sets FACET_REQUIRE_SHARED_DATA) and on a non-PCD file.
set(FACET_REAL_CLOUD ${PROJECT_SOURCE_DIR}/../shared/data/real/laptop_box_floor_0.pcd)
facet_add_expect_test(cli_reconstruct EXIT 0 OUTPUT "validate\\(\\): no violations" REQUIRES ${FACET_REAL_CLOUD}
  COMMAND facet_cli reconstruct ${FACET_REAL_CLOUD}
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_recon/laptop_box_floor_0.json --png ${CMAKE_CURRENT_BINARY_DIR}/cli_recon)
facet_add_expect_test(cli_reconstruct_not_pcd EXIT 1 OUTPUT "not a PCD file"
  COMMAND facet_cli reconstruct ${CMAKE_CURRENT_SOURCE_DIR}/data/broken_hole_outside.json
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_recon/never.json)

# calibrate from images: 20 rendered stereo poses (60 % of the plate or more in view), then the chain
# image -> dots -> plate pose -> hand-eye on them, against the rendered truth; too few poses refused.
set(FACET_CAL_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_calibrate)
facet_add_expect_test(cli_calibrate_render EXIT 0 OUTPUT "simulated 20 views.*joints.txt"
  COMMAND facet_cli calibrate --simulate 20 --stereo --min-visible 0.6 --seed 3 --render ${FACET_CAL_OUT}/images)
facet_add_expect_test(cli_calibrate_images EXIT 0
  OUTPUT "plate found in 40 of 40 images; 20 poses kept.*dots vs truth: RMS 0\\.0[0-9]+ px.*rotation error 0\\.00[0-9]+°, translation error 0\\.0[0-9]+ mm.*report.html"
  COMMAND facet_cli calibrate --images ${FACET_CAL_OUT}/images --joints ${FACET_CAL_OUT}/images/joints.txt
          --truth ${FACET_CAL_OUT}/images/truth.json --out ${FACET_CAL_OUT}/hand_eye.json --report ${FACET_CAL_OUT}/report)
set_tests_properties(cli_calibrate_render PROPERTIES FIXTURES_SETUP calibrate_images)
set_tests_properties(cli_calibrate_images PROPERTIES FIXTURES_REQUIRED calibrate_images FIXTURES_SETUP calibrate_report)
# The same images against a plate of another code: no image identifies, so the calibration is refused.
facet_add_expect_test(cli_calibrate_images_too_few EXIT 1
  OUTPUT "plate was found in the left image of 0 of 20 poses, at least 3 needed; rejected:.*view-000.left.png \\(left\\): not identified"
  COMMAND facet_cli calibrate --images ${FACET_CAL_OUT}/images --joints ${FACET_CAL_OUT}/images/joints.txt
          --plate ${CMAKE_CURRENT_SOURCE_DIR}/data/plate_other_code.json --out ${FACET_CAL_OUT}/never.json)
set_tests_properties(cli_calibrate_images_too_few PROPERTIES FIXTURES_REQUIRED calibrate_images)
facet_add_expect_test(cli_calibrate_images_need_joints EXIT 1 OUTPUT "--images needs --joints FILE"
  COMMAND facet_cli calibrate --images ${FACET_CAL_OUT}/images --out ${FACET_CAL_OUT}/never.json)

# render / classify / update on files: a box on the table, then a view without it.
set(FACET_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
facet_add_expect_test(cli_render EXIT 0 OUTPUT "3 faces measurable.*valid.png"
  COMMAND facet_cli render --world ${FACET_TEST_DATA}/world_box.json
          --pose ${FACET_TEST_DATA}/pose_oblique.txt --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_render)
# FACET_FAULT (facet/core/fault.hpp) is read at the first call of any fault site; a malformed one is an
# error that names it, not a silently unarmed run.
facet_add_expect_test(cli_fault_malformed EXIT 1 OUTPUT "FACET_FAULT: 'no-such-site:1' is not site:n with n >= 1"
  ENV FACET_FAULT=update:2,no-such-site:1
  COMMAND facet_cli render --world ${FACET_TEST_DATA}/world_box.json
          --pose ${FACET_TEST_DATA}/pose_oblique.txt --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_fault_malformed)
facet_add_expect_test(cli_classify EXIT 0 OUTPUT "0 added, 1 validated, 2 removed, 3 occluded"
  COMMAND facet_cli classify --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --out ${CMAKE_CURRENT_BINARY_DIR}/cli_classify)
# The view's measurement as the evidence: the option reads the cloud (and says what is wrong with it).
facet_add_expect_test(cli_classify_cloud_not_pcd EXIT 1 OUTPUT "not a PCD file"
  COMMAND facet_cli classify --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --cloud ${FACET_TEST_DATA}/world_box.json
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_classify_cloud)
facet_add_expect_test(cli_classify_depth_needs_intrinsics EXIT 1 OUTPUT "classify: --depth needs --intrinsics K"
  COMMAND facet_cli classify --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --depth ${FACET_TEST_DATA}/world_box.json
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_classify_depth)
facet_add_expect_test(cli_update EXIT 0 OUTPUT "6 -> 1 world faces.*5 deleted.*overlay.png"
  COMMAND facet_cli update --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --out ${CMAKE_CURRENT_BINARY_DIR}/cli_update_world.json
          --report ${CMAKE_CURRENT_BINARY_DIR}/cli_update_report.json --png ${CMAKE_CURRENT_BINARY_DIR}/cli_update_png)
facet_add_expect_test(cli_update_bad_pose EXIT 1 OUTPUT "pose file holds .*which is not a number"
  COMMAND facet_cli update --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/world_box.json
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --out ${CMAKE_CURRENT_BINARY_DIR}/x.json
          --report ${CMAKE_CURRENT_BINARY_DIR}/x_report.json)

# update with the camera as classify takes it (--intrinsics K --size WxH, the N10's nominal limits):
# the same decisions as with the N10's sensor file, and the whole state written beside the world.
facet_add_expect_test(cli_update_intrinsics EXIT 0 OUTPUT "6 -> 1 world faces.*5 deleted.*wrote .*cli_update_state.json"
  COMMAND facet_cli update --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --intrinsics ${FACET_TEST_DATA}/n10_intrinsics.txt --size 752x480 --out ${CMAKE_CURRENT_BINARY_DIR}/cli_update_k_world.json
          --report ${CMAKE_CURRENT_BINARY_DIR}/cli_update_k_report.json --state ${CMAKE_CURRENT_BINARY_DIR}/cli_update_state.json)
facet_add_expect_test(cli_update_intrinsics_needs_size EXIT 1 OUTPUT "update: --intrinsics needs --size WxH"
  COMMAND facet_cli update --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --intrinsics ${FACET_TEST_DATA}/n10_intrinsics.txt --out ${CMAKE_CURRENT_BINARY_DIR}/x.json
          --report ${CMAKE_CURRENT_BINARY_DIR}/x_report.json)
# track: the demo's real sequence as the issue runs it (no configuration: the recorded sequence's
# defaults), one line per view, nothing deleted or refused in 15 views, and the report's path.
facet_add_expect_test(cli_track EXIT 0 OUTPUT "\\[15/15\\] frame-000014: C [0-9]+ faces.*15 views: 0 deleted in all, 0 refused.*median per view.*report: .*report.html"
  COMMAND facet_cli track ${PROJECT_SOURCE_DIR}/data/real/apc_shelf --depth-scale 0.0001 --out ${CMAKE_CURRENT_BINARY_DIR}/cli_track)
facet_add_expect_test(cli_track_table_auto EXIT 0
  OUTPUT "table auto: the largest horizontal plane of frame-000000, n = \\(0.0[0-9]+, -0.0[0-9]+, 0.99[0-9]\\).*2 views: 0 deleted"
  COMMAND facet_cli track ${PROJECT_SOURCE_DIR}/data/real/apc_shelf --depth-scale 0.0001 --table auto --frames 0:2
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_track_table_auto ENV FACET_VK_VALIDATION=fatal)
facet_add_expect_test(cli_track_needs_depth_scale EXIT 1 OUTPUT "depth images need --depth-scale"
  COMMAND facet_cli track ${PROJECT_SOURCE_DIR}/data/real/apc_shelf --out ${CMAKE_CURRENT_BINARY_DIR}/cli_track_never)

# recognize on files: the 100 mm box on the table (world_box.json) among three models
# (data/recog_objects: cube_100 and two distractors from data/objects), without and with the current
# view; update reads what it wrote, and deletes the box's faces by that hypothesis.
set(FACET_RECOG_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_recognize)
facet_add_expect_test(cli_recognize EXIT 0
  OUTPUT "table: face 0 .*#1 cube_100: at \\(-?0, -?0, -?0\\) mm.*[^0-9]1 hypotheses in .*hypotheses_overlay.png"
  COMMAND facet_cli recognize --world ${FACET_TEST_DATA}/world_box.json --objects ${FACET_TEST_DATA}/recog_objects
          --out ${FACET_RECOG_OUT}/hypotheses.json)
facet_add_expect_test(cli_recognize_with_view EXIT 0 OUTPUT "#1 cube_100: at \\(-?0, -?0, -?0\\) mm.*[^0-9]1 hypotheses in .*view.png"
  COMMAND facet_cli recognize --world ${FACET_TEST_DATA}/world_box.json --objects ${FACET_TEST_DATA}/recog_objects
          --view ${FACET_TEST_DATA}/world_box.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --out ${FACET_RECOG_OUT}/with_view.json
          --overlay ${FACET_RECOG_OUT}/view.png)
facet_add_expect_test(cli_update_reads_recognized EXIT 0 OUTPUT "6 -> 1 world faces.*5 deleted"
  COMMAND facet_cli update --world ${FACET_TEST_DATA}/world_box.json
          --current ${FACET_TEST_DATA}/current_empty.json --pose ${FACET_TEST_DATA}/pose_oblique.txt
          --hypotheses ${FACET_RECOG_OUT}/hypotheses.json --objects ${FACET_TEST_DATA}/recog_objects
          --calib ${PROJECT_SOURCE_DIR}/calib/ensenso_n10.json --out ${FACET_RECOG_OUT}/updated.json
          --report ${FACET_RECOG_OUT}/update_report.json)
set_tests_properties(cli_update_reads_recognized PROPERTIES DEPENDS cli_recognize)
file(MAKE_DIRECTORY ${FACET_RECOG_OUT}/empty_objects)
facet_add_expect_test(cli_recognize_empty_objects EXIT 1 OUTPUT "--objects .*empty_objects: no object models in the folder"
  COMMAND facet_cli recognize --world ${FACET_TEST_DATA}/world_box.json --objects ${FACET_RECOG_OUT}/empty_objects
          --out ${FACET_RECOG_OUT}/never.json)
facet_add_expect_test(cli_recognize_missing_world EXIT 1 OUTPUT "--world .*no_such_world.json: no such file"
  COMMAND facet_cli recognize --world ${FACET_TEST_DATA}/no_such_world.json --objects ${FACET_TEST_DATA}/recog_objects
          --out ${FACET_RECOG_OUT}/never.json)
facet_add_expect_test(cli_recognize_invalid_world EXIT 1 OUTPUT "broken_hole_outside.json: .*hole 0 lies \\(partly\\) outside"
  COMMAND facet_cli recognize --world ${FACET_TEST_DATA}/broken_hole_outside.json --objects ${FACET_TEST_DATA}/recog_objects
          --out ${FACET_RECOG_OUT}/never.json)

# explore: the view planner in the loop on a planned scenario (an arm for one view, a removal later):
# one line per view, no ghost face at the end, the outputs written; `facet run` refuses the file.
# facet eval on the harder scene kinds: a round arm, touching and stacked objects, the
# robot's pose error; one scene, one seed (release only: under the sanitizers the other sim tests run it).
if(NOT FACET_SANITIZE)
  facet_add_expect_test(cli_eval_hard_scenes EXIT 0 OUTPUT "pose error robot: mean"
    COMMAND facet_cli eval --scenes 1 --seeds 1 --recognizer facet --arm round --touching 1 --stacks 1 --pose-error robot
            --out ${CMAKE_CURRENT_BINARY_DIR}/cli_eval_hard)
  # A run that fails (an injected fault in its second update) fails the evaluation: exit 1 naming it,
  # after every output is written.
  facet_add_expect_test(cli_eval_failed_run EXIT 1
    OUTPUT "wrote .*eval.json.*eval: the evaluation failed: fixed \\(oracle\\): 1 run failed \\(first: .*update: injected fault"
    ENV FACET_FAULT=update:2
    COMMAND facet_cli eval --scenes 1 --seeds 1 --recognizer oracle --out ${CMAKE_CURRENT_BINARY_DIR}/cli_eval_failed)
  # The demo likewise: a failed evaluation run ends it non-zero (cli_demo is the clean run). The quick
  # scenarios take 11 views, so the 12th update is the evaluation's first.
  facet_add_expect_test(cli_demo_failed_run EXIT 1
    OUTPUT "FAILED: fixed \\(facet\\): 1 run failed.*demo: fixed \\(facet\\): 1 run failed"
    ENV FACET_FAULT=update:12
    COMMAND facet_cli demo --quick --out ${CMAKE_CURRENT_BINARY_DIR}/cli_demo_failed)
endif()
set(FACET_EXPLORE_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_explore)
facet_add_expect_test(cli_explore EXIT 0
  OUTPUT "view 0 \\(front\\): listed in the scenario.*view 1 \\(c[0-9]+\\): planned c[0-9]+: score .*stopped after [0-9]+ views: .*ghost faces at the end: 0.*views.json"
  COMMAND facet_cli explore ${PROJECT_SOURCE_DIR}/data/scenarios/explore_arm.json --budget 6 --recognizer oracle
          --out ${FACET_EXPLORE_OUT})
facet_add_expect_test(cli_explore_outputs EXIT 0 OUTPUT "\"format\": \"facet.explore/1\".*\"reason\": .*\"ghost_faces\": 0"
  COMMAND ${CMAKE_COMMAND} -E cat ${FACET_EXPLORE_OUT}/views.json ${FACET_EXPLORE_OUT}/result.json)
facet_add_expect_test(cli_explore_world_valid EXIT 0 OUTPUT "valid B-Rep" COMMAND facet_cli brep validate ${FACET_EXPLORE_OUT}/world.json)
set_tests_properties(cli_explore_outputs cli_explore_world_valid PROPERTIES DEPENDS cli_explore)
facet_add_expect_test(cli_run_planned_scenario EXIT 1 OUTPUT "explore_arm: mode 'planned': .*run it with `facet explore`"
  COMMAND facet_cli run ${PROJECT_SOURCE_DIR}/data/scenarios/explore_arm.json --out ${CMAKE_CURRENT_BINARY_DIR}/cli_run_planned)

# report.html in headless Chromium (tests/report_browser.py) on what cli_demo (demo --quick),
# cli_explore (planned views, no pictures) and cli_calibrate_images (every image drawn) wrote:
# no console message, every number as the JSON files
# hold it, every picture there, a screenshot that is not blank. Skipped without chromium, unless
# FACET_REQUIRE_CHROMIUM=1. Not under the sanitizers: the browser is none of facet's code, and the pages
# are the release build's.
if(NOT FACET_SANITIZE)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_executable(png_stats png_stats.cpp)
  target_link_libraries(png_stats PRIVATE PNG::PNG facet_warnings)
  add_test(NAME report_browser
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report_browser.py --png-stats $<TARGET_FILE:png_stats>
            ${CMAKE_CURRENT_BINARY_DIR}/cli_demo ${FACET_EXPLORE_OUT} ${FACET_CAL_OUT}/report)
  set_tests_properties(cli_demo PROPERTIES FIXTURES_SETUP demo_output)
  set_tests_properties(cli_explore PROPERTIES FIXTURES_SETUP explore_output)
  set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 FIXTURES_REQUIRED "demo_output;explore_output;calibrate_report")
endif()

# The tool's runs on Vulkan, too, with the validation layer fatal.
set_tests_properties(cli_demo cli_reconstruct cli_render cli_classify cli_update cli_recognize cli_recognize_with_view
  cli_update_reads_recognized cli_explore PROPERTIES ENVIRONMENT FACET_VK_VALIDATION=fatal)

# Soak: views of a changing simulated scene with bad views and injected faults (tests/soak.cpp).
# CI runs the short one; `make soak` (ctest label "long") the 10,000-view one.
add_executable(facet_soak soak.cpp)
target_link_libraries(facet_soak PRIVATE facet facet_warnings CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
# Under ASan, freed memory sits in quarantine and resident memory says nothing about growth, and the
# sanitizers' costs say nothing about a view's time (the release run checks both); there the short soak
# checks everything else, on fewer views. Its timing gate (p99 within 2 x the median) measures the
# machine as much as facet when other tests run beside it: the release soak runs alone (RUN_SERIAL).
if(FACET_SANITIZE)
  set(FACET_SOAK_SHORT --views 120 --warmup 40 --max-rss-growth-mb 1000 --max-p99-ratio 0)
else()
  set(FACET_SOAK_SHORT --views 300 --warmup 100)
endif()
add_test(NAME soak_short COMMAND facet_soak ${FACET_SOAK_SHORT} --seed 7
  --json ${CMAKE_CURRENT_BINARY_DIR}/soak_short.json)
# Static soak (tests/static_soak.cpp): an unchanging scene from the arm's views, with the robot's pose
# error and registration on; any false removal fails it. Not under the sanitizers (the candidates'
# inverse kinematics alone takes minutes there); `facet_static_soak --views 2000` is the long one.
add_executable(facet_static_soak static_soak.cpp)
target_link_libraries(facet_static_soak PRIVATE facet facet_warnings CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
if(NOT FACET_SANITIZE)
  add_test(NAME static_soak_pose_error COMMAND facet_static_soak --views 60 --seed 3 --pose-error robot --registration on
    --sensor ${PROJECT_SOURCE_DIR}/calib/sim_n10_independent.json)
  set_tests_properties(static_soak_pose_error PROPERTIES TIMEOUT 600 ENVIRONMENT FACET_VK_VALIDATION=fatal)
endif()
add_test(NAME soak_long COMMAND facet_soak --views 10000 --warmup 1000 --seed 1
  --json ${PROJECT_BINARY_DIR}/soak_long.json)
set_tests_properties(soak_short PROPERTIES TIMEOUT 900 ENVIRONMENT FACET_VK_VALIDATION=fatal)
if(NOT FACET_SANITIZE)
  set_tests_properties(soak_short PROPERTIES RUN_SERIAL TRUE)
endif()
set_tests_properties(soak_long PROPERTIES TIMEOUT 3600 LABELS long ENVIRONMENT FACET_VK_VALIDATION=fatal)

# facet track --bag (ros/): a bag written from the APC shelf sequence, its poses only by tf
# interpolation, gives the folder's result view by view; a missing or too-old transform and an unknown
# encoding are refused naming the topic and the time (tests/ros/check_bag_track.py).
if(FACET_HAVE_ROS)
  add_test(NAME bag_track_equals_folder
    COMMAND ${FACET_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/ros/check_bag_track.py $<TARGET_FILE:facet_cli>
            ${PROJECT_SOURCE_DIR}/data/real/apc_shelf ${PROJECT_SOURCE_DIR}/calib/tracker_sr300.json
            ${CMAKE_CURRENT_BINARY_DIR}/bag_track)
  set_tests_properties(bag_track_equals_folder PROPERTIES PASS_REGULAR_EXPRESSION "checks: all passed"
    FAIL_REGULAR_EXPRESSION "FAIL:" ENVIRONMENT FACET_VK_VALIDATION=fatal TIMEOUT 300)
endif()
# facet_node (ros/node.cpp) against a local roscore: the same bag played with rosbag play --clock; the
# node integrates every view and ends with facet track's world, and its last markers draw every face
# (tests/ros/check_node.py). RUN_SERIAL: roscore, the node and rosbag play are three processes.
if(FACET_HAVE_ROS)
  add_test(NAME node_bag_play_ends_with_the_same_world
    COMMAND ${FACET_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/ros/check_node.py $<TARGET_FILE:facet_cli>
            $<TARGET_FILE:facet_node> ${PROJECT_SOURCE_DIR}/data/real/apc_shelf
            ${PROJECT_SOURCE_DIR}/calib/tracker_sr300.json ${CMAKE_CURRENT_BINARY_DIR}/node_bag_play)
  set_tests_properties(node_bag_play_ends_with_the_same_world PROPERTIES PASS_REGULAR_EXPRESSION "checks: all passed"
    FAIL_REGULAR_EXPRESSION "FAIL:" ENVIRONMENT FACET_VK_VALIDATION=fatal TIMEOUT 400 RUN_SERIAL TRUE)
endif()

# The Python module (python/): its pytest suite against the module in the build tree (the APC shelf
# sequence through facet.Tracker equals facet track's result; bad arrays; a failure mid-sequence; no
# leak over 1,000 integrates; the GIL released; the stubs). Not in the sanitize build (FACET_PYTHON is
# off there: an ASan-instrumented extension needs the sanitizer's runtime preloaded into an
# uninstrumented python3, whose own allocations LeakSanitizer would then report).
if(FACET_HAVE_PYTHON)
  add_test(NAME python_pytest
    COMMAND ${FACET_DEBIAN_PYTHON3} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python_pytest PROPERTIES TIMEOUT 600 FAIL_REGULAR_EXPRESSION "[1-9][0-9]* (failed|error)"
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;FACET_BIN=$<TARGET_FILE:facet_cli>;FACET_SOURCE_DIR=${PROJECT_SOURCE_DIR};FACET_VK_VALIDATION=fatal")
endif()

# A fresh build has no ctest cost data, so ctest runs the tests in the order they are listed and the
# long ones listed last finish on one core while the other waits (CI builds fresh). Their COST, about
# their seconds under the sanitize preset, starts them first.
foreach(entry cli_demo:42 test_sim_explore:30 soak_short:27 cli_explore:24 test_nbv:22 consumer_find_package:19
              node_bag_play_ends_with_the_same_world:12 bag_track_equals_folder:10)
  string(REPLACE ":" ";" entry ${entry})
  list(GET entry 0 name)
  list(GET entry 1 seconds)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${seconds})
  endif()
endforeach()
