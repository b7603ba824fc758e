//! The fast path of the objective: a population of candidates propagated side by side
//! in SIMD lanes (structure of arrays), one pass over the log per chunk of [`LANES`]
//! candidates, chunks split across threads with rayon.
//!
//! Per sample and lane: `θ = P (ω_raw dt) - (P b) dt` (paper eq. 2 times dt), the exact
//! rotation increment `exp(θ/2) = (cos(φ/2), sin(φ/2)/φ θ)` with `φ = |θ|`, and the
//! Hamilton product `q ⊗ exp(θ/2)`. For `φ ≤ 1/2` (≥ 860 deg/s at 30 Hz) the sine and
//! cosine come from their Taylor series in `u = (φ/2)²` up to `u⁶`; the series alternate
//! with decreasing terms, so the truncation error is below the first omitted term,
//! `u⁷/14! ≤ (1/16)⁷/14! < 5e-20` for the cosine and `u⁷/15! < 3e-21` for `sin(h)/h`,
//! far below one ulp. Lanes with `φ > 1/2` fall back to libm. No fused multiply-add is
//! used (Rust never contracts), so every instruction set gives bit-identical results,
//! and a candidate's result does not depend on its lane neighbours.
//!
//! Epoch angles use a vectorisable `atan` (Cephes' rational approximation with its
//! three-interval range reduction, < 2 ulp), accumulated per lane.

use crate::model::NQ;
use crate::objective::{Aggregate, Objective};
use rayon::prelude::*;

/// Candidates per SIMD chunk.
pub const LANES: usize = 8;

type L = [f64; LANES];

/// Evaluate a population (see [`Objective::eval_batch`]).
pub fn eval_batch(obj: &Objective, qs: &[[f64; NQ]], out: &mut [f64], quality: Option<&mut [f64]>) {
    assert_eq!(qs.len(), out.len(), "one output per candidate");
    let chunks: Vec<(L, L)> = qs
        .par_chunks(LANES)
        .map(|c| eval_chunk_dispatch(obj, c))
        .collect();
    let m = obj.epochs.len() as f64;
    let mut qual = quality;
    for (ci, (sum, cos)) in chunks.iter().enumerate() {
        for l in 0..LANES {
            let i = ci * LANES + l;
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
fn eval_chunk_dispatch(obj: &Objective, c: &[[f64; NQ]]) -> (L, L) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { eval_chunk_avx512(obj, c) };
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { eval_chunk_avx2(obj, c) };
        }
    }
    eval_chunk(obj, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn eval_chunk_avx512(obj: &Objective, c: &[[f64; NQ]]) -> (L, L) {
    eval_chunk(obj, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn eval_chunk_avx2(obj: &Objective, c: &[[f64; NQ]]) -> (L, L) {
    eval_chunk(obj, c)
}

/// Evaluate one chunk on the instruction set the crate was compiled for (the portable
/// path, also what the dispatch tests compare against).
#[cfg(test)]
pub(crate) fn eval_chunk_portable(obj: &Objective, c: &[[f64; NQ]]) -> (L, L) {
    eval_chunk(obj, c)
}

#[inline(always)]
fn splat(v: f64) -> L {
    [v; LANES]
}

/// The per-chunk pass: returns per lane (sum of θ or θ², sum of cos θ).
#[inline(always)]
fn eval_chunk(obj: &Objective, cands: &[[f64; NQ]]) -> (L, L) {
    // structure of arrays: P entries and c = P b per lane; idle lanes hold the nominal model
    let mut p = [splat(0.0); 9];
    let mut cb = [splat(0.0); 3];
    for l in 0..LANES {
        let q = cands
            .get(l)
            .copied()
            .unwrap_or(crate::model::ErrorModel::nominal().to_q());
        for k in 0..9 {
            p[k][l] = q[k];
        }
        for r in 0..3 {
            cb[r][l] = q[3 * r] * q[9] + q[3 * r + 1] * q[10] + q[3 * r + 2] * q[11];
        }
    }
    let q0 = obj.initial_attitude();
    let mut qw = splat(q0.w);
    let mut qx = splat(q0.i);
    let mut qy = splat(q0.j);
    let mut qz = splat(q0.k);
    // running (prefix) sums of the propagated gravity, for the matched filter
    let mut sx = splat(0.0);
    let mut sy = splat(0.0);
    let mut sz = splat(0.0);
    let cap = obj.max_open.max(1);
    let mut ring = vec![[splat(0.0); 3]; cap];
    let (mut head, mut tail) = (0usize, 0usize);
    let mut acc = splat(0.0);
    let mut acc_cos = splat(0.0);
    let mut epoch = 0usize;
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
                for l in 0..LANES {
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
                for l in 0..LANES {
                    // cross = G × g, dot = G · g
                    let cx = wz[l] * gr[1] - wy[l] * gr[2];
                    let cy = wx[l] * gr[2] - wz[l] * gr[0];
                    let cz = wy[l] * gr[0] - wx[l] * gr[1];
                    let sn = (cx * cx + cy * cy + cz * cz).sqrt();
                    let dt = gr[0] * wx[l] + gr[1] * wy[l] + gr[2] * wz[l];
                    let th = atan2_pos(sn, dt);
                    acc[l] += if rms { th * th } else { th };
                    acc_cos[l] += dt / (sn * sn + dt * dt).sqrt();
                }
            }
        }
        // increment: θ = P (ω_raw dt) - (P b) dt
        let (rx, ry, rz, dt) = (s[0], s[1], s[2], s[3]);
        let mut tx = splat(0.0);
        let mut ty = splat(0.0);
        let mut tz = splat(0.0);
        let mut phi2 = splat(0.0);
        for l in 0..LANES {
            tx[l] = p[0][l] * rx + p[1][l] * ry + p[2][l] * rz - cb[0][l] * dt;
            ty[l] = p[3][l] * rx + p[4][l] * ry + p[5][l] * rz - cb[1][l] * dt;
            tz[l] = p[6][l] * rx + p[7][l] * ry + p[8][l] * rz - cb[2][l] * dt;
            phi2[l] = tx[l] * tx[l] + ty[l] * ty[l] + tz[l] * tz[l];
        }
        let (mut c, mut sc) = (splat(0.0), splat(0.0));
        let mut big = false;
        for l in 0..LANES {
            let (cl, sl) = half_angle_series(phi2[l]);
            c[l] = cl;
            sc[l] = sl;
            big |= phi2[l] > 0.25;
        }
        if big {
            for l in 0..LANES {
                if phi2[l] > 0.25 {
                    let phi = phi2[l].sqrt();
                    c[l] = (0.5 * phi).cos();
                    sc[l] = (0.5 * phi).sin() / phi;
                }
            }
        }
        for l in 0..LANES {
            let (dw, dx, dy, dz) = (c[l], sc[l] * tx[l], sc[l] * ty[l], sc[l] * tz[l]);
            let (w, x, y, z) = (qw[l], qx[l], qy[l], qz[l]);
            qw[l] = w * dw - x * dx - y * dy - z * dz;
            qx[l] = w * dx + x * dw + y * dz - z * dy;
            qy[l] = w * dy - x * dz + y * dw + z * dx;
            qz[l] = w * dz + x * dy - y * dx + z * dw;
        }
    }
    (acc, acc_cos)
}

#[inline(always)]
fn sub(a: &L, b: &L) -> L {
    let mut o = *a;
    for l in 0..LANES {
        o[l] -= b[l];
    }
    o
}

#[inline(always)]
fn down_in_body(w: &L, x: &L, y: &L, z: &L) -> (L, L, L) {
    let (mut gx, mut gy, mut gz) = (splat(0.0), splat(0.0), splat(0.0));
    for l in 0..LANES {
        gx[l] = (x[l] * z[l] - w[l] * y[l]) * 2.0;
        gy[l] = (y[l] * z[l] + w[l] * x[l]) * 2.0;
        gz[l] = w[l] * w[l] - x[l] * x[l] - y[l] * y[l] + z[l] * z[l];
    }
    (gx, gy, gz)
}

/// `R(q)^T v` per lane (|q| = 1 assumed, as in the straightforward path's `to_body`).
#[inline(always)]
fn to_body(w: &L, x: &L, y: &L, z: &L, v: &[f64; 3]) -> (L, L, L) {
    let (mut gx, mut gy, mut gz) = (splat(0.0), splat(0.0), splat(0.0));
    for l in 0..LANES {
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
    // cos h = Σ (-u)^k / (2k)!
    let c = 1.0
        - u * (1.0 / 2.0
            - u * (1.0 / 24.0
                - u * (1.0 / 720.0
                    - u * (1.0 / 40320.0 - u * (1.0 / 3628800.0 - u * (1.0 / 479001600.0))))));
    // sin h / h = Σ (-u)^k / (2k+1)!, and sin(h)/φ = (sin h / h) / 2
    let s = 1.0
        - u * (1.0 / 6.0
            - u * (1.0 / 120.0
                - u * (1.0 / 5040.0
                    - u * (1.0 / 362880.0 - u * (1.0 / 39916800.0 - u * (1.0 / 6227020800.0))))));
    (c, 0.5 * s)
}

/// `atan2(y, x)` for `y ≥ 0` without branches (vectorisable): Cephes `atan` with range
/// reduction to `|z| ≤ 0.66`, and `π - atan(y/|x|)` for `x < 0`.
#[inline(always)]
pub fn atan2_pos(y: f64, x: f64) -> f64 {
    const T3P8: f64 = 2.414_213_562_373_095;
    const MOREBITS: f64 = 6.123_233_995_736_766e-17;
    let ax = x.abs();
    let z = y / ax; // +inf when x == 0 (y > 0): handled by the reduction
    let big = z > T3P8;
    let mid = !big && z > 0.66;
    let xr = if big {
        -1.0 / z
    } else if mid {
        (z - 1.0) / (z + 1.0)
    } else {
        z
    };
    let base = if big {
        std::f64::consts::FRAC_PI_2
    } else if mid {
        std::f64::consts::FRAC_PI_4
    } else {
        0.0
    };
    let more = if big {
        MOREBITS
    } else if mid {
        0.5 * MOREBITS
    } else {
        0.0
    };
    let zz = xr * xr;
    let pn = (((-8.750_608_600_031_904e-1 * zz - 1.615_753_718_733_365e1) * zz
        - 7.500_855_792_314_705e1)
        * zz
        - 1.228_866_684_490_136e2)
        * zz
        - 6.485_021_904_942_025e1;
    let pd = ((((zz + 2.485_846_490_142_306e1) * zz + 1.650_270_098_316_988e2) * zz
        + 4.328_810_604_912_903e2)
        * zz
        + 4.853_903_996_359_137e2)
        * zz
        + 1.945_506_571_482_614e2;
    let a = base + (xr * (zz * pn / pd) + xr) + more;
    let a = if y == 0.0 && ax == 0.0 { 0.0 } else { a };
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
            let phi = 0.5 * k as f64 / 20000.0;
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
            let a = eval_chunk_dispatch(&obj, c);
            let b = eval_chunk_portable(&obj, c);
            assert_eq!(a, b);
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
