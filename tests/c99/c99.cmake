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
ctrlgen_test(test_c_printer test_c_printer.cpp)
