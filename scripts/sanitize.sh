#!/usr/bin/env bash
# The test suite under sanitizers, every finding fatal (-fno-sanitize-recover, halt_on_error):
#   build-asan/: the whole ctest suite under AddressSanitizer + LeakSanitizer + UBSan (clang; the same
#                tree holds the fuzz targets, scripts/asan-build.sh);
#   build-tsan/: the service tests (a TSan-built `cdpr-tune serve` and its clients), the batch
#                evaluator, evaluation broker and compare tests under ThreadSanitizer. Built with clang and LLVM's OpenMP runtime
#                with Archer (libarcher, from libomp-14-dev), which tells TSan about OpenMP's
#                barriers; GCC's libgomp does not, and TSan then reports every parallel region's
#                join as a race.
# Both at -O1 without NDEBUG: half of -O3's build time, the reports keep their frames, and Eigen's
# and our assertions are checked too. The soak is a load test of the Release build (scripts/test.sh):
# under ASan its 1 000 connection threads' fake stacks and quarantine are what it would measure.
# Benchmarks are built only in the normal build (scripts/test.sh). The MPI backend's own tests
# (MPI.Ranks, MPI.LostRank: its communication and taker threads) run under TSan, not ASan (Open
# MPI's uninstrumented libraries keep allocations LeakSanitizer would report as ours). The kill -9 test runs 8 rounds
# here (CDPR_CRASH_ROUNDS) against the Release suite's 24 and reliability.sh's 100: the sanitizers
# look at the code path each round takes, which 8 rounds already walk, at a third of the time.
set -euo pipefail
cd "$(dirname "$0")/.."
# Ninja for new build trees (an existing one keeps its generator): it compiles one library's sources
# while another links, where make leaves a core idle at every library (scripts/install-deps.sh has it).
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
source scripts/stages.sh
stage "install dependencies (again)" bash scripts/install-deps.sh
jobs="$(nproc)"

sanitizer_tree asan "ASan+UBSan (suite and fuzz targets)"
ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1" \
LSAN_OPTIONS="suppressions=$PWD/tests/lsan-suppressions.txt" \
UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" CDPR_CRASH_ROUNDS=8 \
  stage "ASan+UBSan: ctest" ctest --test-dir build-asan --output-on-failure -j "$jobs" -E '^(Soak|Dashboard|Front)\.'

sanitizer_tree tsan "TSan"
OMP_TOOL_LIBRARIES=/usr/lib/llvm-14/lib/libarcher.so TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:ignore_noninstrumented_modules=1" CDPR_CRASH_ROUNDS=8 \
  stage "TSan: ctest" ctest --test-dir build-tsan --output-on-failure -j "$jobs" -R '^(Service|Hardening|Crash|BatchEvaluator|EvaluationBroker|Compare)\.|^MPI\.(Ranks|LostRank)$'
