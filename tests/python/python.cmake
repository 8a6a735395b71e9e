# The Python component (issue 26, docs/python.md): optional. It runs where an
# interpreter can import numpy, scipy, matplotlib and pybind11 (Debian:
# python3-numpy python3-scipy python3-matplotlib python3-pybind11, and
# python3-dev for Python.h; tools/install-deps.sh installs them) and is
# skipped, saying which package is missing, elsewhere.
#
#   python_law_values      the C++ values of every model and law of generated/
#                          at 10^4 states (tests/python/law_values.cpp)
#   python_bindings_SPEC   SPEC's module built by ctrlgen.build() and checked
#                          against them bit for bit (tests/python/test_bindings.py)
#   python_closed_loops    ctrlgen.simulate against the C++ closed loops
#   python_example         docs/examples/gain_sweep.py writes its figures

# Debian's interpreter first: its packages are the ones install-deps.sh installs (a python3 earlier on
# PATH, a pyenv's, may have none of them).
find_program(CTRLGEN_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT CTRLGEN_PYTHON)
  find_program(CTRLGEN_PYTHON NAMES python3)
endif()
set(python_missing "")
if(NOT CTRLGEN_PYTHON)
  set(python_missing "python3")
else()
  foreach(module_package IN ITEMS "numpy:python3-numpy" "scipy:python3-scipy" "matplotlib:python3-matplotlib"
                                  "pybind11:python3-pybind11")
    string(REPLACE ":" ";" pair ${module_package})
    list(GET pair 0 module)
    list(GET pair 1 package)
    execute_process(COMMAND ${CTRLGEN_PYTHON} -c "import ${module}" RESULT_VARIABLE failed OUTPUT_QUIET ERROR_QUIET)
    if(failed)
      list(APPEND python_missing ${package})
    endif()
  endforeach()
  execute_process(COMMAND ${CTRLGEN_PYTHON} -c "import sysconfig, os; assert os.path.isfile(os.path.join(sysconfig.get_paths()['include'], 'Python.h'))"
                  RESULT_VARIABLE failed OUTPUT_QUIET ERROR_QUIET)
  if(failed)
    list(APPEND python_missing python3-dev)
  endif()
endif()
if(python_missing)
  string(REPLACE ";" " " python_missing "${python_missing}")
  message(STATUS "Python component: skipped (missing ${python_missing}; tools/install-deps.sh installs them)")
  return()
endif()
message(STATUS "Python component: tested with ${CTRLGEN_PYTHON}")

add_executable(law_values ${CMAKE_CURRENT_SOURCE_DIR}/python/law_values.cpp)
target_link_libraries(law_values PRIVATE ctrlgen_generated)
target_include_directories(law_values PRIVATE ${gen_manifest_dir} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(law_values PRIVATE cxx_std_17)

set(python_values ${CMAKE_CURRENT_BINARY_DIR}/python_values)
set(python_environment
    "CTRLGEN_EXE=$<TARGET_FILE:ctrlgen>" "CTRLGEN_CACHE=${CMAKE_CURRENT_BINARY_DIR}/python_cache"
    "CTRLGEN_SPECS=${PROJECT_SOURCE_DIR}/specs" "CTRLGEN_LAW_VALUES=${python_values}"
    "CTRLGEN_RUNTIME_DIR=${PROJECT_SOURCE_DIR}/runtime" "CXX=${CMAKE_CXX_COMPILER}"
    "PYTHONPATH=${PROJECT_SOURCE_DIR}/python" "MPLBACKEND=Agg" "PYTHONDONTWRITEBYTECODE=1")
add_test(NAME python_law_values COMMAND ${CMAKE_COMMAND} -E make_directory ${python_values})
add_test(NAME python_law_values_written COMMAND law_values ${python_values})
set_tests_properties(python_law_values PROPERTIES FIXTURES_SETUP python_values_folder)
set_tests_properties(python_law_values_written PROPERTIES FIXTURES_REQUIRED python_values_folder FIXTURES_SETUP python_values)

file(GLOB python_specs RELATIVE ${PROJECT_SOURCE_DIR}/specs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/specs/*.toml)
list(SORT python_specs)
# The float module is checked on specs that hold every kind of law and function (a bearing's band law and
# EKF, trig and observers, tracking with limits, a computed torque, a PI with its integral); every module in
# float too would double the compile time of these tests for nothing new.
set(python_float_specs amb_flux3 pendulum levitated_ball two_link_arm tank_level)
foreach(spec_file IN LISTS python_specs)
  get_filename_component(spec ${spec_file} NAME_WE)
  set(float 0)
  if(spec IN_LIST python_float_specs)
    set(float 1)
  endif()
  add_test(NAME python_bindings_${spec} COMMAND ${CTRLGEN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_bindings.py ${spec})
  set_tests_properties(python_bindings_${spec} PROPERTIES FIXTURES_REQUIRED python_values TIMEOUT 900
                       ENVIRONMENT "${python_environment};CTRLGEN_TEST_SPEC=${spec};CTRLGEN_TEST_FLOAT=${float}")
endforeach()

add_executable(closed_loops ${CMAKE_CURRENT_SOURCE_DIR}/python/closed_loops.cpp)
target_link_libraries(closed_loops PRIVATE ctrlgen_generated)
target_include_directories(closed_loops PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(closed_loops PRIVATE cxx_std_17)
set(python_loops ${CMAKE_CURRENT_BINARY_DIR}/python_closed_loops)
add_test(NAME python_closed_loops_written COMMAND ${CMAKE_COMMAND} -E env ${CMAKE_COMMAND} -E make_directory ${python_loops})
add_test(NAME python_closed_loops_cpp COMMAND closed_loops ${python_loops})
set_tests_properties(python_closed_loops_written PROPERTIES FIXTURES_SETUP python_loops_folder)
set_tests_properties(python_closed_loops_cpp PROPERTIES FIXTURES_REQUIRED python_loops_folder FIXTURES_SETUP python_loops)
add_test(NAME python_closed_loops COMMAND ${CTRLGEN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_closed_loops.py)
set_tests_properties(python_closed_loops PROPERTIES FIXTURES_REQUIRED python_loops TIMEOUT 900 COST 40
                     ENVIRONMENT "${python_environment};CTRLGEN_CLOSED_LOOPS=${python_loops}")

# ctrlgen_add_controller(... PYTHON): the module built by CMake, imported.
set(CTRLGEN_PYTHON_EXECUTABLE ${CTRLGEN_PYTHON})
ctrlgen_add_controller(tank_level_py ${PROJECT_SOURCE_DIR}/specs/tank_level.toml PYTHON)
add_test(NAME python_cmake_module
         COMMAND ${CTRLGEN_PYTHON} -c
                 "import sys; sys.path.insert(0, '${CMAKE_CURRENT_BINARY_DIR}/ctrlgen/tank_level_py/python'); import tank_level as m; out = m.level_pi.evaluate(m.Params(), m.level_pi.Gains(), [0.5], m.level_pi.Memory()); assert out.mode in (m.level_pi.Mode.automatic, m.level_pi.Mode.automatic_saturated), out; print(out)")

# The examples of docs/python.md write their figures.
foreach(example IN ITEMS gain_sweep lift_off)
  add_test(NAME python_example_${example}
           COMMAND ${CTRLGEN_PYTHON} ${PROJECT_SOURCE_DIR}/docs/examples/${example}.py ${CMAKE_CURRENT_BINARY_DIR}/python_figures)
  set_tests_properties(python_example_${example} PROPERTIES TIMEOUT 600 ENVIRONMENT "${python_environment}")
endforeach()

add_test(NAME python_build COMMAND ${CTRLGEN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_build.py)
set_tests_properties(python_build PROPERTIES TIMEOUT 600 ENVIRONMENT "${python_environment}")
