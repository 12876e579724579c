#!/usr/bin/env python3
"""Regenerates the tables of results/paper-reproduction.md: the paper's gains simulated by
`cdpr-tune simulate` for scenario one and two, both gain conventions, ideal and cable actuation.

usage: scripts/paper-reproduction.py [path/to/cdpr-tune]   (default build/cdpr-tune)
"""
import json
import subprocess
import sys

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/cdpr-tune"
SCENARIO_TWO = {"name": "two", "mass_scale": 1.1, "disturbance": {"type": "sinusoid"}}


def simulate(doc):
    out = subprocess.run([BIN, "simulate", "-"], input=json.dumps(doc), capture_output=True, text=True, check=True)
    return json.loads(out.stdout)["scenarios"][0]["metrics"]


def row(label, doc):
    m = simulate(doc)
    tensions = "—" if m["max_tension"] is None else f"{m['min_tension']:.1f}–{m['max_tension']:.1f}"
    return (f"| {label} | {m['itae']:.4e} | {m['rmse']:.4e} | {m['mae']:.4e} | {tensions} | "
            f"{m['infeasible_fraction']:.5f} | {'yes' if m['diverged'] else 'no'} |")


print("| case | ITAE | RMSE [m] | MAE [m] | tensions [N] | infeasible | diverged |")
print("|---|---|---|---|---|---|---|")
for scenario, scen in (("one", None), ("two", SCENARIO_TWO)):
    for controller in ("afsc", "synergetic"):
        for convention in ("rate", "time_constant"):
            for actuation in ("ideal", "cables"):
                doc = {"plant": {"actuation": actuation},
                       "controller": {"type": controller, "gain_convention": convention}}
                if scen:
                    doc["scenarios"] = [scen]
                print(row(f"scenario {scenario}, {controller}, {convention}, {actuation}", doc))
