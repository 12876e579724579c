#!/usr/bin/env bash
# Installs the dependencies, builds (Release; the dashboard first) and runs every test with ctest
# (the browser tests among them); then the suite under
# sanitizers (scripts/sanitize.sh) and a smoke run of each fuzz target (scripts/fuzz.sh,
# FUZZ_SECONDS each, default 20). Any failure stops it with a non-zero exit.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
(cd web && npm run --silent build)  # the dashboard into web/dist, which the binary embeds
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCDPR_BUILD_TESTS=ON -DCDPR_BUILD_BENCHMARKS=ON
cmake --build build -j "$(nproc)"
ctest --test-dir build --output-on-failure -j "$(nproc)"
bash scripts/sanitize.sh
bash scripts/fuzz.sh
