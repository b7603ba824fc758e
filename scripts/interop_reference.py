#!/usr/bin/env python3
"""Reference values for tests/cli.rs `exported_calibrations_apply_as_their_tools_apply_them`:
the files `gyrocomp export` wrote from crates/gyrocomp/tests/data/interop_params.json, applied to the raw
log crates/gyrocomp/tests/data/interop_raw.csv by the other tools' own rules:

- imucal (the package itself, pip install imucal): FerrarisCalibrationInfo loaded from
  crates/gyrocomp/tests/data/interop_imucal.json, `calibrate(acc, gyr, "m/s^2", "rad/s")`;
- imu_tk (C++, not on a registry): its documented model X = T K (X_raw - B), applied here
  with numpy to the 21 numbers of crates/gyrocomp/tests/data/interop_gyro.calib and interop_acc.calib.

    gyrocomp export crates/gyrocomp/tests/data/interop_params.json --format imucal --out crates/gyrocomp/tests/data/interop_imucal.json
    gyrocomp export crates/gyrocomp/tests/data/interop_params.json --format imu_tk --out crates/gyrocomp/tests/data/interop
    python3 scripts/interop_reference.py

writes crates/gyrocomp/tests/data/interop_applied_imucal.csv and interop_applied_imu_tk.csv
(t, gx, gy, gz, ax, ay, az: calibrated).
"""
import csv
import os

import numpy as np
from imucal.management import load_calibration_info

HERE = os.path.dirname(os.path.abspath(__file__))
D = os.path.join(HERE, "..", "crates", "gyrocomp", "tests", "data")


def read_raw():
    with open(os.path.join(D, "interop_raw.csv")) as f:
        rows = list(csv.reader(f))[1:]
    a = np.array([[float(v) for v in r] for r in rows])
    return a[:, 0], a[:, 1:4], a[:, 4:7]


def write(name, t, gyr, acc):
    with open(os.path.join(D, name), "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["t", "gx", "gy", "gz", "ax", "ay", "az"])
        for k in range(len(t)):
            w.writerow([repr(float(t[k]))] + [repr(float(v)) for v in gyr[k]] + [repr(float(v)) for v in acc[k]])


def triad(name):
    with open(os.path.join(D, name)) as f:
        v = np.array([float(x) for x in f.read().split()])
    return v[0:9].reshape(3, 3), v[9:18].reshape(3, 3), v[18:21]


def main():
    t, gyr, acc = read_raw()
    cal = load_calibration_info(os.path.join(D, "interop_imucal.json"))
    acc_c, gyr_c = cal.calibrate(acc, gyr, "m/s^2", "rad/s")
    write("interop_applied_imucal.csv", t, gyr_c, acc_c)
    tg, kg, bg = triad("interop_gyro.calib")
    ta, ka, ba = triad("interop_acc.calib")
    gyr_t = ((tg @ kg) @ (gyr - bg).T).T
    acc_t = ((ta @ ka) @ (acc - ba).T).T
    write("interop_applied_imu_tk.csv", t, gyr_t, acc_t)
    print("wrote interop_applied_imucal.csv and interop_applied_imu_tk.csv")


if __name__ == "__main__":
    main()
