# Sourced by scripts/test.sh, sanitize.sh and fuzz.sh: `stage NAME COMMAND...` runs a command and
# notes its wall time; the script that started the run (the first to source this) prints every
# stage's time and the total at its end, pass or fail (a build done in the background overlaps the
# stages beside it, so the times add up to more than the total).
if [ -z "${CDPR_STAGE_LOG:-}" ]; then
  CDPR_STAGE_LOG="$(mktemp)"
  export CDPR_STAGE_LOG
  cdpr_stages_started=$SECONDS
  stage_report() {
    local rc=$?
    echo
    echo "stage times (wall, $(nproc) cores):"
    awk -F'\t' '{ printf "  %-44s %5d s\n", $1, $2 }' "$CDPR_STAGE_LOG"
    printf '  %-44s %5d s\n' "total" $((SECONDS - cdpr_stages_started))
    rm -f "$CDPR_STAGE_LOG"
    if [ -n "${cdpr_background_pid:-}" ]; then  # a run that stops early stops its background builds too
      local queued                                # (only while one is unfinished: its pid is still ours)
      for queued in "$CDPR_SANITIZER_BUILDS"/*.queued; do
        [ -e "${queued%.queued}.rc" ] && continue
        kill -- "-$cdpr_background_pid" 2>/dev/null || kill "$cdpr_background_pid" 2>/dev/null || true
        break
      done
      rm -rf "$CDPR_SANITIZER_BUILDS"
    fi
    return $rc
  }
  trap stage_report EXIT
fi
stage() {
  local name=$1 t0=$SECONDS
  shift
  "$@"
  printf '%s\t%d\n' "$name" $((SECONDS - t0)) >>"$CDPR_STAGE_LOG"
}

# `start_sanitizer_builds TREE...` (scripts/test.sh): builds those sanitizer trees in the background
# (scripts/sanitizer-builds.sh), in its own process group, at idle priority: SCHED_IDLE runs it only
# on CPU time that nothing else wants and gives way to any other process the moment it wakes (nice 19
# where SCHED_IDLE is refused). The Release suite's servers, browser, MPI ranks and slow clients
# leave most of a core idle (results/reliability.md, "CI time"); a build takes that time instead of
# its own stage. CDPR_SANITIZER_BUILDS names the directory scripts/sanitize.sh waits on.
start_sanitizer_builds() {
  CDPR_SANITIZER_BUILDS="$(mktemp -d)"
  export CDPR_SANITIZER_BUILDS
  local idle=(nice -n 19) tree
  chrt --idle 0 true 2>/dev/null && idle=(chrt --idle 0)
  for tree in "$@"; do touch "$CDPR_SANITIZER_BUILDS/$tree.queued"; done  # before sanitize.sh can look
  setsid "${idle[@]}" bash scripts/sanitizer-builds.sh "$CDPR_SANITIZER_BUILDS" "$@" </dev/null &
  cdpr_background_pid=$!
  export CDPR_SANITIZER_BUILDS_PID=$cdpr_background_pid
}
# `sanitizer_tree asan|tsan LABEL`: the tree ready to test. Built here, or, where the run queued it
# in the background, waited for (its build time and the wait are each noted as a stage).
sanitizer_tree() {
  local tree=$1 label=$2 dir=${CDPR_SANITIZER_BUILDS:-} t0=$SECONDS
  if [ -z "$dir" ] || [ ! -e "$dir/$tree.queued" ]; then
    stage "$label: configure and build" bash "scripts/$tree-build.sh"
    return
  fi
  while [ ! -e "$dir/$tree.rc" ]; do
    if ! kill -0 "${CDPR_SANITIZER_BUILDS_PID:-0}" 2>/dev/null && [ ! -e "$dir/$tree.rc" ]; then
      tail -n 80 "$dir/$tree.log" 2>/dev/null || true
      echo "$label: the background build stopped before it finished (scripts/sanitizer-builds.sh)" >&2
      return 1
    fi
    sleep 1
  done
  printf '%s\t%d\n' "$label: configure and build (background)" "$(cat "$dir/$tree.seconds" 2>/dev/null || echo 0)" >>"$CDPR_STAGE_LOG"
  printf '%s\t%d\n' "$label: waiting for that build" $((SECONDS - t0)) >>"$CDPR_STAGE_LOG"
  if [ "$(cat "$dir/$tree.rc")" != 0 ]; then
    tail -n 80 "$dir/$tree.log"
    echo "$label: the build failed (scripts/$tree-build.sh)" >&2
    return 1
  fi
}
