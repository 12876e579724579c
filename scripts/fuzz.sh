#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined) into build-fuzz/ and
# runs each from its seed corpus (tests/fuzz/corpus/<target>) for FUZZ_SECONDS (default 20) seconds,
# two at a time.
# Any crash, sanitizer report, leak or timeout fails the script; the findings are left in
# build-fuzz/findings/. results/reliability.md's long run is `FUZZ_SECONDS=1800 bash scripts/fuzz.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
# Ninja for new build trees (an existing one keeps its generator): it compiles one library's sources
# while another links, where make leaves a core idle at every library (scripts/install-deps.sh has it).
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
source scripts/stages.sh
stage "install dependencies (again)" bash scripts/install-deps.sh
seconds="${FUZZ_SECONDS:-20}"
stage "fuzz targets: configure and build" bash -c "CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=Release \
  -DCDPR_BUILD_TESTS=OFF -DCDPR_BUILD_BENCHMARKS=OFF -DCDPR_BUILD_FUZZERS=ON -DCDPR_SANITIZE=address,undefined \
  -DCDPR_WITH_MPI=OFF >/dev/null && cmake --build build-fuzz -j $(nproc) --target fuzz_job_document fuzz_simulate \
  fuzz_checkpoint fuzz_http >/dev/null"
fuzz_start=$SECONDS
mkdir -p build-fuzz/findings
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
fuzz_one() {  # target: runs it from its seeds; its status in build-fuzz/<target>.status
  local target=$1 work="build-fuzz/corpus/$1" log="build-fuzz/$1.log"  # corpus: the seeds plus what this run finds
  echo failed >"build-fuzz/$target.status"  # until this run says otherwise
  mkdir -p "$work"
  cp tests/fuzz/corpus/"$target"/* "$work"/
  # A fixed seed (FUZZ_SEED) makes the smoke run reproducible: the same inputs in the same order.
  if build-fuzz/tests/fuzz/$target "$work" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
       -max_len=8192 -artifact_prefix=build-fuzz/findings/ -print_final_stats=1 >"$log" 2>&1; then
    echo ok >"build-fuzz/$target.status"
  else
    echo failed >"build-fuzz/$target.status"
  fi
}
# Two targets at a time, one core each (each is single-threaded).
fuzz_one fuzz_job_document & fuzz_one fuzz_simulate & wait
fuzz_one fuzz_checkpoint & fuzz_one fuzz_http & wait
for target in fuzz_job_document fuzz_simulate fuzz_checkpoint fuzz_http; do
  log="build-fuzz/$target.log"
  if [ "$(cat "build-fuzz/$target.status")" != ok ]; then
    tail -n 60 "$log"
    echo "fuzz: $target found a failure (artifact in build-fuzz/findings/)" >&2
    exit 1
  fi
  # One line a target: executions, coverage (edges) and corpus size, for results/reliability.md.
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  echo "fuzz: $target: $runs executions in ${seconds} s, $cov edges covered, $(ls "build-fuzz/corpus/$target" | wc -l) inputs in the corpus, 0 findings"
done
printf '%s\t%d\n' "fuzz: 4 targets x ${seconds} s" $((SECONDS - fuzz_start)) >>"$CDPR_STAGE_LOG"
