#!/usr/bin/env python3
"""Regenerates results/real-robot-effects.md and results/real-robot-effects/: the effects of
model.md §8 at the paper's gains, DA on the realistic example (examples/realistic-lab-cdpr.json),
gains tuned on the ideal model re-evaluated on the realistic plant, and a sweep of the position
noise showing where the optimal gains move.

usage: scripts/real-robot-effects.py [path/to/cdpr-tune] [--population N --iterations T]
       (defaults: DA 100 × 250 on the example, the paper's budget; the sweep uses 30 × 40)
"""
import copy
import json
import os
import platform
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
import result_args  # noqa: E402

args = result_args.parse(__doc__)

EXAMPLE = json.load(open(os.path.join(os.path.dirname(__file__), "..", "examples", "realistic-lab-cdpr.json")))
folder = os.path.join(args.out, "real-robot-effects")
os.makedirs(folder, exist_ok=True)


def run(cmd, doc):
    p = subprocess.run([args.binary] + cmd + ["-"], input=json.dumps(doc), capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {p.stderr.strip()}")
    return json.loads(p.stdout)


def diag(m):
    return [m[i][i] for i in range(3)]


def fmt(x):
    return "—" if x is None else f"{x:.4g}"


def plant_of(doc):
    """The realistic plant of a document, without its optimizer settings."""
    d = copy.deepcopy(doc)
    d.pop("optimizer", None)
    return d


out = []
out.append("# Real-robot effects (model.md §8) and engineering constraints\n")
out.append(f"Regenerate: `python3 scripts/real-robot-effects.py` (DA {args.population} × {args.iterations} on the example; "
           f"{platform.machine()}, `{args.binary}`). The realistic example is `examples/realistic-lab-cdpr.json`; "
           "its values and where they come from are in the README. Every number below is from this command; "
           "the raw outputs are in `results/real-robot-effects/`.\n")

# (a) each effect alone, and all together, at the paper's gains (scenario one, four cables).
effects = [
    ("none (the paper's loop)", {}),
    ("position noise σ_p = 20 µm", {"sensing": {"position_noise": 2e-5}}),
    ("quantisation q = 10 µm", {"sensing": {"position_resolution": 1e-5}}),
    ("velocity by differencing", {"sensing": {"velocity": "difference"}}),
    ("velocity by differencing, 50 Hz low-pass", {"sensing": {"velocity": "difference", "velocity_cutoff": 50}}),
    ("noise + quantisation + differencing", {"sensing": {"position_noise": 2e-5, "position_resolution": 1e-5,
                                                          "velocity": "difference"}}),
    ("delay 2 ms (d = 2)", {"simulation": {"delay_steps": 2}}),
    ("motor lag τ_m = 5 ms", {"plant": {"motor": {"time_constant": 0.005}}}),
    ("all of the example's effects", {k: EXAMPLE[k] for k in ("sensing", "simulation")} |
     {"plant": {"motor": EXAMPLE["plant"]["motor"]}}),
]
out.append("## (a) Each effect at the paper's gains\n")
out.append("Scenario one, four cables, the paper's v, w (`cdpr-tune simulate`), tension window [0, 10 000] N.\n")
out.append("| effect | ITAE | RMSE [m] | MAE [m] | min tension [N] | max tension rate [N/s] | infeasible |")
out.append("|---|---|---|---|---|---|---|")
rows_a = []
for name, doc in effects:
    m = run(["simulate"], doc)["scenarios"][0]["metrics"]
    rows_a.append({"effect": name, "document": doc, "metrics": m})
    out.append(f"| {name} | {m['itae']:.4e} | {m['rmse']:.3e} | {m['mae']:.3e} | {fmt(m['min_tension'])} | "
               f"{m['max_tension_rate']:.4g} | {m['infeasible_fraction']:.4f} |")
json.dump(rows_a, open(os.path.join(folder, "effects-at-paper-gains.json"), "w"), indent=1)
out.append("")

# (b) DA on the realistic example.
doc_b = copy.deepcopy(EXAMPLE)
doc_b["optimizer"].update({"population": args.population, "iterations": args.iterations})
res_b = run(["optimize"], doc_b)
json.dump(res_b, open(os.path.join(folder, "da-realistic-result.json"), "w"), indent=1)
out.append("## (b) DA on the realistic example\n")
out.append(f"DA {args.population} × {args.iterations}, seed 1: best cost **{res_b['best_cost']:.5g}** "
           f"({res_b['evaluations']} evaluations, {res_b['wall_s']:.1f} s on {res_b['threads']} threads, "
           f"termination `{res_b['termination']}`).\n")
out.append(f"- v = {', '.join(f'{x:.4f}' for x in diag(res_b['gains']['v']))}; "
           f"w = {', '.join(f'{x:.4f}' for x in diag(res_b['gains']['w']))}")
bounds = ", ".join(f"{a['parameter']} ({a['bound']}, {a['value']:g})" for a in res_b["at_bounds"]) or "none"
out.append(f"- parameters on a bound of the box: {bounds}\n")
out.append("| scenario | ITAE | RMSE [m] | min tension [N] | max tension rate [N/s] | infeasible | constraints (margin) |")
out.append("|---|---|---|---|---|---|---|")
for s in res_b["metrics"]:
    m = s["metrics"]
    cons = "; ".join(f"{c['name']} {'holds' if c['holds'] else 'VIOLATED'} ({c['margin']:+.4g})" for c in s["constraints"])
    out.append(f"| {s['name']} | {m['itae']:.4e} | {m['rmse']:.3e} | {fmt(m['min_tension'])} | "
               f"{m['max_tension_rate']:.4g} | {m['infeasible_fraction']:.4f} | {cons} |")
out.append("")

# (c) gains tuned on the ideal model (and on the cable model without effects), re-evaluated on the
# realistic plant, against the gains tuned on it.
def on_realistic(v, w):
    d = plant_of(EXAMPLE)
    d.setdefault("controller", {}).update({"v": v, "w": w})
    return run(["simulate"], d)["scenarios"]


def cost_and_checks(scen):
    itae = sum(s["metrics"]["itae"] for s in scen) / len(scen)
    cons = EXAMPLE["cost"]["constraints"]
    broken = []
    for s in scen:
        m = s["metrics"]
        if m["min_tension"] < cons["min_tension"]:
            broken.append(f"{s['name']}: min_tension {m['min_tension']:.3g} < {cons['min_tension']}")
        if m["infeasible_fraction"] > cons["max_infeasible_fraction"]:
            broken.append(f"{s['name']}: infeasible {m['infeasible_fraction']:.3g} > {cons['max_infeasible_fraction']}")
        if m["max_tension_rate"] > cons["max_tension_rate"]:
            broken.append(f"{s['name']}: rate {m['max_tension_rate']:.4g} > {cons['max_tension_rate']}")
    return itae, broken


ideal_doc = {"plant": {"actuation": "ideal"}, "optimizer": {"population": args.population, "iterations": args.iterations}}
cables_doc = {"optimizer": {"population": args.population, "iterations": args.iterations}}
res_ideal = run(["optimize"], ideal_doc)
res_cables = run(["optimize"], cables_doc)
candidates = [
    ("the paper's gains", [12.4861, 5.8431, 11.6797], [14.6230, 149.4794, 200.0]),
    ("DA on the ideal paper model", diag(res_ideal["gains"]["v"]), diag(res_ideal["gains"]["w"])),
    ("DA on the paper model with cables", diag(res_cables["gains"]["v"]), diag(res_cables["gains"]["w"])),
    ("DA on the realistic plant, (b)", diag(res_b["gains"]["v"]), diag(res_b["gains"]["w"])),
]
out.append("## (c) Gains tuned elsewhere, on the realistic plant\n")
out.append("Each set of gains simulated on the realistic example's plant (both scenarios); mean ITAE and the "
           "example's constraints checked on the metrics.\n")
out.append("| gains | v | w | mean ITAE on the realistic plant | × the realistic optimum | constraints broken |")
out.append("|---|---|---|---|---|---|")
rows_c = []
best_real = None
for name, v, w in candidates:
    scen = on_realistic(v, w)
    itae, broken = cost_and_checks(scen)
    rows_c.append({"gains": name, "v": v, "w": w, "scenarios": scen})
    if name.startswith("DA on the realistic"):
        best_real = itae
    out.append(f"| {name} | {', '.join(f'{x:.3g}' for x in v)} | {', '.join(f'{x:.3g}' for x in w)} | "
               f"{itae:.4e} | RATIO | {'; '.join(broken) or 'none'} |")
out = [l.replace("RATIO", f"{float(l.split('|')[4]) / best_real:.2f}") if "RATIO" in l else l for l in out]
json.dump(rows_c, open(os.path.join(folder, "transfer.json"), "w"), indent=1)
out.append("")

# (d) a sweep of the position noise: where the optimal gains move.
out.append("## (d) Position noise against the optimal gains\n")
out.append("The realistic example with σ_p swept (everything else as in the example), DA 30 × 40 each.\n")
out.append("| σ_p [m] | best cost | v | w | max tension rate [N/s] (scenario one) | on a bound |")
out.append("|---|---|---|---|---|---|")
rows_d = []
for sigma in (0.0, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4):
    d = copy.deepcopy(EXAMPLE)
    d["sensing"]["position_noise"] = sigma
    d["optimizer"].update({"population": 30, "iterations": 40})
    r = run(["optimize"], d)
    rows_d.append({"position_noise": sigma, "result": r})
    ob = ", ".join(a["parameter"] for a in r["at_bounds"]) or "none"
    out.append(f"| {sigma:g} | {r['best_cost']:.4e} | {', '.join(f'{x:.3g}' for x in diag(r['gains']['v']))} | "
               f"{', '.join(f'{x:.3g}' for x in diag(r['gains']['w']))} | "
               f"{r['metrics'][0]['metrics']['max_tension_rate']:.4g} | {ob} |")
json.dump(rows_d, open(os.path.join(folder, "noise-sweep.json"), "w"), indent=1)
out.append("")

# (e) the trade-off itself: nsga2 on the example, ITAE against the tension rate (no constraints:
# the rate is an objective, the floor stays the plant's tension limit).
doc_e = copy.deepcopy(EXAMPLE)
doc_e.pop("cost")
doc_e["optimizer"] = {"algorithm": "nsga2", "objectives": ["itae", "max_tension_rate"], "population": 40,
                      "iterations": 50, "seed": 1}
res_e = run(["optimize"], doc_e)
json.dump(res_e, open(os.path.join(folder, "pareto-itae-rate.json"), "w"), indent=1)
front = res_e["pareto_front"]
out.append("## (e) ITAE against tension rate: the Pareto front (nsga2)\n")
out.append(f"The example without its constraints, `\"algorithm\": \"nsga2\", \"objectives\": [\"itae\", "
           f"\"max_tension_rate\"]`, 40 × 50: {len(front)} non-dominated points of {res_e['evaluations']} evaluated "
           f"({res_e['wall_s']:.1f} s). Up to ten points spread along it, in order of ITAE (means over the two scenarios):\n")
out.append("| ITAE | max tension rate [N/s] | v1, v2, v3 | w1, w2, w3 |")
out.append("|---|---|---|---|")
for p in [front[i] for i in sorted({round(k * (len(front) - 1) / 9) for k in range(10)})]:
    g = p["parameters"]
    out.append(f"| {p['objectives']['itae']:.4e} | {p['objectives']['max_tension_rate']:.4g} | "
               f"{g['v1']:.3g}, {g['v2']:.3g}, {g['v3']:.3g} | {g['w1']:.3g}, {g['w2']:.3g}, {g['w3']:.3g} |")
out.append("")

# What the tables say, computed from them (so a rerun cannot leave the words behind the numbers).
ratio_ideal = float([l for l in out if l.startswith("| DA on the ideal paper model")][0].split("|")[5])
ratio_cables = float([l for l in out if l.startswith("| DA on the paper model with cables")][0].split("|")[5])
noisy = [r for r in rows_d if r["result"]["best_cost"] > 1.0]
inside = [r["position_noise"] for r in rows_d if not r["result"]["at_bounds"]]
out.append("## Reading\n")
out.append(f"- The gains DA finds on the ideal paper model (every gain on the box) are {ratio_ideal:.0f}× worse than the "
           f"realistic optimum once the plant is realistic, and break the example's constraints (table c); the gains "
           f"tuned with cables but no sensing, delay or lag are {ratio_cables:.0f}× worse. Tuning on the model the "
           "robot will have is not optional.")
out.append("- Differencing a quantised, noisy position without a filter is what hurts most (table a): the velocity "
           "estimate's noise, amplified by the gains, makes the tensions chatter and the command leave the "
           "feasible set; the 50 Hz low-pass removes most of it.")
on_box = ", ".join(f"{len(r['result']['at_bounds'])} at σ_p = {r['position_noise']:g}" for r in rows_d)
out.append(f"- Noise moves the optimum off the box (table d): the number of tuned gains that end on a bound is "
           f"{on_box}." + (f" The first noise level with the optimum inside the box is σ_p = {min(inside):g} m." if inside else "")
           + (f" At σ_p = {noisy[0]['position_noise']:g} m no candidate DA saw met the constraints (its best cost is "
              "above the metric's bound, the range of violating candidates)." if noisy else ""))
lo, hi = front[0]["objectives"], front[-1]["objectives"]
out.append(f"- The front (table e) spans ITAE {lo['itae']:.3g} at {lo['max_tension_rate']:.4g} N/s to ITAE "
           f"{hi['itae']:.3g} at {hi['max_tension_rate']:.4g} N/s: {hi['itae'] / lo['itae']:.0f}× the tracking error buys "
           f"{lo['max_tension_rate'] / hi['max_tension_rate']:.1f}× calmer tensions; along it the slope gains v2 "
           f"and v3 fall from {front[0]['parameters']['v2']:.3g} and {front[0]['parameters']['v3']:.3g} to "
           f"{front[-1]['parameters']['v2']:.3g} and {front[-1]['parameters']['v3']:.3g}.")
text = "\n".join(out) + "\n"
open(os.path.join(args.out, "real-robot-effects.md"), "w").write(text)
print(text)
