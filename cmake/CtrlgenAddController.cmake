# ctrlgen_add_controller(TARGET SPEC [OUTPUT_DIR DIR] [GENERATOR EXE])
#
# Generates the C++ of SPEC (a ctrlgen TOML spec) at build time, again whenever
# the spec or the generator changes, and makes TARGET an interface library whose
# consumers can `#include "NAME/CONTROLLER.hpp"` (NAME is the spec's `name`).
#
#   ctrlgen_add_controller(bearing_law specs/amb_flux3.toml)
#   target_link_libraries(firmware PRIVATE bearing_law)
#
# GENERATOR is the ctrlgen executable: by default the `ctrlgen` target when this
# project is part of the build, else the installed package's ctrlgen::ctrlgen
# (find_package(ctrlgen)), else a ctrlgen on the PATH; or a path or target given.
# TARGET links the runtime (ctrlgen_runtime or ctrlgen::runtime), which the
# generated headers include; without either it is an error, not a build that
# fails later on a missing ctrlgen/runtime.hpp.
function(ctrlgen_add_controller TARGET SPEC)
  cmake_parse_arguments(ARG "" "OUTPUT_DIR;GENERATOR" "" ${ARGN})
  get_filename_component(spec ${SPEC} ABSOLUTE)
  if(NOT ARG_OUTPUT_DIR)
    set(ARG_OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/ctrlgen/${TARGET})
  endif()
  if(NOT ARG_GENERATOR)
    if(TARGET ctrlgen)
      set(ARG_GENERATOR ctrlgen)
    elseif(TARGET ctrlgen::ctrlgen)
      set(ARG_GENERATOR ctrlgen::ctrlgen)
    else()
      find_program(ARG_GENERATOR ctrlgen REQUIRED)
    endif()
  endif()
  if(TARGET ${ARG_GENERATOR})
    set(generator $<TARGET_FILE:${ARG_GENERATOR}>)
  else()
    set(generator ${ARG_GENERATOR})
  endif()
  if(TARGET ctrlgen_runtime)
    set(runtime ctrlgen_runtime)
  elseif(TARGET ctrlgen::runtime)
    set(runtime ctrlgen::runtime)
  else()
    message(FATAL_ERROR "ctrlgen_add_controller(${TARGET}): no ctrlgen runtime target; "
                        "call find_package(ctrlgen CONFIG REQUIRED) first (or add ctrlgen's source tree)")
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
  target_link_libraries(${TARGET} INTERFACE ${runtime})
endfunction()
