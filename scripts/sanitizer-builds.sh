#!/usr/bin/env bash
# Usage: sanitizer-builds.sh DIR TREE... — the named sanitizer trees (asan: scripts/asan-build.sh,
# tsan: scripts/tsan-build.sh), one after the other, for scripts/test.sh to run in the background at
# idle priority while the Release suite runs. For each tree, in DIR: NAME.queued (the caller writes it
# too, before it starts this), then NAME.log (its output), NAME.seconds (its wall time) and, last,
# NAME.rc (its exit status), which scripts/sanitize.sh waits for.
set -uo pipefail
cd "$(dirname "$0")/.."
dir=$1
shift
for tree in "$@"; do touch "$dir/$tree.queued"; done
# Stopped early (a signal, a full disk): every tree without a status gets one, so no one waits forever.
trap 'for t in "$@"; do [ -e "$dir/$t.rc" ] || echo 1 >"$dir/$t.rc"; done' EXIT
for tree in "$@"; do
  t0=$SECONDS
  bash "scripts/$tree-build.sh" >"$dir/$tree.log" 2>&1
  rc=$?
  echo $((SECONDS - t0)) >"$dir/$tree.seconds"
  echo "$rc" >"$dir/$tree.rc.part" && mv "$dir/$tree.rc.part" "$dir/$tree.rc"
done
