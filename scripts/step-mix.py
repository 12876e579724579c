#!/usr/bin/env python3
"""What one step of the batched kernel executes, and which of the core's resources that bounds.

    python3 scripts/step-mix.py [--bench build/benchmarks/cdpr_benchmarks]
                                [--filter 'BM_BatchedRollout/afsc_cables/8$'] [--dual] [--steps 10]
                                [--skip 2000] [--core 1] [--json out.json] [--trace step.txt]

1. Traces the AVX-512 clone of kernel<8, NoObserver, Dual> instruction by instruction under gdb
   (`stepi`) for --steps steady-state steps of the benchmark's rollout (the VM has no performance
   counters, so the count is taken, not sampled) and classifies each executed instruction.
   --dual: the N >= 5 kernel. --trace: one step, an instruction a line, to diff two builds.
2. Runs the benchmark itself, BM_CoreClock and BM_Zmm/* (benchmarks/rollout_benchmark.cpp: the
   throughput of single 512-bit instructions and of their pairs on this core) pinned to --core.
3. Prints the measured cycles of a step beside a bound per resource, each from the counted mix and
   the measured costs (results/performance.md, "Issue 26, item 5: what holds the step").
The kernel's step is deterministic, so every traced step executes the same count (the JSON records
each step's length).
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
    # A point of the step loop: of the kernel's own instructions in its first few steps, the first
    # one executed as often as most are. The traced steps start there (not necessarily where the
    # source's step starts; each traced "step" is one full turn of the loop all the same).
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
STORE = re.compile(r"\)(\{[^}]*\})*$")  # AT&T: the destination, last, is memory (maybe masked)


def classify(asm):
    """(class, loads, stores) of one instruction in gdb's AT&T syntax; loads counts a memory source
    folded into a vector or scalar operation (a move's memory operand is its class instead)."""
    mnemonic, operands = (asm.split(None, 1) + [""])[:2]
    operands = operands.split("#")[0].strip()  # gdb's comment with a rip-relative address
    memory = "(" in operands
    to_memory = memory and STORE.search(operands) is not None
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
    elif m.startswith("vmov") or m.startswith("vbroadcast") or m.startswith("vpbroadcast"):
        k = ("store" if to_memory else "load") if memory else "vector move"
    elif m.startswith("v"):
        k = "other vector"
    elif m.startswith("k"):
        k = "mask"
    elif m.startswith("j") or m.startswith(("call", "ret", "notrack", "bnd")):
        k = "branch"
    elif m.startswith(("lea", "nop")):
        k = "scalar"
        memory = to_memory = False  # an address computed or skipped, no access
    else:
        k = "scalar"
    if k in ("store", "load", "vector move", "fma", "mul", "add", "div", "sqrt", "other vector") and width:
        k = f"{k} {width}"
    if k.startswith(("load", "store")):
        return k, 0, 0
    if k == "scalar" and to_memory:  # mov to memory stores; add/or/... to memory read and write it
        return k, 0 if m.startswith("mov") else 1, 1
    return k, 1 if memory else 0, 0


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
    found = [s.split() for s in symbols if want.search(s)]
    if not found:
        sys.exit(f"step-mix: no AVX-512 clone of kernel<8, NoObserver, {'true' if a.dual else 'false'}> in {a.bench}")
    _, size, _, symbol = found[0]
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "trace.json")
        env = dict(os.environ, MIX_SYMBOL=symbol, MIX_SIZE=str(int(size, 16)), MIX_FILTER=a.filter,
                   MIX_STEPS=str(a.steps), MIX_SKIP=str(a.skip), MIX_OUT=out)
        run = subprocess.run(["gdb", "-q", "-batch", "-x", os.path.abspath(__file__), a.bench], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if not os.path.exists(out):  # e.g. the filter's benchmark never entered this kernel
            sys.exit("step-mix: gdb traced nothing:\n" + run.stderr[-2000:])
        with open(out) as f:
            t = json.load(f)
    trace, asm, head = t["trace"], {int(k): v for k, v in t["asm"].items()}, t["head"]
    starts = [i for i, pc in enumerate(trace) if pc == head]
    lengths = [b - a_ for a_, b in zip(starts, starts[1:] + [len(trace)])]
    if len(set(lengths)) != 1:
        print(f"warning: the traced steps differ in length: {lengths}", file=sys.stderr)
    steps = len(starts)
    if a.trace:
        with open(a.trace, "w") as f:
            f.writelines(asm[pc] + "\n" for pc in trace[starts[0]:starts[0] + lengths[0]])
    mix, folded, folded_zmm, scalar_stores = collections.Counter(), 0, 0, 0
    for pc in trace:
        k, loads, stores = classify(asm[pc])
        mix[k] += 1
        folded += loads
        folded_zmm += loads if "zmm" in asm[pc] else 0
        scalar_stores += stores
    per = {k: v / steps for k, v in mix.items()}
    total = len(trace) / steps

    rows = bench(a.bench, a.core, f"{a.filter}|BM_CoreClock|BM_Zmm")
    clock_ghz = rows["BM_CoreClock"]["Gcycles"]  # its chain's adds a second, one a cycle
    target = next(r for n, r in rows.items() if re.search(a.filter, n))
    steps_per_rollout = target["steps_per_s"] / target["rollouts_per_s"]
    unit = {"ns": 1, "us": 1e3, "ms": 1e6, "s": 1e9}[target["time_unit"]]
    measured = target["real_time"] * unit / steps_per_rollout * clock_ghz
    c = {n.split("/", 1)[1]: r["cycles"] for n, r in rows.items() if n.startswith("BM_Zmm/")}

    g = lambda k: per.get(k, 0.0)  # noqa: E731
    zst, yst = g("store zmm"), g("store ymm") + g("store xmm")
    # Marginal costs on the two multiply pipes: what a store (a compare) adds to multiply-adds. A zmm
    # store adds fma_fma_store − 2 fma to two of them (φ's pattern) and fma_store − fma to one, so its
    # share is a range; the pair benchmarks show that adds, loads and moves do not compete for them.
    multiplies = (g("fma zmm") + g("mul zmm") + g("fma ymm") + g("fma xmm") + g("mul ymm") + g("mul xmm")) * c["fma"]
    rest = yst * (c["fma_store_ymm"] - c["fma"]) + g("compare") * (c["fma_compare"] - c["fma"])
    store_share = (c["fma_fma_store"] - 2 * c["fma"], c["fma_store"] - c["fma"])
    pipes = [multiplies + rest + zst * share for share in store_share]
    bounds = {
        "multiply pipes (fma, mul, store data, compare)": pipes,
        "add pipes (add, sub)": [(g("add zmm") + g("add ymm") + g("add xmm")) * c["add"]] * 2,
        "store port (vector)": [zst * c["store"] + yst * c["store_ymm"]] * 2,
        "load ports (zmm loads and folded zmm operands)": [(g("load zmm") + folded_zmm / steps) * c["load"]] * 2,
        "divider (div, sqrt)": [(g("div zmm") + g("div xmm")) * c["div"] + (g("sqrt zmm") + g("sqrt xmm")) * c["sqrt"]] * 2,
        "dispatch (8 a cycle)": [total / 8] * 2,
    }
    print(f"{a.filter}: {steps} steps traced, {total:.0f} instructions a step ({folded / steps:.0f} with a "
          f"folded load, {folded_zmm / steps:.0f} of them zmm; {scalar_stores / steps:.0f} scalar stores)")
    for k, v in sorted(per.items(), key=lambda x: -x[1]):
        print(f"  {k:22s} {v:7.1f}")
    print(f"measured: {measured:.0f} cycles a step (clock {clock_ghz:.2f} GHz)")
    for k, (lo, hi) in bounds.items():
        span = f"{lo:4.0f}" if round(lo) == round(hi) else f"{lo:.0f}–{hi:.0f}"
        print(f"  bound, {k:48s} {span:>9s} cycles ({lo / measured:4.0%}" +
              (f"–{hi / measured:4.0%}" if round(lo) != round(hi) else "") + " of measured)")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"filter": a.filter, "bench": os.path.relpath(a.bench), "step_lengths": lengths,
                       "instructions_per_step": total, "mix_per_step": per, "folded_loads_per_step": folded / steps,
                       "folded_zmm_loads_per_step": folded_zmm / steps, "scalar_stores_per_step": scalar_stores / steps,
                       "measured_cycles_per_step": measured, "clock_ghz": clock_ghz, "zmm_costs_cycles": c,
                       "zmm_store_share_of_multiply_pipes": store_share, "bounds_cycles": bounds}, f, indent=1)


if gdb is None and __name__ == "__main__":
    main()
