#!/usr/bin/env python3
"""Independent reference implementation of the objective (paper eq. 5, docs/design.md 5) in
numba-compiled Python: the same propagation as gyrocomp's, one candidate at a time.

Used for two things:
  1. correctness: J of the nominal and the true model agree with `gyrocomp objective
     --epoch-every 1 --accel-window 0` (printed side by side);
  2. speed: ns per sample per candidate of this loop, to compare with `gyrocomp bench`
     / params.json `elapsed_s / evaluations / samples` measured in the same run.

Usage: python3 crates/gyrocomp-report/benches/numba_reference.py LOG_DIR [--threads]
With LOG_DIR a 5000-sample turntable log, it also runs `gyrocomp bench --json` and prints
the speed ratio to its end-to-end PSO 50 x 500 (every sample an epoch).
(LOG_DIR from `gyrocomp simulate turntable --out LOG_DIR`; needs numpy and numba:
`pip install numba`.)
"""
import json
import subprocess
import sys
import time

import numpy as np
from numba import njit, prange


@njit(cache=True)
def objective(t, gyro, accel, q):
    n = t.shape[0]
    # alignment: mean accelerometer gravity over the first second
    m = 0
    fx = fy = fz = 0.0
    while m < n and t[m] - t[0] < 1.0:
        fx += accel[m, 0]; fy += accel[m, 1]; fz += accel[m, 2]
        m += 1
    gx, gy, gz = -fx, -fy, -fz
    roll = np.arctan2(gy, gz)
    pitch = np.arctan2(-gx, np.sqrt(gy * gy + gz * gz))
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    # q = Rz(0) Ry(pitch) Rx(roll)
    w = cp * cr; x = cp * sr; y = sp * cr; z = -sp * sr
    total = 0.0
    for k in range(n):
        # gravity direction in body axes: third row of R(q)
        bx = 2 * (x * z - w * y); by = 2 * (y * z + w * x); bz = w * w - x * x - y * y + z * z
        ax, ay, az = -accel[k, 0], -accel[k, 1], -accel[k, 2]
        an = np.sqrt(ax * ax + ay * ay + az * az)
        ax /= an; ay /= an; az /= an
        cx = ay * bz - az * by; cy = az * bx - ax * bz; cz = ax * by - ay * bx
        total += np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)
        dt = t[k + 1] - t[k] if k + 1 < n else t[k] - t[k - 1]
        ux = gyro[k, 0] - q[9]; uy = gyro[k, 1] - q[10]; uz = gyro[k, 2] - q[11]
        tx = (q[0] * ux + q[1] * uy + q[2] * uz) * dt
        ty = (q[3] * ux + q[4] * uy + q[5] * uz) * dt
        tz = (q[6] * ux + q[7] * uy + q[8] * uz) * dt
        phi = np.sqrt(tx * tx + ty * ty + tz * tz)
        c = np.cos(phi / 2)
        s = np.sin(phi / 2) / phi if phi > 1e-12 else 0.5
        dw, dx, dy, dz = c, s * tx, s * ty, s * tz
        w, x, y, z = (w * dw - x * dx - y * dy - z * dz,
                      w * dx + x * dw + y * dz - z * dy,
                      w * dy - x * dz + y * dw + z * dx,
                      w * dz + x * dy - y * dx + z * dw)
    return total / n


@njit(parallel=True, cache=True)
def population(t, gyro, accel, qs):
    out = np.empty(qs.shape[0])
    for i in prange(qs.shape[0]):
        out[i] = objective(t, gyro, accel, qs[i])
    return out


def main():
    d = sys.argv[1]
    data = np.loadtxt(f"{d}/imu.csv", delimiter=",", skiprows=1)
    t, gyro, accel = data[:, 0].copy(), data[:, 1:4].copy(), data[:, 4:7].copy()
    truth = np.array(json.load(open(f"{d}/truth.json"))["q"])
    nominal = np.array([1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0], dtype=float)
    for name, q, extra in [("nominal", nominal, []), ("truth", truth, ["--params", f"{d}/truth.json"])]:
        ours = objective(t, gyro, accel, q)
        out = subprocess.run(["cargo", "run", "--release", "-q", "--", "objective", f"{d}/imu.csv",
                              "--epoch-every", "1", "--accel-window", "0", "--json"] + extra,
                             capture_output=True, text=True, check=True).stdout
        theirs = json.loads(out)["objective_deg"]
        print(f"J({name}): numba {np.degrees(ours):.6f} deg, gyrocomp {theirs:.6f} deg, "
              f"ratio {theirs / np.degrees(ours):.6f}")
    rng = np.random.default_rng(1)
    qs = nominal + rng.uniform(-0.01, 0.01, size=(50, 12)) * np.r_[np.ones(9), 1e-1 * np.ones(3)]
    fn = population if "--threads" in sys.argv else (lambda t, g, a, qs: np.array([objective(t, g, a, q) for q in qs]))
    fn(t, gyro, accel, qs)  # compile / warm up
    reps, start = 0, time.perf_counter()
    while reps < 3 or time.perf_counter() - start < 2.0:
        fn(t, gyro, accel, qs)
        reps += 1
    el = (time.perf_counter() - start) / reps
    mode = "all cores (prange)" if "--threads" in sys.argv else "one core"
    numba_ns = el * 1e9 / (len(t) * len(qs))
    print(f"numba loop, {mode}: {numba_ns:.2f} ns per sample per candidate "
          f"({len(t)} samples x {len(qs)} candidates, {el * 1e3:.2f} ms per population)")
    # gyrocomp's own pace in the same run: `gyrocomp bench`'s end-to-end PSO 50 x 500 on
    # its built-in 5000-sample turntable log, every sample an epoch (the optimiser and
    # the kernel alone: `calibrate` now runs LM first, stops a metaheuristic early and
    # fits a held-out part too, so its elapsed_s / evaluations is no kernel's pace)
    out = subprocess.run(["cargo", "run", "--release", "-q", "--", "bench", "--json"],
                         capture_output=True, text=True, check=True)
    bench = json.loads(out.stdout)
    pso = next(e for e in bench["end_to_end"] if e["method"] == "pso")
    ns = pso["elapsed_s"] / pso["evaluations"] / pso["samples"] * 1e9
    m = bench["machine"]
    print(f"gyrocomp bench, end-to-end pso {pso['pop']} x {pso['iters']} ({pso['samples']} samples, "
          f"every sample; {m['brand']} {m['microarchitecture']}, {bench['instruction_set']}, "
          f"{bench['threads']} threads): {pso['elapsed_s']:.3f} s, {pso['evaluations']} evaluations, "
          f"{ns:.3f} ns per sample per candidate: {numba_ns / ns:.1f} times the numba loop")

if __name__ == "__main__":
    main()
