# Checks of the checked-in generated/ headers, none of which needs GiNaC:
#   allocation  every generated function, float and double, runs without the heap
#   warnings    every generated header compiles cleanly under strict warnings
#   firmware    ... and for a Cortex-M4F, with no heap or exception symbols
#
# What they exercise comes from generated/ itself: generated_headers.hpp,
# written here, includes every generated/SPEC/*.hpp and lists them as X-macros
# (model.hpp is the plant, any other header a controller), so a new controller
# is tested without anyone listing it. CONFIGURE_DEPENDS makes the build
# reconfigure when headers are added to or removed from generated/.

set(gen_source_dir ${PROJECT_SOURCE_DIR}/generated)
set(gen_manifest_dir ${CMAKE_CURRENT_BINARY_DIR}/generated_code)

file(GLOB gen_headers CONFIGURE_DEPENDS RELATIVE ${gen_source_dir} ${gen_source_dir}/*/*.hpp)
list(SORT gen_headers)
if(NOT gen_headers)
  message(FATAL_ERROR "no headers in ${gen_source_dir}: the generated-code tests would check nothing")
endif()

set(CTRLGEN_GENERATED_INCLUDES "")
set(CTRLGEN_GENERATED_MODELS "")
set(CTRLGEN_GENERATED_CONTROLLERS "")
set(CTRLGEN_GENERATED_OBSERVERS "")
set(CTRLGEN_GENERATED_LOOPS "")
foreach(header IN LISTS gen_headers)
  get_filename_component(spec ${header} DIRECTORY)
  get_filename_component(name ${header} NAME_WLE)
  if(NOT EXISTS ${gen_source_dir}/${spec}/model.hpp)
    message(FATAL_ERROR "generated/${header} has no generated/${spec}/model.hpp beside it")
  endif()
  string(APPEND CTRLGEN_GENERATED_INCLUDES "#include \"${header}\"\n")
  # An observer's header says so in its third line; a law with an estimator includes the observer's header.
  file(STRINGS ${gen_source_dir}/${header} observer_line LIMIT_COUNT 3 REGEX "^// Observer `")
  file(STRINGS ${gen_source_dir}/${header} estimator_include REGEX "^#include \"[a-z_0-9]+\\.hpp\"$")
  list(FILTER estimator_include EXCLUDE REGEX "model\\.hpp")
  if(name STREQUAL "model")
    string(APPEND CTRLGEN_GENERATED_MODELS " \\\n    X(${spec})")
  elseif(observer_line)
    string(APPEND CTRLGEN_GENERATED_OBSERVERS " \\\n    X(${spec}, ${name})")
  else()
    if(estimator_include)
      string(REGEX REPLACE "^#include \"([a-z_0-9]+)\\.hpp\"$" "\\1" observer "${estimator_include}")
      string(APPEND CTRLGEN_GENERATED_LOOPS " \\\n    X(${spec}, ${name}, ${observer})")
    endif()
    string(APPEND CTRLGEN_GENERATED_CONTROLLERS " \\\n    X(${spec}, ${name})")
  endif()
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/generated_code/generated_headers.hpp.in
               ${gen_manifest_dir}/generated_headers.hpp @ONLY)
message(STATUS "Generated-code tests cover: ${gen_headers}")

# allocation: linked against the checked-in headers only, never GiNaC or ctrlgen_core.
add_executable(test_allocation allocation/test_allocation.cpp allocation/counting_allocator.cpp)
target_link_libraries(test_allocation PRIVATE ctrlgen_generated GTest::gtest_main)
target_include_directories(test_allocation PRIVATE ${gen_manifest_dir})
target_compile_features(test_allocation PRIVATE cxx_std_17)
add_test(NAME allocation COMMAND test_allocation)
set_tests_properties(allocation PROPERTIES TIMEOUT 600)

# float: every law in float against its double instantiation, and the
# 16-state rotor's exact linearisation (bench/models/rotor16.sh), generated here.
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/rotor16.toml
  COMMAND bash ${PROJECT_SOURCE_DIR}/bench/models/rotor16.sh > ${CMAKE_CURRENT_BINARY_DIR}/rotor16.toml
  DEPENDS ${PROJECT_SOURCE_DIR}/bench/models/rotor16.sh ${PROJECT_SOURCE_DIR}/specs/amb_voltage4.toml
  VERBATIM)
ctrlgen_add_controller(rotor16_law ${CMAKE_CURRENT_BINARY_DIR}/rotor16.toml)
add_executable(test_float allocation/test_float.cpp)
target_link_libraries(test_float PRIVATE ctrlgen_generated rotor16_law GTest::gtest_main)
target_include_directories(test_float PRIVATE ${gen_manifest_dir})
target_compile_features(test_float PRIVATE cxx_std_17)
gtest_discover_tests(test_float DISCOVERY_TIMEOUT 120)

# coefficients: the overloads with the parameter-only coefficients computed ahead
# give what the plain calls give, for every law, float and double.
add_executable(test_coefficients allocation/test_coefficients.cpp)
target_link_libraries(test_coefficients PRIVATE ctrlgen_generated GTest::gtest_main)
target_include_directories(test_coefficients PRIVATE ${gen_manifest_dir})
target_compile_features(test_coefficients PRIVATE cxx_std_17)
gtest_discover_tests(test_coefficients DISCOVERY_TIMEOUT 120)

# The flags generated code promises to compile cleanly under (README.md, "Using a generated header"), as a
# test, not as build flags: a warning fails `warnings`, not the whole build.
set(gen_strict_flags -std=c++17 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Werror)
set(gen_include_flags -I${PROJECT_SOURCE_DIR}/runtime -I${gen_source_dir} -I${gen_manifest_dir})
set(gen_calls ${CMAKE_CURRENT_SOURCE_DIR}/generated_code/call_every_function.cpp)

# warnings: -O2 -c rather than -fsyntax-only, because the flow-based warnings
# of -Wall (-Wmaybe-uninitialized, -Warray-bounds, ...) need the optimiser.
add_test(NAME warnings
  COMMAND ${CMAKE_CXX_COMPILER} ${gen_strict_flags} -O2 ${gen_include_flags}
          -c ${gen_calls} -o ${CMAKE_CURRENT_BINARY_DIR}/warnings.o)

# firmware: registered even without the toolchain, and then reported as skipped.
find_program(CTRLGEN_ARM_CXX arm-none-eabi-g++)
find_program(CTRLGEN_ARM_NM arm-none-eabi-nm)
find_program(CTRLGEN_ARM_SIZE arm-none-eabi-size)
add_test(NAME firmware
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/firmware/check_firmware.sh
          ${CTRLGEN_ARM_CXX} ${CTRLGEN_ARM_NM} ${CTRLGEN_ARM_SIZE} ${CMAKE_CURRENT_BINARY_DIR}/firmware.o
          -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -fno-exceptions -fno-rtti -O2
          ${gen_strict_flags} -DCTRLGEN_FLOAT_ONLY ${gen_include_flags} -c ${gen_calls})
set_tests_properties(firmware PROPERTIES SKIP_RETURN_CODE 77)

# target_cost: every law built for a Cortex-M4F and run under QEMU; its
# estimated cycles per call must stay within tools/target/budgets.txt.
# Skipped (77) where qemu-system-arm or the ARM toolchain is missing.
add_test(NAME target_cost
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/target_cost.sh --check ${PROJECT_SOURCE_DIR}/tools/target/budgets.txt)
set_tests_properties(target_cost PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 COST 40)
# The same with the coefficients computed ahead (law::coefficients(p, c)), the
# call firmware with its parameters in RAM makes, for every law.
add_test(NAME target_cost_coefficients
  COMMAND ${CMAKE_COMMAND} -E env CTRLGEN_TARGET_FLAGS=-DCTRLGEN_COEFFICIENTS
          bash ${PROJECT_SOURCE_DIR}/tools/target_cost.sh --check ${PROJECT_SOURCE_DIR}/tools/target/budgets_coefficients.txt)
set_tests_properties(target_cost_coefficients PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 COST 40)
# worst_inputs: the search for the target tests' inputs (tools/target/worst_inputs.cpp) on two
# hand-written laws of known modes: every mode reached 8 times, or the unreachable one named.
add_test(NAME worst_inputs COMMAND bash ${PROJECT_SOURCE_DIR}/tools/target/worst_inputs_test.sh)
