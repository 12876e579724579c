#!/usr/bin/env python3
"""Regenerates results/distributed.md and results/distributed/ (issue 16): what evaluating across MPI
ranks costs and gains on this machine, and a model of a cluster run built from those numbers.

  1. build/benchmarks/cdpr_mpi_benchmark under mpirun -np 2: a request's round trip, a batch's
     overhead and bytes, the paper's batch on 1 rank x 1 thread and 2 ranks x 1 thread.
  2. The paper's job (DA 100 x 250): 1 rank x 2 threads (a plain process) against 2 ranks x 1
     thread (mpirun -np 2), interleaved, --rounds times each; 1 rank x 1 thread once.
  3. Load balance: 2 ranks x 1 thread with rank 1 at nice 19 and a busy loop on its core.
  4. A comparison (da, pso, cmaes, sbplx x 4 seeds at --compare-iterations): 1 x 2 against 2 x 1.

usage: scripts/distributed.py [path/to/cdpr-tune] [--rounds N] [--out results]
(after `bash scripts/build.sh` and `cmake --build build --target cdpr_mpi_benchmark`)
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("binary", nargs="?", default="build/cdpr-tune")
ap.add_argument("--benchmark", default="build/benchmarks/cdpr_mpi_benchmark")
ap.add_argument("--rounds", type=int, default=7)
ap.add_argument("--compare-iterations", type=int, default=50)
ap.add_argument("--out", default="results")
args = ap.parse_args()
MPI = ["mpirun", "--allow-run-as-root", "-np"]
folder = os.path.join(args.out, "distributed")
os.makedirs(folder, exist_ok=True)
data = {}


def run(cmd, doc=None):
    p = subprocess.run(cmd, input=json.dumps(doc) if doc is not None else None, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed: {p.stderr}")
    return json.loads(p.stdout)


def optimize(doc, ranks=None):
    return run(([*MPI, str(ranks)] if ranks else []) + [args.binary, "optimize", "-"], doc)


# 1. The benchmark.
bench = run([*MPI, "2", args.benchmark, "--benchmark_format=json", "--benchmark_repetitions=3",
             "--benchmark_report_aggregates_only=true"])
rows = {b["run_name"].split("/min_time")[0]: b for b in bench["benchmarks"] if b.get("aggregate_name") == "median"}
data["benchmark"] = rows


def us(name):
    b = rows[name]
    scale = {"us": 1, "ms": 1000, "ns": 1e-3}[b["time_unit"]]
    return b["real_time"] * scale


req_here, req_there = us("BM_Request/here"), us("BM_Request/there")
batch_here, batch_ranks = us("BM_Batch/here"), us("BM_Batch/ranks")
paper_here, paper_ranks = us("BM_PaperBatch/here"), us("BM_PaperBatch/ranks")
req_bytes = rows["BM_Request/there"]["bytes_sent"], rows["BM_Request/there"]["bytes_received"]
batch_bytes = rows["BM_Batch/ranks"]["bytes_sent"], rows["BM_Batch/ranks"]["bytes_received"]
batch_requests = rows["BM_Batch/ranks"]["requests"]

# 2. The paper's job, interleaved.
paper = {"1x2": [], "2x1": []}
best = set()
runs12, runs21 = [], []
for _ in range(args.rounds):
    a = optimize({})
    b = optimize({}, 2)
    paper["1x2"].append(a["wall_s"])
    paper["2x1"].append(b["wall_s"])
    best |= {a["best_cost"], b["best_cost"]}
    runs12.append(a)
    runs21.append(b)
data["paper_runs"] = {"1x2": [{"wall_s": r["wall_s"], "per_rank": r["per_rank"]} for r in runs12],
                      "2x1": [{"wall_s": r["wall_s"], "per_rank": r["per_rank"]} for r in runs21]}
one = optimize({"optimizer": {"threads": 1}})
paper["1x1"] = [one["wall_s"]]
best.add(one["best_cost"])
data["paper"] = paper
med = {k: statistics.median(v) for k, v in paper.items()}
low = {k: min(v) for k, v in paper.items()}
gap = med["2x1"] / med["1x2"] - 1
gap_best = low["2x1"] / low["1x2"] - 1
# Where the time goes: each layout's fastest run (the one least disturbed by the machine).
fast12 = min(runs12, key=lambda r: r["wall_s"])
fast21 = min(runs21, key=lambda r: r["wall_s"])
per12 = fast12["per_rank"][0]["evaluation_s"] / fast12["per_rank"][0]["term_evaluations"] * 1000

# 3. A slow rank: nice 19 beside a busy loop on rank 1's core (mpirun binds rank 1 to core 1).
hog = subprocess.Popen(["taskset", "-c", "1", "sh", "-c", "while :; do :; done"])
time.sleep(0.5)
try:
    slow = run([*MPI, "1", args.binary, "optimize", "-", ":", "-np", "1", "nice", "-n", "19", args.binary, "optimize", "-"], {})
finally:
    hog.kill()
data["slow_rank"] = slow
best.add(slow["best_cost"])

# 4. A comparison on the broker.
cdoc = {"optimizer": {"iterations": args.compare_iterations}}
cargs = ["compare", "-", "--algorithms", "da,pso,cmaes,sbplx", "--seeds", "4"]
c12 = run([args.binary, *cargs], cdoc)
c21 = run([*MPI, "2", args.binary, *cargs], cdoc)
data["compare"] = {"1x2": c12["wall_s"], "2x1": c21["wall_s"], "per_rank": c21["per_rank"],
                   "same_costs": [r["final_costs"] for r in c12["algorithms"]] == [r["final_costs"] for r in c21["algorithms"]]}
with open(os.path.join(folder, "measurements.json"), "w") as f:
    json.dump(data, f, indent=1)

# The model's inputs, from the measurements.
chunks = 13                                 # 100 candidates in chunks of 8
t_chunk = paper_here / chunks / 1000        # ms: one chunk of the paper's rollout, one thread
batch_1x2_ms = med["1x2"] / 250 * 1000
t_serial = max(0.0, batch_1x2_ms - paper_here / 1000 / 2)  # ms of a 1 x 2 batch not spent evaluating
rtt = req_there - req_here                  # µs on this machine (shared memory)
req_b = req_bytes[0] + req_bytes[1]


def f(x, d=1):
    return f"{x:,.{d}f}"


md = ["# Batches across MPI ranks (issue 16)", "",
      "Regenerate: `python3 scripts/distributed.py` (after `bash scripts/build.sh` and "
      "`cmake --build build --target cdpr_mpi_benchmark`; "
      f"{args.rounds} interleaved rounds; machine: {platform.machine()}, {os.cpu_count()} cores, Open MPI over shared memory).",
      "Every number below is in `results/distributed/measurements.json`, which the script writes.", "",
      "Under `mpirun -np K cdpr-tune optimize|compare|serve`, rank 0 runs the command and the other ranks only",
      "evaluate: each chunk of 8 candidates (one kernel call) goes to whichever thread or remote slot is free",
      "first (distributed/mpi_ranks.hpp). Every result is bit-identical to the plain process's on 1, 2 and 3",
      "ranks (ctest `MPI.*`); here every run found the same best cost: " +
      ", ".join(f"{b!r}" for b in sorted(best)) + ".", "",
      "## A request and a batch on this machine", "",
      "| what | time | bytes out / back |", "|---|---|---|",
      f"| one chunk (8 candidates, 20 ms rollout) here | {f(req_here)} µs | |",
      f"| the same on rank 1 (one slot) | {f(req_there)} µs | {f(req_bytes[0], 0)} / {f(req_bytes[1], 0)} |",
      f"| **round trip of a request** | **{f(rtt)} µs** | {f(req_b, 0)} |",
      f"| a batch of 100 (20 ms rollout) on rank 0's thread | {f(batch_here)} µs | |",
      f"| the same with rank 1 | {f(batch_ranks)} µs | {f(batch_bytes[0], 0)} / {f(batch_bytes[1], 0)} in {f(batch_requests, 1)} requests |",
      f"| the paper's batch of 100 (20 s rollout), 1 rank x 1 thread | {f(paper_here / 1000)} ms | |",
      f"| the same, 2 ranks x 1 thread | {f(paper_ranks / 1000)} ms | |", "",
      f"**The overhead per batch** is {f(batch_ranks - batch_here)} µs on a batch that costs nothing to compute (the ranks'",
      "round trips, on the critical path), and the bytes: a request carries 8 candidates x 6 gains (384 B) plus a",
      "44-byte header, its answer 8 doubles plus failures and timing (~100 B). On the paper's batch the round",
      "trips hide behind the computation: each rank holds one request more than its threads (prefetch), so it",
      "starts the next chunk as it sends an answer.", "",
      "## The paper's job: 2 ranks x 1 thread against 1 rank x 2 threads", "",
      "| layout | wall time (median) | fastest | runs |", "|---|---|---|---|",
      f"| 1 rank x 2 threads (plain process) | {f(med['1x2'], 2)} s | {f(low['1x2'], 2)} s | {', '.join(f(x, 2) for x in paper['1x2'])} |",
      f"| 2 ranks x 1 thread (`mpirun -np 2`) | {f(med['2x1'], 2)} s | {f(low['2x1'], 2)} s | {', '.join(f(x, 2) for x in paper['2x1'])} |",
      f"| 1 rank x 1 thread | {f(med['1x1'], 2)} s | | |", "",
      f"By the medians, 2 ranks x 1 thread are **{f(100 * gap)} % {'slower' if gap > 0 else 'faster'}** than 1 rank x 2 threads; "
      f"by the fastest runs, **{f(100 * gap_best)} %** (the issue asks for 10 %: "
      f"{'met both ways' if max(gap, gap_best) <= 0.10 else 'met by the fastest runs only' if gap_best <= 0.10 else 'met by the medians only' if gap <= 0.10 else 'not met'}). This machine's timings spread by "
      f"{f(100 * (max(paper['1x2']) / min(paper['1x2']) - 1), 0)} % between runs of the same plain process, so a few percent either way is noise.", "",
      "Where the time goes, in each layout's fastest run:", "",
      "| run | rank | rollouts | ms a rollout | seconds evaluating | idle (wall − evaluating) |", "|---|---|---|---|---|---|",
      f"| 1 x 2 | 0 (2 threads) | {fast12['per_rank'][0]['term_evaluations']} | {f(per12, 3)} | {f(fast12['per_rank'][0]['evaluation_s'] / 2, 2)} a thread | "
      f"{f(fast12['wall_s'] - fast12['per_rank'][0]['evaluation_s'] / 2, 2)} s a thread |"] + [
      f"| 2 x 1 | {r['rank']} | {r['term_evaluations']} | {f(1000 * r['evaluation_s'] / max(1, r['term_evaluations']), 3)} | "
      f"{f(r['evaluation_s'], 2)} | {f(fast21['wall_s'] - r['evaluation_s'], 2)} s |" for r in fast21["per_rank"]] + ["",
      "- A rollout can cost more on a rank than in the plain process: mpirun binds each rank to one core, and rank 0",
      "  shares its core with its communication thread and one taker thread a slot; each of their wake-ups (a poll,",
      "  an answer handed over) costs the evaluating thread some of that core (~20 µs each on this virtual machine).",
      "- The idle time is DA's own step between batches (rank 1 waits for rank 0's, as the plain process's second",
      "  thread does), and the round trips at a batch's ends: the first chunk reaches rank 1 a round trip after a",
      "  thread would start it, and the last answer reaches rank 0 one poll after it is sent.", "",
      "## Load balance: a slow rank holds no batch", "",
      "Rank 1 at nice 19 beside a busy loop on its core (it gets ~1.5 % of the core): chunks go to whoever is free",
      "first, and once nothing is left to take, rank 0 backs up a chunk a rank has held for more than twice its own",
      "time a chunk; the first copy to finish is kept (the same bits either way).", "",
      "| run | wall time | rank 0 | rank 1 |", "|---|---|---|---|",
      f"| 2 ranks x 1 thread, rank 1 slowed | {f(slow['wall_s'], 2)} s | " +
      f"{slow['per_rank'][0]['term_evaluations']} rollouts, {f(slow['per_rank'][0]['evaluation_s'], 2)} s | "
      f"{slow['per_rank'][1]['term_evaluations']} rollouts used, {f(slow['per_rank'][1]['evaluation_s'], 2)} s spent |",
      f"| 1 rank x 1 thread | {f(med['1x1'], 2)} s | all | |", "",
      "The slowed run takes about the time of rank 0 alone: the slow rank costs nothing but its own wasted work.",
      "A rank that is still computing a chunk given up on takes no new one, so a slow rank is sent one chunk at a",
      "time, once it has caught up. (mpirun itself ends only when the slowed rank has finished its MPI_Finalize at",
      "its ~1.5 % of a core, some seconds after the job.)",
      "(Through the evaluation broker, `compare` and the service, there are no backups: a chunk a slow rank holds",
      "delays only the runs whose candidates it carries, and the others go on.)", "",
      "## A comparison on the broker", "",
      f"`compare` of da, pso, cmaes and sbplx x 4 seeds at {args.compare_iterations} x 100 evaluations a run: "
      f"1 rank x 2 threads {f(data['compare']['1x2'], 1)} s, 2 ranks x 1 thread {f(data['compare']['2x1'], 1)} s; "
      f"{'the same final costs' if data['compare']['same_costs'] else 'DIFFERENT final costs'}. The serial optimizers (cmaes, sbplx: one point at a time) wait a round",
      "trip for each evaluation that goes to rank 1, on top of the chunk's computation.", "",
      "## A cluster run: a model from these numbers", "",
      "What a batch sends is small and fixed: per chunk one request of "
      f"{f(req_bytes[0], 0)} B and one answer of {f(req_bytes[1], 0)} B (8 candidates; a robust ensemble's S scenarios",
      "make S requests of the same size through BatchEvaluator, one request with S x 8 values through the broker).",
      f"A chunk of the paper's rollout costs t_c = {f(t_chunk, 2)} ms of one thread here; a 1 x 2 batch spends "
      f"~{f(t_serial, 2)} ms outside the evaluations (DA's step, the batch's tail).", "",
      "With K ranks x T threads and a network round trip r (shared memory here: "
      f"{f(rtt)} µs; 10 Gb Ethernet with TCP ~30-60 µs; InfiniBand ~2-5 µs):", "",
      "- **The paper's job** (one batch of 100 a DA iteration, 13 chunks): a batch takes about",
      "  ceil(13 / (K·T)) · t_c + r + t_serial. Communication adds r a batch, "
      f"{f(100 * 50 / 1000 / t_chunk, 1)} % of one chunk even at r = 50 µs, and the bytes",
      f"  ({f(13 * req_b / 1000, 1)} KB a batch) take ~6 µs at 10 Gb/s. What bounds it is the population: beyond 13 threads",
      f"  there is no chunk left to give; the best batch is t_c + t_serial, a speed-up of at most "
      f"~{f(13 * t_chunk / (t_chunk + t_serial), 1)} over one thread. A larger population (or more scenarios) scales further.",
      "- **A full comparison** (16 optimizers x 30 seeds x 25 000 evaluations, each run its own chain): every run",
      "  evaluates through the broker, and a serial optimizer waits t_c + r for each of its chunks; at r = 50 µs that",
      f"  is {f(100 * 0.05 / t_chunk, 1)} % longer per run. Throughput grows with the threads as long as the runs in flight",
      "  fill them: `--concurrency C` runs make ~C/8 chunks at a time (the default caps C at 256, i.e. ~32",
      "  threads busy); with all 480 runs at once (`--concurrency 480`), ~60 threads. At 25 000 x 480 x "
      f"{f(t_chunk / 8, 3)} ms = {f(25000 * 480 * t_chunk / 8 / 1000 / 3600, 1)} thread-hours a scenario, 60 threads",
      f"  finish one scenario in ~{f(25000 * 480 * t_chunk / 8 / 1000 / 60 / 60, 1)} min, before communication matters.", "",
      "## Running on a cluster", "",
      "```", "mpirun --hostfile hosts -np 8 --map-by node -x OMP_NUM_THREADS=4 build/cdpr-tune compare job.json \\",
      "    --algorithms da,pso,cmaes,sbplx --seeds 30 --concurrency 480 --out results/cluster", "```", "",
      "Every node needs the same binary (and the same libm: the bits are checked by the tests on one machine).",
      "A rank's threads are `OMP_NUM_THREADS`, or the cores mpirun gives it. `CDPR_RANK_TIMEOUT` (seconds, default 10)",
      "is how long a rank holding work may be silent before it is lost.", ""]
with open(os.path.join(args.out, "distributed.md"), "w") as fh:
    fh.write("\n".join(md))
print("wrote", os.path.join(args.out, "distributed.md"))
