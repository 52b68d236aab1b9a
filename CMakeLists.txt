cmake_minimum_required(VERSION 3.25)
project(facet VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "B-Rep world model maintenance for robot manipulators")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FACET_WERROR "Treat warnings as errors (CI)" OFF)
option(FACET_BUILD_TESTS "Build the tests" ON)
option(FACET_BUILD_BENCH "Build the benchmarks" ON)
option(FACET_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
# The adapters above the library, each off where its dependency is missing (AUTO) or asked off:
# the Python module (pybind11, NumPy) and the ROS 1 bag reader and node (Debian's ROS packages).
# make deps installs both; the ci preset asks for both (ON: a missing one fails the configure),
# the sanitize preset for neither (see docs/ros.md and python/README.md for why).
set(FACET_PYTHON AUTO CACHE STRING "Build the Python module: ON, OFF or AUTO (when pybind11 and NumPy are found)")
set(FACET_ROS AUTO CACHE STRING "Build facet track --bag and facet_node: ON, OFF or AUTO (when ROS 1 is found)")
set_property(CACHE FACET_PYTHON PROPERTY STRINGS ON OFF AUTO)
set_property(CACHE FACET_ROS PROPERTY STRINGS ON OFF AUTO)
# Debian's interpreter for the adapters' tests and the Python module: its numpy, pytest, rosbag and
# rospy are Debian's packages (a python3 earlier on PATH, e.g. pyenv's, has none of them).
find_program(FACET_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
option(FACET_FUZZ "Build the libFuzzer targets in fuzz/ and give every library libFuzzer's coverage (clang only; use the 'fuzz' preset)" OFF)

include(GNUInstallDirs)
include(cmake/FacetExpect.cmake)

# Warnings live in one INTERFACE target that every facet target links.
add_library(facet_warnings INTERFACE)
target_compile_options(facet_warnings INTERFACE
  -Wall -Wextra -Wno-missing-field-initializers -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wimplicit-fallthrough
  $<$<BOOL:${FACET_WERROR}>:-Werror>)

# UBSan's object-size check is left out: it finds accesses beyond an object that AddressSanitizer finds
# too (every heap, stack and global object is redzoned), and it is a large share of clang's compile
# time for the sanitize build (docs/decisions.md, "Presets").
if(FACET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=object-size -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FACET_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FACET_FUZZ needs clang's libFuzzer: configure with the 'fuzz' preset "
                        "(clang++ from Debian's clang and libclang-rt-14-dev)")
  endif()
  # Coverage for libFuzzer in everything; only the fuzz targets link the fuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(POLYCLIPPING REQUIRED IMPORTED_TARGET polyclipping)
pkg_check_modules(GLU REQUIRED IMPORTED_TARGET glu)
find_package(PNG REQUIRED)

configure_file(include/facet/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/facet/version.hpp @ONLY)

add_subdirectory(ros)  # before src: the tool links the bag reader when there is one
add_subdirectory(src)
add_subdirectory(python)

if(FACET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FACET_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FACET_BUILD_TESTS)
  add_subdirectory(fuzz)  # replays the fuzz corpora everywhere; the libFuzzer binaries with FACET_FUZZ
endif()

# Package export: find_package(facet) + target_link_libraries(app facet::facet).
include(CMakePackageConfigHelpers)
install(DIRECTORY include/facet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/facet/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/facet)
install(DIRECTORY calib/ DESTINATION ${CMAKE_INSTALL_DATADIR}/facet/calib)
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/facet/data)
install(EXPORT facetTargets NAMESPACE facet:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facet)
configure_package_config_file(cmake/facetConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/facetConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facet)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/facetConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/facetConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/facetConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facet)
