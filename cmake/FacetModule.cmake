# facet_module(<name> [DEPENDS <module>...] SOURCES <file>... [PRIVATE <target or lib>...]
#              [SYSTEM_INCLUDES <dir>...])
#
# One module of facet: the shared library facet_<name> (exported as facet::<name>) built from
# src/<name>/, whose public headers are include/facet/<name>/. DEPENDS names the modules it may use;
# they are linked PUBLIC, because a module's headers include theirs. Everything else it needs is
# PRIVATE. Each library is linked with --no-undefined: a call into a module it does not depend on fails
# to link, so the chain is a fact of the build and not a comment.
#
# facet_check_layering() then adds the build step that fails on a wrong-way #include (also of a header
# whose functions are all inline, which the linker cannot see): cmake/check_layering.cmake.
include_guard(GLOBAL)

set(FACET_MODULE_TARGETS "" CACHE INTERNAL "")
set(FACET_MODULE_GRAPH "" CACHE INTERNAL "")

function(facet_module name)
  cmake_parse_arguments(PARSE_ARGV 1 M "" "" "DEPENDS;SOURCES;PRIVATE;SYSTEM_INCLUDES")
  set(target facet_${name})
  add_library(${target} SHARED ${M_SOURCES})
  add_library(facet::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES
    EXPORT_NAME ${name}
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    INSTALL_RPATH "$ORIGIN")  # finds its sibling modules where they are installed
  target_compile_features(${target} PUBLIC cxx_std_20)  # the public headers are C++20
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
           $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  if(M_SYSTEM_INCLUDES)
    target_include_directories(${target} SYSTEM PRIVATE ${M_SYSTEM_INCLUDES})
  endif()
  set(deps)
  foreach(dep IN LISTS M_DEPENDS)
    if(NOT TARGET facet_${dep})
      message(FATAL_ERROR "facet_module(${name}): module '${dep}' is not defined yet; define modules in "
                          "dependency order (docs/architecture.md)")
    endif()
    list(APPEND deps facet_${dep})
  endforeach()
  target_link_libraries(${target}
    PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json ${deps}
    PRIVATE $<BUILD_INTERFACE:facet_warnings> fmt::fmt ${M_PRIVATE})
  # The sanitizers' runtimes are linked into executables only, so their symbols are undefined in a
  # sanitized shared library: --no-undefined holds in the release and ci builds.
  if(NOT FACET_SANITIZE AND NOT FACET_FUZZ)
    target_link_options(${target} PRIVATE LINKER:--no-undefined)
  endif()
  install(TARGETS ${target} EXPORT facetTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

  list(JOIN M_DEPENDS "," dep_text)
  set(FACET_MODULE_TARGETS ${FACET_MODULE_TARGETS} ${target} CACHE INTERNAL "")
  set(FACET_MODULE_GRAPH ${FACET_MODULE_GRAPH} "${name}=${dep_text}" CACHE INTERNAL "")
endfunction()

# The build step that checks every #include of every module against FACET_MODULE_GRAPH. Every module
# library depends on it, so nothing compiles after a wrong-way include.
function(facet_check_layering)
  file(GLOB_RECURSE files CONFIGURE_DEPENDS
    ${PROJECT_SOURCE_DIR}/include/facet/*.hpp ${PROJECT_SOURCE_DIR}/src/*.hpp ${PROJECT_SOURCE_DIR}/src/*.cpp)
  set(stamp ${PROJECT_BINARY_DIR}/facet_layering.stamp)
  list(JOIN FACET_MODULE_GRAPH "|" graph)
  set(FACET_MODULE_GRAPH_ARG "${graph}" CACHE INTERNAL "the module graph as check_layering.cmake reads it")
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} "-DROOT=${PROJECT_SOURCE_DIR}" "-DGRAPH=${graph}"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${files} ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
    COMMENT "Checking that every module includes only the modules below it"
    VERBATIM)
  add_custom_target(facet_layering DEPENDS ${stamp})
  foreach(target IN LISTS FACET_MODULE_TARGETS)
    add_dependencies(${target} facet_layering)
  endforeach()
endfunction()
