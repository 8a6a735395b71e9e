# ctrlgen_add_controller(TARGET SPEC [OUTPUT_DIR DIR] [GENERATOR EXE] [LANGUAGE CXX|C99])
#
# Generates the C++ of SPEC (a ctrlgen TOML spec) at build time, again whenever
# the spec or the generator changes, and makes TARGET an interface library whose
# consumers can `#include "NAME/CONTROLLER.hpp"` (NAME is the spec's `name`).
#
#   ctrlgen_add_controller(bearing_law specs/amb_flux3.toml)
#   target_link_libraries(firmware PRIVATE bearing_law)
#
# LANGUAGE C99 generates C instead (`ctrlgen generate --language c99`,
# docs/c99-backend.md) and makes TARGET a static library of the generated .c
# files (an observer's NAME/OBSERVER.c too, which a loop's CONTROLLER.c
# calls), whose consumers `#include "NAME/CONTROLLER.h"`; the project must have
# enabled C (project(... LANGUAGES C ...) or enable_language(C)). Which .c
# files a spec gives is known only once it is generated, so they are compiled
# as one translation unit, TARGET_sources.c, which the build writes after
# generating (it includes every NAME/*.c under OUTPUT_DIR).
#
# GENERATOR is the ctrlgen executable: by default the `ctrlgen` target when this
# project is part of the build, else the installed package's ctrlgen::ctrlgen
# (find_package(ctrlgen)), else a ctrlgen on the PATH; or a path or target given.
# TARGET links the runtime (ctrlgen_runtime or ctrlgen::runtime), which the
# generated headers include; without either it is an error, not a build that
# fails later on a missing ctrlgen/runtime.hpp.
function(ctrlgen_add_controller TARGET SPEC)
  cmake_parse_arguments(ARG "" "OUTPUT_DIR;GENERATOR;LANGUAGE" "" ${ARGN})
  if(NOT ARG_LANGUAGE)
    set(ARG_LANGUAGE CXX)
  endif()
  if(NOT ARG_LANGUAGE MATCHES "^(CXX|C99)$")
    message(FATAL_ERROR "ctrlgen_add_controller(${TARGET}): LANGUAGE ${ARG_LANGUAGE}: CXX or C99")
  endif()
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
  if(ARG_LANGUAGE STREQUAL "C99")
    _ctrlgen_add_c_controller(${TARGET} ${spec} ${ARG_OUTPUT_DIR} ${generator} ${ARG_GENERATOR} ${runtime})
    return()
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

# LANGUAGE C99 of ctrlgen_add_controller: a script the build runs generates
# the spec and writes TARGET_sources.c including the .c files that run wrote
# (ctrlgen lists them on stdout), known only then; the static library TARGET
# compiles it.
function(_ctrlgen_add_c_controller TARGET spec output_dir generator generator_dependency runtime)
  get_property(languages GLOBAL PROPERTY ENABLED_LANGUAGES)
  if(NOT "C" IN_LIST languages)
    message(FATAL_ERROR "ctrlgen_add_controller(${TARGET} ... LANGUAGE C99): the project has not enabled C "
                        "(project(... LANGUAGES C CXX) or enable_language(C))")
  endif()
  set(unity ${output_dir}/${TARGET}_sources.c)
  set(script ${CMAKE_CURRENT_BINARY_DIR}/${TARGET}_sources.cmake)
  file(WRITE ${script} [=[
execute_process(COMMAND ${GENERATOR} generate ${SPEC} -o ${OUTPUT_DIR} --language c99
                OUTPUT_VARIABLE written RESULT_VARIABLE failed)
if(failed)
  message(FATAL_ERROR "ctrlgen generate ${SPEC} --language c99 failed")
endif()
string(REPLACE "\n" ";" written "${written}")
set(text "/* The C files ctrlgen generated from ${SPEC}, as one translation unit (ctrlgen_add_controller). */\n")
foreach(path IN LISTS written)
  if(path MATCHES "\\.c$")
    file(RELATIVE_PATH relative ${OUTPUT_DIR} ${path})
    string(APPEND text "#include \"${relative}\"\n")
  endif()
endforeach()
file(WRITE ${UNITY} "${text}")
]=])
  add_custom_command(
    OUTPUT ${unity}
    COMMAND ${CMAKE_COMMAND} -DGENERATOR=${generator} -DSPEC=${spec} -DOUTPUT_DIR=${output_dir} -DUNITY=${unity}
            -P ${script}
    DEPENDS ${spec} ${generator_dependency} ${script}
    COMMENT "ctrlgen: generating ${spec} in C99"
    VERBATIM)
  add_library(${TARGET} STATIC ${unity})
  set_target_properties(${TARGET} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_include_directories(${TARGET} PUBLIC ${output_dir})
  target_link_libraries(${TARGET} PUBLIC ${runtime})
endfunction()
