# A project of a user who installed ctrlgen (`cmake --install`): it finds the
# package, generates a controller from a spec with the installed generator
# at build time and runs the usage example against it. The test
# `installed_package` installs the build into a scratch prefix and builds
# this project against that prefix alone.
cmake_minimum_required(VERSION 3.20)
project(package_consumer LANGUAGES CXX)

find_package(ctrlgen 0.1 CONFIG REQUIRED)
if(NOT TARGET ctrlgen::ctrlgen OR NOT TARGET ctrlgen::runtime)
  message(FATAL_ERROR "the ctrlgen package lacks ctrlgen::ctrlgen or ctrlgen::runtime")
endif()
# The generator that runs must be the installed one.
get_target_property(generator ctrlgen::ctrlgen LOCATION)
message(STATUS "ctrlgen generator: ${generator}")

ctrlgen_add_controller(bearing_law ${CTRLGEN_SPEC})
add_executable(use_controller ${CTRLGEN_EXAMPLE})
target_link_libraries(use_controller PRIVATE bearing_law)
target_compile_options(use_controller PRIVATE -Wall -Wextra -Wpedantic -Wconversion -Werror)
