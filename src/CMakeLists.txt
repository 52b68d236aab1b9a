# One shared library per module, linked in the chain of docs/architecture.md. A module links only the
# modules it may use (PUBLIC: their headers appear in its headers), and each library is linked with
# --no-undefined, so a call that runs the wrong way fails to link; cmake/check_layering.cmake fails
# the build on a wrong-way #include before anything compiles. facet::facet is the umbrella of all.
# Each module lists its sources in its own variable.
set(FACET_CORE_SOURCES
  core/json_util.cpp
  core/image_io.cpp
  core/paths.cpp
  core/fault.cpp
  core/error.cpp)
set(FACET_BREP_SOURCES
  brep/brep.cpp
  brep/builder.cpp
  brep/geometry.cpp
  brep/overlap.cpp
  brep/polygon.cpp
  brep/triangulate.cpp
  brep/validate.cpp
  brep/io.cpp
  brep/mesh_import.cpp    # STL / OBJ / PLY files (PCL's VTK readers) to B-Reps
  brep/mesh_topology.cpp
  brep/mesh_faces.cpp
  brep/database.cpp
  brep/shapes.cpp)
set(FACET_SCENE_SOURCES
  scene/correspondence.cpp
  scene/hypothesis_io.cpp
  scene/params_json.cpp)
set(FACET_ROBOT_SOURCES
  robot/kinematics.cpp
  robot/reach.cpp)
set(FACET_CALIB_SOURCES   # calib
  calib/plate_pose.cpp
  calib/plate_detect.cpp
  calib/plate_render.cpp
  calib/image_views.cpp
  calib/hand_eye.cpp
  calib/hand_eye_io.cpp
  calib/simulate.cpp)
set(FACET_RECON_SOURCES   # recon
  recon/cloud.cpp
  recon/segment.cpp
  recon/faces.cpp
  recon/face_polygons.cpp
  recon/build_robust.cpp
  recon/reconstruct.cpp
  recon/synthetic.cpp
  recon/config_io.cpp
  recon/png_io.cpp
  recon/params_json.cpp
  recon/pcd_io.cpp)
set(FACET_CHANGE_SOURCES
  change/change.cpp
  change/params_json.cpp
  change/overlay.cpp)
set(FACET_UPDATE_SOURCES
  update/update.cpp
  update/junction.cpp
  update/deletion.cpp
  update/merge.cpp
  update/rebuild.cpp
  update/params_json.cpp)
set(FACET_RECOG_SOURCES
  recog/choose.cpp
  recog/index.cpp
  recog/placed.cpp
  recog/recognizer.cpp
  recog/scene.cpp
  recog/symmetry.cpp
  recog/turn.cpp
  recog/io.cpp
  recog/params_json.cpp)
set(FACET_NBV_SOURCES
  nbv/planner.cpp
  nbv/params_json.cpp)
set(FACET_REGISTRATION_SOURCES
  registration/registration.cpp
  registration/json.cpp)
set(FACET_TRACKER_SOURCES
  tracker/tracker.cpp
  tracker/sequence.cpp
  tracker/working_surface.cpp)
set(FACET_SIM_SOURCES     # sim
  sim/objects.cpp
  sim/scene.cpp
  sim/sensor.cpp
  sim/scenario.cpp
  sim/scenario_io.cpp
  sim/pose_error.cpp
  sim/recognizer.cpp
  sim/recog_scene.cpp
  sim/run.cpp
  sim/truth.cpp
  sim/result.cpp
  sim/evaluation.cpp
  sim/load.cpp
  sim/explore.cpp)
set(FACET_SENSOR_SOURCES
  sensor/camera.cpp)
set(FACET_GPU_SOURCES
  gpu/vk_context.cpp
  gpu/pin_modules.cpp
  gpu/mesh.cpp
  gpu/cpu_reference.cpp
  gpu/projector.cpp
  gpu/projector_resources.cpp
  gpu/backend.cpp)

# Shaders: GLSL 450 compiled to SPIR-V at build time, checked with spirv-val, and embedded as C
# arrays, so the installed library needs no shader files.
find_package(Vulkan REQUIRED)
find_program(FACET_GLSLANG glslangValidator REQUIRED)
find_program(FACET_SPIRV_VAL spirv-val REQUIRED)
set(FACET_SHADER_HEADERS)
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/include/shaders)
foreach(shader raster.vert limits.frag)
  string(REPLACE "." "_" name ${shader})
  set(header ${PROJECT_BINARY_DIR}/include/shaders/${name}.h)
  add_custom_command(OUTPUT ${header}
    COMMAND ${FACET_GLSLANG} -V --target-env vulkan1.2 -o ${name}.spv ${PROJECT_SOURCE_DIR}/shaders/${shader}
    COMMAND ${FACET_SPIRV_VAL} --target-env vulkan1.2 ${name}.spv
    COMMAND ${FACET_GLSLANG} -V --target-env vulkan1.2 --vn facet_${name} -o ${header} ${PROJECT_SOURCE_DIR}/shaders/${shader}
    DEPENDS ${PROJECT_SOURCE_DIR}/shaders/${shader}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    COMMENT "glslangValidator + spirv-val: ${shader}" VERBATIM)
  list(APPEND FACET_SHADER_HEADERS ${header})
endforeach()

include(${PROJECT_SOURCE_DIR}/cmake/FacetModule.cmake)

find_package(Ceres REQUIRED)
find_package(PCL REQUIRED COMPONENTS common io)
# change: OpenCV core + imgproc only to draw the overlay's legend (src/change/overlay.cpp). Debian's
# per-module -dev packages ship no OpenCVConfig.cmake (that comes with the much larger libopencv-dev),
# so without it find the two libraries directly, as bench/ does.
find_package(OpenCV QUIET COMPONENTS core imgproc)
if(OpenCV_FOUND)
  set(FACET_OPENCV_IMGPROC_INCLUDE_DIR ${OpenCV_INCLUDE_DIRS})
  set(FACET_OPENCV_IMGPROC_LIBS opencv_core opencv_imgproc)
else()
  find_path(FACET_OPENCV_IMGPROC_INCLUDE_DIR opencv2/imgproc.hpp PATH_SUFFIXES opencv4 REQUIRED)
  find_library(FACET_OPENCV_CORE_LIB opencv_core REQUIRED)
  find_library(FACET_OPENCV_IMGPROC_LIB opencv_imgproc REQUIRED)
  set(FACET_OPENCV_IMGPROC_LIBS ${FACET_OPENCV_IMGPROC_LIB} ${FACET_OPENCV_CORE_LIB})
endif()

# Private dependencies stay private (and SYSTEM, so our warnings skip their headers): no Vulkan, PCL,
# Ceres or OpenCV type reaches a public header.
facet_module(core SOURCES ${FACET_CORE_SOURCES} PRIVATE PNG::PNG)
# brep: PCL's io component (through VTK) reads the meshes brep/mesh_import.cpp turns into B-Reps.
facet_module(brep DEPENDS core SOURCES ${FACET_BREP_SOURCES}
  PRIVATE PkgConfig::POLYCLIPPING PkgConfig::GLU ${PCL_LIBRARIES} SYSTEM_INCLUDES ${PCL_INCLUDE_DIRS})
facet_module(sensor DEPENDS core SOURCES ${FACET_SENSOR_SOURCES})
facet_module(scene DEPENDS brep sensor SOURCES ${FACET_SCENE_SOURCES})
facet_module(robot DEPENDS sensor SOURCES ${FACET_ROBOT_SOURCES})
facet_module(gpu DEPENDS scene SOURCES ${FACET_GPU_SOURCES} ${FACET_SHADER_HEADERS} PRIVATE Vulkan::Vulkan)
facet_module(recon DEPENDS brep sensor SOURCES ${FACET_RECON_SOURCES}
  PRIVATE PNG::PNG PkgConfig::POLYCLIPPING ${PCL_LIBRARIES} SYSTEM_INCLUDES ${PCL_INCLUDE_DIRS})
facet_module(change DEPENDS scene SOURCES ${FACET_CHANGE_SOURCES}
  PRIVATE ${FACET_OPENCV_IMGPROC_LIBS} SYSTEM_INCLUDES ${FACET_OPENCV_IMGPROC_INCLUDE_DIR})
facet_module(update DEPENDS change SOURCES ${FACET_UPDATE_SOURCES})
facet_module(recog DEPENDS scene SOURCES ${FACET_RECOG_SOURCES})
facet_module(registration DEPENDS brep sensor SOURCES ${FACET_REGISTRATION_SOURCES})
facet_module(tracker DEPENDS recon update recog registration gpu SOURCES ${FACET_TRACKER_SOURCES})
facet_module(calib DEPENDS robot SOURCES ${FACET_CALIB_SOURCES}
  PRIVATE Ceres::ceres ${FACET_OPENCV_IMGPROC_LIBS} SYSTEM_INCLUDES ${FACET_OPENCV_IMGPROC_INCLUDE_DIR})
facet_module(nbv DEPENDS recog robot gpu SOURCES ${FACET_NBV_SOURCES})
facet_module(sim DEPENDS tracker calib nbv SOURCES ${FACET_SIM_SOURCES})
facet_check_layering()

# The umbrella: everything. A controller that needs only the per-view job links facet::tracker.
add_library(facet INTERFACE)
add_library(facet::facet ALIAS facet)
target_link_libraries(facet INTERFACE ${FACET_MODULE_TARGETS})
install(TARGETS facet EXPORT facetTargets)

# The command-line tool. Each subcommand lives in its own cmd_*.cpp.
add_executable(facet_cli
  app/main.cpp
  app/cmd_brep.cpp
  app/cmd_demo.cpp
  app/cmd_render.cpp
  app/cmd_classify.cpp
  app/registration_options.cpp
  app/cmd_update.cpp
  app/cmd_track.cpp
  app/cmd_recognize.cpp
  app/cmd_calibrate.cpp  # calib
  app/cmd_reconstruct.cpp  # recon
  app/cmd_run.cpp           # sim
  app/cmd_eval.cpp           # sim
  app/cmd_explore.cpp        # sim
  app/intrinsics.cpp
  app/report_html.cpp        # report.html of demo, run, explore, eval
  app/report_evaluation.cpp)  # its evaluation section
set_target_properties(facet_cli PROPERTIES OUTPUT_NAME facet
  RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_include_directories(facet_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(facet_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(facet_cli PRIVATE facet facet_warnings CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
if(FACET_HAVE_ROS)  # facet track --bag (ros/bag.hpp)
  target_link_libraries(facet_cli PRIVATE facet_rosio)
  target_compile_definitions(facet_cli PRIVATE FACET_HAVE_ROSBAG)
endif()
# report.html's style sheet and 3D viewer stay files of their own (readable, checkable) and are
# compiled into the tool as strings, so the page carries them and fetches nothing.
set(FACET_REPORT_ASSETS ${CMAKE_CURRENT_SOURCE_DIR}/app/report/report.css ${CMAKE_CURRENT_SOURCE_DIR}/app/report/viewer.js)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FACET_REPORT_ASSETS} ${CMAKE_CURRENT_SOURCE_DIR}/app/report/assets.hpp.in)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/app/report/report.css FACET_REPORT_CSS)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/app/report/viewer.js FACET_REPORT_JS)
configure_file(app/report/assets.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/app/report_assets.hpp @ONLY)
target_include_directories(facet_cli PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
install(TARGETS facet_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
