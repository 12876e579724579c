"""The command line every results/ script shares: the binary to run, DA's budget, the output folder."""
import argparse


def parse(doc):
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("binary", nargs="?", default="build/cdpr-tune")
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--iterations", type=int, default=250)
    ap.add_argument("--out", default="results")
    return ap.parse_args()
