#!/usr/bin/env bash
# Interleaved A/B of benchmarks/rollout_benchmark.cpp: OLD (a commit, built in a worktree with this
# tree's benchmark file, so both sides run the same benchmarks) against this tree's build, ROUNDS
# rounds of old-then-new, pinned to one core; prints each benchmark's medians and new / old.
#
# usage: scripts/ab-bench.sh OLD_COMMIT 'FILTER' [ROUNDS=7] [CORE=1]
#   e.g. scripts/ab-bench.sh 913dff2 'BM_PlatformRollout|BM_BatchedRollout/afsc_cables/8$'
# Needs `bash scripts/build.sh` (or build/ with cdpr_benchmarks) first; the old side builds in
# ${AB_DIR:-/tmp/cdpr-ab}/old (≈ 5 min on two cores the first time).
set -euo pipefail
old=${1:?old commit}
filter=${2:?benchmark filter}
rounds=${3:-7}
core=${4:-1}
here=$(cd "$(dirname "$0")/.." && pwd)
dir=${AB_DIR:-/tmp/cdpr-ab}
mkdir -p "$dir"
if [ ! -d "$dir/old" ]; then git -C "$here" worktree add -q --detach "$dir/old" "$old"; fi
git -C "$dir/old" checkout -q -f --detach "$old"  # -f: the last run left its copy of the benchmark file
cp "$here/benchmarks/rollout_benchmark.cpp" "$dir/old/benchmarks/rollout_benchmark.cpp"
cmake -S "$dir/old" -B "$dir/old/build" -DCMAKE_BUILD_TYPE=Release > "$dir/old-cmake.log"
cmake --build "$dir/old/build" -j2 --target cdpr_benchmarks > "$dir/old-build.log"
cmake --build "$here/build" -j2 --target cdpr_benchmarks > "$dir/new-build.log"
rm -f "$dir"/old-*.json "$dir"/new-*.json
for r in $(seq 1 "$rounds"); do
  for side in old new; do
    bin="$here/build/benchmarks/cdpr_benchmarks"
    [ "$side" = old ] && bin="$dir/old/build/benchmarks/cdpr_benchmarks"
    taskset -c "$core" "$bin" --benchmark_filter="$filter" --benchmark_min_time=0.5 --benchmark_format=json \
      > "$dir/$side-$r.json" 2>/dev/null
  done
done
python3 - "$dir" <<'EOF'
import glob, json, statistics, sys
d = sys.argv[1]
times = {}
for side in ("old", "new"):
    for f in sorted(glob.glob(f"{d}/{side}-*.json")):
        for b in json.load(open(f))["benchmarks"]:
            times.setdefault(b["name"], {}).setdefault(side, []).append(b["real_time"])
print(f"{'benchmark':44s} {'old (ms)':>9s} {'new (ms)':>9s} {'new/old':>8s}")
for name, t in times.items():
    o, n = statistics.median(t["old"]), statistics.median(t["new"])
    print(f"{name:44s} {o:9.2f} {n:9.2f} {n / o:8.3f}")
EOF
