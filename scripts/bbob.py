#!/usr/bin/env python3
"""Regenerates results/bbob.md (and its plots in results/bbob/) by running `cdpr-tune benchmark` on
COCO's bbob suite: every single-objective algorithm of the registry, functions 1-24, instances 1-15.

usage: scripts/bbob.py [--dims 2,3,5,10,20] [--budget-per-dim 1000] [--render]
--render only rewrites the page from the last run's summary (build/bbob/summary.json).
"""
import argparse
import json
import os
import shutil
import subprocess
import time

BIN = os.environ.get("CDPR_TUNE", "build/cdpr-tune")
_REGISTRY = subprocess.run([BIN, "algorithms", "--details"], capture_output=True, text=True, check=True).stdout
ALGORITHMS = [line.split("\t")[0] for line in _REGISTRY.splitlines() if line.split("\t")[3] == "single-objective"]
OUT = "build/bbob"  # the whole output (runs.csv is large); the page keeps the summary's tables and plots


def run(dims, budget):
    cmd = [BIN, "benchmark", "--suite", "bbob", "--algorithms", ",".join(ALGORITHMS), "--dims", dims,
           "--instances", "1-15", "--budget-per-dim", str(budget), "--out", OUT]
    start = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return " ".join(cmd), time.time() - start


def at_budget(summary, algorithm, dim, group):
    for c in summary["ecdf"]:
        if c["algorithm"] == algorithm and c["dim"] == dim and c["group"] == group:
            return c["y"][-1]
    return float("nan")


def render(summary, command, wall):
    dims, groups = summary["dims"], ["separable", "moderate", "ill-conditioned", "multi-modal", "weakly-structured"]
    top = max(dims)
    order = sorted(summary["algorithms"], key=lambda a: -sum(at_budget(summary, a, d, "all") for d in dims))
    lines = [
        "# COCO's bbob suite: DA and the baselines",
        "",
        f"`{command}` ({wall / 60:.1f} min on this 2-core machine; regenerate with `scripts/bbob.py`).",
        f"Every single-objective algorithm of the registry, once per (function 1–24, dimension, instance 1–15),"
        f" budget {summary['budget_per_dim']} × d evaluations, population {summary['population']} for the"
        " population-based ones. The values are COCO's own (`optimizer/bbob.cpp`, tested against COCO's published"
        " values); runtimes are exact (every improvement kept with its evaluation number).",
        "",
        "The measure is COCO's: the fraction of (function, instance, target) triples solved, over COCO's 51 targets"
        " Δf = f − f_opt ≤ 10², …, 10⁻⁸ — the right end of each runtime ECDF (`ecdf_dD.svg`, below). A budget of"
        f" {summary['budget_per_dim']} × d is short by COCO's standards (published runs use 10⁴–10⁶ × d): it shows"
        " early progress, where the algorithms here differ most, and it fits this machine.",
        "",
        "## Fraction of targets reached at the budget, all functions",
        "",
        "| algorithm | " + " | ".join(f"{d}-D" for d in dims) + " |",
        "|---|" + "---|" * len(dims),
    ]
    for a in order:
        lines.append(f"| {a} | " + " | ".join(f"{at_budget(summary, a, d, 'all'):.3f}" for d in dims) + " |")
    lines += ["", f"## By function group, {top}-D", "",
              "| algorithm | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
    for a in order:
        lines.append(f"| {a} | " + " | ".join(f"{at_budget(summary, a, top, g):.3f}" for g in groups) + " |")
    da_rank = order.index("da") + 1 if "da" in order else None
    lines += ["", "## Reading it", "",
              f"- DA ranks {da_rank} of {len(order)} by the fraction summed over dimensions." if da_rank else "",
              "- `random` is the floor: an algorithm below it in a column spends its budget worse than sampling.",
              "- Failed runs (an exception in a library): " + (", ".join(
                  f"{f['algorithm']} f{f['function']} {f['dim']}-D i{f['instance']}" for f in summary["failures"]) or "none") + ".",
              "- Beside algorithms of COCO's data archive (DIRECT, a PSO–GA hybrid, R-SHADE): results/bbob-archive.md"
              " (`scripts/bbob_archive.py`). The runs here are also written in COCO's own data format (`--out`), for cocopp.",
              "", "## Runtime ECDFs", ""]
    for d in dims:
        lines.append(f"![{d}-D](bbob/ecdf_d{d}.svg)")
    return "\n".join(lines) + "\n"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--dims", default="2,3,5,10,20")
    p.add_argument("--budget-per-dim", type=int, default=1000)
    p.add_argument("--render", action="store_true")
    a = p.parse_args()
    meta = os.path.join(OUT, "command.json")
    if not a.render:
        command, wall = run(a.dims, a.budget_per_dim)
        json.dump({"command": command, "wall_s": wall}, open(meta, "w"))
    m = json.load(open(meta))
    summary = json.load(open(os.path.join(OUT, "summary.json")))
    os.makedirs("results/bbob", exist_ok=True)
    for d in summary["dims"]:
        shutil.copy(os.path.join(OUT, f"ecdf_d{d}.svg"), f"results/bbob/ecdf_d{d}.svg")
    open("results/bbob.md", "w").write(render(summary, m["command"], m["wall_s"]))


if __name__ == "__main__":
    main()
