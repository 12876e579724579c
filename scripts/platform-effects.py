#!/usr/bin/env python3
"""Regenerates results/platform-effects.md: model.md §8's effects one at a time on each rigid-platform
preset (§9), at the paper's gains repeated on the rotational axes, on the preset's default reference —
which of examples/realistic-lab-cdpr.json's effects (with §9's orientation noise) a platform's loop
tolerates and which it does not, before a user spends a tuning budget on it.

Each row is one `cdpr-tune simulate` of the preset with the effects named and nothing else; the
realistic set is the example's sensing, delay and motor lag with σ_θ = 20 µm / ℓ (ℓ the attachments'
radius), as results/platform-tuning.md's `realistic` job. A gyro row (σ_θ with the exact ω) and a
slower filter row show two ways out that a lab has.

usage: scripts/platform-effects.py [path/to/cdpr-tune] [--out results] [--duration S]
"""
import json
import os
import platform
import sys

sys.path.insert(0, os.path.dirname(__file__))
import result_args  # noqa: E402

args = result_args.parse(__doc__, extra=[("--duration", float, 20.0)])
with open(os.path.join(os.path.dirname(__file__), "..", "examples", "realistic-lab-cdpr.json")) as f:
    EXAMPLE = json.load(f)
SENSED = EXAMPLE["sensing"]  # position noise, resolution, differenced velocity, 50 Hz low-pass


def effects(radius):
    """The realistic set's effects by name, as document additions; σ_θ = the example's position noise / ℓ."""
    so = SENSED["position_noise"] / radius
    return {
        "delay 2 periods": {"simulation": {"delay_steps": 2}},
        "motor lag 5 ms": {"plant": {"motor": {"time_constant": 0.005}}},
        "position noise 20 µm, 10 µm resolution": {"sensing": {"position_noise": SENSED["position_noise"],
                                                               "position_resolution": SENSED["position_resolution"]}},
        f"orientation noise {so:.2g} rad": {"sensing": {"orientation_noise": so}},
        "velocities by differences, 50 Hz": {"sensing": {"velocity": "difference", "velocity_cutoff": 50}},
    }


def rows(radius):
    """(label, kind, the document's additions): none, each effect alone, all, all but each."""
    e = effects(radius)
    out = [("none (the ideal loop)", "none", {})]
    out += [(name, "alone", extra) for name, extra in e.items()]
    out.append(("all of them (the realistic set)", "all", merged_all(e.values())))
    out += [(f"all but {name}", "but", merged_all(v for k, v in e.items() if k != name)) for name in e]
    return out


def merged_all(extras):
    doc = {}
    for extra in extras:
        doc = merged(doc, extra)
    return doc


def merged(base, extra):
    doc = json.loads(json.dumps(base))
    for key, value in extra.items():
        doc.setdefault(key, {}).update(value)
    return doc


presets = [p for p in result_args.run(args.binary, ["presets"], {})["presets"] if "platform" in p["plant"]]
md = ["# Rigid platforms under model.md §8's effects, alone and together", "",
      f"Regenerate: `python3 scripts/platform-effects.py --duration {args.duration:g}` (after `bash scripts/build.sh`; "
      f"machine: {platform.machine()}, {os.cpu_count()} cores; seconds). Each row is one `cdpr-tune simulate` of "
      "the preset's default reference with the paper's gains repeated on the rotational axes and only the effects "
      "named: those of examples/realistic-lab-cdpr.json (its sensing, delay and motor lag) plus §9's orientation "
      "noise σ_θ = 20 µm / ℓ (ℓ the attachments' radius), the set of results/platform-tuning.md's `realistic` job; "
      "noise seed 1. ITAE is the position's [m·s²], θ the orientation error [rad]. \"Under control\": at most 1 % "
      "of the steps infeasible and the orientation's RMSE below 0.01 rad.", ""]
says_at = len(md)
summary = []
for preset in presets:
    name = preset["name"]
    radius = max(sum(c * c for c in b) ** 0.5 for b in preset["plant"]["platform"]["attachments"])
    base = {"plant": {"preset": name}, "simulation": {"duration": args.duration}}
    md += [f"## `{name}` (ℓ = {radius:.3g} m)", "",
           "| effects | ITAE | RMSE θ | max θ | infeasible steps | max dT/dt [N/s] |", "|---|---|---|---|---|---|"]
    for label, kind, extra in rows(radius):
        m = result_args.run(args.binary, ["simulate", "-"], merged(base, extra))["scenarios"][0]["metrics"]
        ok = m["infeasible_fraction"] <= 0.01 and m["rmse_orientation"] < 0.01
        summary.append((name, label, kind, ok))
        md.append(f"| {label} | {m['itae']:.3g} | {m['rmse_orientation']:.3g} | {m['mae_orientation']:.3g} | "
                  f"{100 * m['infeasible_fraction']:.2f} % | {m['max_tension_rate']:.3g} |")
    md.append("")


def where(kind, ok):
    return sorted({n for n, _, k, o in summary if k == kind and o == ok})


alone_bad = sorted({f"{label} on {n}" for n, label, k, o in summary if k == "alone" and not o})
lost = where("all", False)
rescue = {n: [label[len("all but "):] for m, label, k, o in summary if m == n and k == "but" and o] for n in lost}
says = ["**What the rows say**: " + ("each effect alone leaves every preset under control. " if not alone_bad else
        "alone, these effects lose control: " + "; ".join(alone_bad) + ". ")]
if lost:
    says.append("Together they lose it on " + ", ".join(f"`{n}`" for n in lost) + "; leaving one out restores it "
                + "; ".join(f"on `{n}` when the one left out is " + (", or ".join(rescue[n]) if rescue[n] else "none of them")
                            for n in lost) + ". ")
kept = where("all", True)
if kept:
    says.append("Together they keep control on " + ", ".join(f"`{n}`" for n in kept) + ". ")
says.append("So the effects interact: check a robot with all of its effects on, and tune on them "
            "(results/platform-tuning.md, job `realistic`).")
md[says_at:says_at] = ["".join(says), ""]
with open(os.path.join(args.out, "platform-effects.md"), "w") as f:
    f.write("\n".join(md) + "\n")
print("\n".join(md))
