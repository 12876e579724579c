#!/usr/bin/env bash
# Runs the libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined; built in build-asan/ by
# scripts/asan-build.sh, which it calls if scripts/sanitize.sh has not) each from its seed corpus
# (tests/fuzz/corpus/<target>) for FUZZ_SECONDS (default 20) seconds, two at a time.
# Any crash, sanitizer report, leak or timeout fails the script; the findings and the grown corpora
# are left in build-asan/fuzz/. results/reliability.md's long run is `FUZZ_SECONDS=1800 bash scripts/fuzz.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
# Ninja for new build trees (an existing one keeps its generator): it compiles one library's sources
# while another links, where make leaves a core idle at every library (scripts/install-deps.sh has it).
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
source scripts/stages.sh
stage "install dependencies (again)" bash scripts/install-deps.sh
seconds="${FUZZ_SECONDS:-20}"
# The targets live in the ASan+UBSan tree (scripts/asan-build.sh); built here when sanitize.sh has not.
[ -x build-asan/tests/fuzz/fuzz_http ] || stage "ASan+UBSan (suite and fuzz targets): configure and build" bash scripts/asan-build.sh
fuzz_start=$SECONDS
mkdir -p build-asan/fuzz/findings
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
fuzz_one() {  # target: runs it from its seeds; its status in build-asan/fuzz/<target>.status
  local target=$1 work="build-asan/fuzz/corpus/$1" log="build-asan/fuzz/$1.log"  # corpus: the seeds plus what this run finds
  echo failed >"build-asan/fuzz/$target.status"  # until this run says otherwise
  mkdir -p "$work"
  cp tests/fuzz/corpus/"$target"/* "$work"/
  # A fixed seed (FUZZ_SEED) makes the smoke run reproducible: the same inputs in the same order.
  if build-asan/tests/fuzz/$target "$work" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
       -max_len=8192 -artifact_prefix=build-asan/fuzz/findings/ -print_final_stats=1 >"$log" 2>&1; then
    echo ok >"build-asan/fuzz/$target.status"
  else
    echo failed >"build-asan/fuzz/$target.status"
  fi
}
# Two targets at a time, one core each (each is single-threaded).
fuzz_one fuzz_job_document & fuzz_one fuzz_simulate & wait
fuzz_one fuzz_checkpoint & fuzz_one fuzz_http & wait
for target in fuzz_job_document fuzz_simulate fuzz_checkpoint fuzz_http; do
  log="build-asan/fuzz/$target.log"
  if [ "$(cat "build-asan/fuzz/$target.status")" != ok ]; then
    tail -n 60 "$log"
    echo "fuzz: $target found a failure (artifact in build-asan/fuzz/findings/)" >&2
    exit 1
  fi
  # One line a target: executions, coverage (edges) and corpus size, for results/reliability.md.
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  echo "fuzz: $target: $runs executions in ${seconds} s, $cov edges covered, $(ls "build-asan/fuzz/corpus/$target" | wc -l) inputs in the corpus, 0 findings"
done
printf '%s\t%d\n' "fuzz: 4 targets x ${seconds} s" $((SECONDS - fuzz_start)) >>"$CDPR_STAGE_LOG"
