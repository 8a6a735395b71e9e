# ctrlgen_add_controller(TARGET SPEC [OUTPUT_DIR DIR] [GENERATOR EXE] [LANGUAGE CXX|C99] [PYTHON])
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
# PYTHON (with LANGUAGE CXX) also generates NAME/python_module.cpp
# (`ctrlgen generate --python`, docs/python.md) and builds it as the Python
# extension module TARGET_python, named NAME as the spec's `name`, into
# OUTPUT_DIR/python (import NAME with that folder on sys.path), for the
# interpreter CTRLGEN_PYTHON_EXECUTABLE (default python3 on the PATH).
#
# GENERATOR is the ctrlgen executable: by default the `ctrlgen` target when this
# project is part of the build, else the installed package's ctrlgen::ctrlgen
# (find_package(ctrlgen)), else a ctrlgen on the PATH; or a path or target given.
# TARGET links the runtime (ctrlgen_runtime or ctrlgen::runtime), which the
# generated headers include; without either it is an error, not a build that
# fails later on a missing ctrlgen/runtime.hpp.
function(ctrlgen_add_controller TARGET SPEC)
  cmake_parse_arguments(ARG "PYTHON" "OUTPUT_DIR;GENERATOR;LANGUAGE" "" ${ARGN})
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
  if(ARG_LANGUAGE STREQUAL "C99" AND ARG_PYTHON)
    message(FATAL_ERROR "ctrlgen_add_controller(${TARGET}): PYTHON binds the C++ headers: not with LANGUAGE C99")
  endif()
  if(ARG_LANGUAGE STREQUAL "C99")
    _ctrlgen_add_c_controller(${TARGET} ${spec} ${ARG_OUTPUT_DIR} ${generator} ${ARG_GENERATOR} ${runtime})
    return()
  endif()
  set(stamp ${ARG_OUTPUT_DIR}/.${TARGET}.stamp)
  set(python_flag "")
  set(python_source "")
  if(ARG_PYTHON)
    # The module's name is the spec's `name`, read here so that the build knows the source's path.
    file(STRINGS ${spec} name_line REGEX "^[ \t]*name[ \t]*=[ \t]*\"[A-Za-z_][A-Za-z_0-9]*\"" LIMIT_COUNT 1)
    if(NOT name_line)
      message(FATAL_ERROR "ctrlgen_add_controller(${TARGET} ... PYTHON): no `name = \"...\"` line in ${SPEC}")
    endif()
    string(REGEX REPLACE ".*\"([A-Za-z_][A-Za-z_0-9]*)\".*" "\\1" model_name "${name_line}")
    set(python_flag --python)
    set(python_source ${ARG_OUTPUT_DIR}/${model_name}/python_module.cpp)
  endif()
  add_custom_command(
    OUTPUT ${stamp} ${python_source}
    COMMAND ${generator} generate ${spec} -o ${ARG_OUTPUT_DIR} ${python_flag}
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${spec} ${ARG_GENERATOR}
    COMMENT "ctrlgen: generating ${SPEC}"
    VERBATIM)
  add_custom_target(${TARGET}_generate DEPENDS ${stamp})
  add_library(${TARGET} INTERFACE)
  add_dependencies(${TARGET} ${TARGET}_generate)
  target_include_directories(${TARGET} INTERFACE ${ARG_OUTPUT_DIR})
  target_link_libraries(${TARGET} INTERFACE ${runtime})
  if(ARG_PYTHON)
    _ctrlgen_add_python_module(${TARGET} ${model_name} ${python_source} ${ARG_OUTPUT_DIR}/python)
  endif()
endfunction()

# PYTHON of ctrlgen_add_controller: TARGET_python, the extension module NAME in
# OUTPUT, for the interpreter CTRLGEN_PYTHON_EXECUTABLE (default: python3 on
# the PATH), which must import pybind11 (Debian: python3-pybind11) and have
# its headers (python3-dev); asked of the interpreter itself, so that the
# module is built for the Python that imports it.
function(_ctrlgen_add_python_module TARGET name source output)
  if(NOT CTRLGEN_PYTHON_EXECUTABLE)
    find_program(CTRLGEN_PYTHON_EXECUTABLE NAMES python3 REQUIRED)
  endif()
  execute_process(COMMAND ${CTRLGEN_PYTHON_EXECUTABLE} -c
                          "import pybind11, sysconfig; print(pybind11.get_include()); print(sysconfig.get_paths()['include']); print(sysconfig.get_config_var('EXT_SUFFIX'))"
                  OUTPUT_VARIABLE found RESULT_VARIABLE failed ERROR_VARIABLE why OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(failed)
    message(FATAL_ERROR "ctrlgen_add_controller(${TARGET} ... PYTHON): ${CTRLGEN_PYTHON_EXECUTABLE} cannot import pybind11 "
                        "(Debian: python3-pybind11; or set CTRLGEN_PYTHON_EXECUTABLE): ${why}")
  endif()
  string(REPLACE "\n" ";" found "${found}")
  list(GET found 0 pybind11_include)
  list(GET found 1 python_include)
  list(GET found 2 suffix)
  if(NOT EXISTS ${python_include}/Python.h)
    message(FATAL_ERROR "ctrlgen_add_controller(${TARGET} ... PYTHON): no ${python_include}/Python.h (Debian: python3-dev)")
  endif()
  add_library(${TARGET}_python MODULE ${source})
  set_target_properties(${TARGET}_python PROPERTIES OUTPUT_NAME ${name} PREFIX "" SUFFIX ${suffix}
                        LIBRARY_OUTPUT_DIRECTORY ${output} CXX_VISIBILITY_PRESET hidden)
  target_include_directories(${TARGET}_python SYSTEM PRIVATE ${pybind11_include} ${python_include})
  target_compile_features(${TARGET}_python PRIVATE cxx_std_17)
  target_link_libraries(${TARGET}_python PRIVATE ${TARGET})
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
