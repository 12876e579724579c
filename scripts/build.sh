#!/usr/bin/env bash
# Installs the dependencies and builds the cdpr-tune binary (Release) into build/; the results/
# scripts run that binary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
(cd web && npm run --silent build)  # the dashboard into web/dist, which the binary embeds
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target cdpr-tune >/dev/null
