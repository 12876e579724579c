#!/usr/bin/env bash
# Both sanitizer trees, one after the other (scripts/asan-build.sh, then scripts/tsan-build.sh), for
# scripts/test.sh to run in the background at idle priority while the Release suite runs. For each
# tree, in DIR: NAME.log (its output), NAME.seconds (its wall time) and, last, NAME.rc (its exit
# status), which scripts/sanitize.sh waits for.
set -uo pipefail
cd "$(dirname "$0")/.."
dir=$1
for tree in asan tsan; do
  t0=$SECONDS
  bash "scripts/$tree-build.sh" >"$dir/$tree.log" 2>&1
  rc=$?
  echo $((SECONDS - t0)) >"$dir/$tree.seconds"
  echo "$rc" >"$dir/$tree.rc.part" && mv "$dir/$tree.rc.part" "$dir/$tree.rc"
done
