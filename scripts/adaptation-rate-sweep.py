#!/usr/bin/env python3
"""Regenerates the table of results/adaptation-rate.md: AFSC at the paper's gains for a sweep of the
adaptation rate Γ (controller.fuzzy.adaptation_rate), on the paper's scenarios and on a new task.

usage: scripts/adaptation-rate-sweep.py [path/to/cdpr-tune]   (default build/cdpr-tune)
"""
import json
import subprocess
import sys

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/cdpr-tune"
TWO = [{"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}]
CASES = [
    ("scenario one, cables: ITAE", {}, "itae"),
    ("scenario two, ideal: RMSE", {"plant": {"actuation": "ideal"}, "scenarios": TWO}, "rmse"),
    ("scenario two, cables: RMSE", {"scenarios": TWO}, "rmse"),
    ("6-cable frame, min-jerk line: RMSE",
     {"plant": {"anchors": [[0, 0, 3], [2, -0.5, 3.2], [4, 0, 3], [4, 4, 3], [2, 4.5, 3.2], [0, 4, 3]]},
      "trajectory": {"type": "line", "start": [1.5, 1.5, 1.0], "end": [2.5, 2.5, 1.8], "duration": 3.0},
      "simulation": {"duration": 4.0}}, "rmse"),
]
RATES = [0, 1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6, 3e6, 1e7]


def simulate(doc):
    out = subprocess.run([BIN, "simulate", "-"], input=json.dumps(doc), capture_output=True, text=True, check=True)
    return json.loads(out.stdout)["scenarios"][0]["metrics"]


print("| Γ | " + " | ".join(c[0] for c in CASES) + " |")
print("|---|" + "---|" * len(CASES))
for rate in RATES:
    cells = []
    for _, doc, metric in CASES:
        d = json.loads(json.dumps(doc))
        d.setdefault("controller", {})["fuzzy"] = {"adaptation_rate": rate}
        m = simulate(d)
        cell = f"{m[metric]:.3e}"
        if m["diverged"]:
            cell = "diverged"
        elif m["infeasible_fraction"] > 0.01:
            cell += f" ({100 * m['infeasible_fraction']:.0f} % infeasible)"
        cells.append(cell)
    syn = ""
    print(f"| {rate:g} | " + " | ".join(cells) + " |")
syn_cells = []
for _, doc, metric in CASES:
    d = json.loads(json.dumps(doc))
    d.setdefault("controller", {})["type"] = "synergetic"
    syn_cells.append(f"{simulate(d)[metric]:.3e}")
print("| synergetic law (no compensator) | " + " | ".join(syn_cells) + " |")
