"""What every results/ script shares: its command line (the binary to run, DA's budget, the output
folder, and any options of its own), running a cdpr-tune command on a document, and reading a gain
matrix's diagonal."""
import argparse
import json
import subprocess
import sys


def parse(doc, population=100, iterations=250, extra=()):
    """extra: (flag, type, default) of the script's own options."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("binary", nargs="?", default="build/cdpr-tune")
    ap.add_argument("--population", type=int, default=population)
    ap.add_argument("--iterations", type=int, default=iterations)
    ap.add_argument("--out", default="results")
    for flag, kind, default in extra:
        ap.add_argument(flag, type=kind, default=default)
    return ap.parse_args()


def run(binary, cmd, doc):
    """`binary cmd…` with the document on stdin; its JSON output, or exit with its stderr."""
    p = subprocess.run([binary] + cmd, input=json.dumps(doc), capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed: {p.stderr}")
    return json.loads(p.stdout)


def diag(m):
    """The diagonal of a gain matrix as optimize reports it (3 × 3, or 6 × 6 on a platform)."""
    return [m[i][i] for i in range(len(m))]
