#!/usr/bin/env python3
"""Regenerates results/new-frames.md and results/new-frames/: for each frame preset (cdpr-tune
presets), its wrench-feasible workspace (cdpr-tune workspace: SVG slices, feasible fraction, the
default trajectory's smallest capacity margin), and DA at the paper's budget (100 x 250) tuning the
AFSC gains on its default circle, nominal and robust (nominal + the paper's scenario two), beside
the paper's own gains on the same frame; at the tuned gains, the tensions and the tracking error
over time.

usage: scripts/new-frames.py [path/to/cdpr-tune] [--population N --iterations T] [--out results]
"""
import csv
import json
import os
import platform
import sys

sys.path.insert(0, os.path.dirname(__file__))
import result_args  # noqa: E402
from svgplot import line_plot  # noqa: E402

args = result_args.parse(__doc__)

folder = os.path.join(args.out, "new-frames")
os.makedirs(folder, exist_ok=True)
TWO = {"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}
OPT = {"population": args.population, "iterations": args.iterations, "seed": 1}


def run(cmd, doc):
    return result_args.run(args.binary, cmd, doc)


diag = result_args.diag


def fmt_gains(g):
    return "v = [" + ", ".join(f"{x:.4g}" for x in diag(g["v"])) + "], w = [" + ", ".join(f"{x:.4g}" for x in diag(g["w"])) + "]"


presets = [p for p in run(["presets"], {})["presets"] if "platform" not in p["plant"]]  # platforms: platform-tuning.py
md = ["# New frames: the presets' workspaces, and DA tuning the AFSC on each", "",
      "Regenerate: `python3 scripts/new-frames.py` (after `bash scripts/build.sh`; "
      f"{args.population} x {args.iterations} DA, seed 1; machine: {platform.machine()}, {os.cpu_count()} cores).",
      "Every number below is read from the files in `results/new-frames/` that the script writes.", "",
      "The capacity margin is how far, in newtons, every force the job needs (the weight, the",
      "trajectory's accelerations, the scenarios' disturbances and masses: `checks.force_box`) stays",
      "inside what the cables can apply with T_min <= T <= T_max (plant/workspace.hpp). The tension",
      "distribution keeps every applied tension within [T_min, T_max] by construction (model.md §3), so",
      "`min_tension` is at or above the preset's floor on every row; what the floor costs shows in the",
      "infeasible fraction (commands the cables could not meet: the nearest feasible force was applied).", "",
      "Where DA ends on a bound (listed under each table), the best gains lie outside the paper's box",
      "[0.1, 100] (the paper's own w3 = 200 does too): the robust jobs push every gain to 100 on every",
      "frame. `optimizer.bounds` widens the box; these runs keep the paper's so that the frames compare.",
      "Tensions and errors are plotted at the tuned gains on the nominal scenario.", ""]
summary = []
for preset in presets:
    name = preset["name"]
    base = {"plant": {"preset": name}}
    ws = run(["workspace", "-", "--svg", os.path.join(folder, name + "-workspace.svg")], base)  # (--csv: every point)
    with open(os.path.join(folder, name + "-workspace.json"), "w") as f:
        json.dump(ws, f, indent=2)
    check = ws["checks"]["workspace"]
    md += [f"## `{name}`: {preset['description']}", "",
           f"![workspace of {name}](new-frames/{name}-workspace.svg)", "",
           f"- Feasible fraction of the volume of the anchors' bounding box (down to the floor; Halton points, "
           f"one per 0.1 m cell): **{100 * ws['feasible_fraction']:.1f} %** (of the 0.1 m grid's nodes "
           f"{100 * ws['feasible_node_fraction']:.1f} %: the box's faces, always infeasible, weigh in the nodes' share); "
           f"the default circle's smallest margin: "
           f"**{check['min_margin']:.3g} N** at t = {check['min_margin_at']['t']:.3g} s "
           f"(required forces [0, 0, {ws['force_box']['center'][2]:.4g}] ± "
           f"[{', '.join(f'{x:.3g}' for x in ws['force_box']['half_widths'])}] N).", ""]
    rows = []
    paper = run(["simulate", "-"], dict(base, scenarios=[{"name": "nominal"}, TWO]))
    for m in paper["scenarios"]:
        rows.append(("paper's gains (Table 4)", m["name"], None, m["metrics"], None))
    for job, scenarios in (("nominal", [{"name": "nominal"}]), ("robust", [{"name": "nominal"}, TWO])):
        doc = dict(base, scenarios=scenarios, optimizer=OPT)
        with open(os.path.join(folder, f"{name}-{job}.json"), "w") as f:
            json.dump(doc, f, indent=2)
        result = run(["optimize", "-"], doc)
        with open(os.path.join(folder, f"{name}-{job}-result.json"), "w") as f:
            json.dump(result, f, indent=2)
        for m in result["metrics"]:
            rows.append((f"DA, {job}", m["name"], result["gains"], m["metrics"], result))
        summary.append((name, job, result))
        # The tuned loop over time: the first scenario's series at the best gains.
        tuned = dict(base, scenarios=scenarios[:1],
                     controller={"v": diag(result["gains"]["v"]), "w": diag(result["gains"]["w"])})
        with open(os.path.join(folder, f"{name}-{job}-tuned.json"), "w") as f:
            json.dump(tuned, f, indent=2)
        series_path = os.path.join(folder, f"{name}-{job}-series.csv")  # read, plotted, not kept (≈ 4 MB)
        run(["simulate", "-", "--series", series_path], tuned)
        with open(series_path) as f:
            data = list(csv.DictReader(f))[:-1:10]  # every 10th control step (the plots' resolution)
        os.remove(series_path)
        t = [float(r["t"]) for r in data]
        cables = len(preset["plant"]["anchors"])
        lo, hi = preset["plant"]["tension_limits"]
        tension_series = [{"label": f"T{i}", "x": t, "y": [float(r[f"T{i}"]) for r in data]} for i in range(1, cables + 1)]
        tension_series.append({"label": f"T_min = {lo:g} N", "x": [t[0], t[-1]], "y": [lo, lo]})
        with open(os.path.join(folder, f"{name}-{job}-tensions.svg"), "w") as f:
            f.write(line_plot(tension_series, f"{name}, DA {job} gains: cable tensions (nominal scenario)", "t [s]",
                              "tension [N]", log_y=False))
        with open(os.path.join(folder, f"{name}-{job}-error.svg"), "w") as f:
            f.write(line_plot([{"label": "|P_d - P|", "x": t, "y": [max(float(r["error"]), 1e-9) for r in data]}],
                              f"{name}, DA {job} gains: tracking error (nominal scenario)", "t [s]", "error [m]", log_y=True))
    md += ["| gains | scenario | ITAE | RMSE [m] | MAE [m] | min T [N] | max T [N] | infeasible | max dT/dt [N/s] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for label, scen, gains, m, result in rows:
        md.append(f"| {label} | {scen} | {m['itae']:.4g} | {m['rmse']:.3g} | {m['mae']:.3g} | {m['min_tension']:.4g} | "
                  f"{m['max_tension']:.4g} | {100 * m['infeasible_fraction']:.2f} % | {m['max_tension_rate']:.3g} |")
    md.append("")
    for job in ("nominal", "robust"):
        result = next(r for n, j, r in summary if n == name and j == job)
        md.append(f"- DA {job}: {fmt_gains(result['gains'])}; best cost {result['best_cost']:.6g}; "
                  f"{result['evaluations']} evaluations in {result['wall_s']:.1f} s"
                  + ("; on a bound: " + ", ".join(f"{b['parameter']} ({b['bound']})" for b in result["at_bounds"]) if result.get("at_bounds") else "") + ".")
    md += ["", f"Tensions and error over time (every 10th control step; `{name}-<job>-tuned.json` simulates them with "
           f"`cdpr-tune simulate FILE --series out.csv`) at the nominal DA gains: "
           f"[tensions](new-frames/{name}-nominal-tensions.svg), [error](new-frames/{name}-nominal-error.svg); "
           f"robust: [tensions](new-frames/{name}-robust-tensions.svg), [error](new-frames/{name}-robust-error.svg).", ""]

md += ["## Tuning time per frame", "",
       "| preset | job | evaluations | wall time [s] | rollouts/s |", "|---|---|---|---|---|"]
for name, job, r in summary:
    rollouts = r["evaluations"] * (2 if job == "robust" else 1)
    md.append(f"| {name} | {job} | {r['evaluations']} | {r['wall_s']:.1f} | {rollouts / r['wall_s']:.0f} |")
md.append("")
with open(os.path.join(args.out, "new-frames.md"), "w") as f:
    f.write("\n".join(md) + "\n")
print("\n".join(md))
