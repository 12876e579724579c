#!/usr/bin/env python3
"""What one step of the batched kernel executes, and which of the core's resources that bounds.

    python3 scripts/step-mix.py [--bench build/benchmarks/cdpr_benchmarks]
                                [--filter 'BM_BatchedRollout/afsc_cables/8$'] [--steps 10] [--json out.json]

1. Traces the AVX-512 clone of kernel<8, NoObserver, Dual> instruction by instruction under gdb
   (`stepi`) for --steps steady-state steps of the benchmark's rollout (the VM has no performance
   counters, so the count is taken, not sampled) and classifies each executed instruction.
2. Runs the benchmark itself, BM_CoreClock and BM_Zmm/* (benchmarks/rollout_benchmark.cpp: the
   throughput of single 512-bit instructions and of their pairs on this core) pinned to one core.
3. Prints the measured cycles of a step beside a bound per resource, each from the counted mix and
   the measured costs (results/performance.md, "Issue 26, item 5: what holds the step").
The kernel's step is deterministic, so every traced step executes the same count (it checks).
"""
import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile

# ---- Part 1, inside gdb: the trace.
try:
    import gdb  # noqa: F401  (present only when gdb runs this file)
except ImportError:
    gdb = None

if gdb is not None:
    env = os.environ
    gdb.execute("set pagination off")
    gdb.execute("set confirm off")
    gdb.execute("break '%s'" % env["MIX_SYMBOL"])
    gdb.execute("run --benchmark_filter='%s' --benchmark_min_time=0.01 > /dev/null" % env["MIX_FILTER"])
    frame = gdb.selected_frame
    entry, size = frame().pc(), int(env["MIX_SIZE"])
    # Find the step loop: of the kernel's own instructions in its first few steps, the first one
    # executed as often as most are is the loop's head.
    warm = []
    for _ in range(40000):
        warm.append(frame().pc())
        gdb.execute("stepi", to_string=True)
    counts = collections.Counter(pc for pc in warm if entry <= pc < entry + size)
    typical = collections.Counter(c for c in counts.values() if c > 1).most_common(1)[0][0]
    first = {}
    for i, pc in enumerate(warm):
        first.setdefault(pc, i)
    head = min((pc for pc in counts if counts[pc] == typical), key=lambda pc: first[pc])
    gdb.execute("delete")
    gdb.execute("break *%d" % head)
    gdb.execute("ignore 2 %s" % env["MIX_SKIP"])  # into the steady state
    gdb.execute("continue")
    gdb.execute("delete")
    arch = frame().architecture()
    trace, seen = [], 0
    while True:
        pc = frame().pc()
        if pc == head:
            seen += 1
            if seen > int(env["MIX_STEPS"]):
                break
        trace.append(pc)
        gdb.execute("stepi", to_string=True)
    text = {str(pc): arch.disassemble(pc)[0]["asm"] for pc in set(trace)}
    with open(env["MIX_OUT"], "w") as f:
        json.dump({"head": head, "trace": trace, "asm": text}, f)
    gdb.execute("kill")
    gdb.execute("quit")


# ---- Part 2, plain Python: classification, measurement, bounds.
def classify(asm):
    """(class, folded_load) of one instruction in gdb's AT&T syntax."""
    mnemonic, operands = (asm.split(None, 1) + [""])[:2]
    memory = "(" in operands
    width = "zmm" if "zmm" in operands else "ymm" if "ymm" in operands else "xmm" if "xmm" in operands else ""
    m = mnemonic
    if re.match(r"vf(n)?m(add|sub)", m):
        k = "fma"
    elif m.startswith("vmulp") or m.startswith("vmuls"):
        k = "mul"
    elif re.match(r"v(add|sub)[ps][ds]$", m):
        k = "add"
    elif m.startswith("vdiv"):
        k = "div"
    elif m.startswith("vsqrt"):
        k = "sqrt"
    elif m.startswith("vcmp") or m.startswith("vucomi") or m.startswith("vcomi"):
        k = "compare"
    elif m.startswith("vblendm") or m.startswith("vpblendm"):
        k = "blend"
    elif m.startswith("vmov") or m.startswith("vbroadcast"):
        if memory:
            k = "store" if "(" in operands.split(",")[-1] else "load"
        else:
            k = "vector move"
    elif m.startswith("v"):
        k = "other vector"
    elif m.startswith("k"):
        k = "mask"
    elif m.startswith("j") or m in ("call", "ret"):
        k = "branch"
    else:
        k = "scalar"
    if k in ("store", "load", "vector move", "fma", "mul", "add", "div", "sqrt", "other vector") and width:
        k = f"{k} {width}"
    return k, memory and not k.startswith(("load", "store"))


def bench(binary, core, pattern):
    out = subprocess.run(["taskset", "-c", str(core), binary, f"--benchmark_filter={pattern}",
                          "--benchmark_format=json", "--benchmark_repetitions=3"],
                         check=True, capture_output=True, text=True).stdout
    rows = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            rows[b["run_name"]] = b
    return rows


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", default=os.path.join(here, "..", "build", "benchmarks", "cdpr_benchmarks"))
    p.add_argument("--filter", default="BM_BatchedRollout/afsc_cables/8$")
    p.add_argument("--dual", action="store_true", help="the N >= 5 kernel (kernel<8, NoObserver, true>)")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--skip", type=int, default=2000, help="loop heads to pass before tracing")
    p.add_argument("--core", type=int, default=1)
    p.add_argument("--json", help="write the counts, costs and bounds here")
    p.add_argument("--trace", help="write one traced step here, an instruction a line (to diff two builds)")
    a = p.parse_args()

    symbols = subprocess.run(["nm", "-S", a.bench], check=True, capture_output=True, text=True).stdout.split("\n")
    want = re.compile(r"kernelILi8ENS0_10NoObserverELb%dE.*\.arch_x86_64_v4$" % (1 if a.dual else 0))
    _, size, _, symbol = next(s.split() for s in symbols if want.search(s))
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "trace.json")
        env = dict(os.environ, MIX_SYMBOL=symbol, MIX_SIZE=str(int(size, 16)), MIX_FILTER=a.filter, MIX_STEPS=str(a.steps),
                   MIX_SKIP=str(a.skip), MIX_OUT=out)
        subprocess.run(["gdb", "-q", "-batch", "-x", os.path.abspath(__file__), a.bench], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t = json.load(open(out))
    trace, asm, head = t["trace"], {int(k): v for k, v in t["asm"].items()}, t["head"]
    starts = [i for i, pc in enumerate(trace) if pc == head]
    lengths = {b - a_ for a_, b in zip(starts, starts[1:] + [len(trace)])}
    if len(lengths) != 1:
        print(f"warning: the traced steps differ in length: {sorted(lengths)}", file=sys.stderr)
    steps = len(starts)
    if a.trace:
        with open(a.trace, "w") as f:
            end = starts[1] if len(starts) > 1 else len(trace)
            f.writelines(asm[pc] + "\n" for pc in trace[starts[0]:end])
    mix, folded = collections.Counter(), 0
    for pc in trace:
        k, f = classify(asm[pc])
        mix[k] += 1
        folded += f
    per = {k: v / steps for k, v in mix.items()}
    total = len(trace) / steps

    rows = bench(a.bench, a.core, f"{a.filter}|BM_CoreClock|BM_Zmm")
    clock_ns = rows["BM_CoreClock"]["real_time"] * 1e6 / 1e8  # ms for 1e8 dependent adds
    target = next(r for n, r in rows.items() if re.search(a.filter, n))
    steps_per_rollout = target["steps_per_s"] / target["rollouts_per_s"]
    unit = {"ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9}[target["time_unit"]]
    measured = target["real_time"] * unit / steps_per_rollout / clock_ns
    c = {n.split("/", 1)[1]: r["cycles"] for n, r in rows.items() if n.startswith("BM_Zmm/")}

    g = per.get
    zst, yst = g("store zmm", 0), g("store ymm", 0) + g("store xmm", 0)
    # Marginal costs: a store's (a compare's) share of the multiply pipes is what it adds to a
    # multiply-add, fma_store − fma (fma_compare − fma); the pair benchmarks show that adds, loads
    # and moves do not compete for them.
    fma_pipes = ((g("fma zmm", 0) + g("mul zmm", 0)) * c["fma"] + (g("fma ymm", 0) + g("fma xmm", 0) +
                 g("mul ymm", 0) + g("mul xmm", 0)) * c["fma"] + zst * (c["fma_store"] - c["fma"]) +
                 yst * (c["fma_store_ymm"] - c["fma"]) + g("compare", 0) * (c["fma_compare"] - c["fma"]))
    bounds = {
        "multiply pipes (fma, mul, store data, compare)": fma_pipes,
        "add pipes (add, sub)": (g("add zmm", 0) + g("add ymm", 0) + g("add xmm", 0)) * c["add"],
        "store port": zst * c["store"] + yst * c["store_ymm"],
        "load ports (loads and folded operands)": (sum(v for k, v in per.items() if k.startswith("load")) +
                                                  folded / steps) * c["load"],
        "divider (div, sqrt)": (g("div zmm", 0) + g("div xmm", 0)) * c["div"] + (g("sqrt zmm", 0) + g("sqrt xmm", 0)) * c["sqrt"],
        "dispatch (8 a cycle)": total / 8,
    }
    print(f"{a.filter}: {steps} steps traced, {total:.0f} instructions a step ({folded / steps:.0f} with a folded load)")
    for k, v in sorted(per.items(), key=lambda x: -x[1]):
        print(f"  {k:22s} {v:7.1f}")
    print(f"measured: {measured:.0f} cycles a step (clock {1 / clock_ns:.2f} GHz)")
    for k, v in bounds.items():
        print(f"  bound, {k:40s} {v:6.0f} cycles ({v / measured:5.1%} of measured)")
    if a.json:
        json.dump({"filter": a.filter, "instructions_per_step": total, "mix_per_step": per,
                   "folded_loads_per_step": folded / steps, "measured_cycles_per_step": measured,
                   "clock_ghz": 1 / clock_ns, "zmm_costs_cycles": c, "bounds_cycles": bounds},
                  open(a.json, "w"), indent=1)


if gdb is None and __name__ == "__main__":
    main()
