cmake_minimum_required(VERSION 3.25)
project(cdpr_tune VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)  # ISO C++ (FMA contraction is switched off separately, below)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CDPR_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CDPR_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenMP REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(NLopt REQUIRED)
find_package(Pagmo REQUIRED)
# Debian ships NLopt's C and C++ packages with one config name; either target carries the C API we use.
if(TARGET NLopt::nlopt)
  set(CDPR_NLOPT NLopt::nlopt)
else()
  set(CDPR_NLOPT NLopt::nlopt_cxx)
endif()

# -ffp-contract=off: GCC contracts a*b+c into FMA by default even in ISO C++ mode; off keeps every
# build (and every ISA clone of the batched kernel) to the same IEEE operations, hence the same bits.
# Letting the compiler fuse in the kernel alone let chaotic documents drift from rollout() by up to
# 5e-7 relative (results/performance.md), beyond issue 6's 1e-9. Where fusing pays (the compensator
# and its exp), the shared formulas call std::fma explicitly: it is correctly rounded, so every ISA
# gives the same bits whether it is an instruction or glibc's fma.
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # clang (fuzz and TSan builds) reports each `omp simd` loop it leaves scalar; GCC vectorises them.
  add_compile_options(-Wno-pass-failed)
endif()

# Sanitizer builds (scripts/sanitize.sh): the whole tree instrumented, every finding fatal.
set(CDPR_SANITIZE "" CACHE STRING "Sanitizers for the whole build, e.g. address,undefined or thread (empty: none)")
if(CDPR_SANITIZE)
  add_compile_options(-fsanitize=${CDPR_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${CDPR_SANITIZE})
  if(CDPR_SANITIZE MATCHES "address")
    # Eigen/Memory.h stops trusting malloc's 16-byte alignment under __SANITIZE_ADDRESS__ and frees
    # with its own scheme what libpagmo (not instrumented) allocated with plain malloc
    # (pagmo::cmaes::~cmaes). glibc's malloc is 16-byte aligned on x86-64: say so.
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endif()
# libFuzzer targets (tests/fuzz/, scripts/fuzz.sh): clang only, built in the ASan+UBSan tree beside
# the test suite (scripts/asan-build.sh), so one sanitizer build serves both. The sources the fuzz
# inputs steer (parsers, the request path, the checks before a run) are instrumented for coverage;
# the closed loop's hot code is not, since the same tree's test suite runs it (coverage there doubled
# the suite's time) and a fuzz input's reach into it is decided by the document it parsed.
option(CDPR_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
if(CDPR_BUILD_FUZZERS)
  set_source_files_properties(job/json_reader.cpp job/job_document.cpp job/presets.cpp job/checkpoint.cpp job/work.cpp
    job/workspace_check.cpp job/report.cpp job/tuning_problem.cpp rollout/trajectory.cpp
    server/http_support.cpp server/routes.cpp server/service.cpp server/job_request.cpp server/handlers/jobs.cpp
    server/handlers/simulate.cpp server/handlers/workspace.cpp
    PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link SKIP_PRECOMPILE_HEADERS ON)
endif()

# Precompiled headers (CI time, issue 29): each library and test target parses Eigen, nlohmann/json,
# cpp-httplib and GoogleTest once instead of in every source (1.5–2 s a source; 6 % of a Release
# build, results/reliability.md: instantiation, not parsing, is most of it). Only headers that need
# no configuring macro; a source compiled with its own options (COMPILE_OPTIONS below) skips them,
# since a precompiled header must see the same options.
option(CDPR_PRECOMPILED_HEADERS "Precompile the third-party headers of each target" ON)
function(cdpr_precompile target)
  if(CDPR_PRECOMPILED_HEADERS)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()
set(CDPR_STD_HEADERS <algorithm> <array> <cmath> <functional> <map> <memory> <optional> <string> <string_view> <vector>)

# Model code: no I/O (plant/, controller/, rollout/).
add_library(cdpr_model
  plant/frame.cpp plant/tension_distribution.cpp plant/sensing.cpp plant/workspace.cpp
  plant/platform.cpp plant/platform_presets.cpp
  controller/fuzzy_compensator.cpp controller/controller.cpp
  rollout/trajectory.cpp rollout/metrics.cpp rollout/rollout.cpp rollout/closed_loop.cpp rollout/platform_rollout.cpp)
target_include_directories(cdpr_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cdpr_model PUBLIC Eigen3::Eigen)
# `#pragma omp simd` in the closed loop's lanes (no OpenMP runtime needed for that);
# -fno-math-errno: sqrt becomes an instruction; -fno-trapping-math: branches on lanes become blends.
# Neither changes an IEEE result.
set_source_files_properties(rollout/closed_loop.cpp rollout/platform_rollout.cpp PROPERTIES
  COMPILE_OPTIONS "-fopenmp-simd;-fno-math-errno;-fno-trapping-math" SKIP_PRECOMPILE_HEADERS ON)
if(CDPR_SANITIZE MATCHES "undefined")
  # UBSan's pointer-overflow check on the kernel's unrolled lane loops is 33 of the 46 s this one
  # source takes to compile under ASan + UBSan (CI time, issue 29, results/reliability.md). Its array
  # accesses stay checked by ASan and every other UB check stays on; the reference path the suite
  # compares it with (tests/oracle/) keeps this one too.
  set_property(SOURCE rollout/closed_loop.cpp rollout/platform_rollout.cpp APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=pointer-overflow)
endif()
# The one-lane instance of the closed loop's dual Newton method (plant/dual_newton.hpp) reads its
# `omp simd` lane loops too.
set_source_files_properties(plant/tension_distribution.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd"
  SKIP_PRECOMPILE_HEADERS ON)
cdpr_precompile(cdpr_model <Eigen/Dense> ${CDPR_STD_HEADERS})

# Optimizers: a box-bounded problem and batch evaluation; nothing about robots, no I/O.
add_library(cdpr_optimizer optimizer/problem.cpp optimizer/broker.cpp optimizer/dragonfly.cpp optimizer/test_functions.cpp optimizer/bbob.cpp
  optimizer/tracker.cpp optimizer/algorithms.cpp optimizer/nlopt_baselines.cpp optimizer/pagmo_baselines.cpp
  optimizer/statistics.cpp)
target_include_directories(cdpr_optimizer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cdpr_optimizer PUBLIC OpenMP::OpenMP_CXX PRIVATE ${CDPR_NLOPT} Pagmo::pagmo)
cdpr_precompile(cdpr_optimizer ${CDPR_STD_HEADERS})

# The job document, the adapter that binds it to an optimizer problem, and the JSON/CSV renderings,
# shared by the CLI and the service.
add_library(cdpr_job job/json_reader.cpp job/job_document.cpp job/presets.cpp job/workspace_check.cpp job/workspace_map.cpp job/tuning_problem.cpp job/report.cpp job/optimize.cpp job/evaluate.cpp job/benchmark.cpp job/coco_data.cpp
  job/compare.cpp job/svg_plot.cpp job/checkpoint.cpp job/work.cpp)
target_link_libraries(cdpr_job PUBLIC cdpr_model cdpr_optimizer nlohmann_json::nlohmann_json)
cdpr_precompile(cdpr_job <nlohmann/json.hpp> <Eigen/Dense> ${CDPR_STD_HEADERS})

# The web dashboard (web/, built by `npm ci && npm run build` into web/dist), embedded into the
# binary: one file to copy, nothing to find at run time.
set(CDPR_WEB_DIST ${PROJECT_SOURCE_DIR}/web/dist)
set(CDPR_WEB_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
# The embed step runs on every build and rewrites the source only when an asset changed (the assets
# may appear after configuration, when npm run build comes later).
add_custom_target(cdpr_web_assets ALL COMMAND ${CMAKE_COMMAND} -DDIST=${CDPR_WEB_DIST} -DOUT=${CDPR_WEB_ASSETS}
  -P ${PROJECT_SOURCE_DIR}/scripts/embed_web.cmake BYPRODUCTS ${CDPR_WEB_ASSETS})

# The HTTP job service: cpp-httplib + the SQLite job store.
add_library(cdpr_server server/lifecycle.cpp server/job_store.cpp server/job_request.cpp server/job_runner.cpp server/events.cpp
  server/metrics.cpp server/http_support.cpp server/routes.cpp server/service.cpp server/openapi.cpp
  server/handlers/jobs.cpp server/handlers/simulate.cpp server/handlers/workspace.cpp server/handlers/catalog.cpp
  server/handlers/ranks.cpp server/handlers/dashboard.cpp server/handlers/operations.cpp ${CDPR_WEB_ASSETS})
add_dependencies(cdpr_server cdpr_web_assets)
target_link_libraries(cdpr_server PUBLIC cdpr_job SQLite::SQLite3 PkgConfig::HTTPLIB)
# Eigen before cpp-httplib: <resolv.h> (from httplib.h) defines `_res`, a parameter name in Eigen.
cdpr_precompile(cdpr_server <Eigen/Dense> <nlohmann/json.hpp> <httplib.h> ${CDPR_STD_HEADERS})
set_source_files_properties(${CDPR_WEB_ASSETS} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

add_executable(cdpr-tune cli/main.cpp)
target_link_libraries(cdpr-tune PRIVATE cdpr_job cdpr_server)

# Batches across MPI ranks (distributed/, issue 16): Open MPI from Debian (openmpi-bin,
# libopenmpi-dev), on when found. Without it the binary is the same but for `mpirun`.
option(CDPR_WITH_MPI "Evaluate batches across MPI ranks when an MPI library is found" ON)
if(CDPR_WITH_MPI)
  find_package(MPI COMPONENTS CXX)
  if(NOT MPI_CXX_FOUND)
    message(STATUS "cdpr-tune: no MPI found; building without the MPI backend")
    set(CDPR_WITH_MPI OFF)
  endif()
endif()
if(CDPR_WITH_MPI)
  add_library(cdpr_distributed distributed/mpi_ranks.cpp distributed/rank0.cpp distributed/worker.cpp distributed/wire.cpp
              distributed/transport.cpp)
  target_include_directories(cdpr_distributed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(cdpr_distributed PUBLIC cdpr_optimizer PRIVATE MPI::MPI_CXX)
  target_link_libraries(cdpr-tune PRIVATE cdpr_distributed)
  target_compile_definitions(cdpr-tune PRIVATE CDPR_WITH_MPI)
endif()

if(CDPR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CDPR_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(CDPR_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
