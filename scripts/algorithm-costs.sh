#!/usr/bin/env bash
# Measures what each optimizer costs besides its evaluations: wall time and peak RSS of one thread on
# a problem whose evaluations are nearly free (sphere; NSGA-II on a 10-step rollout), at sizes where
# the dominant term shows. The constants of the registry's cost model (OwnCost, optimizer/
# algorithms.cpp) are pessimistic fits of these numbers; rerun after changing an algorithm.
#   bash scripts/algorithm-costs.sh [build/cdpr-tune]
set -euo pipefail
bin="${1:-build/cdpr-tune}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
run() {  # name document
  echo "$2" >"$tmp/job.json"
  /usr/bin/time -f "%e %M" "$bin" optimize "$tmp/job.json" 2>"$tmp/time" >/dev/null
  read -r seconds kb <"$tmp/time"
  printf '%-52s %8s s %8s MB\n' "$1" "$seconds" "$((kb / 1024))"
}
sphere() {  # algorithm dim population evaluations
  run "$1 d=$2 P=$3 evaluations=$4" \
    "{\"problem\":{\"type\":\"function\",\"name\":\"sphere\",\"dim\":$2},\"optimizer\":{\"algorithm\":\"$1\",\"population\":$3,\"max_evaluations\":$4,\"threads\":1}}"
}
for d in 10 100; do
  for a in random crs2 direct direct_l isres esch mlsl sbplx bobyqa pso de sade abc gwo; do sphere "$a" "$d" 20 100000; done
done
sphere direct 10 20 400000
sphere mlsl 10 20 400000
sphere da 10 1000 20000
sphere da 10 2000 40000
sphere da 100 1000 20000
sphere cmaes 200 8 400
sphere cmaes 400 8 400
sphere cmaes 200 64 3200
for p in 1000 2000 4000; do  # NSGA-II: the initial population and one generation
  run "nsga2 P=$p one generation" \
    "{\"simulation\":{\"duration\":0.01},\"optimizer\":{\"algorithm\":\"nsga2\",\"objectives\":[\"itae\",\"iae\"],\"population\":$p,\"max_evaluations\":$((2 * p)),\"threads\":1}}"
done
