#!/usr/bin/env python3
"""Near-minimax (Chebyshev) polynomial coefficients of the kernel's series.

Generator of the `*_C` tables in crates/gyrocomp/src/objective/kernel.rs; run `python3 scripts/minimax.py` (needs
mpmath, which ships with sympy) and paste its output. Each fit is mpmath's `chebyfit`
at 40 significant digits; the printed error is the fit's largest absolute error over
the interval (the functions are ~1 there, so it is also the relative error), before the
coefficients are rounded to f64 (half an ulp each, weighted by powers of the small
argument). Coefficients are printed highest power first, as `horner` takes them.
"""
import mpmath as mp

mp.mp.dps = 40


def chord_asin(y):
    """2 asin(c/2) / c with c = sqrt(y): the epoch angle over the chord |G - g|."""
    if y == 0:
        return mp.mpf(1)
    c = mp.sqrt(y)
    return 2 * mp.asin(c / 2) / c


def sinc(x):
    """sin(phi) / phi with phi = sqrt(x)."""
    if x == 0:
        return mp.mpf(1)
    p = mp.sqrt(x)
    return mp.sin(p) / p


def versc(x):
    """(1 - cos(phi)) / phi^2 with phi = sqrt(x), as 2 sin^2(phi/2) / phi^2."""
    if x == 0:
        return mp.mpf(1) / 2
    p = mp.sqrt(x)
    return 2 * mp.sin(p / 2) ** 2 / x


def atan_over(z):
    """atan(r) / r with r = sqrt(z), |r| <= tan(pi/8) after atan2_pos's reduction."""
    if z == 0:
        return mp.mpf(1)
    r = mp.sqrt(z)
    return mp.atan(r) / r


FITS = [
    ("CHORD_ASIN_C", chord_asin, mp.mpf(1) / 4, 9),
    ("SINC_C", sinc, mp.mpf(4) / 100, 5),
    ("VERSC_C", versc, mp.mpf(4) / 100, 5),
    ("ATAN_C", atan_over, mp.tan(mp.pi / 8) ** 2, 12),
]

for name, f, hi, n in FITS:
    poly, err = mp.chebyfit(f, [0, hi], n, error=True)
    print(f"// {f.__doc__.strip()} on [0, {mp.nstr(hi, 3)}]: fit error {mp.nstr(err, 2)}")
    print(f"const {name}: [f64; {n}] = [")
    for c in poly:
        print(f"    {float(c)!r},")
    print("];")

# Reference values for the tests (kernel::tests::series_match_the_reference), written
# beside them: name, argument (exactly representable), value to 20 digits.
if __name__ == "__main__":
    import pathlib

    out = pathlib.Path(__file__).resolve().parent.parent / "crates" / "gyrocomp" / "tests" / "data" / "series_reference.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = ["name,x,value"]
    for name, f, hi, _ in FITS:
        for k in range(257):
            x = float(hi) * k / 256  # the f64 argument the test passes
            rows.append(f"{name},{x!r},{mp.nstr(f(mp.mpf(x)), 20)}")
    out.write_text("\n".join(rows) + "\n")
    print(f"// wrote {out.relative_to(out.parent.parent.parent)}")
