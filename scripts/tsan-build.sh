#!/usr/bin/env bash
# Configures and builds build-tsan/: clang under ThreadSanitizer at -O1 without NDEBUG, with the MPI
# backend, only the targets scripts/sanitize.sh's TSan suite runs (the service and its clients, the
# batch evaluator, evaluation broker and compare tests, the MPI backend's own tests). The build's
# output goes to build-tsan/build.log; a failure prints its end.
set -euo pipefail
cd "$(dirname "$0")/.."
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
CC=clang CXX=clang++ cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS=-O1 \
  -DCDPR_SANITIZE=thread -DCDPR_BUILD_TESTS=ON -DCDPR_BUILD_BENCHMARKS=OFF -DCDPR_WITH_MPI=ON >/dev/null
cmake --build build-tsan -j "$(nproc)" --target cdpr-tune server_tests optimizer_tests tuning_tests mpi_ranks_tests \
  >build-tsan/build.log 2>&1 || { tail -n 60 build-tsan/build.log; echo "tsan-build: the build failed (build-tsan/build.log)" >&2; exit 1; }
