#!/usr/bin/env bash
# Configures and builds build-asan/: the whole tree with clang under AddressSanitizer + LeakSanitizer +
# UBSan, every finding fatal, at -O1 without NDEBUG (half of -O3's build time; the reports keep
# their frames, and Eigen's and our assertions are checked too): the test suite (scripts/sanitize.sh
# runs it) and the libFuzzer targets (scripts/fuzz.sh runs them). One tree for both: the libraries
# are built once. No benchmarks (the normal build has them) and no MPI backend (its own tests run
# under TSan: Open MPI's uninstrumented libraries keep allocations LeakSanitizer would report as ours).
# The build's output goes to build-asan/build.log; a failure prints its end.
set -euo pipefail
cd "$(dirname "$0")/.."
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
CC=clang CXX=clang++ cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS=-O1 \
  -DCDPR_SANITIZE=address,undefined -DCDPR_BUILD_TESTS=ON -DCDPR_BUILD_BENCHMARKS=OFF -DCDPR_BUILD_FUZZERS=ON \
  -DCDPR_WITH_MPI=OFF >/dev/null
cmake --build build-asan -j "$(nproc)" >build-asan/build.log 2>&1 ||
  { tail -n 60 build-asan/build.log; echo "asan-build: the build failed (build-asan/build.log)" >&2; exit 1; }
