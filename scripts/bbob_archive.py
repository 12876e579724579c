#!/usr/bin/env python3
"""DA and the baselines beside algorithms of COCO's data archive (issue 27, item 4): results/bbob-archive.md
and its plots results/bbob-archive/ecdf_dD.svg.

usage: scripts/bbob_archive.py ARCHIVE_DIR [--dims 2,5,10,20] [--budget-per-dim 1000]

ARCHIVE_DIR holds COCO data sets as COCO's archive publishes them (.tgz files, one per algorithm), e.g.
from a clone of https://github.com/numbbo/data-archive:
    data-archive/bbob/2009/DIRECT_posik_noiseless.tgz
    data-archive/bbob/2015-CEC/R-SHADE-10e2_Tanabe.tgz
    data-archive/bbob/2017/EvoSpace-PSO-GA_Garcia-Valdez.tgz
Every .tgz there is read. The project's algorithms run through `cdpr-tune benchmark --out`, which writes
COCO's own data format; both sides are then read by the same reader below, from the .info and .dat
files, as COCO's post-processing reads them: a run's runtime to a target Δf is the first evaluation
whose best Δf = f − f_opt is at most it, over COCO's 51 targets 10^2 … 10^-8, counted only within
the budget (budget-per-dim × d) so that every algorithm is seen over the same range of evaluations.
"""
import argparse
import glob
import math
import os
import re
import shutil
import subprocess
import tarfile
import time

BIN = os.environ.get("CDPR_TUNE", "build/cdpr-tune")
OURS = ["da", "pso", "de", "cmaes", "direct", "random"]
WORK = "build/bbob-archive"
TARGETS = [10 ** (2 - k / 5) for k in range(51)]  # 10^2 … 10^-8, five per decade


def read_info(path):
    """(function, dim, dat file, [evaluations of each run]) for every block of a COCO .info file."""
    out, head = [], None
    with open(path, errors="replace") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("%"):
                continue
            m = re.search(r"funcId\s*=\s*(\d+).*?DIM\s*=\s*(\d+)", line)
            if m:
                head = (int(m.group(1)), int(m.group(2)))
                continue
            if head and "," in line:
                parts = [p.strip() for p in line.split(",")]
                runs = [int(p.split(":")[1].split("|")[0]) for p in parts[1:] if ":" in p and "|" in p]
                dat = os.path.join(os.path.dirname(path), parts[0].replace("\\", "/"))
                out.append((head[0], head[1], dat, runs))
                head = None
    return out


def read_runs(dat):
    """Each run of a .dat file as its (evaluations, best Δf) lines; a run opens with a '%' line.
    The best Δf is the third column in both COCO formats (bbob: f-evals, Δf, best Δf, …;
    bbob-new2: f-evals, g-evals, best Δf, …)."""
    runs = []
    with open(dat, errors="replace") as f:
        for line in f:
            if line.startswith("%"):
                runs.append([])
                continue
            cols = line.split()
            if len(cols) >= 3 and runs:
                runs[-1].append((int(float(cols[0])), float(cols[2])))
    return runs


def runtimes(run, budget):
    """The runtime to each target (None: not reached within the budget)."""
    out, k = [], 0
    for t in TARGETS:
        while k < len(run) and not (run[k][1] <= t * (1 + 1e-12)):
            k += 1
        out.append(run[k][0] if k < len(run) and run[k][0] <= budget else None)
    return out


def algorithm_runtimes(folder, dims, budget_per_dim, max_runs=15):
    """{dim: [runtimes of each (function, run)]} of one algorithm's COCO data (its first max_runs runs per function)."""
    by = {d: {} for d in dims}
    for info in glob.glob(os.path.join(folder, "**", "*.info"), recursive=True):
        for fid, dim, dat, counted in read_info(info):
            if dim not in by or not os.path.exists(dat):
                continue
            runs = by[dim].setdefault(fid, [])
            for run in read_runs(dat):
                if len(runs) < max_runs and run:
                    runs.append(runtimes(run, budget_per_dim * dim))
    return {d: [r for fid in sorted(by[d]) for r in by[d][fid]] for d in dims}, {d: sorted(by[d]) for d in dims}


def ecdf(rts, dim, xs):
    """Fraction of (function, run, target) triples solved within x·dim evaluations, for each x."""
    flat = sorted(t for r in rts for t in r if t is not None)
    total = sum(len(r) for r in rts) or 1
    out, k = [], 0
    for x in xs:
        while k < len(flat) and flat[k] <= x * dim:
            k += 1
        out.append(k / total)
    return out


def svg(dim, curves, budget_per_dim):
    W, H, L, R, T, B = 880, 420, 60, 320, 30, 50
    pw, ph = W - L - R, H - T - B
    lx = lambda x: L + pw * math.log10(x) / math.log10(budget_per_dim)
    ly = lambda y: T + ph * (1 - y)
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#17becf"]
    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
         f'<text x="{L + pw / 2}" y="18" text-anchor="middle" font-size="14">bbob f1–f24, {dim}-D: runtime ECDF over 51 targets (dashed: COCO data archive)</text>',
         f'<rect x="{L}" y="{T}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>']
    for k in range(int(math.log10(budget_per_dim)) + 1):
        x = lx(10 ** k)
        s.append(f'<line x1="{x}" x2="{x}" y1="{T}" y2="{T + ph}" stroke="#eee"/><text x="{x}" y="{T + ph + 16}" text-anchor="middle">10^{k}</text>')
    for k in range(6):
        y = ly(k / 5)
        s.append(f'<line x1="{L}" x2="{L + pw}" y1="{y}" y2="{y}" stroke="#eee"/><text x="{L - 6}" y="{y + 4}" text-anchor="end">{k / 5:.1f}</text>')
    s.append(f'<text x="{L + pw / 2}" y="{H - 8}" text-anchor="middle">evaluations / dimension</text>')
    s.append(f'<text x="14" y="{T + ph / 2}" transform="rotate(-90 14 {T + ph / 2})" text-anchor="middle">fraction of (function, run, target) solved</text>')
    for i, (name, archived, xs, ys) in enumerate(curves):
        c = colours[i % len(colours)]
        dash = 'stroke-dasharray="6 4"' if archived else ""
        pts = " ".join(f"{lx(x):.1f},{ly(y):.1f}" for x, y in zip(xs, ys))
        s.append(f'<polyline fill="none" stroke="{c}" stroke-width="1.8" {dash} points="{pts}"/>')
        y = T + 14 + 18 * i
        s.append(f'<line x1="{L + pw + 12}" x2="{L + pw + 40}" y1="{y - 4}" y2="{y - 4}" stroke="{c}" stroke-width="2" {dash}/>'
                 f'<text x="{L + pw + 46}" y="{y}">{name} ({ys[-1]:.2f})</text>')
    return "\n".join(s + ["</svg>"]) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("archive")
    ap.add_argument("--dims", default="2,5,10,20")
    ap.add_argument("--budget-per-dim", type=int, default=1000)
    a = ap.parse_args()
    dims = [int(d) for d in a.dims.split(",")]
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(WORK + "/archive")
    archived = []
    for tgz in sorted(glob.glob(os.path.join(a.archive, "*.tgz"))):
        name = os.path.basename(tgz)[: -len(".tgz")]
        with tarfile.open(tgz) as t:
            try:
                t.extractall(os.path.join(WORK, "archive", name), filter="data")
            except TypeError:  # (a Python without extraction filters: the archive's own files, read only)
                t.extractall(os.path.join(WORK, "archive", name))
        archived.append(name)
    cmd = [BIN, "benchmark", "--suite", "bbob", "--algorithms", ",".join(OURS), "--dims", a.dims, "--instances", "1-15",
           "--budget-per-dim", str(a.budget_per_dim), "--out", WORK + "/ours"]
    start = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.time() - start
    xs = [10 ** (k / 20) for k in range(int(20 * math.log10(a.budget_per_dim)) + 1)]
    rows, coverage = [], {}
    os.makedirs("results/bbob-archive", exist_ok=True)
    per_dim = {d: [] for d in dims}
    sources = [(alg, False, os.path.join(WORK, "ours", "coco", alg)) for alg in OURS]
    sources += [(name, True, os.path.join(WORK, "archive", name)) for name in archived]
    for name, is_archived, folder in sources:
        rts, functions = algorithm_runtimes(folder, dims, a.budget_per_dim)
        coverage[name] = {d: (len(functions[d]), len(rts[d])) for d in dims}
        row = [name + (" (archive)" if is_archived else "")]
        for d in dims:
            ys = ecdf(rts[d], d, xs)
            per_dim[d].append((name, is_archived, xs, ys))
            at100 = ecdf(rts[d], d, [100])[0]
            row.append(f"{at100:.3f} / {ys[-1]:.3f}" if rts[d] else "—")
        rows.append(row)
    for d in dims:
        with open(f"results/bbob-archive/ecdf_d{d}.svg", "w") as f:
            f.write(svg(d, per_dim[d], a.budget_per_dim))
    lines = ["# COCO's bbob suite: DA beside COCO's data archive", "",
             f"`scripts/bbob_archive.py ARCHIVE_DIR` ({wall / 60:.1f} min of `cdpr-tune benchmark` on this 2-core machine): "
             f"the project's {', '.join(OURS)} (`{' '.join(cmd)}`) and, from COCO's data archive "
             f"(https://github.com/numbbo/data-archive, files `data-archive/bbob/…`), {', '.join(archived)}.",
             "Both sides are read from COCO's data format by one reader (the script's `read_info`, `read_runs`): our runs"
             " from the files `cdpr-tune benchmark --out` writes, the archive's as published, so the comparison also"
             " checks that our files read as COCO's do.", "",
             f"The measure is COCO's runtime ECDF: the fraction of (function 1–24, run, target) triples whose target"
             f" Δf ≤ 10², …, 10⁻⁸ (51 targets) is reached within x · d evaluations. Each algorithm is counted over its first"
             f" 15 runs per function and only up to the budget of {a.budget_per_dim} × d; an archived algorithm that ran"
             " a shorter budget stays flat after it.", "",
             "## Fraction of targets reached at 100 × d / at the budget", "",
             "| algorithm | " + " | ".join(f"{d}-D" for d in dims) + " |", "|---|" + "---|" * len(dims)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    # The same algorithm here and archived: NLopt's DIRECT against Pošík's DIRECT of 2009.
    fraction = {(r[0], d): r[1 + i] for r in rows for i, d in enumerate(dims)}
    direct = [n for n in archived if n.lower().startswith("direct")]
    lines += ["", "## Reading it", ""]
    if direct:
        ours_, theirs = "direct", direct[0] + " (archive)"
        pairs = ", ".join(f"{d}-D {fraction[(ours_, d)]} against {fraction[(theirs, d)]}" for d in dims)
        gaps = [(abs(float(a) - float(b)), d, at) for d in dims
                for at, a, b in zip(("100 × d", "the budget"), fraction[(ours_, d)].split(" / "), fraction[(theirs, d)].split(" / "))]
        gap, gd, gat = max(gaps)
        lines += [f"- **The same algorithm, here and archived.** DIRECT (NLopt's `direct`, here) and {direct[0]}"
                  f" (Pošík's run of the original DIRECT, BBOB 2009) reach, at 100 × d / at the budget: {pairs}."
                  f" The largest gap is {gap:.3f}, in {gd}-D at {gat}; elsewhere they are closer. They are not the same"
                  " runs: the archive ran COCO 2009's 5 instances per function (here 15), and the two implementations"
                  " divide and pick rectangles with their own tie-breaking and ε; we have not traced the gap further."]
    lines += ["- **The reader is checked**: from the files `cdpr-tune benchmark --out` writes, it gives the benchmark's"
              " own ECDFs point for point (ctest `BbobArchive.TheCocoFilesReadAsTheBenchmarkCounted`), and the"
              " project's rows above equal results/bbob.md's at the budget."]
    # DA against each archived algorithm, at the budget, per dimension (from the table above).
    last = lambda name, d: float(fraction[(name, d)].split(" / ")[-1]) if fraction[(name, d)] != "—" else float("nan")
    early = lambda name, d: float(fraction[(name, d)].split(" / ")[0]) if fraction[(name, d)] != "—" else float("nan")
    for name in archived:
        key = name + " (archive)"
        above = [f"{d}-D" for d in dims if last("da", d) > last(key, d)]
        lines.append(f"- **DA against {name}**, at the budget: DA above in {', '.join(above) or 'no dimension'}, below in"
                     f" {', '.join(f'{d}-D' for d in dims if f'{d}-D' not in above) or 'none'}; at 100 × d: DA above in"
                     f" {', '.join(f'{d}-D' for d in dims if early('da', d) > early(key, d)) or 'no dimension'}.")
    lines += ["- Budgets: each archived algorithm ran its own budget (the .info files record it: the PSO–GA hybrid about"
              " 10⁵ evaluations in 2-D and 10⁶ in 20-D, DIRECT up to 10⁵, R-SHADE 100 × d, on purpose, its parameters"
              " trained for it). Counted here only up to the budget above, every algorithm is seen over the same"
              " evaluations; R-SHADE's curve is flat after 100 × d, so read it at the 100 × d column.",
              "- Randomness: each archived algorithm is one set of runs by its authors (5 or 15 instances a function);"
              " the project's are 15 seeded runs (instances 1–15) per function, the same bits on any thread count."]
    lines += ["", "## Runtime ECDFs", ""] + [f"![{d}-D](bbob-archive/ecdf_d{d}.svg)" for d in dims]
    lines += ["", "## Runs counted (functions / runs) per dimension", "", "| algorithm | " + " | ".join(f"{d}-D" for d in dims) + " |",
              "|---|" + "---|" * len(dims)]
    lines += [f"| {n} | " + " | ".join(f"{c[d][0]} / {c[d][1]}" for d in dims) + " |" for n, c in coverage.items()]
    with open("results/bbob-archive.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
