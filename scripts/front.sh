#!/usr/bin/env bash
# Starts Debian's nginx (scripts/install-deps.sh installs it) in front of a running `cdpr-tune serve`:
# TLS with a self-signed certificate made on the first start (replace cert.pem and key.pem in the
# front's folder with your own), limits per client address, slow-client timeouts, Server-Sent Events
# unbuffered, and the service's --max-body mirrored. Runs in the foreground (Ctrl-C or SIGTERM stops
# it). The configuration is scripts/front/nginx.conf.in; settings by environment:
#   CDPR_FRONT_LISTEN  address nginx listens on (TLS)              default 0.0.0.0:8443
#   CDPR_UPSTREAM      the service's --listen                       default 127.0.0.1:8080
#   CDPR_FRONT_DIR     configuration, certificate, logs, pid        default ./var/front
#   CDPR_MAX_BODY      the service's --max-body, bytes              default 1048576
#   CDPR_FRONT_RATE    requests a second per client (burst 4x)      default 20
#   CDPR_FRONT_CONNECTIONS  requests in progress per client         default 64
#   CDPR_FRONT_HOSTNAME     the certificate's name                  default the machine's hostname
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
listen="${CDPR_FRONT_LISTEN:-0.0.0.0:8443}"
upstream="${CDPR_UPSTREAM:-127.0.0.1:8080}"
dir="${CDPR_FRONT_DIR:-./var/front}"
max_body="${CDPR_MAX_BODY:-1048576}"
rate="${CDPR_FRONT_RATE:-20}"
connections="${CDPR_FRONT_CONNECTIONS:-64}"
name="${CDPR_FRONT_HOSTNAME:-$(hostname)}"
command -v nginx >/dev/null || { echo "front: nginx is not installed (bash scripts/install-deps.sh)" >&2; exit 1; }
mkdir -p "$dir/tmp"
dir="$(cd "$dir" && pwd)"
if [ ! -s "$dir/cert.pem" ] || [ ! -s "$dir/key.pem" ]; then
  openssl req -x509 -newkey rsa:2048 -sha256 -days 825 -nodes -keyout "$dir/key.pem" -out "$dir/cert.pem" \
    -subj "/CN=$name" -addext "subjectAltName=DNS:$name,DNS:localhost,IP:127.0.0.1" 2>/dev/null
  chmod 600 "$dir/key.pem"
  echo "front: made a self-signed certificate for $name, localhost and 127.0.0.1 in $dir/cert.pem"
fi
sed -e "s|@DIR@|$dir|g" -e "s|@LISTEN@|$listen|g" -e "s|@UPSTREAM@|$upstream|g" -e "s|@MAX_BODY@|$max_body|g" \
    -e "s|@RATE@|$rate|g" -e "s|@BURST@|$((rate * 4))|g" -e "s|@CONNECTIONS@|$connections|g" \
    "$here/front/nginx.conf.in" >"$dir/nginx.conf"
nginx -t -q -e "$dir/error.log" -p "$dir" -c "$dir/nginx.conf"
echo "front: https://$listen -> http://$upstream (logs in $dir)"
exec nginx -e "$dir/error.log" -p "$dir" -c "$dir/nginx.conf"
