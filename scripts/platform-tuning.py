#!/usr/bin/env python3
"""Regenerates results/platform-tuning.md and results/platform-tuning/: model.md §9's rigid-platform
presets (cogiro, ipanema-2, ipanema-3) tuned from job documents, as a user would run them.

For each preset: its constant-orientation workspace (`cdpr-tune workspace`: SVG slices at the
reference orientation), then DA tuning the AFSC's 12 gains (v1..v6, w1..w6) on the preset's default
reference (a 0.2 m circle turning by 0.05 rad), nominal and robust (nominal + a heavier platform
pushed by a force and a moment) and realistic (examples/realistic-lab-cdpr.json's sensing, delay, motor
lag and two scenarios, with §9's orientation noise), beside the paper's gains repeated on the
rotational axes; at the
tuned gains, tensions and position and orientation errors over time. Then `cdpr-tune compare` of DA
against the three best baselines of results/comparison-paper-scenario.md (crs2, pso, bobyqa) on
CoGiRo, several seeds, one budget.

usage: scripts/platform-tuning.py [path/to/cdpr-tune] [--population N --iterations T] [--out results]
       [--duration S] [--seeds K]
"""
import csv
import json
import os
import platform
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import result_args  # noqa: E402
from result_args import diag  # noqa: E402
from svgplot import line_plot  # noqa: E402

args = result_args.parse(__doc__, population=40, iterations=50,
                         extra=[("--duration", float, 20.0), ("--seeds", int, 5)])

STARTED = time.monotonic()
folder = os.path.join(args.out, "platform-tuning")
os.makedirs(folder, exist_ok=True)
PUSHED = {"name": "pushed", "mass_scale": 1.1,
          "disturbance": {"type": "sinusoid", "amplitude": [20, 10, 20], "moment_amplitude": [4, 4, 2], "frequency": 10}}
# examples/realistic-lab-cdpr.json's effects and scenarios on a platform, plus §9's orientation noise:
# its position noise over the attachments' radius (set per preset), what forward kinematics from the same
# encoders gives. Its cost constraints are in that 4-cable robot's newtons and are left out.
with open(os.path.join(os.path.dirname(__file__), "..", "examples", "realistic-lab-cdpr.json")) as f:
    REALISTIC = json.load(f)
OPT = {"population": args.population, "iterations": args.iterations, "seed": 1}
SIM = {"duration": args.duration}
BASELINES = ["crs2", "pso", "bobyqa"]


def run(cmd, doc):
    return result_args.run(args.binary, cmd, doc)


def fmt(v):
    return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"


def save(name, data):
    with open(os.path.join(folder, name), "w") as f:
        json.dump(data, f, indent=2)


presets = [p for p in run(["presets"], {})["presets"] if "platform" in p["plant"]]
budget = args.population * args.iterations
md = ["# Rigid platforms tuned from job documents (model.md §9)", "",
      f"Regenerate: `python3 scripts/platform-tuning.py --population {args.population} --iterations {args.iterations} "
      f"--duration {args.duration:g} --seeds {args.seeds}` (after `bash scripts/build.sh`; machine: {platform.machine()}, "
      f"{os.cpu_count()} cores). Every number below is read from the files the script writes in `results/platform-tuning/`.", "",
      f"**Budget**: DA {args.population} × {args.iterations} = {budget} evaluations of {args.duration:g} s rollouts "
      f"({args.duration / 20:g} × one lap of the preset's circle), seed 1. Why not the paper's 100 × 250: a platform "
      "rollout runs in the batched kernel at 13–15× the point mass's cost per candidate (results/platforms.md, "
      "\"Speed\"; rollouts/s per job in \"Tuning time\" below), so 25 000 evaluations are minutes per job, and this "
      "page runs nine jobs and a 20-run comparison; at this budget it takes WALL_MINUTES minutes on two cores, and "
      "stays comparable with its earlier versions.", "",
      "Gains: AFSC, the 12 parameters `v1..v6`, `w1..w6` (translation x, y, z, then rotation about x, y, z) in the "
      "paper's box [0.1, 100]; the cost is §9's `itae + λ·itae_orientation` with λ = ℓ, the attachments' radius. "
      "Scenario `pushed`: mass and inertia × 1.1, a force [20, 10, 20] N and a moment [4, 4, 2] N·m at 10 rad/s. "
      "Job `realistic`: the effects of examples/realistic-lab-cdpr.json (sensing: position noise 20 µm, 10 µm "
      "resolution, differenced velocity low-passed at 50 Hz; a delay of 2 periods; a 5 ms motor lag) and its two "
      "scenarios (`one`; `two`: mass × 1.1 and the default sinusoidal force, another noise seed), plus §9's "
      "orientation noise σ_θ = 20 µm / ℓ (the same encoders through forward kinematics); the example's cost "
      "constraints are in its own robot's newtons and are left out, the tables show the tensions and their rate.", ""]
says_at = len(md)  # "What the runs say", written below once the runs are in
summary = []
realistic_costs = {}  # preset: (ITAE of scenario one at the nominal job's gains, at the realistic job's)
for preset in presets:
    name = preset["name"]
    base = {"plant": {"preset": name}, "simulation": SIM}
    radius = max(sum(c * c for c in b) ** 0.5 for b in preset["plant"]["platform"]["attachments"])
    realistic = {"plant": {"preset": name, "motor": REALISTIC["plant"]["motor"]},
                 "simulation": dict(SIM, **REALISTIC["simulation"]),
                 "sensing": dict(REALISTIC["sensing"], orientation_noise=REALISTIC["sensing"]["position_noise"] / radius)}
    ws = run(["workspace", "-", "--svg", os.path.join(folder, name + "-workspace.svg")], base)
    check = ws["checks"]["workspace"]
    md += [f"## `{name}`", "", preset["description"], "",
           f"![workspace of {name}](platform-tuning/{name}-workspace.svg)", "",
           f"- Constant-orientation workspace at R_d(0) (the required wrench box: forces ± "
           f"{fmt(ws['wrench_box']['half_widths'][:3])} N, moments ± {fmt(ws['wrench_box']['half_widths'][3:])} N·m): "
           f"**{100 * ws['feasible_fraction']:.1f} %** of the anchors' bounding box at a {ws['grid']['step']:g} m grid; "
           f"the reference's smallest margin {check['min_margin']:.4g} N (scaled wrench space).", ""]
    rows = []
    paper = run(["simulate", "-"], dict(base, scenarios=[{"name": "nominal"}, PUSHED]))
    paper_realistic = run(["simulate", "-"], dict(realistic, scenarios=REALISTIC["scenarios"]))
    for m in paper["scenarios"] + paper_realistic["scenarios"]:
        rows.append(("paper's v, w repeated", m["name"], m["metrics"]))
    for job, doc_base, scenarios in (("nominal", base, [{"name": "nominal"}]), ("robust", base, [{"name": "nominal"}, PUSHED]),
                                     ("realistic", realistic, REALISTIC["scenarios"])):
        doc = dict(doc_base, scenarios=scenarios, optimizer=OPT)
        save(f"{name}-{job}.json", doc)
        result = run(["optimize", "-"], doc)
        save(f"{name}-{job}-result.json", result)
        for m in result["metrics"]:
            rows.append((f"DA, {job}", m["name"], m["metrics"]))
        summary.append((name, job, result))
        tuned = dict(doc_base, scenarios=scenarios[:1], controller=result["best_controller"])
        save(f"{name}-{job}-tuned.json", tuned)
        series_path = os.path.join(folder, f"{name}-{job}-series.csv")  # read, plotted, not kept
        run(["simulate", "-", "--series", series_path], tuned)
        with open(series_path) as f:
            data = list(csv.DictReader(f))[:-1:10]
        os.remove(series_path)
        t = [float(r["t"]) for r in data]
        lo = preset["plant"]["tension_limits"][0]
        tensions = [{"label": f"T{i}", "x": t, "y": [float(r[f"T{i}"]) for r in data]} for i in range(1, 9)]
        tensions.append({"label": f"T_min = {lo:g} N", "x": [t[0], t[-1]], "y": [lo, lo]})
        with open(os.path.join(folder, f"{name}-{job}-tensions.svg"), "w") as f:
            f.write(line_plot(tensions, f"{name}, DA {job} gains: cable tensions ({scenarios[0]['name']})", "t [s]",
                              "tension [N]", log_y=False))
        errors = [{"label": "|P_d - P| [m]", "x": t, "y": [max(float(r["error"]), 1e-12) for r in data]},
                  {"label": "theta = |Log(R_d R^T)| [rad]", "x": t, "y": [max(float(r["theta"]), 1e-12) for r in data]}]
        with open(os.path.join(folder, f"{name}-{job}-error.svg"), "w") as f:
            f.write(line_plot(errors, f"{name}, DA {job} gains: position and orientation errors ({scenarios[0]['name']})", "t [s]",
                              "error", log_y=True))
    # The nominal job's gains on the realistic model: what gains tuned on the ideal loop do on hardware.
    da_nominal = next(r for n, j, r in summary if n == name and j == "nominal")
    transfer = run(["simulate", "-"], dict(realistic, scenarios=REALISTIC["scenarios"], controller=da_nominal["best_controller"]))
    for m in transfer["scenarios"]:
        rows.append(("DA, nominal, on the realistic model", m["name"], m["metrics"]))
    realistic_costs[name] = (transfer["scenarios"][0]["metrics"]["itae"],
                             next(r for n, j, r in summary if n == name and j == "realistic")["metrics"][0]["metrics"]["itae"])
    md += ["| gains | scenario | ITAE [m·s²] | ITAE orientation [rad·s²] | RMSE [m] | RMSE orientation [rad] | "
           "min T [N] | max T [N] | infeasible | max dT/dt [N/s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for label, scen, m in rows:
        md.append(f"| {label} | {scen} | {m['itae']:.4g} | {m['itae_orientation']:.4g} | {m['rmse']:.3g} | "
                  f"{m['rmse_orientation']:.3g} | {m['min_tension']:.4g} | {m['max_tension']:.4g} | "
                  f"{100 * m['infeasible_fraction']:.2f} % | {m['max_tension_rate']:.3g} |")
    md.append("")
    for job in ("nominal", "robust", "realistic"):
        r = next(r for n, j, r in summary if n == name and j == job)
        md.append(f"- DA {job}: v = {fmt(diag(r['gains']['v']))}, w = {fmt(diag(r['gains']['w']))}; best cost "
                  f"{r['best_cost']:.6g}; {r['evaluations']} evaluations in {r['wall_s']:.1f} s"
                  + ("; on a bound: " + ", ".join(f"{b['parameter']} ({b['bound']})" for b in r["at_bounds"])
                     if r.get("at_bounds") else "") + ".")
    md += ["", f"Over time at the DA gains (every 10th step, the job's first scenario; `{name}-<job>-tuned.json` runs them): "
           + "; ".join(f"{job} [tensions](platform-tuning/{name}-{job}-tensions.svg), [errors](platform-tuning/{name}-{job}-error.svg)"
                       for job in ("nominal", "robust", "realistic")) + ".", ""]

# What the runs say, from them: DA's gains on the box's bounds, and its gain over the paper's gains.
on_bound = {(n, j): len(r.get("at_bounds", [])) for n, j, r in summary}
gain_p, gain_o = [], []
for name in (p["name"] for p in presets):
    da_nominal = next(r for n, j, r in summary if n == name and j == "nominal")
    base_doc = {"plant": {"preset": name}, "simulation": SIM, "scenarios": [{"name": "nominal"}]}
    paper_nominal = run(["simulate", "-"], base_doc)["scenarios"][0]["metrics"]
    tuned = da_nominal["metrics"][0]["metrics"]
    gain_p.append(paper_nominal["itae"] / tuned["itae"])
    gain_o.append(paper_nominal["itae_orientation"] / tuned["itae_orientation"])
all_twelve = [f"{n} {j}" for (n, j), c in on_bound.items() if c == 12]
md[says_at:says_at] = [
    f"**What the runs say**: DA ends on the paper's box's upper bound on {min(on_bound.values())}–"
    f"{max(on_bound.values())} of the 12 gains per job (all twelve: {', '.join(all_twelve) or 'none'}; listed under "
    "each table): at this budget and in this box the stiffest gains win, as on the point-mass frames "
    "(results/new-frames.md). `optimizer.bounds` widens the box; these runs keep the paper's so that the robots "
    f"compare. DA's nominal gains cut the nominal position ITAE {min(gain_p):.1f}–{max(gain_p):.1f}× and the "
    f"orientation's {min(gain_o):.1f}–{max(gain_o):.1f}× against the paper's gains repeated. With a larger budget "
    "or a wider box expect the gains to move further; check `max_tension_rate` (chattering) before hardware. "
    "On the realistic model (sensing, delay, lag), the nominal job's gains give a position ITAE (scenario `one`) "
    + ", ".join(f"{a / b:.3g}× ({n})" for n, (a, b) in realistic_costs.items())
    + " that of the gains tuned on the realistic model itself: tune on the effects the robot has.", ""]

# DA against the three best baselines of the paper-scenario comparison, on CoGiRo.
compare_doc = {"plant": {"preset": "cogiro"}, "simulation": SIM, "optimizer": OPT}
save("cogiro-compare.json", compare_doc)
path = os.path.join(folder, "cogiro-compare-input.json")
with open(path, "w") as f:
    json.dump(compare_doc, f)
p = subprocess.run([args.binary, "compare", path, "--algorithms", ",".join(["da"] + BASELINES),
                    "--seeds", str(args.seeds)], capture_output=True, text=True)
os.remove(path)
if p.returncode != 0:
    sys.exit("compare failed: " + p.stderr)
cmp = json.loads(p.stdout)
save("cogiro-compare-result.json", cmp)
md += ["## DA against crs2, pso and bobyqa on CoGiRo", "",
       f"`cdpr-tune compare` of `cogiro-compare.json` (nominal scenario, 12 gains), {cmp['budget']} evaluations per run, "
       f"seeds 1–{args.seeds}, wall time {cmp['wall_s']:.0f} s. p vs DA: two-sided Mann–Whitney U on the final costs. "
       "The three are the best of results/comparison-paper-scenario.md's scenario one (at 25 000 evaluations, "
       "6 gains); here the budget is small for 12 gains, which is the question a user with a platform asks.", "",
       "| algorithm | median cost | IQR | min | max | p vs DA | median evaluations |", "|---|---|---|---|---|---|---|"]
for a in sorted(cmp["algorithms"], key=lambda a: a["median"]):
    pv = "—" if a["p_value_vs_da"] is None else f"{a['p_value_vs_da']:.3g}"
    evals = sorted(a["evaluations"])[len(a["evaluations"]) // 2]
    md.append(f"| {a['algorithm']} | {a['median']:.6g} | {a['iqr']:.3g} | {a['min']:.6g} | {a['max']:.6g} | {pv} | {evals} |")
md.append("")
md += ["## Tuning time", "", "| preset | job | evaluations | wall time [s] | rollouts/s |", "|---|---|---|---|---|"]
for name, job, r in summary:
    rollouts = r["evaluations"] * (1 if job == "nominal" else 2)
    md.append(f"| {name} | {job} | {r['evaluations']} | {r['wall_s']:.1f} | {rollouts / r['wall_s']:.1f} |")
md.append("")
md = [line.replace("WALL_MINUTES", f"{(time.monotonic() - STARTED) / 60:.1f}") for line in md]
with open(os.path.join(args.out, "platform-tuning.md"), "w") as f:
    f.write("\n".join(md) + "\n")
print("\n".join(md))
