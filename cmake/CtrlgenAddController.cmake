# ctrlgen_add_controller(TARGET SPEC [OUTPUT_DIR DIR] [GENERATOR EXE])
#
# Generates the C++ of SPEC (a ctrlgen TOML spec) at build time, again whenever
# the spec or the generator changes, and makes TARGET an interface library whose
# consumers can `#include "NAME/CONTROLLER.hpp"` (NAME is the spec's `name`).
#
#   ctrlgen_add_controller(bearing_law specs/amb_flux3.toml)
#   target_link_libraries(firmware PRIVATE bearing_law)
#
# GENERATOR is the ctrlgen executable: the `ctrlgen` target when this project is
# part of the build (the default), or a path to an installed ctrlgen.
function(ctrlgen_add_controller TARGET SPEC)
  cmake_parse_arguments(ARG "" "OUTPUT_DIR;GENERATOR" "" ${ARGN})
  get_filename_component(spec ${SPEC} ABSOLUTE)
  if(NOT ARG_OUTPUT_DIR)
    set(ARG_OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/ctrlgen/${TARGET})
  endif()
  if(NOT ARG_GENERATOR)
    if(TARGET ctrlgen)
      set(ARG_GENERATOR ctrlgen)
    else()
      find_program(ARG_GENERATOR ctrlgen REQUIRED)
    endif()
  endif()
  if(TARGET ${ARG_GENERATOR})
    set(generator $<TARGET_FILE:${ARG_GENERATOR}>)
  else()
    set(generator ${ARG_GENERATOR})
  endif()
  set(stamp ${ARG_OUTPUT_DIR}/.${TARGET}.stamp)
  add_custom_command(
    OUTPUT ${stamp}
    COMMAND ${generator} generate ${spec} -o ${ARG_OUTPUT_DIR}
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${spec} ${ARG_GENERATOR}
    COMMENT "ctrlgen: generating ${SPEC}"
    VERBATIM)
  add_custom_target(${TARGET}_generate DEPENDS ${stamp})
  add_library(${TARGET} INTERFACE)
  add_dependencies(${TARGET} ${TARGET}_generate)
  target_include_directories(${TARGET} INTERFACE ${ARG_OUTPUT_DIR})
  if(TARGET ctrlgen_runtime)
    target_link_libraries(${TARGET} INTERFACE ctrlgen_runtime)
  endif()
endfunction()
