# One library, facet::facet. Each module lists its sources in its own variable.
set(FACET_CORE_SOURCES
  core/json_util.cpp)
set(FACET_BREP_SOURCES
  brep/brep.cpp
  brep/builder.cpp
  brep/geometry.cpp
  brep/polygon.cpp
  brep/triangulate.cpp
  brep/validate.cpp
  brep/io.cpp
  brep/shapes.cpp)
set(FACET_CALIB_SOURCES   # calib
  calib/kinematics.cpp
  calib/plate_pose.cpp
  calib/hand_eye.cpp
  calib/hand_eye_io.cpp
  calib/simulate.cpp)

add_library(facet SHARED
  ${FACET_CORE_SOURCES}
  ${FACET_BREP_SOURCES}
  ${FACET_CALIB_SOURCES})
add_library(facet::facet ALIAS facet)
set_target_properties(facet PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME facet)
target_include_directories(facet PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(facet
  PUBLIC Eigen3::Eigen
  PRIVATE $<BUILD_INTERFACE:facet_warnings> fmt::fmt nlohmann_json::nlohmann_json
          PkgConfig::POLYCLIPPING PkgConfig::GLU PNG::PNG)
find_package(Ceres REQUIRED)
target_link_libraries(facet PRIVATE Ceres::ceres)

install(TARGETS facet EXPORT facetTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The command-line tool. Each subcommand lives in its own cmd_*.cpp.
add_executable(facet_cli
  app/main.cpp
  app/cmd_brep.cpp
  app/cmd_demo.cpp
  app/cmd_calibrate.cpp)  # calib
set_target_properties(facet_cli PROPERTIES OUTPUT_NAME facet
  RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_include_directories(facet_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(facet_cli PRIVATE facet facet_warnings CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
install(TARGETS facet_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
