# The ROS 1 adapters, outside the library's module chain (nothing in src/ or include/ includes ROS):
# facet_rosio (the messages' contents as facet's types, and the bag as a sequence over the C++17
# reader on rosbag_storage + tf2) that `facet track --bag` links, and the node facet_node (roscpp, tf2_ros). Built when FACET_ROS is ON, or AUTO
# and Debian's ROS 1 packages are there.
set(FACET_HAVE_ROS OFF PARENT_SCOPE)
if(FACET_ROS STREQUAL "OFF")
  return()
endif()
set(_required "")
if(FACET_ROS STREQUAL "ON")
  set(_required REQUIRED)
endif()
# A part of ROS 1 that is not there: the configure fails with FACET_ROS=ON, else ROS is left out.
macro(facet_ros_missing what)
  if(FACET_ROS STREQUAL "ON")
    message(FATAL_ERROR "FACET_ROS=ON: ${what} is missing (make deps installs Debian's ROS 1 packages)")
  endif()
  set(FACET_ROSBAG_FOUND OFF)
endmacro()
# rosbag_storage's pkg-config file names a pluginlib.pc that Debian 12 does not ship, so the bag
# reader's libraries are found one by one.
set(FACET_ROSBAG_FOUND ON)
set(FACET_ROSBAG_LIBS)
foreach(_lib rosbag_storage tf2 roscpp_serialization rostime cpp_common console_bridge)
  find_library(FACET_LIB_${_lib} ${_lib})
  if(NOT FACET_LIB_${_lib})
    facet_ros_missing(lib${_lib})
  endif()
  list(APPEND FACET_ROSBAG_LIBS ${FACET_LIB_${_lib}})
endforeach()
pkg_check_modules(FACET_ROSCPP ${_required} IMPORTED_TARGET roscpp tf2_ros)
# rosbag/bag.h includes pluginlib, whose Debian 12 packages (pluginlib-dev, libclass-loader-dev and
# the ROS 2 utilities they use) keep their headers one folder down: /usr/include/<name>/<name>/.
set(FACET_ROSBAG_INCLUDE_DIRS)
foreach(_pkg pluginlib class_loader rcpputils rcutils ament_index_cpp)
  find_path(FACET_${_pkg}_INCLUDE_DIR ${_pkg} PATHS /usr/include/${_pkg} NO_DEFAULT_PATH)
  if(FACET_${_pkg}_INCLUDE_DIR)
    list(APPEND FACET_ROSBAG_INCLUDE_DIRS ${FACET_${_pkg}_INCLUDE_DIR})
  endif()
endforeach()
foreach(_header sensor_msgs/Image.h visualization_msgs/MarkerArray.h std_srvs/Trigger.h tf2_msgs/TFMessage.h)
  find_file(_found_${_header} ${_header} PATHS /usr/include NO_CACHE)
  if(NOT _found_${_header})
    facet_ros_missing(${_header})
  endif()
endforeach()
if(NOT FACET_ROSBAG_FOUND OR NOT FACET_ROSCPP_FOUND)
  message(STATUS "facet: ROS 1 not found, no facet track --bag and no facet_node (FACET_ROS=${FACET_ROS})")
  return()
endif()
set(FACET_HAVE_ROS ON PARENT_SCOPE)
message(STATUS "facet: ROS 1 found: facet track --bag and facet_node")

# The translation units that include ROS 1 headers are C++17 (ROS 1's messages do not compile as
# C++20) and see facet only through plain.hpp; facet_rosio (C++20) converts. Its facet libraries are
# linked PRIVATE so that C++20 does not reach the C++17 node through them.
add_library(facet_rosbag_reader STATIC bag_reader.cpp)
set_target_properties(facet_rosbag_reader PROPERTIES CXX_STANDARD 17 POSITION_INDEPENDENT_CODE ON)
target_include_directories(facet_rosbag_reader SYSTEM PRIVATE ${FACET_ROSBAG_INCLUDE_DIRS})
target_link_libraries(facet_rosbag_reader PUBLIC ${FACET_ROSBAG_LIBS} PRIVATE facet_warnings fmt::fmt Eigen3::Eigen)

add_library(facet_rosio SHARED messages.cpp bag.cpp)
target_include_directories(facet_rosio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(facet_rosio PRIVATE facet_tracker facet_rosbag_reader facet_warnings fmt::fmt)
set_target_properties(facet_rosio PROPERTIES INSTALL_RPATH "$ORIGIN")
install(TARGETS facet_rosio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})


# The node: its ROS 1 layer (node.cpp, C++17) over facet_node_core (C++20: the tracker behind a
# queue and a worker thread, the replies of its services), which it sees through node_core.hpp.
add_library(facet_node_core STATIC node_core.cpp view_worker.cpp)
set_target_properties(facet_node_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(facet_node_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(facet_node_core PRIVATE facet_rosio facet_tracker facet_nbv facet_warnings fmt::fmt
  nlohmann_json::nlohmann_json)
add_executable(facet_node node.cpp)
set_target_properties(facet_node PROPERTIES CXX_STANDARD 17 RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(facet_node PRIVATE facet_node_core PkgConfig::FACET_ROSCPP facet_warnings fmt::fmt)
install(TARGETS facet_node RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
