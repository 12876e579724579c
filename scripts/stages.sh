# Sourced by scripts/test.sh, sanitize.sh and fuzz.sh: `stage NAME COMMAND...` runs a command and
# notes its wall time; the script that started the run (the first to source this) prints every
# stage's time and the total at its end, pass or fail.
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
