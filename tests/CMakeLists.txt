find_package(GTest REQUIRED)
include(GoogleTest)

# The tests' own code at -O1 in a Release build (the generator they test stays at the build's level):
# a fifth less compile time for sixty files, and no test measures speed (the benchmarks of bench/ do).
# What they compute is the same bits: x86-64 rounds each operation in SSE at any level and has no fused
# multiply-add to contract into.
string(REPLACE "-O3" "-O1" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")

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
ctrlgen_add_controller(tank_level_controllers ${PROJECT_SOURCE_DIR}/specs/tank_level.toml)
ctrlgen_add_controller(dc_motor_speed_controllers ${PROJECT_SOURCE_DIR}/specs/dc_motor_speed.toml)
ctrlgen_add_controller(thermal_plant_controllers ${PROJECT_SOURCE_DIR}/specs/thermal_plant.toml)
ctrlgen_add_controller(cart_pole_lqr_controllers ${PROJECT_SOURCE_DIR}/specs/cart_pole_lqr.toml)
ctrlgen_add_controller(tora_lqr_controllers ${PROJECT_SOURCE_DIR}/specs/tora_lqr.toml)
ctrlgen_add_controller(acrobot_lqr_controllers ${PROJECT_SOURCE_DIR}/specs/acrobot_lqr.toml)
ctrlgen_add_controller(pvtol_hover_controllers ${PROJECT_SOURCE_DIR}/specs/pvtol_hover.toml)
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
  # ctrlgen_core's precompiled GiNaC, Eigen and fmt (generator/CMakeLists.txt): a test file parses
  # them in a second or two, and there are sixty.
  if(NOT CMAKE_CXX_COMPILER_LAUNCHER)
    target_precompile_headers(${name} REUSE_FROM ctrlgen_core)
  endif()
  if(ARG_LABEL)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600 LABELS ${ARG_LABEL})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

# Each area of tests in its own file; see the file headers for what they check.
foreach(area IN ITEMS calculus definitions expression_growth names zero_test random_models analysis zero_dynamics singular_set flatness models flywheel cli point_decisions spec_errors determinism synthesis fold emit voltage_bearing linear_controller)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${area}.cpp)
    ctrlgen_test(test_${area} test_${area}.cpp)
  endif()
endforeach()

# Observers: the observability analysis (analysis/observability) and the high_gain method.
ctrlgen_test(test_observability test_observability.cpp)
# The pendulum's high-gain observer and the law on its estimate, generated and compiled.
ctrlgen_add_controller(pendulum_observer_controllers ${PROJECT_SOURCE_DIR}/tests/textbook/observers/pendulum_angle.toml)
ctrlgen_test(test_high_gain test_high_gain.cpp LIBS pendulum_observer_controllers)

# The function table (symbolic/functions) and the name policies of the backends (targets/).
ctrlgen_test(test_functions test_functions.cpp)
ctrlgen_test(test_name_policy test_name_policy.cpp)
# The passes between synthesis and printing (generator/passes/).
ctrlgen_test(test_factor_sums test_factor_sums.cpp)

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

# Observers in the loop the firmware runs (tests/observer_loop.hpp).
ctrlgen_add_controller(pendulum_controllers ${PROJECT_SOURCE_DIR}/specs/pendulum.toml)
ctrlgen_test(test_observer_loop test_observer_loop.cpp LIBS flux3_controllers selfsensing4_controllers pendulum_controllers)
# A linear plant's EKF (tests/textbook/observers/dc_motor_current.toml): the Kalman filter of the exact hold.
ctrlgen_add_controller(dc_motor_observer_controllers ${PROJECT_SOURCE_DIR}/tests/textbook/observers/dc_motor_current.toml)
ctrlgen_test(test_ekf test_ekf.cpp LIBS flux3_controllers selfsensing4_controllers dc_motor_observer_controllers)

# Tracking and input limits: the lift-off of the zero-bias bearings.
ctrlgen_test(test_liftoff test_liftoff.cpp LIBS liftoff3_controllers liftoff4_controllers)
target_include_directories(test_liftoff PRIVATE ${PROJECT_SOURCE_DIR}/examples)

# The examples beyond bearings: the two-link arm and the levitated ball.
ctrlgen_test(test_examples test_examples.cpp LIBS two_link_arm_controllers levitated_ball_controllers)

# The PID on any output: a level, a speed and a temperature loop.
ctrlgen_test(test_pid_output test_pid_output.cpp LIBS tank_level_controllers dc_motor_speed_controllers thermal_plant_controllers)

# method = "backstepping" on strict-feedback chains: the test plants of
# tests/backstepping/ and specs/flexible_joint.toml.
ctrlgen_add_controller(bs_book2_controllers ${CMAKE_CURRENT_SOURCE_DIR}/backstepping/book2.toml)
ctrlgen_add_controller(bs_chain3_controllers ${CMAKE_CURRENT_SOURCE_DIR}/backstepping/chain3.toml)
ctrlgen_add_controller(bs_adaptive2_controllers ${CMAKE_CURRENT_SOURCE_DIR}/backstepping/adaptive2.toml)
ctrlgen_add_controller(flexible_joint_controllers ${PROJECT_SOURCE_DIR}/specs/flexible_joint.toml)
ctrlgen_test(test_backstepping test_backstepping.cpp LIBS bs_book2_controllers bs_chain3_controllers bs_adaptive2_controllers
             flexible_joint_controllers)
add_test(NAME backstepping_warnings
  COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Werror -O2
          -I${PROJECT_SOURCE_DIR}/runtime -I${CMAKE_CURRENT_BINARY_DIR}/ctrlgen/bs_book2_controllers
          -I${CMAKE_CURRENT_BINARY_DIR}/ctrlgen/bs_chain3_controllers -I${CMAKE_CURRENT_BINARY_DIR}/ctrlgen/bs_adaptive2_controllers
          -c ${CMAKE_CURRENT_SOURCE_DIR}/backstepping/strict_warnings.cpp -o ${CMAKE_CURRENT_BINARY_DIR}/backstepping_warnings.o)
# Linear designs at an equilibrium (lqr, pole_placement): the solvers, and the
# cart-pole, the TORA, the acrobot and the PVTOL in closed loop with their regions of attraction.
ctrlgen_test(test_linear_design test_linear_design.cpp LIBS cart_pole_lqr_controllers tora_lqr_controllers acrobot_lqr_controllers pvtol_hover_controllers)
# Dynamic extension: the algorithm, and the unicycle, PVTOL and quadrotor in closed loop.
ctrlgen_test(test_dynamic_extension test_dynamic_extension.cpp LIBS unicycle_controllers pvtol_controllers quadrotor_controllers)

# The textbook corpus (tests/textbook/): published answers and closed loops.
# Label `textbook`: ctest -L textbook.
ctrlgen_test(test_textbook test_textbook.cpp LABEL textbook)

# Hostile inputs (issue 22): numbers beyond double's range, design constants a
# method divides by, names too long for a file; through the executable.
ctrlgen_test(test_hostile_inputs test_hostile_inputs.cpp)
ctrlgen_test(test_lowering test_lowering.cpp)

# synthesise()'s post-condition on the laws' Lyapunov certificates (synthesis/lyapunov_check.hpp).
ctrlgen_test(test_lyapunov_check test_lyapunov_check.cpp)

# The interpreter of the lowered program (generator/lower/interpreter.hpp) on
# hand-built modules, and its kernels against runtime/ctrlgen/runtime.hpp.
ctrlgen_test(test_interpreter test_interpreter.cpp)
target_include_directories(test_interpreter PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
# The lowered program of every spec against its Law and Model, by the interpreter.
ctrlgen_test(test_lowered test_lowered.cpp)
# The interpreter against the compiled headers printed from the same program: bit for bit.
ctrlgen_test(test_interpreted_code test_interpreted_code.cpp LIBS flux3_controllers selfsensing4_controllers
             switching_axis_controllers flywheel_model voltage1_model voltage4_model arm_controllers
             pendulum_controllers)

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
# the seeds for a bounded minute, a third of its cases issue 22's shapes
# (longer on demand: ctrlgen_fuzz --seconds N; larger shapes: --chain-states N ...).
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
  ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/chain_sin.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds/definitions_chain.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_flux3.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_selfsensing4.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_switching_axis.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_voltage1.toml
  ${PROJECT_SOURCE_DIR}/specs/planar_arm3.toml
  ${PROJECT_SOURCE_DIR}/specs/levitated_ball.toml
  ${PROJECT_SOURCE_DIR}/specs/amb_liftoff3.toml)
add_test(NAME fuzz_minute COMMAND ctrlgen_fuzz --seconds 60 --seed 1 --save ${CMAKE_CURRENT_BINARY_DIR}/fuzz-found ${fuzz_seeds})
set_tests_properties(fuzz_minute PROPERTIES TIMEOUT 300 COST 60)

# The installed package: cmake --install, then a project that uses only the
# install tree (find_package(ctrlgen), ctrlgen_add_controller, the runtime).
add_test(NAME installed_package
  COMMAND ${CMAKE_COMMAND} -E env --unset=MAKEFLAGS
          bash ${CMAKE_CURRENT_SOURCE_DIR}/package/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})

# The same bytes from a Debug build of the generator (issue 13.6).
add_test(NAME debug_build_same_bytes
  COMMAND ${CMAKE_COMMAND} -E env --unset=MAKEFLAGS
          bash ${CMAKE_CURRENT_SOURCE_DIR}/debug_build_same_bytes.sh ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/debug-generator)
# COST: the longest tests first (a clean clone has no timings of its own for CTest to order by), so that
# the short ones fill the other core instead of the long ones running alone at the end.
set_tests_properties(debug_build_same_bytes PROPERTIES TIMEOUT 1500 COST 300)

# Size limits of generator/ (docs/architecture.md, rule 6): no file over 600 lines, no function
# (lambdas included) over 80; tools/function_lengths_allowed.txt lists what is still to split.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME function_lengths
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/function_lengths.py
            --allow ${PROJECT_SOURCE_DIR}/tools/function_lengths_allowed.txt ${PROJECT_SOURCE_DIR}/generator)
endif()

# The C99 backend: the C runtime twin, generated C laws (tests/c99/).
include(${CMAKE_CURRENT_SOURCE_DIR}/c99/c99.cmake)

# The Python component (optional): bindings per spec, closed loops in SciPy (tests/python/).
include(${CMAKE_CURRENT_SOURCE_DIR}/python/python.cmake)

# The loop checked at the operating point (generator/check/): closed forms, an estimator block, the nonlinear loop.
ctrlgen_test(test_loop test_loop.cpp)

# The runtime's sine and cosine (test_trig.cpp): every float of the reduced range. The C twin
# (tests/trig/trig_kernels.c) is built three times: as generated C is on the host (plain), with
# every multiply-add fused (fused: -DCTRLGEN_TRIG_FUSED, -mfma on x86-64; the test skips elsewhere),
# and with the C library's trig (libm: -DCTRLGEN_LIBM_TRIG).
foreach(variant IN ITEMS plain fused libm)
  add_library(ctrlgen_trig_c_${variant} STATIC ${CMAKE_CURRENT_SOURCE_DIR}/trig/trig_kernels.c)
  target_include_directories(ctrlgen_trig_c_${variant} PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
  set_target_properties(ctrlgen_trig_c_${variant} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(ctrlgen_trig_c_${variant} PRIVATE -Wall -Wextra -Wpedantic -Wconversion -Werror)
  target_compile_definitions(ctrlgen_trig_c_${variant} PRIVATE TRIG_C_VARIANT=${variant})
endforeach()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(ctrlgen_trig_c_fused PRIVATE -mfma -ffp-contract=fast)
  target_compile_definitions(ctrlgen_trig_c_fused PRIVATE CTRLGEN_TRIG_FUSED)
endif()
target_compile_definitions(ctrlgen_trig_c_libm PRIVATE CTRLGEN_LIBM_TRIG)
ctrlgen_test(test_trig test_trig.cpp LIBS ctrlgen_runtime ctrlgen_trig_c_plain ctrlgen_trig_c_fused ctrlgen_trig_c_libm)
