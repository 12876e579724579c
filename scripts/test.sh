#!/usr/bin/env bash
# Installs the dependencies, builds (Release; the dashboard first) and runs every test with ctest
# (the browser tests among them); then the suite under
# sanitizers (scripts/sanitize.sh) and a smoke run of each fuzz target (scripts/fuzz.sh,
# FUZZ_SECONDS each, default 20). Any failure stops it with a non-zero exit.
# Each stage's wall time is printed at the end (scripts/stages.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
# Ninja for new build trees (an existing one keeps its generator): it compiles one library's sources
# while another links, where make leaves a core idle at every library (scripts/install-deps.sh has it).
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
source scripts/stages.sh
stage "install dependencies" bash scripts/install-deps.sh
stage "dashboard (npm run build)" bash -c 'cd web && npm run --silent build'  # web/dist, which the binary embeds
stage "Release: configure" cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCDPR_BUILD_TESTS=ON -DCDPR_BUILD_BENCHMARKS=ON
stage "Release: build" cmake --build build -j "$(nproc)"
# The ASan tree builds in the background while the Release suite runs (scripts/stages.sh). Not the
# TSan tree as well: built beside the CPU-bound ASan suite it slowed that suite as much as it gained
# (results/reliability.md, "CI time").
start_sanitizer_builds asan
stage "Release: ctest" ctest --test-dir build --output-on-failure -j "$(nproc)"
bash scripts/sanitize.sh
bash scripts/fuzz.sh
