#!/usr/bin/env python3
"""Regenerates results/comparison-test-functions.md and results/comparison-paper-scenario.md by
running `cdpr-tune compare`.

usage:
  scripts/comparison.py functions [--seeds 30] [--jobs 2]
  scripts/comparison.py paper [--population 100 --iterations 250 --seeds 10] [--only NAME,...] [--render]
`functions` runs its jobs in parallel, one thread each. `paper` runs one compare job at a time on
every core (the evaluation broker gathers all 16 algorithms' runs into the kernel's lanes), saves each
job's result as comparison-paper-scenario/NAME/result.json and prints the page; --only runs some of
the jobs, --render only prints the page from the saved results. The defaults are the issue's
settings; results/ says which were used.
"""
import argparse
import concurrent.futures as cf
import json
import os
import statistics
import subprocess
import sys

BIN = os.environ.get("CDPR_TUNE", "build/cdpr-tune")
# Every single-objective algorithm the binary offers, from its registry (`cdpr-tune algorithms
# --details`: name, library, checkpoints, objectives, description), not from a copy.
_REGISTRY = subprocess.run([BIN, "algorithms", "--details"], capture_output=True, text=True, check=True).stdout
ALGORITHMS = ",".join(line.split("\t")[0] for line in _REGISTRY.splitlines() if line.split("\t")[3] == "single-objective")
# (name, upper bound, shift): shift = 0.2·ub moves every optimum off the origin (DA's Lévy flight is
# biased toward 0), except schwefel, whose optimum (420.97 per coordinate) would leave the box.
FUNCTIONS = [("sphere", 100), ("schwefel_2_22", 10), ("schwefel_1_2", 100), ("schwefel_2_21", 100),
             ("rosenbrock", 30), ("step", 100), ("quartic", 1.28), ("schwefel", 500), ("rastrigin", 5.12),
             ("ackley", 32), ("griewank", 600), ("penalized_1", 50), ("penalized_2", 50)]
# The DA paper's Table 1 (dragonfly.md): mean (std) of DA, 10-D, 30 agents × 500 iterations, 30 runs.
PAPER = {"sphere": (2.85e-18, 7.16e-18), "rosenbrock": (7.60, 6.79), "rastrigin": (16.0, 9.48),
         "ackley": (0.231, 0.487), "griewank": (0.193, 0.0735)}


def compare(doc, seeds, out_dir=None):
    cmd = [BIN, "compare", "-", "--algorithms", ALGORITHMS, "--seeds", str(seeds)]
    if out_dir:
        cmd += ["--out", out_dir]
    p = subprocess.run(cmd, input=json.dumps(doc), capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def fmt(v):
    return "—" if v is None else f"{v:.3g}"


def functions(args):
    docs = []
    for name, ub in FUNCTIONS:
        shift = 0.0 if name == "schwefel" else 0.2 * ub
        docs.append((name, shift, {"problem": {"type": "function", "name": name, "dim": 10, "shift": shift},
                                   "optimizer": {"population": 30, "iterations": 500, "seed": 1, "threads": 1}}))
    with cf.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda d: compare(d[2], args.seeds), docs))
    algos = ALGORITHMS.split(",")
    print(f"Command: `python3 scripts/comparison.py functions --seeds {args.seeds} --jobs {args.jobs}`.\n")
    print("### Median final cost over the seeds (budget 15 000 evaluations)\n")
    print("| function | shift | " + " | ".join(algos) + " |")
    print("|---|---|" + "---|" * len(algos))
    for (name, shift, _), res in zip(docs, results):
        rows = {r["algorithm"]: r for r in res["algorithms"]}
        best = min(rows[a]["median"] for a in algos if rows[a]["median"] is not None)
        cells = [("**" + fmt(rows[a]["median"]) + "**") if rows[a]["median"] == best else fmt(rows[a]["median"]) for a in algos]
        print(f"| {name} | {shift:g} | " + " | ".join(cells) + " |")
    print("\n### Two-sided Mann–Whitney p-value of each baseline against DA (final costs; costs within 1e-9 relative count as ties)\n")
    print("| function | " + " | ".join(algos[1:]) + " |")
    print("|---|" + "---|" * (len(algos) - 1))
    for (name, _, _), res in zip(docs, results):
        rows = {r["algorithm"]: r for r in res["algorithms"]}
        print(f"| {name} | " + " | ".join(fmt(rows[a]["p_value_vs_da"]) for a in algos[1:]) + " |")
    print("\n### Our DA beside the DA paper's Table 1 (mean (std) over the seeds)\n")
    print("| function | paper: mean (std) | ours: mean (std) | ours: median | failed runs |")
    print("|---|---|---|---|---|")
    for (name, _, _), res in zip(docs, results):
        da = next(r for r in res["algorithms"] if r["algorithm"] == "da")
        costs = [c for c in da["final_costs"] if c is not None]
        paper = PAPER.get(name)
        paper_cell = f"{paper[0]:.3g} ({paper[1]:.3g})" if paper else "—"
        print(f"| {name} | {paper_cell} | {statistics.mean(costs):.3g} ({statistics.stdev(costs):.3g}) | "
              f"{da['median']:.3g} | {len(da['failures'])} |")
    fails = [(name, r["algorithm"], f) for (name, _, _), res in zip(docs, results) for r in res["algorithms"] for f in r["failures"]]
    print(f"\nFailed runs in all: {len(fails)}" + "".join(f"\n- {n} / {a} / seed {f['seed']}: {f['reason']}" for n, a, f in fails))


def paper_jobs(args):
    opt = {"population": args.population, "iterations": args.iterations, "seed": 1, "threads": 0}
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "..", "examples", "realistic-lab-cdpr.json")) as f:
        realistic = json.load(f)
    realistic["optimizer"] = opt
    return [("scenario-one", "scenario one (cables)", {"optimizer": opt}),
            ("robust-ensemble", "scenario one + two (cables, mean ITAE)",
             {"scenarios": [{"name": "nominal"}, {"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}],
              "optimizer": opt}),
            ("realistic", "the realistic lab CDPR (examples/realistic-lab-cdpr.json: noise, quantisation, "
             "differenced velocity, 2-period delay, motor lag, constraints; scenarios one and two)", realistic),
            # The same at a tenth of the iterations: what a shorter budget changes (render_budget_change).
            ("realistic-tenth", "the realistic lab CDPR at a tenth of the iterations",
             dict(realistic, optimizer=dict(opt, iterations=max(1, args.iterations // 10))))]


def fine(v):
    """A median or cost to 7 digits (the optima differ in the 5th), or — where there is none."""
    return "—" if v is None else f"{v:.7g}"


def by_median(rows):
    """The algorithms' rows best median first, those with none last."""
    return sorted(rows, key=lambda r: (r["median"] is None, r["median"] or 0))


def render_budget_change(base):
    """The realistic example's ranking at the full budget beside the one at a tenth of it."""
    runs = {}
    for name in ("realistic", "realistic-tenth"):
        path = os.path.join(base, name, "result.json")
        if not os.path.exists(path):
            return
        with open(path) as f:
            runs[name] = {r["algorithm"]: r for r in json.load(f)["algorithms"]}
    rank = {name: {r["algorithm"]: i + 1 for i, r in enumerate(by_median(rs.values()))} for name, rs in runs.items()}
    full, tenth = runs["realistic"], runs["realistic-tenth"]
    print("### the realistic lab CDPR: the full budget against a tenth of it\n")
    print("From the two jobs above (`realistic` and `realistic-tenth`, the same document and seeds, separate runs). "
          "Change: the median at the full budget relative to the one at a tenth.\n")
    print("| algorithm | rank, full | median, full | rank, tenth | median, tenth | change | p vs DA, full | p vs DA, tenth |")
    print("|---|---|---|---|---|---|---|---|")
    for a in sorted(full, key=lambda a: rank["realistic"][a]):
        m1, m0 = full[a]["median"], tenth[a]["median"] if a in tenth else None
        change = "—" if m1 is None or not m0 else f"{(m1 - m0) / m0:+.2%}"
        print(f"| {a} | {rank['realistic'][a]} | {fine(m1)} | {rank['realistic-tenth'].get(a, '—')} | "
              f"{fine(m0)} | {change} | {fmt(full[a]['p_value_vs_da'])} | "
              f"{fmt(tenth[a]['p_value_vs_da']) if a in tenth else '—'} |")
    print()


def paper(args):
    jobs = paper_jobs(args)
    base = os.path.join(args.out, "comparison-paper-scenario")
    only = set(args.only.split(",")) if args.only else {name for name, _, _ in jobs}
    if not args.render:
        for name, _, doc in jobs:
            if name not in only:
                continue
            res = compare(doc, args.seeds, os.path.join(base, name))
            res["command"] = (f"python3 scripts/comparison.py paper --population {args.population} "
                              f"--iterations {args.iterations} --seeds {args.seeds} --only {name}")
            with open(os.path.join(base, name, "result.json"), "w") as f:
                json.dump(res, f, indent=1)
            print(f"{name}: {res['wall_s']:.0f} s, lane occupancy {res['lanes']['occupancy']:.3f}", file=sys.stderr)
    for name, label, _ in jobs:
        path = os.path.join(base, name, "result.json")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            res = json.load(f)
        lanes = res["lanes"]
        print(f"### {label}\n")
        print(f"Command: `{res['command']}`. Budget {res['budget']} evaluations per run, {len(res['seeds'])} seeds; "
              f"wall time of the whole job {res['wall_s'] / 60:.1f} min on {res['threads']} threads, "
              f"{res['concurrency']} runs at a time, {lanes['evaluations']:,} rollouts in {lanes['chunks']:,} "
              f"8-lane chunks (lane occupancy {lanes['occupancy']:.3f}).\n")
        print(f"Plot: [comparison-paper-scenario/{name}/convergence.svg](comparison-paper-scenario/{name}/convergence.svg); "
              f"table, per-seed curves: `comparison-paper-scenario/{name}/`.\n")
        # No per-run wall time: the runs share the lanes (up to `concurrency` at once), so a run's
        # elapsed time says how long it waited beside the others, not what it cost.
        print("| algorithm | median cost | IQR | min | max | p vs DA | median evaluations | failed runs |")
        print("|---|---|---|---|---|---|---|---|")
        for r in by_median(res["algorithms"]):
            evals = [e for e in r["evaluations"] if e is not None]
            print(f"| {r['algorithm']} | {fine(r['median'])} | {fmt(r['iqr'])} | {fine(r['min'])} | {fine(r['max'])} | "
                  f"{fmt(r['p_value_vs_da'])} | {statistics.median(evals) if evals else float('nan'):.0f} | "
                  f"{len(r['failures'])} |")
        print()
    render_budget_change(base)


ap = argparse.ArgumentParser()
ap.add_argument("what", choices=["functions", "paper"])
ap.add_argument("--seeds", type=int)
ap.add_argument("--population", type=int, default=100)
ap.add_argument("--iterations", type=int, default=250)
ap.add_argument("--jobs", type=int, default=2)
ap.add_argument("--out", default="results")
ap.add_argument("--only", help="paper: the jobs to run (scenario-one, robust-ensemble, realistic, realistic-tenth)")
ap.add_argument("--render", action="store_true", help="paper: print the page from the saved results only")
a = ap.parse_args()
if a.seeds is None:
    a.seeds = 30 if a.what == "functions" else 10
functions(a) if a.what == "functions" else paper(a)
