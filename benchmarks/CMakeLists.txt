find_package(benchmark REQUIRED)

add_executable(cdpr_benchmarks rollout_benchmark.cpp)
target_link_libraries(cdpr_benchmarks PRIVATE cdpr_job benchmark::benchmark)
target_compile_definitions(cdpr_benchmarks PRIVATE CDPR_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")

# `cmake --build build --target run-benchmarks` builds and runs the whole suite.
add_custom_target(run-benchmarks
  COMMAND cdpr_benchmarks --benchmark_counters_tabular=true --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
  DEPENDS cdpr_benchmarks
  USES_TERMINAL)

# Issue 13: a compare of every algorithm on the evaluation broker against DA's own rate (≈ 1 min).
add_executable(cdpr_compare_benchmark compare_benchmark.cpp)
target_link_libraries(cdpr_compare_benchmark PRIVATE cdpr_job benchmark::benchmark)
add_custom_target(run-compare-benchmark
  COMMAND cdpr_compare_benchmark --benchmark_counters_tabular=true
  DEPENDS cdpr_compare_benchmark
  USES_TERMINAL)

add_executable(cdpr_status_latency status_latency.cpp)
target_link_libraries(cdpr_status_latency PRIVATE cdpr_server)

# Issue 16: a request's round trip and a batch's overhead on other MPI ranks (run under mpirun;
# scripts/distributed.py runs it for results/distributed.md).
if(CDPR_WITH_MPI)
  add_executable(cdpr_mpi_benchmark mpi_benchmark.cpp)
  target_link_libraries(cdpr_mpi_benchmark PRIVATE cdpr_job cdpr_distributed benchmark::benchmark)
endif()
