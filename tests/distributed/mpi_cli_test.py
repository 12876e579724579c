#!/usr/bin/env python3
"""cdpr-tune under a real mpirun (issue 16), end to end.

  same bits   optimize and compare give, under mpirun -np 1, 2 and 3 (--oversubscribe on 2 cores),
              the result of the plain process but for timing fields: the paper's job, the
              real-robot example (noise, delay, two scenarios, constraints), an 8-cable preset,
              nsga2's two objectives, a test function, and a comparison of four algorithms.
  service     mpirun -np 2 cdpr-tune serve: GET /v1/ranks lists both ranks; a job gives the CLI's bits.
  dead rank   kill -9 of rank 1 mid-job: mpirun ends every rank within seconds (Open MPI's fault
              model), and the job resumes from its checkpoint when the service starts again, with
              the bits of a run never interrupted.
  silent rank SIGSTOP of rank 1 mid-job (CDPR_RANK_TIMEOUT=2): the job fails naming rank 1, which
              GET /v1/ranks shows lost; the next job runs on rank 0 alone, with the same bits.

usage: mpi_cli_test.py CDPR_TUNE MPIRUN [EXAMPLES_DIR]
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

BIN, MPIRUN = sys.argv[1], sys.argv[2]
EXAMPLES = sys.argv[3] if len(sys.argv) > 3 else os.path.join(os.path.dirname(__file__), "..", "..", "examples")
MPI = [MPIRUN, "--oversubscribe", "--allow-run-as-root", "-np"]
TIMING = ("wall_s", "per_thread", "per_rank", "threads", "lanes", "concurrency", "message")
failures = []
# Rollouts of 5 s instead of the paper's 20 where a job only has to give the same bits on any rank
# count: that does not depend on their length, and the suite runs this test alone.
SECONDS = 5.0


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def timeless(r):
    """A result without what depends on timing (as tests/server/server_process.hpp's timeless)."""
    if isinstance(r, dict):
        return {k: timeless(v) for k, v in r.items() if k not in TIMING and k != "elapsed_s"}
    if isinstance(r, list):
        return [timeless(v) for v in r]
    return r


def cli(args, document, ranks=None, env=None):
    cmd = ([*MPI, str(ranks)] if ranks else []) + [BIN, *args]
    p = subprocess.run(cmd, input=json.dumps(document), capture_output=True, text=True, timeout=900,
                       env={**os.environ, **(env or {})})
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {p.returncode}\n{p.stderr}")
    return json.loads(p.stdout)


def same_bits():
    with open(os.path.join(EXAMPLES, "realistic-lab-cdpr.json")) as f:
        realistic = json.load(f)
    realistic["optimizer"].update({"population": 16, "iterations": 4})
    realistic["simulation"] = {**realistic.get("simulation", {}), "duration": SECONDS}
    jobs = {
        "paper job": {"simulation": {"duration": SECONDS}, "optimizer": {"iterations": 12}},
        "real-robot example": realistic,
        "cube-8 preset": {"plant": {"preset": "cube-8"}, "simulation": {"duration": SECONDS},
                          "optimizer": {"population": 16, "iterations": 4}},
        "nsga2, two objectives": {"simulation": {"duration": SECONDS},
                                  "optimizer": {"algorithm": "nsga2", "objectives": ["itae", "ise"], "population": 16, "iterations": 4}},
        "test function": {"problem": {"type": "function", "name": "rastrigin", "dim": 6},
                          "optimizer": {"population": 30, "iterations": 20}},
    }
    for name, doc in jobs.items():
        alone = timeless(cli(["optimize", "-"], doc))
        for ranks in (1, 2, 3):
            r = cli(["optimize", "-"], doc, ranks)
            check(timeless(r) == alone, f"optimize, {name}: the same result on {ranks} rank(s)")
            check(len(r["per_rank"]) == ranks, f"optimize, {name}: per_rank has {ranks} entries")
            check(r["per_rank"][0]["term_evaluations"] == sum(t["term_evaluations"] for t in r["per_thread"]),
                  f"optimize, {name}: rank 0's entry is its threads' sum")
            check(sum(w["term_evaluations"] for w in r["per_rank"]) == r["evaluations"] * len(doc.get("scenarios", [0])),
                  f"optimize, {name}: the ranks' evaluations add up to evaluations x scenarios")
    doc = {"simulation": {"duration": SECONDS}, "optimizer": {"iterations": 5}}
    args = ["compare", "-", "--algorithms", "da,pso,sbplx,cmaes", "--seeds", "2"]
    alone = timeless(cli(args, doc))
    for ranks in (2, 3):
        r = cli(args, doc, ranks)
        check(timeless(r) == alone, f"compare: the same result on {ranks} ranks")
        check(all(w["term_evaluations"] > 0 for w in r["per_rank"]), f"compare on {ranks} ranks: every rank evaluated")


class Service:
    def __init__(self, data, ranks=None, env=None):
        cmd = ([*MPI, str(ranks)] if ranks else []) + [BIN, "serve", "--listen", "127.0.0.1:0", "--data-dir", data]
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env={**os.environ, **(env or {})})
        line = self.p.stdout.readline()
        if "serving on http://" not in line:
            raise RuntimeError("the service did not start: " + line + self.p.stderr.read())
        self.url = line.split("serving on ")[1].split()[0]

    def get(self, path):
        with urllib.request.urlopen(self.url + path, timeout=30) as r:
            return json.load(r)

    def post(self, path, doc):
        req = urllib.request.Request(self.url + path, data=json.dumps(doc).encode(), method="POST",
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            return json.load(r)

    def wait(self, job, until=("succeeded", "failed", "cancelled"), seconds=300, progress=None):
        end = time.time() + seconds
        while time.time() < end:
            j = self.get("/v1/jobs/" + job)
            if j["status"] in until:
                return j
            if progress is not None and (j.get("progress") or {}).get("iteration", 0) >= progress:
                return j
            time.sleep(0.1)
        raise RuntimeError(f"job {job} still {j['status']} after {seconds} s")

    def stop(self, seconds=60):
        self.p.send_signal(signal.SIGTERM)
        return self.p.wait(timeout=seconds)


def service():
    doc = {"simulation": {"duration": SECONDS}, "optimizer": {"iterations": 20}}
    with tempfile.TemporaryDirectory() as data:
        s = Service(data, ranks=2)
        try:
            ranks = s.get("/v1/ranks")["ranks"]
            check([r["rank"] for r in ranks] == [0, 1] and ranks[1]["alive"], "service: GET /v1/ranks lists ranks 0 and 1")
            job = s.post("/v1/jobs", doc)["id"]
            result = s.wait(job)["result"]
            alone = cli(["optimize", "-"], doc)
            check(result["best_cost"] == alone["best_cost"] and result["gains"] == alone["gains"],
                  "service on 2 ranks: a job gives the CLI's bits")
            check(result["per_rank"][1]["term_evaluations"] > 0, "service on 2 ranks: rank 1 evaluated")
        finally:
            s.stop()


def dead_rank():  # (the paper's 20 s rollouts: the job must still be running when the rank dies)
    doc = {"optimizer": {"iterations": 150}}
    with tempfile.TemporaryDirectory() as data:
        s = Service(data, ranks=2)
        job = s.post("/v1/jobs", doc)["id"]
        s.wait(job, progress=20)
        victim = s.get("/v1/ranks")["ranks"][1]["pid"]
        os.kill(victim, signal.SIGKILL)
        started = time.time()
        try:
            code = s.p.wait(timeout=60)
            check(code != 0, f"dead rank: mpirun ends every rank, exit {code}, in {time.time() - started:.1f} s")
        except subprocess.TimeoutExpired:
            check(False, "dead rank: mpirun still running 60 s after rank 1 died")
            s.p.kill()
            return
        plain = Service(data)
        try:
            j = plain.wait(job)
            alone = cli(["optimize", "-"], doc)
            check(j["status"] == "succeeded" and j["result"]["best_cost"] == alone["best_cost"] and
                  j["result"]["gains"] == alone["gains"], "dead rank: the job resumes on restart with the bits of an uninterrupted run")
        finally:
            plain.stop()


def silent_rank():  # (as dead_rank)
    doc = {"optimizer": {"iterations": 150}}
    with tempfile.TemporaryDirectory() as data:
        s = Service(data, ranks=2, env={"CDPR_RANK_TIMEOUT": "2"})
        victim = s.get("/v1/ranks")["ranks"][1]["pid"]
        try:
            job = s.post("/v1/jobs", doc)["id"]
            s.wait(job, progress=10)
            os.kill(victim, signal.SIGSTOP)
            started = time.time()
            j = s.wait(job, seconds=60)
            check(j["status"] == "failed" and "rank 1 (host" in (j.get("error") or "") and "did not answer for 2 s" in j["error"],
                  f"silent rank: the job fails naming rank 1 in {time.time() - started:.1f} s: {j.get('error')}")
            ranks = s.get("/v1/ranks")["ranks"]
            check(not ranks[1]["alive"] and "did not answer" in ranks[1].get("lost", ""), "silent rank: GET /v1/ranks shows it lost")
            small = {"optimizer": {"iterations": 10}}
            after = s.wait(s.post("/v1/jobs", small)["id"])
            check(after["status"] == "succeeded" and after["result"]["best_cost"] == cli(["optimize", "-"], small)["best_cost"],
                  "silent rank: the next job runs on rank 0 alone with the same bits")
        finally:
            os.kill(victim, signal.SIGCONT)
            try:
                s.stop()
            except subprocess.TimeoutExpired:
                check(False, "silent rank: mpirun still running 60 s after SIGTERM")
                s.p.kill()


if __name__ == "__main__":
    for part in (same_bits, service, dead_rank, silent_rank):
        try:
            part()
        except Exception as e:  # a part that cannot run is a failure, named
            check(False, f"{part.__name__}: {e}")
    print(f"{len(failures)} failure(s)")
    sys.exit(1 if failures else 0)
