//! The fast path of the objective: a population of candidates propagated side by side
//! in SIMD lanes (structure of arrays), one pass over the log per chunk of [`LANES`]
//! candidates, chunks split across threads with rayon.
//!
//! Per sample and lane: `θ = P (ω_raw dt) - (P b) dt` (paper eq. 2 times dt), the exact
//! rotation increment `exp(θ/2) = (cos(φ/2), sin(φ/2)/φ θ)` with `φ = |θ|`, and the
//! Hamilton product `q ⊗ exp(θ/2)`. For `φ ≤ 0.2` rad per sample (1146 deg/s at 100 Hz,
//! 344 deg/s at 30 Hz) the sine and cosine come from their Taylor series in
//! `u = (φ/2)² ≤ 0.01` up to `u⁴`; the series alternate with decreasing terms, so the
//! truncation error is below the first omitted term, `u⁵/10! < 3e-17` for the cosine
//! and `u⁵/11! < 3e-18` for `sin(h)/h`, under one ulp. Lanes with `φ > 0.2` fall back to
//! libm. Products and sums use IEEE fused multiply-add (`f64::mul_add`, correctly
//! rounded in hardware or in libm), so every instruction set gives bit-identical
//! results, and a candidate's result never depends on its lane neighbours.
//!
//! Epoch angles (`atan2` with one division and a series, [`atan2_pos`]) are taken in a
//! separate pass over blocks of buffered epochs, so their divider latency does not stall
//! the rotation chain.

use crate::model::NQ;
use crate::objective::{Aggregate, Objective};
use rayon::prelude::*;

/// Largest `φ²` (rad²) the series serve: `φ ≤ 0.2` rad per sample (1146 deg/s at 100 Hz).
pub const SERIES_MAX_PHI2: f64 = 0.04;

/// Candidates per SIMD chunk (wide chunks, for large batches).
pub const LANES: usize = 16;

/// Candidates per SIMD chunk for batches too small to give every thread a wide chunk.
pub const NARROW_LANES: usize = 8;

/// Lanes of one chunk (`W` candidates side by side).
type L<const W: usize> = [f64; W];

/// Evaluate a population (see [`Objective::eval_batch`]).
pub fn eval_batch(obj: &Objective, qs: &[[f64; NQ]], out: &mut [f64], quality: Option<&mut [f64]>) {
    assert_eq!(qs.len(), out.len(), "one output per candidate");
    // wide chunks when there is enough work for every thread, narrow ones otherwise (a
    // lane's result does not depend on the chunk width)
    if qs.len() >= LANES * rayon::current_num_threads() {
        eval_batch_w::<LANES>(obj, qs, out, quality)
    } else {
        eval_batch_w::<NARROW_LANES>(obj, qs, out, quality)
    }
}

fn eval_batch_w<const W: usize>(
    obj: &Objective,
    qs: &[[f64; NQ]],
    out: &mut [f64],
    quality: Option<&mut [f64]>,
) {
    let chunks: Vec<(L<W>, L<W>)> = if quality.is_some() {
        qs.par_chunks(W)
            .map(|c| eval_chunk_dispatch::<W, true>(obj, c))
            .collect()
    } else {
        qs.par_chunks(W)
            .map(|c| eval_chunk_dispatch::<W, false>(obj, c))
            .collect()
    };
    let m = obj.epochs.len() as f64;
    let mut qual = quality;
    for (ci, (sum, cos)) in chunks.iter().enumerate() {
        for l in 0..W {
            let i = ci * W + l;
            if i >= qs.len() {
                break;
            }
            out[i] = match obj.aggregate {
                Aggregate::Mean => sum[l] / m,
                Aggregate::Rms => (sum[l] / m).sqrt(),
            };
            if let Some(q) = qual.as_deref_mut() {
                q[i] = (cos[l] / m).clamp(0.0, 1.0);
            }
        }
    }
}

/// Evaluate one chunk, choosing the widest instruction set the CPU has at run time.
fn eval_chunk_dispatch<const W: usize, const Q: bool>(
    obj: &Objective,
    c: &[[f64; NQ]],
) -> (L<W>, L<W>) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { eval_chunk_avx512::<W, Q>(obj, c) };
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { eval_chunk_avx2::<W, Q>(obj, c) };
        }
    }
    eval_chunk::<W, Q>(obj, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn eval_chunk_avx512<const W: usize, const Q: bool>(
    obj: &Objective,
    c: &[[f64; NQ]],
) -> (L<W>, L<W>) {
    eval_chunk::<W, Q>(obj, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn eval_chunk_avx2<const W: usize, const Q: bool>(
    obj: &Objective,
    c: &[[f64; NQ]],
) -> (L<W>, L<W>) {
    eval_chunk::<W, Q>(obj, c)
}

/// Evaluate one chunk on the instruction set the crate was compiled for (the portable
/// path, also what the dispatch tests compare against).
#[cfg(test)]
pub(crate) fn eval_chunk_portable<const W: usize>(
    obj: &Objective,
    c: &[[f64; NQ]],
) -> (L<W>, L<W>) {
    eval_chunk::<W, true>(obj, c)
}

/// The per-chunk pass: returns per lane (sum of θ or θ², sum of cos θ).
#[inline(always)]
fn eval_chunk<const W: usize, const QUALITY: bool>(
    obj: &Objective,
    cands: &[[f64; NQ]],
) -> (L<W>, L<W>) {
    // structure of arrays: P entries and c = P b per lane; idle lanes hold the nominal model
    let mut p = [[0.0; W]; 9];
    let mut ncb = [[0.0; W]; 3];
    for l in 0..W {
        let q = cands
            .get(l)
            .copied()
            .unwrap_or(crate::model::ErrorModel::nominal().to_q());
        for k in 0..9 {
            p[k][l] = q[k];
        }
        for r in 0..3 {
            ncb[r][l] = -(q[3 * r] * q[9] + q[3 * r + 1] * q[10] + q[3 * r + 2] * q[11]);
        }
    }
    let q0 = obj.initial_attitude();
    let mut qw = [q0.w; W];
    let mut qx = [q0.i; W];
    let mut qy = [q0.j; W];
    let mut qz = [q0.k; W];
    // running (prefix) sums of the propagated gravity, for the matched filter
    let mut sx = [0.0; W];
    let mut sy = [0.0; W];
    let mut sz = [0.0; W];
    let cap = obj.max_open.max(1);
    let mut ring = vec![[[0.0; W]; 3]; cap];
    let (mut head, mut tail) = (0usize, 0usize);
    let mut acc = [0.0; W];
    let mut acc_cos = [0.0; W];
    let mut epoch = 0usize;
    let mut block = [([0.0; W], [0.0; W]); BLOCK];
    let mut nblock = 0usize;
    let rms = obj.aggregate == Aggregate::Rms;
    let filtered = obj.filtered;
    let down_n = obj.down_n.as_deref();

    for (i, s) in obj.steps.iter().enumerate() {
        let ev = obj.events[i];
        if filtered || ev != 0 {
            // gravity direction in body axes, scaled by |q|^2
            let (gx, gy, gz) = match down_n {
                None => down_in_body(&qw, &qx, &qy, &qz),
                Some(v) => to_body(&qw, &qx, &qy, &qz, &v[i]),
            };
            if filtered {
                for _ in 0..(ev & 0xffff) {
                    ring[head % cap] = [sx, sy, sz];
                    head += 1;
                }
                for l in 0..W {
                    sx[l] += gx[l];
                    sy[l] += gy[l];
                    sz[l] += gz[l];
                }
            }
            for _ in 0..(ev >> 16) {
                let (wx, wy, wz) = if filtered {
                    let st = ring[tail % cap];
                    tail += 1;
                    (sub(&sx, &st[0]), sub(&sy, &st[1]), sub(&sz, &st[2]))
                } else {
                    (gx, gy, gz)
                };
                let gr = obj.epochs[epoch].g_ref;
                epoch += 1;
                // |G × g|² and G · g go to the block; angles are taken in a separate,
                // pipelined pass (their sqrt/div latency would otherwise stall the
                // rotation chain)
                let slot = &mut block[nblock];
                for l in 0..W {
                    let cx = fma(wz[l], gr[1], -(wy[l] * gr[2]));
                    let cy = fma(wx[l], gr[2], -(wz[l] * gr[0]));
                    let cz = fma(wy[l], gr[0], -(wx[l] * gr[1]));
                    slot.0[l] = fma(cx, cx, fma(cy, cy, cz * cz));
                    slot.1[l] = fma(gr[0], wx[l], fma(gr[1], wy[l], gr[2] * wz[l]));
                }
                nblock += 1;
                if nblock == BLOCK {
                    angle_pass::<W, QUALITY>(
                        &block[..nblock],
                        rms,
                        !filtered,
                        &mut acc,
                        &mut acc_cos,
                    );
                    nblock = 0;
                }
            }
        }
        // increment: θ = P (ω_raw dt) - (P b) dt
        let (rx, ry, rz, dt) = (s[0], s[1], s[2], s[3]);
        let mut tx = [0.0; W];
        let mut ty = [0.0; W];
        let mut tz = [0.0; W];
        let mut phi2 = [0.0; W];
        for l in 0..W {
            tx[l] = fma(
                p[0][l],
                rx,
                fma(p[1][l], ry, fma(p[2][l], rz, ncb[0][l] * dt)),
            );
            ty[l] = fma(
                p[3][l],
                rx,
                fma(p[4][l], ry, fma(p[5][l], rz, ncb[1][l] * dt)),
            );
            tz[l] = fma(
                p[6][l],
                rx,
                fma(p[7][l], ry, fma(p[8][l], rz, ncb[2][l] * dt)),
            );
            phi2[l] = fma(tx[l], tx[l], fma(ty[l], ty[l], tz[l] * tz[l]));
        }
        let (mut c, mut sc) = ([0.0; W], [0.0; W]);
        let mut big = false;
        for l in 0..W {
            let (cl, sl) = half_angle_series(phi2[l]);
            c[l] = cl;
            sc[l] = sl;
            big |= phi2[l] > SERIES_MAX_PHI2;
        }
        if big {
            for l in 0..W {
                if phi2[l] > SERIES_MAX_PHI2 {
                    let phi = phi2[l].sqrt();
                    c[l] = (0.5 * phi).cos();
                    sc[l] = (0.5 * phi).sin() / phi;
                }
            }
        }
        for l in 0..W {
            let (dw, dx, dy, dz) = (c[l], sc[l] * tx[l], sc[l] * ty[l], sc[l] * tz[l]);
            let (w, x, y, z) = (qw[l], qx[l], qy[l], qz[l]);
            qw[l] = fma(w, dw, -fma(x, dx, fma(y, dy, z * dz)));
            qx[l] = fma(w, dx, fma(x, dw, fma(y, dz, -(z * dy))));
            qy[l] = fma(w, dy, fma(-x, dz, fma(y, dw, z * dx)));
            qz[l] = fma(w, dz, fma(x, dy, fma(-y, dx, z * dw)));
        }
    }
    angle_pass::<W, QUALITY>(&block[..nblock], rms, !filtered, &mut acc, &mut acc_cos);
    (acc, acc_cos)
}

/// Epochs buffered before an angle pass.
const BLOCK: usize = 64;

/// Accumulate θ (or θ²) and cos θ of buffered epochs `(|G × g|², G · g)` per lane.
///
/// With `unit` (unfiltered epochs: `|G| = 1` and `|g| = |q|² = 1` to rounding), lanes
/// with `G · g > 0` and `|G × g|² ≤ 1/16` (θ ≤ 14.5°) take `θ = asin |G × g|` from its
/// series (no division); the others, and every lane when any needs it, take
/// [`atan2_pos`] and are selected per lane, so a lane's value never depends on its
/// neighbours.
#[inline(always)]
fn angle_pass<const W: usize, const QUALITY: bool>(
    block: &[(L<W>, L<W>)],
    rms: bool,
    unit: bool,
    acc: &mut L<W>,
    acc_cos: &mut L<W>,
) {
    for (s2, d) in block {
        let mut sn = [0.0; W];
        let mut th = [0.0; W];
        let mut all_fast = unit;
        for l in 0..W {
            sn[l] = s2[l].sqrt();
            let fast = d[l] > 0.0 && s2[l] <= ASIN_MAX_S2;
            th[l] = asin_series(sn[l], s2[l]);
            all_fast &= fast;
        }
        if !all_fast {
            for l in 0..W {
                let fast = unit && d[l] > 0.0 && s2[l] <= ASIN_MAX_S2;
                if !fast {
                    th[l] = atan2_pos(sn[l], d[l]);
                }
            }
        }
        for l in 0..W {
            acc[l] = if rms {
                fma(th[l], th[l], acc[l])
            } else {
                acc[l] + th[l]
            };
            if QUALITY {
                acc_cos[l] += d[l] / fma(sn[l], sn[l], d[l] * d[l]).sqrt();
            }
        }
    }
}

/// Largest `|G × g|²` served by [`asin_series`] (θ ≤ 14.5°).
const ASIN_MAX_S2: f64 = 0.0625;

/// `asin x` for `0 ≤ x ≤ 1/4` (`x2 = x²`): `Σ c_k x^(2k+1)`,
/// `c_k = (2k)! / (4^k (k!)² (2k+1))`, to `k = 12`; the terms decrease geometrically
/// (ratio < x² ≤ 1/16), so the truncation error is below `2 c_13 x^27 < 1e-18 x`.
#[inline(always)]
pub fn asin_series(x: f64, x2: f64) -> f64 {
    const C: [f64; 13] = asin_coefficients();
    let mut p = C[12];
    for k in (0..12).rev() {
        p = fma(p, x2, C[k]);
    }
    x * p
}

const fn asin_coefficients() -> [f64; 13] {
    let mut c = [0.0; 13];
    let mut k = 0;
    // c_k = prod_{j=1..k} (2j-1)/(2j) / (2k+1)
    let mut ratio = 1.0;
    while k < 13 {
        c[k] = ratio / (2 * k + 1) as f64;
        ratio *= (2 * k + 1) as f64 / (2 * k + 2) as f64;
        k += 1;
    }
    c
}

/// `a * b + c` with one rounding (IEEE fused multiply-add: the same result on every
/// instruction set, in hardware or in libm).
#[inline(always)]
fn fma(a: f64, b: f64, c: f64) -> f64 {
    a.mul_add(b, c)
}

#[inline(always)]
fn sub<const W: usize>(a: &L<W>, b: &L<W>) -> L<W> {
    let mut o = *a;
    for l in 0..W {
        o[l] -= b[l];
    }
    o
}

#[inline(always)]
fn down_in_body<const W: usize>(w: &L<W>, x: &L<W>, y: &L<W>, z: &L<W>) -> (L<W>, L<W>, L<W>) {
    let (mut gx, mut gy, mut gz) = ([0.0; W], [0.0; W], [0.0; W]);
    for l in 0..W {
        gx[l] = fma(x[l], z[l], -(w[l] * y[l])) * 2.0;
        gy[l] = fma(y[l], z[l], w[l] * x[l]) * 2.0;
        gz[l] = fma(w[l], w[l], fma(z[l], z[l], -fma(x[l], x[l], y[l] * y[l])));
    }
    (gx, gy, gz)
}

/// `R(q)^T v` per lane (|q| = 1 assumed, as in the straightforward path's `to_body`).
#[inline(always)]
fn to_body<const W: usize>(
    w: &L<W>,
    x: &L<W>,
    y: &L<W>,
    z: &L<W>,
    v: &[f64; 3],
) -> (L<W>, L<W>, L<W>) {
    let (mut gx, mut gy, mut gz) = ([0.0; W], [0.0; W], [0.0; W]);
    for l in 0..W {
        let q = crate::attitude::Quat {
            w: w[l],
            x: x[l],
            y: y[l],
            z: z[l],
        };
        let b = q.to_body(*v);
        gx[l] = b[0];
        gy[l] = b[1];
        gz[l] = b[2];
    }
    (gx, gy, gz)
}

/// `(cos(φ/2), sin(φ/2)/φ)` from `φ²` by Taylor series in `u = φ²/4`, exact to below
/// one ulp for `φ² ≤ 1/4` (error bound in the module docs).
#[inline(always)]
pub fn half_angle_series(phi2: f64) -> (f64, f64) {
    let u = 0.25 * phi2;
    // cos h = Σ (-u)^k / (2k)! to u⁴ (Horner, fused multiply-add)
    let mut c = 1.0 / 40320.0;
    for k in [-1.0 / 720.0, 1.0 / 24.0, -0.5, 1.0] {
        c = fma(c, u, k);
    }
    // sin h / h = Σ (-u)^k / (2k+1)! to u⁴, and sin(h)/φ = (sin h / h) / 2
    let mut s = 1.0 / 362880.0;
    for k in [-1.0 / 5040.0, 1.0 / 120.0, -1.0 / 6.0, 1.0] {
        s = fma(s, u, k);
    }
    (c, 0.5 * s)
}

/// `atan2(y, x)` for `y ≥ 0` without branches (vectorisable) and with a single
/// division: reduce `z = y/|x|` to `|r| ≤ tan(π/8)` by `atan z = π/4 + atan((z-1)/(z+1))`
/// or `π/2 - atan(1/z)` (one quotient of selected terms), then the Taylor series
/// `atan r = Σ (-1)^k r^(2k+1)/(2k+1)` to `r^41`: alternating with decreasing terms, its
/// truncation error is below `tan(π/8)^43/43 < 8e-19`, far under one ulp of the result.
/// `x < 0` maps to `π - atan(y/|x|)`.
#[inline(always)]
pub fn atan2_pos(y: f64, x: f64) -> f64 {
    const T3P8: f64 = 2.414_213_562_373_095; // tan(3π/8)
    const TP8: f64 = 0.414_213_562_373_095_1; // tan(π/8)
    let ax = x.abs();
    let big = y > T3P8 * ax;
    let mid = !big && y > TP8 * ax;
    let num = if big {
        -ax
    } else if mid {
        y - ax
    } else {
        y
    };
    let den = if big {
        y
    } else if mid {
        y + ax
    } else {
        ax
    };
    let base = if big {
        std::f64::consts::FRAC_PI_2
    } else if mid {
        std::f64::consts::FRAC_PI_4
    } else {
        0.0
    };
    let r = if den == 0.0 { 0.0 } else { num / den };
    let z = r * r;
    let mut p = -1.0 / 41.0;
    for k in (0..20).rev() {
        let c = if k % 2 == 0 { 1.0 } else { -1.0 } / (2 * k + 1) as f64;
        p = fma(p, z, c);
    }
    let a = fma(r, p, base);
    if x < 0.0 {
        std::f64::consts::PI - a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::{tests_support::wobble_log, ObjectiveOptions};

    #[test]
    fn series_matches_libm() {
        let mut worst: f64 = 0.0;
        for k in 0..=20000 {
            let phi = 0.2 * k as f64 / 20000.0;
            let (c, s) = half_angle_series(phi * phi);
            let ce = (0.5 * phi).cos();
            let se = if phi > 0.0 {
                (0.5 * phi).sin() / phi
            } else {
                0.5
            };
            worst = worst.max((c - ce).abs()).max((s - se).abs());
        }
        assert!(worst < 3e-16, "{worst}");
    }

    #[test]
    fn asin_series_matches_libm() {
        let mut worst: f64 = 0.0;
        for k in 1..=20000 {
            let x = 0.25 * k as f64 / 20000.0;
            let e = x.asin();
            worst = worst.max((asin_series(x, x * x) - e).abs() / e);
        }
        assert!(worst < 3e-16, "{worst}");
    }

    #[test]
    fn atan2_matches_libm() {
        let mut worst: f64 = 0.0;
        for i in 0..2000 {
            for j in 0..50 {
                let y = (i as f64 * 0.37).sin().abs() * 10f64.powi(j % 7 - 3);
                let x = (i as f64 * 1.3 + j as f64).cos() * 10f64.powi((j * 3) % 7 - 3);
                let r = y.atan2(x);
                let a = atan2_pos(y, x);
                worst = worst.max((a - r).abs() / r.abs().max(1e-300));
            }
        }
        assert!(worst < 5e-16, "{worst}");
        assert_eq!(atan2_pos(0.0, 1.0), 0.0);
        assert!((atan2_pos(1.0, 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-16);
        assert!((atan2_pos(0.0, -1.0) - std::f64::consts::PI).abs() < 1e-16);
    }

    #[test]
    fn dispatch_matches_portable_and_threads_do_not_matter() {
        let log = wobble_log(2000, 100.0);
        let obj = Objective::new(&log, &ObjectiveOptions::default()).unwrap();
        let qs: Vec<[f64; NQ]> = (0..50)
            .map(|i| {
                let mut q = crate::model::ErrorModel::nominal().to_q();
                q[(i * 5) % 12] += 0.003 * i as f64;
                q
            })
            .collect();
        for c in qs.chunks(LANES) {
            let a = eval_chunk_dispatch::<LANES, true>(&obj, c);
            let b = eval_chunk_portable::<LANES>(&obj, c);
            assert_eq!(a, b);
        }
        // the chunk width does not change a lane's result
        let wide = eval_chunk_dispatch::<LANES, true>(&obj, &qs[..LANES]);
        for (h, c) in qs[..LANES].chunks(NARROW_LANES).enumerate() {
            let narrow = eval_chunk_dispatch::<NARROW_LANES, true>(&obj, c);
            for l in 0..NARROW_LANES {
                assert_eq!(
                    narrow.0[l].to_bits(),
                    wide.0[h * NARROW_LANES + l].to_bits()
                );
                assert_eq!(
                    narrow.1[l].to_bits(),
                    wide.1[h * NARROW_LANES + l].to_bits()
                );
            }
        }
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut out = vec![0.0; qs.len()];
            pool.install(|| obj.eval_batch(&qs, &mut out, None));
            out
        };
        let one = run(1);
        let two = run(2);
        assert_eq!(
            one.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            two.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
