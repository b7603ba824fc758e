#!/usr/bin/env python3
"""Reference values for tests/allan.rs: a 4096-sample static log at 100 Hz (white noise,
a Gauss-Markov drift and a slow ramp on each axis; numpy seed 20261217) and
allantools' overlapping Allan deviation (oadev, data_type='freq', taus='octave') of each
of its six channels, as read back from the file.

    pip install allantools numpy
    python3 scripts/allan_reference.py

writes crates/gyrocomp/tests/data/allan_input.csv and crates/gyrocomp/tests/data/allan_reference.csv
(channel 0-2 gyro x, y, z in rad/s, 3-5 accelerometer x, y, z in m/s^2).
"""
import csv
import os

import allantools
import numpy as np

RATE = 100.0
N = 4096
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "crates", "gyrocomp", "tests", "data")


def main():
    rng = np.random.default_rng(20261217)
    t = np.arange(N) / RATE
    cols = []
    for c in range(6):
        white = rng.normal(0.0, [2e-3, 3e-3, 1.5e-3, 0.01, 0.012, 0.008][c], N)
        gm = np.zeros(N)
        phi = np.exp(-1.0 / (RATE * 5.0))
        e = rng.normal(0.0, 1e-4, N)
        for k in range(1, N):
            gm[k] = phi * gm[k - 1] + e[k]
        ramp = 1e-5 * (c + 1) * t
        base = [0.001, -0.002, 0.0005, 0.05, -0.03, -9.80665][c]
        cols.append(base + white + gm + ramp)
    path = os.path.join(OUT, "allan_input.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["t", "gx", "gy", "gz", "ax", "ay", "az"])
        for k in range(N):
            w.writerow([repr(float(t[k]))] + [repr(float(cols[c][k])) for c in range(6)])
    # read back what the file holds, exactly as gyrocomp will
    with open(path) as f:
        rows = list(csv.reader(f))[1:]
    data = np.array([[float(v) for v in r[1:]] for r in rows])
    with open(os.path.join(OUT, "allan_reference.csv"), "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["channel", "m", "tau_s", "adev"])
        for c in range(6):
            taus, adev, _, ns = allantools.oadev(
                data[:, c], rate=RATE, data_type="freq", taus="octave"
            )
            for tau, a in zip(taus, adev):
                w.writerow([c, int(round(tau * RATE)), repr(float(tau)), repr(float(a))])
    print("wrote", path, "and allan_reference.csv")


if __name__ == "__main__":
    main()
