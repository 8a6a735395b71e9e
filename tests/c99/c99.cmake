# The C99 backend's checks (issue 24, item 5): the C runtime twin against the
# C++ runtime, and the flags generated C must compile under, for the host and
# a Cortex-M4F.
enable_language(C)

# The flags generated C promises to compile cleanly under (docs/c99-backend.md).
set(c99_strict_flags -std=c99 -Wall -Wextra -Wpedantic -Wconversion -Werror)
set(c99_cortex_m4_flags -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb)
find_program(CTRLGEN_ARM_CC arm-none-eabi-gcc)

# The C kernels compiled as C, linked into a C++ test beside the C++ kernels.
add_library(ctrlgen_c_runtime_kernels STATIC ${CMAKE_CURRENT_SOURCE_DIR}/c99/runtime_kernels.c)
target_include_directories(ctrlgen_c_runtime_kernels PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
set_target_properties(ctrlgen_c_runtime_kernels PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(ctrlgen_c_runtime_kernels PRIVATE -Wall -Wextra -Wpedantic -Wconversion -Werror)
ctrlgen_test(test_c_runtime test_c_runtime.cpp LIBS ctrlgen_c_runtime_kernels ctrlgen_runtime)

# c99_runtime_host / c99_runtime_cortex_m4: runtime.h under the strict flags,
# at -O2 (the flow-based warnings need the optimiser). The ARM one is skipped
# (77) without arm-none-eabi-gcc.
add_test(NAME c99_runtime_host
  COMMAND ${CMAKE_C_COMPILER} ${c99_strict_flags} -O2 -I${PROJECT_SOURCE_DIR}/runtime
          -c ${CMAKE_CURRENT_SOURCE_DIR}/c99/runtime_kernels.c -o ${CMAKE_CURRENT_BINARY_DIR}/c99_runtime_host.o)
add_test(NAME c99_runtime_cortex_m4
  COMMAND sh -c "[ -x \"$0\" ] || exit 77; exec \"$@\"" ${CTRLGEN_ARM_CC}
          ${CTRLGEN_ARM_CC} ${c99_strict_flags} ${c99_cortex_m4_flags} -O2 -I${PROJECT_SOURCE_DIR}/runtime
          -c ${CMAKE_CURRENT_SOURCE_DIR}/c99/runtime_kernels.c -o ${CMAKE_CURRENT_BINARY_DIR}/c99_runtime_cortex_m4.o)
set_tests_properties(c99_runtime_cortex_m4 PROPERTIES SKIP_RETURN_CODE 77)

# The C printer on hand-built modules: the text compiles under the strict
# flags (host and Cortex-M4F) and computes what the program says.
ctrlgen_test(test_c_printer test_c_printer.cpp LIBS ctrlgen_runtime)

# Every spec of specs/ in C99 (ctrlgen_add_controller LANGUAGE C99), compiled
# under the strict flags for the host and a Cortex-M4F, and equal to the C++
# of generated/ at random arguments, bit for bit (test_c99_equals_cpp, whose
# calls compare_source.cpp prints from the lowered modules).
file(GLOB c99_specs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/specs/*.toml)
list(SORT c99_specs)
set(c99_libraries "")
foreach(spec IN LISTS c99_specs)
  get_filename_component(stem ${spec} NAME_WE)
  ctrlgen_add_controller(c99_${stem} ${spec} LANGUAGE C99 OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/c99_generated/${stem})
  list(APPEND c99_libraries c99_${stem})
endforeach()
add_custom_target(c99_generated_all DEPENDS ${c99_libraries})

add_executable(c99_compare_source c99/compare_source.cpp)
target_link_libraries(c99_compare_source PRIVATE ctrlgen_core)
# One source a spec: the comparisons of all specs in one file were a 50,000-line translation unit that
# compiled for minutes on one core at the end of the build; a spec each, they compile side by side.
set(c99_comparisons "")
foreach(spec IN LISTS c99_specs)
  get_filename_component(stem ${spec} NAME_WE)
  set(comparison ${CMAKE_CURRENT_BINARY_DIR}/c99_equals_cpp/${stem}.cpp)
  add_custom_command(OUTPUT ${comparison}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/c99_equals_cpp
    COMMAND c99_compare_source ${comparison} ${spec}
    DEPENDS c99_compare_source ${spec}
    COMMENT "c99: the C-against-C++ comparisons of ${stem}"
    VERBATIM)
  list(APPEND c99_comparisons ${comparison})
endforeach()
add_executable(test_c99_equals_cpp ${c99_comparisons})
target_include_directories(test_c99_equals_cpp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(test_c99_equals_cpp PRIVATE ctrlgen_generated ${c99_libraries} GTest::gtest_main)
target_compile_features(test_c99_equals_cpp PRIVATE cxx_std_17)
# -O0: the comparisons' bodies are long and run 200 trials; optimised they compiled five times slower for
# no difference in a bit (x86-64 rounds every double and float operation in SSE at any level, and has no
# fused multiply-add to contract into), and the C they are compared with is the optimised build's.
target_compile_options(test_c99_equals_cpp PRIVATE -O0)
gtest_discover_tests(test_c99_equals_cpp DISCOVERY_TIMEOUT 120)

# c99_compile_host / c99_compile_cortex_m4: every generated .c on its own
# under the strict flags at -O2.
foreach(target_kind IN ITEMS host cortex_m4)
  if(target_kind STREQUAL "host")
    set(cc ${CMAKE_C_COMPILER})
    set(flags ${c99_strict_flags})
  else()
    set(cc ${CTRLGEN_ARM_CC})
    set(flags ${c99_strict_flags} ${c99_cortex_m4_flags})
  endif()
  add_test(NAME c99_compile_${target_kind}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/c99/compile_all.sh ${cc} ${CMAKE_CURRENT_BINARY_DIR}/c99_generated
            ${PROJECT_SOURCE_DIR}/runtime ${flags} -O2)
  set_tests_properties(c99_compile_${target_kind} PROPERTIES SKIP_RETURN_CODE 77)
endforeach()

# c99_misra: cppcheck's MISRA C:2012 addon over every generated .c, passing
# when it reports only the documented deviations (tests/c99/misra_deviations.txt).
add_test(NAME c99_misra
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/c99/misra_check.sh ${CMAKE_CURRENT_BINARY_DIR}/c99_generated
          ${PROJECT_SOURCE_DIR}/runtime ${CMAKE_CURRENT_SOURCE_DIR}/c99/misra_deviations.txt)
set_tests_properties(c99_misra PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 COST 60)

# target_cost_c99: every C99 law built for a Cortex-M4F and run under QEMU as
# target_cost runs the C++ ones (tools/target_cost.sh --language c99), within
# 5 % of the C++ law's budget in tools/target/budgets.txt, worst case. A spec
# whose observers the C99 backend cannot print yet is left out, and said so.
add_test(NAME target_cost_c99
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/target_cost.sh --language c99 --build ${PROJECT_BINARY_DIR}
          --check ${PROJECT_SOURCE_DIR}/tools/target/budgets.txt --slack 5)
set_tests_properties(target_cost_c99 PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 COST 80)
