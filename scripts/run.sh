#!/usr/bin/env bash
# Installs the dependencies, builds (Release) and runs the main job: the paper's setup, simulated.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target cdpr-tune >/dev/null
echo '{}' | build/cdpr-tune simulate -
