#!/usr/bin/env python3
"""Regenerates results/da-paper-scenario.md and results/da-paper-scenario/: DA 100 × 250 (the
paper's budget) on scenario one (ideal and cable actuation) and on a robust ensemble (scenario one +
scenario two, cables), beside the paper's own gains simulated under the same documents.

usage: scripts/da-paper-scenario.py [path/to/cdpr-tune] [--population N --iterations T]
"""
import csv
import json
import os
import platform
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
import result_args  # noqa: E402
from svgplot import line_plot  # noqa: E402

args = result_args.parse(__doc__)

TWO = {"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}
OPT = {"population": args.population, "iterations": args.iterations, "seed": 1}
JOBS = [
    ("scenario-one-ideal", "scenario one, ideal actuation", {"plant": {"actuation": "ideal"}, "optimizer": OPT}),
    ("scenario-one-cables", "scenario one, cables", {"optimizer": OPT}),
    ("robust-ensemble", "scenario one + two, cables (mean ITAE)",
     {"scenarios": [{"name": "nominal"}, TWO], "optimizer": OPT}),
]
folder = os.path.join(args.out, "da-paper-scenario")
os.makedirs(folder, exist_ok=True)


def run(cmd, doc):
    p = subprocess.run([args.binary] + cmd, input=json.dumps(doc), capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


rows, series = [], []
for name, label, doc in JOBS:
    with open(os.path.join(folder, name + ".json"), "w") as f:
        json.dump(doc, f, indent=2)
    curve_path = os.path.join(folder, name + "-curve.csv")
    result = run(["optimize", "-", "--curve", curve_path], doc)
    with open(os.path.join(folder, name + "-result.json"), "w") as f:
        json.dump(result, f, indent=2)
    paper = run(["simulate", "-"], doc)["scenarios"]
    paper_cost = sum(s["metrics"]["itae"] for s in paper) / len(paper)
    with open(curve_path) as f:
        pts = list(csv.DictReader(f))
    series.append({"label": label, "x": [int(p["evaluations"]) for p in pts], "y": [float(p["best_cost"]) for p in pts]})
    rows.append((label, result, paper_cost, paper))

with open(os.path.join(folder, "convergence.svg"), "w") as f:
    f.write(line_plot(series, f"DA {args.population} x {args.iterations}: best ITAE so far", "evaluations", "best cost (ITAE)"))

cpu = "unknown"
try:
    with open("/proc/cpuinfo") as f:
        cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
except (OSError, StopIteration):
    pass


def diag(m):
    return ", ".join(f"{m[i][i]:.4f}" for i in range(3))


print(f"Machine: {cpu}, {os.cpu_count()} cores, {platform.system()}.\n")
print("| job | best cost (DA) | paper's gains, same model | v (diagonal) | w (diagonal) | evaluations | wall [s] | threads |")
print("|---|---|---|---|---|---|---|---|")
for label, r, paper_cost, _ in rows:
    print(f"| {label} | {r['best_cost']:.4e} | {paper_cost:.4e} | {diag(r['gains']['v'])} | {diag(r['gains']['w'])} | "
          f"{r['evaluations']} | {r['wall_s']:.1f} | {r['threads']} |")
print("\nMetrics at the best gains (per scenario):\n")
print("| job | scenario | ITAE | RMSE [m] | MAE [m] | tensions [N] | infeasible |")
print("|---|---|---|---|---|---|---|")
for label, r, _, _ in rows:
    for s in r["metrics"]:
        m = s["metrics"]
        t = "—" if m["max_tension"] is None else f"{m['min_tension']:.1f}–{m['max_tension']:.1f}"
        print(f"| {label} | {s['name']} | {m['itae']:.4e} | {m['rmse']:.4e} | {m['mae']:.4e} | {t} | {m['infeasible_fraction']:.5f} |")
