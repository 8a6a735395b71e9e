# Google Benchmark of the generated laws against a hand-written baseline.
# Needs only the checked-in headers (ctrlgen_generated): no GiNaC, no generator.
# Measure an optimised build (the default RelWithDebInfo is -O2); see
# docs/performance.md.
if(CMAKE_BUILD_TYPE STREQUAL "Debug")
  message(WARNING "bench/: a Debug build measures unoptimised code; use Release or RelWithDebInfo")
endif()

add_executable(bench_laws bench_laws.cpp)
target_link_libraries(bench_laws PRIVATE ctrlgen_generated benchmark::benchmark)
target_include_directories(bench_laws PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(bench_laws PRIVATE cxx_std_17)

# cmake --build BUILD --target run_bench: 10 interleaved repetitions, the JSON
# report in BUILD/bench/bench_laws.json (tools/bench_summary.py summarises it).
add_custom_target(run_bench
  COMMAND bench_laws --benchmark_repetitions=10 --benchmark_enable_random_interleaving=true
          --benchmark_min_time=0.2 --benchmark_report_aggregates_only=true
          --benchmark_out=${CMAKE_CURRENT_BINARY_DIR}/bench_laws.json --benchmark_out_format=json
  DEPENDS bench_laws
  USES_TERMINAL
  COMMENT "Running bench_laws (report: ${CMAKE_CURRENT_BINARY_DIR}/bench_laws.json)"
  VERBATIM)
