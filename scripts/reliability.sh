#!/usr/bin/env bash
# Regenerates results/reliability.md: the long runs behind issue 17's figures, on this machine.
#   FUZZ_SECONDS (default 600) per fuzz target, two targets at a time (one core each);
#   CDPR_CRASH_ROUNDS (default 100) kill -9 rounds of tests/server/crash_test.cpp;
#   SOAK_SECONDS (default 600) of tests/server/soak.cpp (200 clients, two jobs computing), alone;
#   the sanitizer suites of scripts/sanitize.sh, counted.
# About 45 minutes on two cores with the defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
fuzz_seconds="${FUZZ_SECONDS:-600}"
crash_rounds="${CDPR_CRASH_ROUNDS:-100}"
soak_seconds="${SOAK_SECONDS:-600}"
log=build/reliability
bash scripts/build.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCDPR_BUILD_TESTS=ON >/dev/null
cmake --build build -j "$(nproc)" --target server_tests cdpr_soak >/dev/null
mkdir -p "$log"

# Fuzzing: build once (FUZZ_SECONDS=0 would run nothing), then two targets at a time.
FUZZ_SECONDS=1 bash scripts/fuzz.sh >/dev/null
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
fuzz_one() {
  local target=$1 work="build-asan/fuzz/corpus/$1"
  mkdir -p "$work"
  cp tests/fuzz/corpus/"$target"/* "$work"/
  if build-asan/tests/fuzz/"$target" "$work" -max_total_time="$fuzz_seconds" -timeout=10 -rss_limit_mb=4096 \
       -max_len=8192 -artifact_prefix=build-asan/fuzz/findings/ -print_final_stats=1 >"$log/$target.log" 2>&1; then
    echo ok >"$log/$target.status"
  else
    echo FAILED >"$log/$target.status"
  fi
}
fuzz_one fuzz_job_document & fuzz_one fuzz_simulate & wait
fuzz_one fuzz_checkpoint & fuzz_one fuzz_http & wait
fuzz_rows=""
for target in fuzz_job_document fuzz_simulate fuzz_checkpoint fuzz_http; do
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log/$target.log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log/$target.log" | tail -1 | grep -o '[0-9]*')
  corpus=$(ls "build-asan/fuzz/corpus/$target" | wc -l)
  findings=$([ "$(cat "$log/$target.status")" = ok ] && echo 0 || echo "see build-asan/fuzz/findings/")
  fuzz_rows+="| \`$target\` | $fuzz_seconds s | $runs | $cov | $corpus | $findings |"$'\n'
done

# kill -9 crash consistency.
CDPR_CRASH_ROUNDS="$crash_rounds" build/tests/server_tests --gtest_filter='Crash.*' >"$log/crash.log" 2>&1 \
  && crash_status="passed" || crash_status="FAILED"
crash_line=$(grep '^crash:' "$log/crash.log" || echo "crash: no summary (see $log/crash.log)")

# Soak, alone on the machine.
build/tests/cdpr_soak --seconds "$soak_seconds" >"$log/soak.log" 2>&1 && soak_status="passed" || soak_status="FAILED"

# Sanitizers.
bash scripts/sanitize.sh >"$log/sanitize.log" 2>&1 && sanitize_status="passed" || sanitize_status="FAILED"
sanitize_counts=$(grep -E 'tests passed|tests failed out of' "$log/sanitize.log" | sed 's/^/    /')

{
  cat <<EOF
# Reliability: fuzzing, sanitizers, kill -9, load and soak

Regenerate with \`bash scripts/reliability.sh\` (about 45 minutes on two cores; FUZZ_SECONDS,
CDPR_CRASH_ROUNDS and SOAK_SECONDS set the lengths). Every figure below is from its last run, on
$(nproc) cores ($(date -u +%Y-%m-%d)). CI (\`scripts/test.sh\`) runs the same tests shorter on every
change: each fuzz target 20 s, 24 kill -9 rounds, a 20 s soak, and both sanitizer suites whole.

## Fuzzing (libFuzzer, clang 14, \`-fsanitize=fuzzer,address,undefined\`, leaks detected)

| target | time | executions | edges covered | corpus | findings |
|---|---|---|---|---|---|
${fuzz_rows}
Targets (\`tests/fuzz/\`): the job document parser and validator (a JobError with a one-line, valid
UTF-8 message, or a document); \`simulate\` on every document the parser accepts up to 4 000 steps;
DA checkpoint restore from stored bytes (JobError, or an exact round trip); the HTTP request path
(route, headers, body, every route) through the service's own handler (\`Service::handle_raw\`,
cpp-httplib's request processing on an in-memory connection), where a 500 counts as a finding.
Seeds: \`tests/fuzz/corpus/\` (the spec's and README's documents, real checkpoints, one request per route).

## kill -9 crash consistency (\`tests/server/crash_test.cpp\`): $crash_status

    $crash_line

At seeded-random moments a client submits (DA, another algorithm, compare), deletes finished jobs
and the service is killed with SIGKILL; after each restart every job the client was told was
accepted (202) is listed exactly once unless its deletion was confirmed (204), and at the end each
Idempotency-Key still names its job, every DA job's result equals the uninterrupted run bit for bit,
and the others say they restarted. A truncated, corrupted or empty \`jobs.db\` is a one-line
start-up error naming the file (exit 1), never a crash or a silently empty store.

## Load and soak (\`tests/server/soak.cpp\`, \`--seconds $soak_seconds\`): $soak_status

$(grep '^soak:' "$log/soak.log" | sed 's/^/    /')

200 clients on loopback: three quarters poll \`GET /v1/jobs/{id}\` (one in eight lists jobs) every
20 ms, a quarter follow \`/events\` for 2 s and reconnect with \`Last-Event-ID\`, while
\`--workers 2\` compute two DA jobs. Latency is of the polls; RSS growth is counted from the first
tenth of the run. Slow and many-connection clients: \`tests/server/hardening_test.cpp\` (300 idle
connections, streams past \`--max-streams\` refused with 503, /healthz answering in under a second
throughout, slots of closed streams back within a second).

## Sanitizers (\`scripts/sanitize.sh\`): $sanitize_status

The whole ctest suite but the soak (a load test of the Release build) under ASan + LeakSanitizer +
UBSan (GCC 12, -O1 with assertions, \`-fno-sanitize-recover=all\`),
and the service, hardening, crash and batch-evaluator tests under TSan (clang 14 with LLVM's OpenMP
runtime and Archer, so OpenMP's barriers are seen):

$sanitize_counts

## Findings and fixes (issue 17)

Each has a regression test in \`tests/server/hardening_test.cpp\`, \`tests/job/json_reader_test.cpp\`
or \`tests/cli/cli_test.cpp\`.

| finding | fix |
|---|---|
| 120 KB of nested brackets crashed the server and the CLI (recursive \`dump()\` in an error message) | nesting capped at 64 in the parser; \`describe()\` bounded by its output, not the value's depth |
| \`algorithms × seeds × population × iterations\` wrapped to 0 and a 2^64-evaluation job was accepted | all caps in saturating arithmetic (\`job/work.cpp\`) |
| work no cap bounded: DA's O(P²) neighbour search, population × dimension, chunked bodies, series of 10^6 samples, 720 MB trajectory tables | \`--max-neighbour-pairs\`, \`--max-state-values\`, \`--max-body\` on chunked bodies too, \`--max-series-samples\` (series written as text, memory returned), \`--max-table-bytes\`, \`--max-rollout-steps\` |
| 500 on bytes that are not UTF-8, and on a message cut inside a character | messages made valid UTF-8 (\`\\xNN\`), cuts at character boundaries, \`dump\` with replacement as a last line |
| 300 idle connections or 260 open streams starved /healthz; a closed stream was noticed after up to 30 s | a connection pool that grows to \`--http-threads\` (1 024), \`--max-streams\` (503), a keep-alive comment every second |
| std::regex route matching recursed once per character (8 000-character path crashed) | paths over 256 bytes refused (414) before routing; metrics' route labels without regex |
| cancelling a compare job waited for the run in progress (9 s) | cancel reaches the running run |
| \`page_size=5abc\` read as 5; resumed jobs showed iteration 0; 404 for other methods | whole-string parsing; the checkpoint's progress on resume; 405 with \`Allow\` |
| pagmo tests could not run under ASan (Eigen's aligned free of malloc'd memory) | \`EIGEN_MALLOC_ALREADY_ALIGNED=1\` in the ASan build |
| a zero-length \`jobs.db\` started an empty store; SQLite's multi-line integrity report | refused with a one-line message naming the file |
| SIGTERM mid-job exited 134; \`{"optimizer": null}\` stopped every restart | a sigwait thread joined before destruction (exit 0); stored documents re-read by the parser, a bad one fails alone |
| TSan builds crashed at load (GCC instruments target_clones' ifunc resolver) | no clones under TSan or clang |
| found by \`fuzz_checkpoint\` in CI's first smoke run: a stored checkpoint's random word past 2^64 escaped as \`std::out_of_range\`, and \`strtoull\` read a word with a non-hex character as its prefix and \`-1\` as 2^64 − 1 | every word parsed strictly, every damaged field a JobError (\`job/checkpoint.cpp\`); the input is in the seed corpus |
| found by the ASan build at -O1 (assertions on): the nearest-force BVLS decomposed an empty W_F when its last step put every tension on a bound | it stops there (same result, no undefined decomposition) |
| found on the way: DA ignored NaN costs where every other algorithm stops | DA stops with the same error |
| found by \`fuzz_job_document\` in the long run (425 522 executions): a key holding a newline made a two-line error message | control characters are escaped like ill-formed bytes (\`printable_utf8\`); the input is in the seed corpus |
| found by UBSan in the long run's sanitizer suite: a service stopped right after a random-search job started built the result's gains from an empty best point | a run stopped before its first evaluation reports \`"gains": null\` and no metrics |
EOF
} >results/reliability.md
echo "results/reliability.md written"
grep -q FAILED results/reliability.md && { echo "reliability: a run FAILED (see $log/)" >&2; exit 1; } || true
