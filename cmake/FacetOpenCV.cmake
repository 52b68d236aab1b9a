# facet_find_opencv_calib3d(): the imported target facet::opencv_calib3d (OpenCV core + calib3d) for
# the hand-eye test and benchmark, which hold our calibration against cv::calibrateHandEye.
# Debian's libopencv-calib3d-dev ships headers and libraries but no OpenCVConfig.cmake (that comes
# with the much larger libopencv-dev), so the two libraries are found directly; set
# FACET_OPENCV_INCLUDE_DIR, FACET_OPENCV_CORE_LIB and FACET_OPENCV_CALIB3D_LIB to use another OpenCV.
include_guard(GLOBAL)

function(facet_find_opencv_calib3d)
  if(TARGET facet::opencv_calib3d)
    return()
  endif()
  find_path(FACET_OPENCV_INCLUDE_DIR opencv2/calib3d.hpp PATH_SUFFIXES opencv4)
  find_library(FACET_OPENCV_CORE_LIB opencv_core)
  find_library(FACET_OPENCV_CALIB3D_LIB opencv_calib3d)
  if(NOT FACET_OPENCV_INCLUDE_DIR OR NOT FACET_OPENCV_CORE_LIB OR NOT FACET_OPENCV_CALIB3D_LIB)
    message(FATAL_ERROR
      "OpenCV calib3d not found (opencv2/calib3d.hpp: ${FACET_OPENCV_INCLUDE_DIR}, "
      "libopencv_core: ${FACET_OPENCV_CORE_LIB}, libopencv_calib3d: ${FACET_OPENCV_CALIB3D_LIB}). "
      "The hand-eye test and benchmark need it: install the Debian package libopencv-calib3d-dev "
      "(`make deps` does), or configure with FACET_BUILD_TESTS=OFF and FACET_BUILD_BENCH=OFF.")
  endif()
  add_library(facet::opencv_calib3d INTERFACE IMPORTED GLOBAL)
  # An imported target's include directories reach its users as SYSTEM: OpenCV's headers stay out
  # of facet_warnings.
  set_target_properties(facet::opencv_calib3d PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${FACET_OPENCV_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${FACET_OPENCV_CALIB3D_LIB};${FACET_OPENCV_CORE_LIB}")
endfunction()
