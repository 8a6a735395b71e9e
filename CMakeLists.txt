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

# runtime/: header-only, C++17.
add_library(ctrlgen_runtime INTERFACE)
target_include_directories(ctrlgen_runtime INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/runtime)
target_compile_features(ctrlgen_runtime INTERFACE cxx_std_17)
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
