#!/usr/bin/env python3
"""Reference positions for crates/gyrocomp/src/wellpath.rs: 101 stations over 1000 m of measured depth
(a vertical start, a build, a turn, a hold and a drop; numpy seed 7 adds survey noise),
positioned by welleng's minimum curvature (welleng.survey.Survey: n, e, tvd, dls).

    pip install welleng
    python3 scripts/mincurve_reference.py

writes crates/gyrocomp/tests/data/mincurve_reference.csv: md_m, inc_deg, azi_deg, north_m, east_m,
tvd_m, dls_deg_30m.
"""
import csv
import os

import numpy as np
import welleng as we

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    rng = np.random.default_rng(7)
    md = np.linspace(0.0, 1000.0, 101)
    inc = np.clip(np.interp(md, [0, 200, 500, 700, 1000], [0, 0, 45, 45, 20]), 0, None)
    azi = np.interp(md, [0, 300, 600, 1000], [30, 30, 120, 150])
    inc = np.clip(inc + rng.normal(0, 0.05, md.size), 0, None)
    inc[0] = 0.0
    azi = (azi + rng.normal(0, 0.2, md.size)) % 360.0
    s = we.survey.Survey(md=md, inc=inc, azi=azi)
    path = os.path.join(HERE, "..", "crates", "gyrocomp", "tests", "data", "mincurve_reference.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["md_m", "inc_deg", "azi_deg", "north_m", "east_m", "tvd_m", "dls_deg_30m"])
        for k in range(md.size):
            w.writerow([repr(float(v)) for v in (md[k], inc[k], azi[k], s.n[k], s.e[k], s.tvd[k], s.dls[k])])
    print("wrote", path)


if __name__ == "__main__":
    main()
