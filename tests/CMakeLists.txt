find_package(GTest REQUIRED)
include(GoogleTest)

# The project's own build regenerates its controllers with the same CMake
# function users call; tests compile against these fresh headers, and
# test_determinism checks they equal the checked-in generated/.
ctrlgen_add_controller(flux3_controllers ${PROJECT_SOURCE_DIR}/specs/amb_flux3.toml)
ctrlgen_add_controller(selfsensing4_controllers ${PROJECT_SOURCE_DIR}/specs/amb_selfsensing4.toml)
ctrlgen_add_controller(switching_axis_controllers ${PROJECT_SOURCE_DIR}/specs/amb_switching_axis.toml)
ctrlgen_add_controller(flywheel_model ${PROJECT_SOURCE_DIR}/specs/amb_flywheel.toml)
ctrlgen_add_controller(voltage1_model ${PROJECT_SOURCE_DIR}/specs/amb_voltage1.toml)
ctrlgen_add_controller(voltage4_model ${PROJECT_SOURCE_DIR}/specs/amb_voltage4.toml)
ctrlgen_add_controller(arm_controllers ${PROJECT_SOURCE_DIR}/specs/planar_arm3.toml)
ctrlgen_add_controller(liftoff3_controllers ${PROJECT_SOURCE_DIR}/specs/amb_liftoff3.toml)
ctrlgen_add_controller(liftoff4_controllers ${PROJECT_SOURCE_DIR}/specs/amb_liftoff4.toml)
ctrlgen_add_controller(two_link_arm_controllers ${PROJECT_SOURCE_DIR}/specs/two_link_arm.toml)
ctrlgen_add_controller(levitated_ball_controllers ${PROJECT_SOURCE_DIR}/specs/levitated_ball.toml)
ctrlgen_add_controller(unicycle_controllers ${PROJECT_SOURCE_DIR}/specs/unicycle.toml)
ctrlgen_add_controller(pvtol_controllers ${PROJECT_SOURCE_DIR}/specs/pvtol.toml)
ctrlgen_add_controller(quadrotor_controllers ${PROJECT_SOURCE_DIR}/specs/quadrotor.toml)

# ctrlgen_test(NAME SOURCES... [LIBS libs...] [LABEL label])
function(ctrlgen_test name)
  cmake_parse_arguments(ARG "" "LABEL" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ctrlgen_core GTest::gtest_main ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CTRLGEN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CTRLGEN_EXE="$<TARGET_FILE:ctrlgen>"
    CTRLGEN_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}"
    CTRLGEN_CXX="${CMAKE_CXX_COMPILER}")
  add_dependencies(${name} ctrlgen)
  if(ARG_LABEL)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600 LABELS ${ARG_LABEL})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

# Each area of tests in its own file; see the file headers for what they check.
foreach(area IN ITEMS calculus definitions names zero_test random_models analysis zero_dynamics singular_set flatness models flywheel cli point_decisions spec_errors determinism synthesis fold emit voltage_bearing linear_controller)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${area}.cpp)
    ctrlgen_test(test_${area} test_${area}.cpp)
  endif()
endforeach()

# test_cli and test_point_decisions parse the executable's --json output (the generator's imported
# target is not visible from this folder, hence the find_package).
find_package(nlohmann_json REQUIRED)
foreach(reads_json IN ITEMS test_cli test_point_decisions)
  if(TARGET ${reads_json})
    target_link_libraries(${reads_json} PRIVATE nlohmann_json::nlohmann_json)
  endif()
endforeach()

foreach(area IN ITEMS generated_numeric design_time fault jacobians closed_loop section4 adaptive pid vibrating_base voltage_backstepping voltage_rotor mass_matrix runtime)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${area}.cpp)
    ctrlgen_test(test_${area} test_${area}.cpp LIBS flux3_controllers selfsensing4_controllers switching_axis_controllers flywheel_model voltage1_model voltage4_model arm_controllers)
    target_include_directories(test_${area} PRIVATE ${PROJECT_SOURCE_DIR}/examples)
  endif()
endforeach()

# Tracking and input limits: the lift-off of the zero-bias bearings.
ctrlgen_test(test_liftoff test_liftoff.cpp LIBS liftoff3_controllers liftoff4_controllers)
target_include_directories(test_liftoff PRIVATE ${PROJECT_SOURCE_DIR}/examples)

# The examples beyond bearings: the two-link arm and the levitated ball.
ctrlgen_test(test_examples test_examples.cpp LIBS two_link_arm_controllers levitated_ball_controllers)

# Dynamic extension: the algorithm, and the unicycle, PVTOL and quadrotor in closed loop.
ctrlgen_test(test_dynamic_extension test_dynamic_extension.cpp LIBS unicycle_controllers pvtol_controllers quadrotor_controllers)

# The textbook corpus (tests/textbook/): published answers and closed loops.
# Label `textbook`: ctest -L textbook.
ctrlgen_test(test_textbook test_textbook.cpp LABEL textbook)

# The usage example of the README runs as a test, so it cannot rot.
add_test(NAME example_use_controller COMMAND use_controller)

# Allocation, firmware and warning checks of the generated code.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/generated_code.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/generated_code.cmake)
endif()

# CTRLGEN_FIRMWARE_ONLY: a project that builds the usage example from
# generated/ and runtime/ alone, with no generator target (hence no GiNaC).
add_test(NAME firmware_only_build
  COMMAND ${CMAKE_COMMAND} -E env --unset=MAKEFLAGS
          ${CMAKE_CTEST_COMMAND} --build-and-test
          ${PROJECT_SOURCE_DIR}/examples/firmware_consumer ${CMAKE_CURRENT_BINARY_DIR}/firmware_consumer
          --build-generator ${CMAKE_GENERATOR}
          --build-options -DCTRLGEN_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          --test-command use_controller)

# The README's code examples are taken from code the tests run: the first
# (the levitated ball) from test_examples.cpp, the second from use_controller.cpp.
add_test(NAME readme_first_example
  COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md -DBLOCK=0
          -DEXAMPLE=${CMAKE_CURRENT_SOURCE_DIR}/test_examples.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_example.cmake)
add_test(NAME readme_example
  COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md -DBLOCK=1
          -DEXAMPLE=${PROJECT_SOURCE_DIR}/examples/use_controller.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_example.cmake)

# The fuzzer over the spec reader and the pipeline (tests/fuzz/fuzz_specs.cpp):
# every case it ever failed on replays in fuzz_regressions; fuzz_minute mutates
# the seeds for a bounded minute (longer on demand: ctrlgen_fuzz --seconds N).
add_executable(ctrlgen_fuzz fuzz/fuzz_specs.cpp)
target_link_libraries(ctrlgen_fuzz PRIVATE ctrlgen_core)
target_include_directories(ctrlgen_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(ctrlgen_fuzz PRIVATE
  CTRLGEN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CTRLGEN_EXE="$<TARGET_FILE:ctrlgen>"
  CTRLGEN_CXX="${CMAKE_CXX_COMPILER}")
add_dependencies(ctrlgen_fuzz ctrlgen)
file(GLOB fuzz_regressions CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/*.toml)
if(fuzz_regressions)
  add_test(NAME fuzz_regressions COMMAND ctrlgen_fuzz --replay ${fuzz_regressions})
endif()
set(fuzz_seeds
  ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/pendulum.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/ball.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_flux3.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_selfsensing4.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_switching_axis.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_voltage1.toml
  ${PROJECT_SOURCE_DIR}/specs/planar_arm3.toml
  ${PROJECT_SOURCE_DIR}/specs/levitated_ball.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_liftoff3.toml)
add_test(NAME fuzz_minute COMMAND ctrlgen_fuzz --seconds 60 --seed 1 --save ${CMAKE_CURRENT_BINARY_DIR}/fuzz-found ${fuzz_seeds})
set_tests_properties(fuzz_minute PROPERTIES TIMEOUT 300)

# The installed package: cmake --install, then a project that uses only the
# install tree (find_package(ctrlgen), ctrlgen_add_controller, the runtime).
add_test(NAME installed_package
  COMMAND ${CMAKE_COMMAND} -E env --unset=MAKEFLAGS
          bash ${CMAKE_CURRENT_SOURCE_DIR}/package/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})

# The same bytes from a Debug build of the generator (issue 13.6).
add_test(NAME debug_build_same_bytes
  COMMAND ${CMAKE_COMMAND} -E env --unset=MAKEFLAGS
          bash ${CMAKE_CURRENT_SOURCE_DIR}/debug_build_same_bytes.sh ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/debug-generator)
set_tests_properties(debug_build_same_bytes PROPERTIES TIMEOUT 1500)
