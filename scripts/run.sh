#!/usr/bin/env bash
# Installs the dependencies, builds (Release) and starts the main job: the HTTP job service on
# 127.0.0.1:8080 with its store in ./var (Ctrl-C stops it; jobs survive and resume on the next start).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
exec build/cdpr-tune serve --listen "${CDPR_LISTEN:-127.0.0.1:8080}" --data-dir "${CDPR_DATA_DIR:-./var}" "$@"
