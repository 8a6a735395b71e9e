# A firmware project that uses ctrlgen's checked-in generated code only:
# CTRLGEN_FIRMWARE_ONLY builds no generator and needs no GiNaC. The test
# `firmware_only_build` configures and builds this project.
cmake_minimum_required(VERSION 3.20)
project(firmware_consumer LANGUAGES CXX)

set(CTRLGEN_FIRMWARE_ONLY ON CACHE BOOL "" FORCE)
add_subdirectory(${CTRLGEN_SOURCE_DIR} ctrlgen)

add_executable(use_controller ${CTRLGEN_SOURCE_DIR}/examples/use_controller.cpp)
target_link_libraries(use_controller PRIVATE ctrlgen::generated)
target_compile_features(use_controller PRIVATE cxx_std_17)
