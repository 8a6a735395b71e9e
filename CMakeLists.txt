cmake_minimum_required(VERSION 3.20)
project(ctrlgen VERSION 0.1.0 LANGUAGES CXX)

# Firmware users need only the runtime and the checked-in generated headers:
# no GiNaC, no generator.
option(CTRLGEN_FIRMWARE_ONLY "Build only runtime/ and generated/ (no GiNaC, no generator)" OFF)
option(CTRLGEN_BUILD_TESTS "Build the tests" ON)
option(CTRLGEN_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

include(GNUInstallDirs)

# runtime/: header-only, C++17. Installed with its headers; ctrlgen::runtime
# in the build tree and in the installed package alike.
add_library(ctrlgen_runtime INTERFACE)
target_include_directories(ctrlgen_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/runtime>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(ctrlgen_runtime INTERFACE cxx_std_17)
set_target_properties(ctrlgen_runtime PROPERTIES EXPORT_NAME runtime)
add_library(ctrlgen::runtime ALIAS ctrlgen_runtime)

# generated/: the checked-in controllers, header-only.
add_library(ctrlgen_generated INTERFACE)
target_include_directories(ctrlgen_generated INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/generated)
target_link_libraries(ctrlgen_generated INTERFACE ctrlgen_runtime)
add_library(ctrlgen::generated ALIAS ctrlgen_generated)

if(CTRLGEN_FIRMWARE_ONLY)
  return()
endif()

add_subdirectory(generator)
include(CtrlgenAddController)

# `cmake --install`: the generator, the runtime's headers and a CMake package,
# so that another project's find_package(ctrlgen CONFIG REQUIRED) gives
# ctrlgen::ctrlgen (the executable), ctrlgen::runtime and
# ctrlgen_add_controller(TARGET SPEC) running the installed generator
# (tests/package/ builds and runs such a project against an install tree).
include(CMakePackageConfigHelpers)
install(TARGETS ctrlgen ctrlgen_runtime EXPORT ctrlgenTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY runtime/ctrlgen DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The Python package (docs/python.md): on Debian's sys.path for /usr/local; it finds PREFIX/bin/ctrlgen
# and PREFIX/include from where it is.
install(DIRECTORY python/ctrlgen DESTINATION lib/python3/dist-packages PATTERN "__pycache__" EXCLUDE)
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/ctrlgen)
install(FILES runtime/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/ctrlgen RENAME LICENSE.runtime)
set(CTRLGEN_PACKAGE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ctrlgen)
install(EXPORT ctrlgenTargets NAMESPACE ctrlgen:: DESTINATION ${CTRLGEN_PACKAGE_DIR})
configure_package_config_file(cmake/ctrlgenConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/ctrlgenConfig.cmake
  INSTALL_DESTINATION ${CTRLGEN_PACKAGE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ctrlgenConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ctrlgenConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/ctrlgenConfigVersion.cmake
  cmake/CtrlgenAddController.cmake DESTINATION ${CTRLGEN_PACKAGE_DIR})

file(GLOB CTRLGEN_SPECS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/specs/*.toml)

# `make regenerate`: rewrite generated/ from specs/ (then commit it).
add_custom_target(regenerate
  COMMAND ctrlgen generate ${CTRLGEN_SPECS} -o ${CMAKE_CURRENT_SOURCE_DIR}/generated
  DEPENDS ctrlgen ${CTRLGEN_SPECS}
  COMMENT "Regenerating generated/ from specs/"
  VERBATIM)

add_subdirectory(examples)

if(CTRLGEN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(CTRLGEN_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ is not built")
  endif()
endif()
