#!/usr/bin/env bash
# Installs the dependencies and builds the cdpr-tune binary (Release) into build/; the results/
# scripts run that binary.
set -euo pipefail
cd "$(dirname "$0")/.."
# Ninja for new build trees (an existing one keeps its generator): it compiles one library's sources
# while another links, where make leaves a core idle at every library (scripts/install-deps.sh has it).
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
bash scripts/install-deps.sh
(cd web && npm run --silent build)  # the dashboard into web/dist, which the binary embeds
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target cdpr-tune >/dev/null
