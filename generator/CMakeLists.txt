find_package(PkgConfig REQUIRED)
pkg_check_modules(GINAC REQUIRED IMPORTED_TARGET ginac)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)

# One folder per pipeline stage; the library is everything but the command line.
add_library(ctrlgen_core STATIC
  symbolic/calculus.cpp
  symbolic/functions.cpp
  symbolic/definition.cpp
  symbolic/expression_size.cpp
  symbolic/symmetric_solve.cpp
  symbolic/canonical.cpp
  symbolic/numeric_form.cpp
  symbolic/zero_test.cpp
  symbolic/function_algebra.cpp
  symbolic/factor_set.cpp
  symbolic/positivity.cpp
  spec/parse.cpp
  spec/parse_expressions.cpp
  spec/parse_parameters.cpp
  spec/parse_variables.cpp
  spec/parse_definitions.cpp
  spec/parse_mass_matrices.cpp
  spec/parse_controllers.cpp
  spec/parse_affine.cpp
  spec/names.cpp
  targets/name_policy.cpp
  spec/expression_checks.cpp
  spec/spec_file.cpp
  analysis/lie.cpp
  analysis/relative_degree.cpp
  analysis/decoupling.cpp
  analysis/normal_form.cpp
  analysis/equilibrium.cpp
  analysis/zero_dynamics.cpp
  analysis/derivation.cpp
  analysis/analyses.cpp
  analysis/flatness.cpp
  analysis/one_forms.cpp
  analysis/dynamic_extension.cpp
  analysis/observability.cpp
  synthesis/high_gain_observer.cpp
  synthesis/extended_law.cpp
  synthesis/law.cpp
  synthesis/keys.cpp
  synthesis/methods.cpp
  synthesis/linearizing.cpp
  synthesis/axis.cpp
  synthesis/io_linearization.cpp
  synthesis/flat_linearization.cpp
  synthesis/adaptive_output_backstepping.cpp
  synthesis/pid.cpp
  synthesis/biased_pid.cpp
  synthesis/output_feedback_backstepping.cpp
  synthesis/output_feedback_backstepping_plant.cpp
  synthesis/output_feedback_backstepping_voltages.cpp
  passes/factor_sums.cpp
  synthesis/linear_controller.cpp
  synthesis/backstepping.cpp
  synthesis/riccati.cpp
  synthesis/placement.cpp
  synthesis/linear_design.cpp
  synthesis/lqr.cpp
  synthesis/pole_placement.cpp
  synthesis/lyapunov_check.cpp
  synthesis/observers.cpp
  synthesis/ekf_observer.cpp
  lower/program.cpp
  lower/expression_graph.cpp
  lower/block_lowering.cpp
  print/cpp_printer.cpp
  print/cpp_header.cpp
  print/cpp_law.cpp
  lower/support.cpp
  lower/model_lowering.cpp
  lower/observer_lowering.cpp
  lower/law_body.cpp
  lower/law_modes.cpp
  lower/shared_values.cpp
  lower/law_linear.cpp
  lower/law_step.cpp
  lower/law_lowering.cpp
  lower/law_module.cpp
  lower/law_loop.cpp
  check/firmware_law.cpp
  check/loop.cpp
  check/loop_frequency.cpp
  check/loop_text.cpp
  lower/lift.cpp
  lower/interpreter.cpp
  lower/expressions.cpp
  lower/calls.cpp
  print/c_names.cpp
  print/c_function.cpp
  print/c_printer.cpp
  print/python_bindings.cpp
  generated_c.cpp
  emit/layout.cpp
  emit/printed_form.cpp
  emit/latex.cpp
  emit/sha256.cpp
  emit/cpp_emitter.cpp
  emit/report.cpp
  pipeline.cpp
  output_folder.cpp
  symbolic/double_range.cpp
  generated_numbers.cpp)
target_include_directories(ctrlgen_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(ctrlgen_core PUBLIC cxx_std_20)
# -Wno-restrict: GCC 12 at -O2/-O3 reports impossible overlaps in
# "literal" + std::string (GCC bug 105329), a false positive in every file
# that builds strings; the generated code is checked with the full set.
target_compile_options(ctrlgen_core PRIVATE -Wall -Wextra $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
target_link_libraries(ctrlgen_core PUBLIC PkgConfig::GINAC fmt::fmt tomlplusplus::tomlplusplus Eigen3::Eigen)
# GiNaC's headers parsed once for the library's hundred files, not once each (12-40 % of a file's compile
# time, most of a clean build's: CI and tests/debug_build_same_bytes.sh build from scratch). Not under a
# compiler launcher: ccache does not cache a build that reads a precompiled header unless configured to,
# and a developer's incremental builds gain more from ccache.
if(NOT CMAKE_CXX_COMPILER_LAUNCHER)
  target_precompile_headers(ctrlgen_core PRIVATE <Eigen/Dense> <ginac/ginac.h> <fmt/format.h> <map> <set> <string> <vector>)
endif()
# The interpreter (lower/calls.cpp) calls the runtime's sin and cos, so that it computes what the code does.
target_link_libraries(ctrlgen_core PRIVATE ctrlgen_runtime)

# The command line: each verb builds one structured view (cli/analysis_view,
# cli/eval) and renders it as JSON or as text.
add_executable(ctrlgen
  cli/main.cpp
  cli/point.cpp
  cli/linearization.cpp
  cli/analysis_view.cpp
  cli/eval.cpp
  cli/observability_view.cpp)
target_link_libraries(ctrlgen PRIVATE ctrlgen_core nlohmann_json::nlohmann_json)
target_compile_definitions(ctrlgen PRIVATE CTRLGEN_VERSION="${PROJECT_VERSION}")
target_compile_options(ctrlgen PRIVATE -Wall -Wextra)
if(NOT CMAKE_CXX_COMPILER_LAUNCHER)
  target_precompile_headers(ctrlgen REUSE_FROM ctrlgen_core)
endif()

# What each of the lowering's decisions saves, measured by tools/pass_cost.sh.
add_executable(ctrlgen_lowering_variant EXCLUDE_FROM_ALL ../tools/lowering_variant.cpp)
target_link_libraries(ctrlgen_lowering_variant PRIVATE ctrlgen_core)
