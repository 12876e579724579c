#!/usr/bin/env bash
# Installs, builds and starts cdpr-tune as a deployment on a network would run it: the service on
# loopback with a bearer token, and Debian's nginx in front of it (scripts/front.sh: TLS with a
# self-signed certificate made on the first start, limits per client, slow-client timeouts, events
# unbuffered, --max-body mirrored). Ctrl-C or SIGTERM stops both; jobs resume on the next start.
#   CDPR_FRONT_LISTEN (default 0.0.0.0:8443)  where clients connect (https)
#   CDPR_DATA_DIR     (default ./var)         the store, the token (token) and the front's files (front/)
#   further settings: scripts/front.sh; `serve` flags: append them to this command
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
data="${CDPR_DATA_DIR:-./var}"
mkdir -p "$data"
if [ ! -s "$data/token" ]; then
  (umask 077 && head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$data/token")
  echo "deploy: made a bearer token in $data/token"
fi
upstream="127.0.0.1:${CDPR_SERVICE_PORT:-8080}"
max_body=1048576  # the service's default, or its --max-body among the flags: the front mirrors it
prev=""
for a in "$@"; do
  [ "$prev" = "--max-body" ] && max_body="$a"
  prev="$a"
done
build/cdpr-tune serve --listen "$upstream" --data-dir "$data" --token-file "$data/token" "$@" &
service=$!
trap 'set +e; kill "$service" ${front:+"$front"} 2>/dev/null; wait' INT TERM EXIT
CDPR_UPSTREAM="$upstream" CDPR_FRONT_DIR="$data/front" CDPR_MAX_BODY="$max_body" bash scripts/front.sh &
front=$!
wait -n "$service" "$front"
