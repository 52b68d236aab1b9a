cmake_minimum_required(VERSION 3.25)
project(facet_consumer LANGUAGES CXX)
find_package(facet REQUIRED)
# An application that uses all of facet links the umbrella.
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE facet::facet)
# A robot controller that needs only the per-view job links the tracker module: no simulation, no
# Ceres calibration (run.cmake checks what it loads).
add_executable(controller controller.cpp)
target_link_libraries(controller PRIVATE facet::tracker)
