#!/usr/bin/env bash
# Installs everything cdpr-tune needs to build, test and run: Debian 12 packages, and the dashboard's
# npm packages (web/package-lock.json).
# Idempotent: apt-get skips what is already installed. Used by the README commands and by .ci/run.
set -euo pipefail
packages=(
  g++ cmake make ninja-build pkg-config python3   # python3: scripts/ that regenerate results/; ninja: the builds
  libeigen3-dev          # fixed-size linear algebra (cable geometry, tension distribution)
  libomp-dev             # OpenMP runtime headers (g++ ships libgomp; this keeps clang builds working too)
  libnlopt-cxx-dev       # NLopt baselines (crs2, direct, isres, esch, mlsl, sbplx, bobyqa)
  libpagmo-dev           # pagmo2 baselines (pso, cmaes, de, sade, abc, gwo)
  libcpp-httplib-dev     # HTTP service
  libsqlite3-dev         # the service's embedded job store
  curl                   # the README's example requests
  nlohmann-json3-dev     # the job document and every JSON output
  libgtest-dev           # unit tests
  libglpk-dev            # tests: the linear program the workspace margin is checked against
  libmujoco-dev          # tests: MuJoCo, the independent engine the rigid platform (model.md §9) is checked against
  libbenchmark-dev       # benchmarks/
  clang libclang-rt-14-dev  # libFuzzer and its sanitizer runtimes (scripts/fuzz.sh)
  chromium               # the dashboard's browser tests (web/tests/, driven by playwright-core)
  openmpi-bin libopenmpi-dev  # batches across MPI ranks (distributed/; optional at configure time)
  nginx openssl          # the deployment front (scripts/front.sh: TLS, limits per client) and its test
)
# Node.js and npm build the dashboard (web/) from the npm registry's packages; this kind of machine
# has them. Elsewhere, Debian's own.
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# playwright-core 1.66 needs Node.js >= 20 (Debian 12's own nodejs is 18: say so rather than fail later).
node -e 'process.exit(+process.versions.node.split(".")[0] >= 20 ? 0 : 1)' ||
  { echo "install-deps: the dashboard's tests need Node.js >= 20, found $(node --version)" >&2; exit 1; }
# The dashboard's packages, exactly as web/package-lock.json pins them (no scripts run: esbuild's
# binary comes as its platform package).
(cd "$(dirname "$0")/../web" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error)
