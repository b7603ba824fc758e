"""Time one calibration from Python (numpy arrays) against the command line on the same
log, interleaved, and check the two params.json agree.

    python scripts/python_vs_cli.py LOG.csv [--runs 3] [-- CLI calibrate options]

The log is read once with pandas (not timed); each Python run times `gyrocomp.Log(...)`
from the arrays plus `gyrocomp.calibrate(log, ...)`; each command-line run times the
whole process (`gyrocomp calibrate LOG.csv ... --out p.json`, its CSV reading included).
Python options are the command-line ones after `--` with dashes as underscores
(`--method lm` -> method="lm").
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import pandas as pd

import gyrocomp

ROOT = pathlib.Path(__file__).resolve().parents[1]


def python_options(args):
    """`--method lm --no-team` -> {"method": "lm", "no_team": True} (numbers as numbers)."""
    out, i = {}, 0
    while i < len(args):
        key = args[i].lstrip("-").replace("-", "_")
        if i + 1 < len(args) and not args[i + 1].startswith("--"):
            v = args[i + 1]
            for conv in (int, float):
                try:
                    v = conv(v)
                    break
                except ValueError:
                    pass
            out[key], i = v, i + 2
        else:
            out[key], i = True, i + 1
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--cli", default=str(ROOT / "target" / "release" / "gyrocomp"))
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    a = ap.parse_args(argv[:cut])
    cli_args = argv[cut + 1:]
    opts = python_options(cli_args)
    df = pd.read_csv(a.log)
    cols = df.columns
    g, acc = df[["gx", "gy", "gz"]].to_numpy(), df[["ax", "ay", "az"]].to_numpy()
    t = df["t"].to_numpy() if "t" in cols else None
    extra = {k: df[k].to_numpy() for k in ("temp_c", "md") if k in cols}
    print(f"{a.log}: {len(df)} samples; options {opts}", flush=True)
    py, cl = [], []
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d) / "p.json"
        for run in range(a.runs):
            start = time.perf_counter()
            subprocess.run([a.cli, "calibrate", a.log, *cli_args, "--out", str(out)],
                           check=True, stderr=subprocess.DEVNULL)
            cl.append(time.perf_counter() - start)
            start = time.perf_counter()
            log = gyrocomp.Log(t, g, acc, name=a.log, **extra)
            built = time.perf_counter() - start
            cal = gyrocomp.calibrate(log, **opts)
            py.append(time.perf_counter() - start)
            print(f"run {run + 1}: cli {cl[-1]:.2f} s, python {py[-1]:.2f} s "
                  f"(Log from arrays {built * 1e3:.0f} ms)", flush=True)
            x, y = json.loads(cal.to_json()), json.loads(out.read_text())
            x.pop("elapsed_s"), y.pop("elapsed_s")
            assert x == y, "python and the command line disagree"
    mc, mp = statistics.median(cl), statistics.median(py)
    print(f"median: cli {mc:.2f} s, python {mp:.2f} s, python / cli = {mp / mc:.3f} "
          f"(min {min(py) / min(cl):.3f}); params.json equal")


if __name__ == "__main__":
    sys.exit(main())
