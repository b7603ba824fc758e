"""Reference values for crates/gyrocomp/src/stats/dist.rs (the survival functions of the F and chi^2
distributions), from scipy. Run: python3 scripts/stats_reference.py (writes
crates/gyrocomp/tests/data/f_reference.csv and crates/gyrocomp/tests/data/chi2_reference.csv)."""
from pathlib import Path

from scipy import stats

out = Path(__file__).resolve().parent.parent / "crates" / "gyrocomp" / "tests" / "data"
with open(out / "f_reference.csv", "w") as fh:
    fh.write("f,d1,d2,sf\n")
    for d1 in [1, 2, 3, 6, 9, 12]:
        for d2 in [1, 4, 10, 30, 100, 1000, 20000]:
            for f in [0.05, 0.5, 1.0, 2.0, 4.4, 10.0, 50.0]:
                fh.write(f"{f!r},{d1},{d2},{float(stats.f.sf(f, d1, d2))!r}\n")
with open(out / "chi2_reference.csv", "w") as fh:
    fh.write("x,k,sf\n")
    for k in [1, 2, 3, 6, 9, 12, 21, 40]:
        for x in [0.01, 0.5, 1.0, 3.0, 9.0, 23.0, 50.0, 120.0, 200.0, 400.0]:
            fh.write(f"{x!r},{k},{float(stats.chi2.sf(x, k))!r}\n")
