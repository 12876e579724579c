find_package(GTest REQUIRED)
include(GoogleTest)

# The test oracle (tests/oracle/): the independent slow rollout the closed loop is held to.
add_library(cdpr_test_support STATIC oracle/reference_rollout.cpp oracle/platform_reference.cpp)
target_include_directories(cdpr_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cdpr_test_support PUBLIC cdpr_model)

# One precompiled header for every test target (they share their compile options; the macros some
# add, such as CDPR_TUNE_BINARY, appear in none of its headers).
add_library(cdpr_test_pch OBJECT pch.cpp)
target_link_libraries(cdpr_test_pch PRIVATE cdpr_job GTest::gtest)
cdpr_precompile(cdpr_test_pch <gtest/gtest.h> <nlohmann/json.hpp> <Eigen/Dense> ${CDPR_STD_HEADERS})

function(cdpr_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE cdpr_job cdpr_test_support GTest::gtest_main)
  if(CDPR_PRECOMPILED_HEADERS)
    target_precompile_headers(${name} REUSE_FROM cdpr_test_pch)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

# The MPI backend's messages (distributed/wire.cpp has no MPI call: tested without mpirun).
cdpr_test(wire_tests distributed/wire_test.cpp ${PROJECT_SOURCE_DIR}/distributed/wire.cpp)
cdpr_test(plant_tests plant/frame_test.cpp plant/tension_distribution_test.cpp plant/nearest_force_test.cpp
  plant/dynamics_test.cpp plant/sensing_test.cpp plant/workspace_test.cpp)
# The dual Newton method's and the nearest force's 8-lane instances as the kernel compiles them
# (`omp simd` lane loops).
set_source_files_properties(plant/tension_distribution_test.cpp plant/nearest_force_test.cpp PROPERTIES
  COMPILE_OPTIONS "-fopenmp-simd" SKIP_PRECOMPILE_HEADERS ON)
# GLPK: the linear program the capacity margin is tested against (tests only).
find_library(GLPK_LIBRARY glpk REQUIRED)
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
target_include_directories(plant_tests PRIVATE ${GLPK_INCLUDE_DIR})
target_link_libraries(plant_tests PRIVATE ${GLPK_LIBRARY})
# model.md §9's rigid platform against MuJoCo (Debian's libmujoco-dev, tests only, like GLPK) and an LP.
# (The library and header, not Debian's mujoco::mujoco target: it names /usr/include/libqhull_r, which
# only libqhull-dev installs.)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
cdpr_test(platform_tests plant/platform_test.cpp)
target_include_directories(platform_tests PRIVATE ${GLPK_INCLUDE_DIR} ${MUJOCO_INCLUDE_DIR})
target_link_libraries(platform_tests PRIVATE ${GLPK_LIBRARY} ${MUJOCO_LIBRARY})
cdpr_test(controller_tests controller/fuzzy_compensator_test.cpp controller/controller_test.cpp controller/exp_series_test.cpp)
cdpr_test(rollout_tests rollout/trajectory_test.cpp rollout/rollout_test.cpp rollout/closed_loop_test.cpp rollout/validation_test.cpp
  rollout/platform_kernel_test.cpp)
cdpr_test(job_tests job/job_document_test.cpp job/json_reader_test.cpp job/work_test.cpp job/checkpoint_test.cpp
  job/workspace_check_test.cpp job/presets_test.cpp job/workspace_map_test.cpp job/platform_job_test.cpp)
cdpr_test(cli_tests cli/cli_test.cpp)
target_compile_definitions(cli_tests PRIVATE CDPR_TUNE_BINARY="$<TARGET_FILE:cdpr-tune>"
  CDPR_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
add_dependencies(cli_tests cdpr-tune)
cdpr_test(optimizer_tests optimizer/dragonfly_test.cpp optimizer/test_functions_test.cpp optimizer/algorithms_test.cpp
  optimizer/statistics_test.cpp optimizer/batch_evaluator_test.cpp optimizer/broker_test.cpp optimizer/bbob_test.cpp)
# COCO's published bbob values (tests/optimizer/data/bbob_coco_values.csv names their source).
target_compile_definitions(optimizer_tests PRIVATE
  CDPR_BBOB_COCO_VALUES="${CMAKE_CURRENT_SOURCE_DIR}/optimizer/data/bbob_coco_values.csv")
cdpr_test(tuning_tests job/tuning_problem_test.cpp job/compare_test.cpp job/benchmark_test.cpp job/coco_data_test.cpp
  job/early_stop_test.cpp)
cdpr_test(allocation_tests rollout/allocation_test.cpp)
cdpr_test(server_tests server/service_test.cpp server/hardening_test.cpp server/hardening_round2_test.cpp server/crash_test.cpp)
target_link_libraries(server_tests PRIVATE cdpr_server)
target_compile_definitions(server_tests PRIVATE CDPR_TUNE_BINARY="$<TARGET_FILE:cdpr-tune>")
add_dependencies(server_tests cdpr-tune)

# The MPI backend (distributed/) under a real mpirun, 3 ranks on the 2 cores: the backend's own
# tests (ranks stopped in MPI.LostRank, whose session then exits 3 without MPI_Finalize by design:
# judged by gtest's verdict), and the CLI and the service end to end (tests/distributed/mpi_cli_test.py).
if(CDPR_WITH_MPI)
  add_executable(mpi_ranks_tests distributed/mpi_ranks_test.cpp)
  target_link_libraries(mpi_ranks_tests PRIVATE cdpr_distributed GTest::gtest)
  set(CDPR_MPIRUN ${MPIEXEC_EXECUTABLE} --oversubscribe --allow-run-as-root ${MPIEXEC_NUMPROC_FLAG})
  add_test(NAME MPI.Ranks COMMAND ${CDPR_MPIRUN} 3 $<TARGET_FILE:mpi_ranks_tests> --gtest_filter=MpiRanks.* --gtest_color=no)
  add_test(NAME MPI.LostRank COMMAND ${CDPR_MPIRUN} 3 $<TARGET_FILE:mpi_ranks_tests> --gtest_filter=LostRank.* --gtest_color=no)
  set_tests_properties(MPI.LostRank PROPERTIES PASS_REGULAR_EXPRESSION "\\[  PASSED  \\] 1 test"
    FAIL_REGULAR_EXPRESSION "\\[  FAILED  \\]")
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME MPI.CommandLineAndService COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/distributed/mpi_cli_test.py
    $<TARGET_FILE:cdpr-tune> ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples)
  set_tests_properties(MPI.Ranks MPI.LostRank MPI.CommandLineAndService PROPERTIES RUN_SERIAL TRUE TIMEOUT 600)
endif()

# The dashboard in a real browser (web/tests/): Debian's chromium, driven by playwright-core, against
# a real `cdpr-tune serve`. Needs `npm ci` in web/ (scripts/install-deps.sh) and the built assets.
find_program(CDPR_NODE node REQUIRED)
add_test(NAME Dashboard.Browser COMMAND ${CDPR_NODE} --test tests/dashboard.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
set_tests_properties(Dashboard.Browser PROPERTIES ENVIRONMENT "CDPR_TUNE_BINARY=$<TARGET_FILE:cdpr-tune>"
  TIMEOUT 400 RUN_SERIAL TRUE)
# The dashboard's parameter importance against closed-form first-order indices (no browser).
add_test(NAME Dashboard.Importance COMMAND ${CDPR_NODE} --test tests/importance.test.mjs WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)

# The deployment front (scripts/front.sh: Debian's nginx with TLS) in front of a real service, and the
# slow-client attack of issue 29 with and without it (tests/server/front_test.py).
find_program(CDPR_NGINX nginx PATHS /usr/sbin REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Front.SlowClients COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/server/front_test.py
  $<TARGET_FILE:cdpr-tune> ${PROJECT_SOURCE_DIR}/scripts/front.sh)
set_tests_properties(Front.SlowClients PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# Issue 24: the README's "where to add" table stays true (its files exist, each row touches at most
# 3, the closed loops name no controller, only the registry names an algorithm).
add_test(NAME WhereToAdd.TheReadmeTableHolds COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/where_to_add_test.py
  ${PROJECT_SOURCE_DIR})

# Issue 27: scripts/bbob_archive.py's reader of COCO's data format gives the benchmark's own ECDFs
# from the files `cdpr-tune benchmark --out` writes (what results/bbob-archive.md reads the archive with).
add_test(NAME BbobArchive.TheCocoFilesReadAsTheBenchmarkCounted COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/bbob_archive_reader_test.py
  $<TARGET_FILE:cdpr-tune> ${PROJECT_SOURCE_DIR}/scripts)

# Load and soak against a real `cdpr-tune serve` (tests/server/soak.cpp); a short run in ctest, the
# 10-minute run of results/reliability.md by hand.
add_executable(cdpr_soak server/soak.cpp)
target_link_libraries(cdpr_soak PRIVATE cdpr_server cdpr_test_support GTest::gtest)
target_compile_definitions(cdpr_soak PRIVATE CDPR_TUNE_BINARY="$<TARGET_FILE:cdpr-tune>")
add_dependencies(cdpr_soak cdpr-tune)
add_test(NAME Soak.Short COMMAND cdpr_soak --seconds 20)
set_tests_properties(Soak.Short PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# allocation_test.cpp replaces operator new/delete with malloc/free to count allocations; GCC 12
# at -O1 (the sanitizer builds) sees the inlined pair and warns that free meets new.
set_source_files_properties(rollout/allocation_test.cpp PROPERTIES COMPILE_OPTIONS "-Wno-mismatched-new-delete")
