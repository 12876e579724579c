#!/usr/bin/env python3
"""Issue 27, item 4: scripts/bbob_archive.py reads COCO's data format as the benchmark counts runtimes.
A small `cdpr-tune benchmark --out` run: the runtime ECDFs that the script computes from the COCO files
(.info, .dat) equal, point for point, those the benchmark computes from its exact runtimes (summary.json)
— so the files say what the runs did, and the archive's files are read the same way.

usage: bbob_archive_reader_test.py CDPR_TUNE SCRIPTS_DIR
"""
import importlib.util
import json
import subprocess
import sys
import tempfile

binary, scripts = sys.argv[1], sys.argv[2]
spec = importlib.util.spec_from_file_location("bbob_archive", f"{scripts}/bbob_archive.py")
reader = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reader)

with tempfile.TemporaryDirectory() as out:
    algorithms, dims, budget = ["da", "cmaes", "direct", "random"], [2, 5], 200
    subprocess.run([binary, "benchmark", "--suite", "bbob", "--algorithms", ",".join(algorithms), "--dims", "2,5",
                    "--instances", "1-3", "--functions", "1-24", "--budget-per-dim", str(budget), "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    summary = json.load(open(f"{out}/summary.json"))
    checked = 0
    for alg in algorithms:
        rts, functions = reader.algorithm_runtimes(f"{out}/coco/{alg}", dims, budget)
        for d in dims:
            assert functions[d] == list(range(1, 25)), (alg, d, functions[d])
            assert len(rts[d]) == 24 * 3, (alg, d, len(rts[d]))
            curve = next(c for c in summary["ecdf"] if c["algorithm"] == alg and c["dim"] == d and c["group"] == "all")
            got = reader.ecdf(rts[d], d, [10 ** x for x in curve["x"]])
            worst = max(abs(a - b) for a, b in zip(got, curve["y"]))
            assert worst < 1e-12, f"{alg} {d}-D: the COCO files give {got}, the benchmark {curve['y']}"
            checked += len(got)
    print(f"{checked} ECDF points of {len(algorithms)} algorithms in 2 dimensions agree")
