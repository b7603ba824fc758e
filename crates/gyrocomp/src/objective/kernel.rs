//! The fast path of the objective: a population of candidates propagated side by side
//! in SIMD lanes (structure of arrays, [`super::simd::Lanes`]), one pass over the log
//! per chunk of [`LANES`] candidates, chunks split across threads with rayon.
//!
//! Per sample and lane: `θ = P (ω_raw dt) - (P b) dt` (paper eq. 2 times dt) and the
//! exact rotation by it, `φ = |θ|`. Without the Earth-rate correction (the default) the
//! navigation-frame down vector is constant, so only gravity in body axes is propagated:
//! `g ← exp(-[θ]×) g = g + A (g × θ) + B (g × θ) × θ` (Rodrigues) with
//! `A = sin φ / φ`, `B = (1 - cos φ) / φ²`, 18 fused operations. With the correction the
//! attitude quaternion is propagated, `q ← q ⊗ exp(θ/2)`,
//! `exp(θ/2) = (cos(φ/2), sin(φ/2)/φ θ)`, and gravity is `R(q)ᵀ d_n(t)`. For `φ ≤ 0.2`
//! rad per sample (1146 deg/s at 100 Hz, 344 deg/s at 30 Hz) the trigonometric
//! coefficients come from polynomials ([`rodrigues_series`]: near-minimax fits;
//! [`half_angle_series`]: Taylor series) whose error is below one ulp (bounds on each);
//! lanes with `φ > 0.2` fall back to the `libm` crate. Only IEEE operations are used (fused multiply-add, correctly rounded
//! sqrt and division), so every instruction set gives bit-identical results, and a
//! candidate's result never depends on its lane neighbours.
//!
//! Epoch angles: unfiltered epochs from the chord, `θ = 2 asin(|G - g|/2)` (a polynomial
//! without division up to 29 deg, Kahan's `2 atan2(|G - g|, |G + g|)` beyond), taken as
//! each sample is reached; window sums by [`atan2_pos`] in a separate pass over blocks
//! of buffered epochs. docs/design.md §5 writes the angle as `atan2(|G × g|, G · g)`, which is
//! what the straightforward path computes; the chord form is the same angle, as stable,
//! and agrees with it to 1e-11 relative in J (tested, including angles past 29 deg).

use super::epochs::{Epoch, Track};
use super::options::Aggregate;
use super::simd::{Lanes, Pair, Portable};
use crate::attitude::{HALF_ANGLE_MAX_PHI2, HALF_COS_C, HALF_SINC_C};
use crate::model::NQ;
use rayon::prelude::*;

/// Largest `φ²` (rad²) the series serve: `φ ≤ 0.2` rad per sample (1146 deg/s at 100 Hz).
pub const SERIES_MAX_PHI2: f64 = 0.04;
// the half-angle series serve that far (the near-minimax fits were made for it)
const _: () = assert!(SERIES_MAX_PHI2 <= HALF_ANGLE_MAX_PHI2);

/// Candidates per wide chunk: two 8-lane registers side by side ([`Pair`]), two
/// independent dependency chains for the out-of-order core.
pub const LANES: usize = 16;

/// Candidates per narrow chunk: one 8-lane register, for batches too small to give
/// every thread a wide chunk, and for remainders of at most 8.
pub const NARROW_LANES: usize = 8;

/// Per-lane results of a chunk: (sum of θ or θ², sum of cos θ); a narrow chunk fills
/// the first [`NARROW_LANES`].
pub(crate) type ChunkSums = ([f64; LANES], [f64; LANES]);

/// The chunks `(first candidate, count)` of a batch of `k` on `threads` threads: narrow
/// chunks when `k ≤ 8 threads` (each thread gets work), else wide chunks and a narrow
/// one for a remainder of at most 8. A lane's result never depends on the chunking.
pub fn chunk_plan(k: usize, threads: usize) -> Vec<(usize, usize)> {
    let mut plan = Vec::new();
    let mut start = 0;
    let width = if k <= NARROW_LANES * threads.max(1) {
        NARROW_LANES
    } else {
        LANES
    };
    while start < k {
        // a remainder of at most 8 makes a narrow chunk (the dispatch goes by count)
        let n = (k - start).min(width);
        plan.push((start, n));
        start += n;
    }
    plan
}

/// Evaluate a population (see [`super::Objective::eval_batch`]).
pub fn eval_batch(obj: &Track, qs: &[[f64; NQ]], out: &mut [f64], quality: Option<&mut [f64]>) {
    check_batch(qs, out, quality.as_deref());
    let plan = chunk_plan(qs.len(), rayon::current_num_threads());
    let with_quality = quality.is_some();
    let chunks: Vec<ChunkSums> = plan
        .par_iter()
        .map(|&(s, n)| eval_chunk_any(obj, &qs[s..s + n], with_quality))
        .collect();
    finish_batch(obj, &plan, &chunks, out, quality);
}

/// A batch's outputs have one slot per candidate (panics otherwise, before writing).
pub(crate) fn check_batch(qs: &[[f64; NQ]], out: &[f64], quality: Option<&[f64]>) {
    assert_eq!(qs.len(), out.len(), "one output per candidate");
    if let Some(q) = quality {
        assert_eq!(qs.len(), q.len(), "one quality per candidate");
    }
}

/// One chunk's sums, with or without the quality sums.
pub(crate) fn eval_chunk_any(obj: &Track, c: &[[f64; NQ]], quality: bool) -> ChunkSums {
    if quality {
        eval_chunk_dispatch::<true>(obj, c)
    } else {
        eval_chunk_dispatch::<false>(obj, c)
    }
}

/// J (and the quality) of every candidate from its chunk's sums.
pub(crate) fn finish_batch(
    obj: &Track,
    plan: &[(usize, usize)],
    chunks: &[ChunkSums],
    out: &mut [f64],
    quality: Option<&mut [f64]>,
) {
    let m = obj.epochs.len() as f64;
    let mut qual = quality;
    for (&(start, n), (sum, cos)) in plan.iter().zip(chunks) {
        for l in 0..n {
            let i = start + l;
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

/// The instruction set the kernel runs on here: `"avx512"`, `"avx2+fma"` or `"portable"`.
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("fma") {
            return "avx512";
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return "avx2+fma";
        }
    }
    "portable"
}

/// Evaluate one chunk (at most [`NARROW_LANES`] candidates in one register, else
/// [`LANES`] in two), choosing the widest instruction set the CPU has at run time.
fn eval_chunk_dispatch<const Q: bool>(obj: &Track, c: &[[f64; NQ]]) -> ChunkSums {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX-512F and FMA (checked just above).
            return unsafe { eval_chunk_avx512::<Q>(obj, c) };
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { eval_chunk_avx2::<Q>(obj, c) };
        }
    }
    eval_chunk_portable::<Q>(obj, c)
}

/// [`eval_chunk`] in AVX-512 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn eval_chunk_avx512<const Q: bool>(obj: &Track, c: &[[f64; NQ]]) -> ChunkSums {
    use super::simd::Avx512;
    if c.len() <= NARROW_LANES {
        eval_chunk::<Avx512, Q>(obj, c)
    } else {
        eval_chunk::<Pair<Avx512>, Q>(obj, c)
    }
}

/// [`eval_chunk`] in AVX2 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn eval_chunk_avx2<const Q: bool>(obj: &Track, c: &[[f64; NQ]]) -> ChunkSums {
    use super::simd::Avx2;
    if c.len() <= NARROW_LANES {
        eval_chunk::<Avx2, Q>(obj, c)
    } else {
        eval_chunk::<Pair<Avx2>, Q>(obj, c)
    }
}

/// [`eval_chunk`] in portable lanes (any CPU; what the dispatch tests compare against).
fn eval_chunk_portable<const Q: bool>(obj: &Track, c: &[[f64; NQ]]) -> ChunkSums {
    if c.len() <= NARROW_LANES {
        eval_chunk::<Portable, Q>(obj, c)
    } else {
        eval_chunk::<Pair<Portable>, Q>(obj, c)
    }
}

/// The attitude state of a chunk's lanes, advanced sample by sample.
trait Propagator<V: Lanes> {
    /// Direction of gravity in body axes at sample `i`, per lane (unit to rounding).
    fn gravity(&self, i: usize) -> [V; 3];
    /// Apply the body-frame rotation increment `θ` (`φ² = |θ|²`) to every lane.
    fn advance(&mut self, t: &[V; 3], phi2: V);
    /// Restart every lane's gravity at the unit direction `g` (tool frame).
    fn reset(&mut self, g: [f64; 3]);
}

/// Gravity propagated directly (no Earth-rate correction: the navigation-frame down
/// vector is constant): `g_b ← exp(-[θ]×) g_b`, by Rodrigues' formula
/// `g + A (g × θ) + B (g × θ) × θ` with `A = sin φ / φ`, `B = (1 - cos φ) / φ²`.
struct GravityLanes<V> {
    g: [V; 3],
}

impl<V: Lanes> Propagator<V> for GravityLanes<V> {
    #[inline(always)]
    fn gravity(&self, _i: usize) -> [V; 3] {
        self.g
    }

    #[inline(always)]
    fn advance(&mut self, t: &[V; 3], phi2: V) {
        let (mut a, mut b) = rodrigues_lanes(phi2);
        let big = phi2.gt(V::splat(SERIES_MAX_PHI2));
        if V::any(big) {
            (a, b) = beyond_series(phi2, (a, b), rodrigues_libm);
        }
        let [gx, gy, gz] = self.g;
        let [tx, ty, tz] = *t;
        // u = g × θ, v = u × θ
        let ux = gy.fms(tz, gz.mul(ty));
        let uy = gz.fms(tx, gx.mul(tz));
        let uz = gx.fms(ty, gy.mul(tx));
        let vx = uy.fms(tz, uz.mul(ty));
        let vy = uz.fms(tx, ux.mul(tz));
        let vz = ux.fms(ty, uy.mul(tx));
        self.g = [
            a.fma(ux, b.fma(vx, gx)),
            a.fma(uy, b.fma(vy, gy)),
            a.fma(uz, b.fma(vz, gz)),
        ];
    }

    #[inline(always)]
    fn reset(&mut self, g: [f64; 3]) {
        self.g = splat3(g);
    }
}

/// Replace the pair `(a, b)` in the lanes with `φ² > SERIES_MAX_PHI2` by `f(φ²)`
/// (the registers go through arrays here, in the caller's target-feature context; the
/// scalar work is out of line).
#[inline(always)]
fn beyond_series<V: Lanes>(phi2: V, ab: (V, V), f: fn(f64) -> (f64, f64)) -> (V, V) {
    let (mut p, mut a, mut b) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    phi2.store(&mut p);
    ab.0.store(&mut a);
    ab.1.store(&mut b);
    beyond_series_scalar(V::N, &p, &mut a, &mut b, f);
    (V::load(&a), V::load(&b))
}

/// The scalar part of [`beyond_series`] (cold).
#[inline(never)]
#[cold]
fn beyond_series_scalar(
    n: usize,
    p: &[f64; LANES],
    a: &mut [f64; LANES],
    b: &mut [f64; LANES],
    f: fn(f64) -> (f64, f64),
) {
    for l in 0..n {
        if p[l] > SERIES_MAX_PHI2 {
            (a[l], b[l]) = f(p[l]);
        }
    }
}

/// The attitude quaternion propagated (Earth-rate correction on: the down vector moves
/// in the navigation frame, `down_n[i]`): `q ← q ⊗ exp(θ/2)`.
struct QuatLanes<'a, V> {
    q: [V; 4],
    down_n: &'a [[f64; 3]],
}

impl<V: Lanes> Propagator<V> for QuatLanes<'_, V> {
    /// `R(q)ᵀ d_n` (|q| = 1 assumed, as on the straightforward path).
    #[inline(always)]
    fn gravity(&self, i: usize) -> [V; 3] {
        let [w, x, y, z] = self.q;
        let [d0, d1, d2] = splat3(self.down_n[i]);
        let (one, two) = (V::splat(1.0), V::splat(2.0));
        let (xx, yy, zz) = (x.mul(x), y.mul(y), z.mul(z));
        let (xy, xz, yz) = (x.mul(y), x.mul(z), y.mul(z));
        let (wx, wy, wz) = (w.mul(x), w.mul(y), w.mul(z));
        // columns of R = C_b^n
        let r00 = one.sub(two.mul(yy.add(zz)));
        let r11 = one.sub(two.mul(xx.add(zz)));
        let r22 = one.sub(two.mul(xx.add(yy)));
        let (r01, r10) = (two.mul(xy.sub(wz)), two.mul(xy.add(wz)));
        let (r02, r20) = (two.mul(xz.add(wy)), two.mul(xz.sub(wy)));
        let (r12, r21) = (two.mul(yz.sub(wx)), two.mul(yz.add(wx)));
        [
            r00.fma(d0, r10.fma(d1, r20.mul(d2))),
            r01.fma(d0, r11.fma(d1, r21.mul(d2))),
            r02.fma(d0, r12.fma(d1, r22.mul(d2))),
        ]
    }

    #[inline(always)]
    fn advance(&mut self, t: &[V; 3], phi2: V) {
        let (mut c, mut sc) = half_angle_lanes(phi2);
        if V::any(phi2.gt(V::splat(SERIES_MAX_PHI2))) {
            (c, sc) = beyond_series(phi2, (c, sc), half_angle_libm);
        }
        let [w, x, y, z] = self.q;
        let (dw, dx, dy, dz) = (c, sc.mul(t[0]), sc.mul(t[1]), sc.mul(t[2]));
        self.q = [
            w.fms(dw, x.fma(dx, y.fma(dy, z.mul(dz)))),
            w.fma(dx, x.fma(dw, y.fms(dz, z.mul(dy)))),
            w.fma(dy, y.fma(dw, z.fms(dx, x.mul(dz)))),
            w.fma(dz, x.fma(dy, z.fms(dw, y.mul(dx)))),
        ];
    }

    /// Resets restart gravity, not an attitude: a track with resets has no Earth rate
    /// (it always propagates [`GravityLanes`]), so this is never called.
    #[inline(always)]
    fn reset(&mut self, _g: [f64; 3]) {}
}

/// The per-chunk pass: returns per lane (sum of θ or θ², sum of cos θ).
#[inline(always)]
fn eval_chunk<V: Lanes, const QUALITY: bool>(obj: &Track, cands: &[[f64; NQ]]) -> ChunkSums {
    debug_assert!(V::N <= LANES && cands.len() <= V::N);
    let q0 = obj.q0;
    let (acc, cos) = match obj.down_n.as_deref() {
        None => {
            let d = crate::attitude::Quat::from_unit(&q0).down_in_body();
            let g = splat3(d);
            propagate::<V, QUALITY, _>(obj, cands, GravityLanes { g })
        }
        Some(down_n) => {
            let q = [q0.w, q0.i, q0.j, q0.k];
            let q = [
                V::splat(q[0]),
                V::splat(q[1]),
                V::splat(q[2]),
                V::splat(q[3]),
            ];
            propagate::<V, QUALITY, _>(obj, cands, QuatLanes { q, down_n })
        }
    };
    let (mut a, mut c) = ([0.0; LANES], [0.0; LANES]);
    acc.store(&mut a);
    cos.store(&mut c);
    (a, c)
}

/// [`eval_chunk`] on any [`Lanes`] type (without the quality sums): what
/// [`super::opcount`] runs its counting lane through.
pub(crate) fn eval_chunk_with<V: Lanes>(obj: &Track, cands: &[[f64; NQ]]) -> ChunkSums {
    eval_chunk::<V, false>(obj, cands)
}

/// Per-lane model constants of a chunk: the P entries and `-P b`; idle lanes hold the
/// nominal model.
#[inline(always)]
fn model_lanes<V: Lanes>(cands: &[[f64; NQ]]) -> ([V; 9], [V; 3]) {
    let mut p = [[0.0; LANES]; 9];
    let mut ncb = [[0.0; LANES]; 3];
    for l in 0..V::N {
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
    let mut pv = [V::splat(0.0); 9];
    for k in 0..9 {
        pv[k] = V::load(&p[k]);
    }
    let ncbv = [V::load(&ncb[0]), V::load(&ncb[1]), V::load(&ncb[2])];
    (pv, ncbv)
}

/// One pass over the log for a chunk: compensate, propagate, and take the epoch angles
/// (window sums of the propagated gravity with the matched filter, else the gravity
/// itself).
#[inline(always)]
fn propagate<V: Lanes, const QUALITY: bool, S: Propagator<V>>(
    obj: &Track,
    cands: &[[f64; NQ]],
    state: S,
) -> (V, V) {
    let acc = Sums {
        theta: V::splat(0.0),
        cos: V::splat(0.0),
        rms: obj.aggregate == Aggregate::Rms,
    };
    if obj.filtered {
        propagate_windows::<V, QUALITY, S>(obj, cands, state, acc)
    } else {
        propagate_points::<V, QUALITY, S>(obj, cands, state, acc)
    }
}

/// θ = P (ω_raw dt) - (P b) dt of one step `r = ω_raw dt` of `dt` seconds, and `|θ|²`.
#[inline(always)]
fn increment<V: Lanes>(p: &[V; 9], ncb: &[V; 3], r: &[f64; 3], dt: f64) -> ([V; 3], V) {
    let [rx, ry, rz]: [V; 3] = splat3(*r);
    let dt = V::splat(dt);
    // (no closures here: they would not inherit the caller's target features)
    let t = [
        p[0].fma(rx, p[1].fma(ry, p[2].fma(rz, ncb[0].mul(dt)))),
        p[3].fma(rx, p[4].fma(ry, p[5].fma(rz, ncb[1].mul(dt)))),
        p[6].fma(rx, p[7].fma(ry, p[8].fma(rz, ncb[2].mul(dt)))),
    ];
    let phi2 = t[0].fma(t[0], t[1].fma(t[1], t[2].mul(t[2])));
    (t, phi2)
}

/// Unfiltered epochs (one sample each): the angle of each is taken as its sample is
/// reached, from the gravity in registers.
#[inline(always)]
fn propagate_points<V: Lanes, const QUALITY: bool, S: Propagator<V>>(
    obj: &Track,
    cands: &[[f64; NQ]],
    mut state: S,
    mut acc: Sums<V>,
) -> (V, V) {
    let (p, ncb) = model_lanes::<V>(cands);
    let mut epochs = obj.epochs.iter();
    let mut resets = obj.resets.iter();
    let mut next_reset = resets.next();
    for (i, (r, &dt)) in obj.rot.iter().zip(&obj.dt).enumerate() {
        if let Some(r) = next_reset.filter(|r| r.sample == i) {
            state.reset(r.g);
            next_reset = resets.next();
        }
        let closing = obj.events[i][1];
        if closing != 0 {
            let g = state.gravity(i);
            for ep in epochs.by_ref().take(closing as usize) {
                let (th, cs) = point_angle(&g, ep.g_ref);
                acc.add::<QUALITY>(th, cs);
            }
        }
        let (t, phi2) = increment(&p, &ncb, r, dt);
        state.advance(&t, phi2);
    }
    (acc.theta, acc.cos)
}

/// Filtered epochs: running (prefix) sums of the propagated gravity, a ring of the sums
/// at open windows, and the window sums' angles taken in blocks.
#[inline(always)]
fn propagate_windows<V: Lanes, const QUALITY: bool, S: Propagator<V>>(
    obj: &Track,
    cands: &[[f64; NQ]],
    mut state: S,
    mut acc: Sums<V>,
) -> (V, V) {
    let (p, ncb) = model_lanes::<V>(cands);
    let zero = V::splat(0.0);
    let mut sum = [zero; 3];
    let cap = obj.max_open.max(1);
    let mut ring = vec![[zero; 3]; cap];
    let (mut head, mut tail) = (0usize, 0usize);
    let mut epoch = 0usize;
    let mut block = [[zero; 3]; BLOCK];
    let mut nblock = 0usize;
    let mut resets = obj.resets.iter();
    let mut next_reset = resets.next();
    for (i, (r, &dt)) in obj.rot.iter().zip(&obj.dt).enumerate() {
        // a restart after a fault: no window is open across it (the track drops them)
        if let Some(r) = next_reset.filter(|r| r.sample == i) {
            state.reset(r.g);
            next_reset = resets.next();
        }
        let [opening, closing] = obj.events[i];
        let g = state.gravity(i);
        for _ in 0..opening {
            ring[head % cap] = sum;
            head += 1;
        }
        sum = [sum[0].add(g[0]), sum[1].add(g[1]), sum[2].add(g[2])];
        for _ in 0..closing {
            // the window sum goes to the block; the angles are taken in a separate
            // pass (their sqrt/div latency would otherwise stall the propagation)
            let st = ring[tail % cap];
            tail += 1;
            block[nblock] = [sum[0].sub(st[0]), sum[1].sub(st[1]), sum[2].sub(st[2])];
            nblock += 1;
            if nblock == BLOCK {
                window_angles::<V, QUALITY>(&block, &obj.epochs[epoch..], &mut acc);
                epoch += nblock;
                nblock = 0;
            }
        }
        let (t, phi2) = increment(&p, &ncb, r, dt);
        state.advance(&t, phi2);
    }
    window_angles::<V, QUALITY>(&block[..nblock], &obj.epochs[epoch..], &mut acc);
    (acc.theta, acc.cos)
}

/// Each component in every lane (written out: `array::map` with a register method is
/// not inlined into the target-feature context).
#[inline(always)]
fn splat3<V: Lanes>(v: [f64; 3]) -> [V; 3] {
    [V::splat(v[0]), V::splat(v[1]), V::splat(v[2])]
}

/// Window sums buffered before an angle pass.
const BLOCK: usize = 32;

/// Running per-lane sums of the epoch angles.
struct Sums<V> {
    /// Σ θ, or Σ θ² with `rms`.
    theta: V,
    /// Σ cos θ.
    cos: V,
    /// Whether to sum θ².
    rms: bool,
}

impl<V: Lanes> Sums<V> {
    /// Add one epoch's θ and (with `QUALITY`) cos θ.
    #[inline(always)]
    fn add<const QUALITY: bool>(&mut self, th: V, cs: V) {
        self.theta = if self.rms {
            th.fma(th, self.theta)
        } else {
            self.theta.add(th)
        };
        if QUALITY {
            self.cos = self.cos.add(cs);
        }
    }
}

/// `(θ, cos θ)` per lane between a unit reference `G` and a propagated gravity `g` of
/// unit length (to rounding), from the chord `c = |G - g| = 2 sin(θ/2)`:
/// `θ = 2 asin(c/2)` by [`chord_asin_poly`] when `c ≤ 1/2` (θ ≤ 29°, no division), else
/// Kahan's `θ = 2 atan2(|G - g|, |G + g|)`, accurate over the whole range;
/// `cos θ = 1 - c²/2`. The slow branch is selected per lane, so a lane's value never
/// depends on its neighbours.
#[inline(always)]
fn point_angle<V: Lanes>(g: &[V; 3], g_ref: [f64; 3]) -> (V, V) {
    let [g0, g1, g2]: [V; 3] = splat3(g_ref);
    let (dx, dy, dz) = (g0.sub(g[0]), g1.sub(g[1]), g2.sub(g[2]));
    let c2 = dx.fma(dx, dy.fma(dy, dz.mul(dz)));
    let c = c2.sqrt();
    let mut th = c.mul(horner(c2, &CHORD_ASIN_C));
    let fast = c2.le(V::splat(CHORD_MAX_C2));
    if !V::all(fast) {
        let (sx, sy, sz) = (g0.add(g[0]), g1.add(g[1]), g2.add(g[2]));
        let p2 = sx.fma(sx, sy.fma(sy, sz.mul(sz)));
        let slow = V::splat(2.0).mul(atan2_pos_lanes(c, p2.sqrt()));
        th = V::select(fast, th, slow);
    }
    (th, V::splat(-0.5).fma(c2, V::splat(1.0)))
}

/// Accumulate θ (or θ²) and cos θ of buffered window sums `w` per lane against their
/// epochs' unit references `G`: `θ = atan2(|G × w|, G · w)` by [`atan2_pos`].
#[inline(always)]
fn window_angles<V: Lanes, const QUALITY: bool>(
    block: &[[V; 3]],
    eps: &[Epoch],
    acc: &mut Sums<V>,
) {
    for (w, ep) in block.iter().zip(eps) {
        let [g0, g1, g2]: [V; 3] = splat3(ep.g_ref);
        let [wx, wy, wz] = *w;
        let cx = wz.fms(g1, wy.mul(g2));
        let cy = wx.fms(g2, wz.mul(g0));
        let cz = wy.fms(g0, wx.mul(g1));
        let s2 = cx.fma(cx, cy.fma(cy, cz.mul(cz)));
        let d = g0.fma(wx, g1.fma(wy, g2.mul(wz)));
        let sn = s2.sqrt();
        let th = atan2_pos_lanes(sn, d);
        let cs = if QUALITY {
            // a zero sum has θ = atan2(0, 0) = 0, so cos θ = 1 (not 0/0)
            let n = sn.fma(sn, d.mul(d)).sqrt();
            let zero = V::splat(0.0);
            V::select(n.eq(zero), V::splat(1.0), d.div(n))
        } else {
            d
        };
        acc.add::<QUALITY>(th, cs);
    }
}

/// Largest squared chord `|G - g|²` served by the series (`|G - g| ≤ 1/2`, θ ≤ 28.96°).
const CHORD_MAX_C2: f64 = 0.25;

/// `Σ c_k x^k` per lane by Horner's rule with fused multiply-adds, coefficients
/// highest power first.
#[inline(always)]
fn horner<V: Lanes, const N: usize>(x: V, c: &[f64; N]) -> V {
    let mut p = V::splat(c[0]);
    for &ck in &c[1..] {
        p = p.fma(x, V::splat(ck));
    }
    p
}

/// `2 asin(c/2) / c` from `c2 = c² ≤ 1/4`: the epoch angle over its chord
/// `c = |G - g|`, by a near-minimax polynomial (`CHORD_ASIN_C`, fit error 1.5e-18).
pub fn chord_asin_poly(c2: f64) -> f64 {
    horner(c2, &CHORD_ASIN_C)
}

// The three tables below are near-minimax (Chebyshev) fits generated by
// `python3 scripts/minimax.py` (mpmath at 40 digits, which also writes the reference
// values the tests compare against, tests/data/series_reference.csv). Highest power
// first.

/// `2 asin(c/2) / c` in `y = c²` on `[0, 1/4]`; fit error 1.5e-18 (the function is
/// within [1, 1.011] there, so the error is under 1/100 ulp).
const CHORD_ASIN_C: [f64; 9] = [
    2.2477865578541042e-07,
    8.285279582651925e-07,
    4.2426728996882466e-06,
    2.1846892484047617e-05,
    0.00011867955067729839,
    0.0006975446389385303,
    0.00468750000009573,
    0.04166666666666577,
    1.0,
];

/// `sin φ / φ` in `x = φ²` on `[0, 0.04]`; fit error 5.0e-18 (under 1/20 ulp).
const SINC_C: [f64; 5] = [
    2.753227755130291e-06,
    -0.00019841261077848242,
    0.00833333333208149,
    -0.1666666666666604,
    1.0,
];

/// `(1 - cos φ) / φ²` in `x = φ²` on `[0, 0.04]`; fit error 4.2e-19 (under 1/100 ulp).
const VERSC_C: [f64; 5] = [
    2.753644992131011e-07,
    -2.480157999816272e-05,
    0.0013888888887845596,
    -0.041666666666666144,
    0.5,
];

/// `(sin φ / φ, (1 - cos φ) / φ²)` per lane from `φ² ≤ 0.04` by near-minimax
/// polynomials ([`SINC_C`], [`VERSC_C`]) whose fit errors are under 1/20 ulp.
#[inline(always)]
fn rodrigues_lanes<V: Lanes>(phi2: V) -> (V, V) {
    (horner(phi2, &SINC_C), horner(phi2, &VERSC_C))
}

/// `(sin φ / φ, (1 - cos φ) / φ²)` from `φ² ≤ 0.04` by near-minimax polynomials
/// (`SINC_C`, `VERSC_C`) whose fit errors are under 1/20 ulp; one value of the lanes'
/// computation.
pub fn rodrigues_series(phi2: f64) -> (f64, f64) {
    rodrigues_lanes(phi2)
}

/// `(sin φ / φ, (1 - cos φ) / φ²)` by the `libm` crate (the same bits on every machine,
/// unlike the platform's libm, which may pick an FMA variant at run time), for `φ²`
/// beyond the series' range (`1 - cos φ = 2 sin²(φ/2)`, free of cancellation).
fn rodrigues_libm(phi2: f64) -> (f64, f64) {
    let phi = phi2.sqrt();
    let h = libm::sin(0.5 * phi);
    (libm::sin(phi) / phi, 2.0 * h * h / phi2)
}

/// `(cos(φ/2), sin(φ/2)/φ)` per lane from `φ² ≤ 0.04` by Taylor series in
/// `u = φ²/4 ≤ 0.01` (the exact path's, [`HALF_COS_C`], [`HALF_SINC_C`]); alternating
/// with decreasing terms, the truncation errors are below `u⁵/10! < 3e-17` and
/// `u⁵/11! < 3e-18`, under one ulp.
#[inline(always)]
fn half_angle_lanes<V: Lanes>(phi2: V) -> (V, V) {
    let u = V::splat(0.25).mul(phi2);
    (
        horner(u, &HALF_COS_C),
        V::splat(0.5).mul(horner(u, &HALF_SINC_C)),
    )
}

/// `(cos(φ/2), sin(φ/2)/φ)` from `φ² ≤ 0.04` by Taylor series in `u = φ²/4` (error
/// under one ulp); one value of the lanes' computation.
pub fn half_angle_series(phi2: f64) -> (f64, f64) {
    half_angle_lanes(phi2)
}

/// `(cos(φ/2), sin(φ/2)/φ)` by the `libm` crate (see [`rodrigues_libm`]), for `φ²`
/// beyond the series' range.
fn half_angle_libm(phi2: f64) -> (f64, f64) {
    let phi = phi2.sqrt();
    (libm::cos(0.5 * phi), libm::sin(0.5 * phi) / phi)
}

/// `atan(r) / r` in `z = r²` on `[0, tan²(π/8)]`, near-minimax (generated by
/// `scripts/minimax.py`, like the tables above); fit error 1.3e-18 (under 1/100 ulp).
const ATAN_C: [f64; 12] = [
    -0.017805397205419446,
    0.03796525745386593,
    -0.05035102456601552,
    0.05846878297330872,
    -0.06662951813629191,
    0.07692045330902225,
    -0.09090896809064027,
    0.11111110744919658,
    -0.14285714279250245,
    0.19999999999940893,
    -0.3333333333333312,
    1.0,
];

/// `atan2(y, x)` for `y ≥ 0` (see [`atan2_pos`]) per lane, without branches.
#[inline(always)]
fn atan2_pos_lanes<V: Lanes>(y: V, x: V) -> V {
    const T3P8: f64 = 2.414_213_562_373_095; // tan(3π/8)
    const TP8: f64 = 0.414_213_562_373_095_1; // tan(π/8)
    let ax = x.abs();
    let big = y.gt(V::splat(T3P8).mul(ax));
    let mid = V::and_not(y.gt(V::splat(TP8).mul(ax)), big);
    let num = V::select(big, V::splat(-1.0).mul(ax), V::select(mid, y.sub(ax), y));
    let den = V::select(big, y, V::select(mid, y.add(ax), ax));
    let base = V::select(
        big,
        V::splat(std::f64::consts::FRAC_PI_2),
        V::select(mid, V::splat(std::f64::consts::FRAC_PI_4), V::splat(0.0)),
    );
    let zero = V::splat(0.0);
    let r = V::select(den.eq(zero), zero, num.div(den));
    let a = r.fma(horner(r.mul(r), &ATAN_C), base);
    V::select(zero.gt(x), V::splat(std::f64::consts::PI).sub(a), a)
}

/// `atan2(y, x)` for `y ≥ 0` without branches (vectorisable) and with a single
/// division: reduce `z = y/|x|` to `|r| ≤ tan(π/8)` by `atan z = π/4 + atan((z-1)/(z+1))`
/// or `π/2 - atan(1/z)` (one quotient of selected terms), then `atan r = r p(r²)` with
/// a near-minimax `p` (`ATAN_C`, fit error 1.3e-18, far under one ulp of the result).
/// `x < 0` maps to `π - atan(y/|x|)`.
pub fn atan2_pos(y: f64, x: f64) -> f64 {
    atan2_pos_lanes(y, x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::tests_support::wobble_log;
    use crate::objective::{ObjectiveOptions, Track};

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

    /// The fitted polynomials against mpmath's values at 40 digits (committed beside
    /// the tests by their generator, scripts/minimax.py): within one ulp (Horner's
    /// rounding, the fit error being under 1/20 ulp).
    #[test]
    fn series_match_the_reference() {
        let table = include_str!("../../tests/data/series_reference.csv");
        let mut worst = std::collections::HashMap::new();
        for line in table.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let (x, want): (f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
            let got = match f[0] {
                "CHORD_ASIN_C" => chord_asin_poly(x),
                "SINC_C" => rodrigues_series(x).0,
                "VERSC_C" => rodrigues_series(x).1,
                "ATAN_C" => horner(x, &ATAN_C),
                other => panic!("unknown table {other}"),
            };
            let ulp = f64::EPSILON * want.abs().log2().floor().exp2();
            let e = worst.entry(f[0]).or_insert(0.0f64);
            *e = e.max((got - want).abs() / ulp);
        }
        assert_eq!(worst.len(), 4);
        for (name, w) in worst {
            assert!(w <= 1.0, "{name}: {w} ulp");
        }
        assert_eq!(rodrigues_series(0.0), (1.0, 0.5));
        assert_eq!(chord_asin_poly(0.0), 1.0);
    }

    #[test]
    fn chord_angle_matches_libm() {
        let mut worst: f64 = 0.0;
        for k in 1..=20000 {
            let c = 0.5 * k as f64 / 20000.0;
            let e = 2.0 * (0.5 * c).asin();
            worst = worst.max((c * chord_asin_poly(c * c) - e).abs() / e);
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

    /// A population around the nominal model, and one far from it: gains up to 5 and
    /// biases up to 25 rad/s drive `φ` past the series (0.2 rad per sample at 100 Hz)
    /// and the epoch angles past the chord series (29 deg), so every fallback runs.
    fn populations() -> Vec<Vec<[f64; NQ]>> {
        let near = (0..50)
            .map(|i| {
                let mut q = crate::model::ErrorModel::nominal().to_q();
                q[(i * 5) % 12] += 0.003 * i as f64;
                q
            })
            .collect();
        let far = (0..21)
            .map(|i| {
                let mut q = crate::model::ErrorModel::nominal().to_q();
                let gain = 1.0 + 2.0 * (i % 3) as f64;
                for k in [0, 4, 8] {
                    q[k] *= gain;
                }
                q[9 + i % 3] += 0.5 * (i as f64 / 20.0);
                q[1] += 0.1 * (i % 5) as f64;
                if i % 7 == 3 {
                    // 25 rad/s: 0.25 rad per sample at 100 Hz
                    q[10] = 25.0;
                }
                q
            })
            .collect();
        vec![near, far]
    }

    fn options() -> [ObjectiveOptions; 4] {
        [
            ObjectiveOptions::default(),
            ObjectiveOptions {
                epoch_every: Some(1),
                accel_window_s: 0.0,
                ..Default::default()
            },
            ObjectiveOptions {
                epoch_every: Some(3),
                accel_window_s: 0.0,
                latitude_deg: Some(40.0),
                aggregate: crate::objective::Aggregate::Rms,
                ..Default::default()
            },
            ObjectiveOptions {
                latitude_deg: Some(-33.0),
                ..Default::default()
            },
        ]
    }

    /// The bits of a chunk's sums (so that -0.0 and +0.0, or two NaNs, are told apart).
    fn bits(c: &ChunkSums) -> Vec<u64> {
        c.0.iter().chain(&c.1).map(|v| v.to_bits()).collect()
    }

    #[test]
    fn chunk_plan_covers_the_batch_and_feeds_every_thread() {
        assert_eq!(
            chunk_plan(50, 2),
            vec![(0, 16), (16, 16), (32, 16), (48, 2)]
        );
        assert_eq!(chunk_plan(16, 2), vec![(0, 8), (8, 8)]);
        assert_eq!(chunk_plan(3, 2), vec![(0, 3)]);
        assert!(chunk_plan(0, 2).is_empty());
        for k in 0..100 {
            for t in 1..5 {
                let plan = chunk_plan(k, t);
                let mut next = 0;
                for &(s, n) in &plan {
                    assert_eq!(s, next);
                    assert!((1..=LANES).contains(&n));
                    next += n;
                }
                assert_eq!(next, k);
                if k <= NARROW_LANES * t {
                    assert_eq!(plan.len(), k.div_ceil(NARROW_LANES), "{k} {t}");
                }
            }
        }
    }

    #[test]
    fn far_candidates_match_the_reference() {
        let log = wobble_log(2000, 100.0);
        for opts in options() {
            let obj = Track::build(&log, &opts).unwrap();
            let qs = &populations()[1];
            let mut out = vec![0.0; qs.len()];
            let mut qual = vec![0.0; qs.len()];
            eval_batch(&obj, qs, &mut out, Some(&mut qual));
            let mut widest: f64 = 0.0;
            for (i, q) in qs.iter().enumerate() {
                let th = obj.angles(q);
                widest = th.iter().fold(widest, |m, &t| m.max(t));
                let r = obj.eval_reference(q);
                // rounding grows with the angle and the number of steps: 1e-11 relative
                assert!(
                    (out[i] - r).abs() <= 1e-11 * r.max(1e-3),
                    "{i}: {} vs {r}",
                    out[i]
                );
                let c = th.iter().map(|t| t.cos()).sum::<f64>() / th.len() as f64;
                assert!((qual[i] - c.clamp(0.0, 1.0)).abs() < 1e-11, "{i}");
            }
            // the population does reach the fallbacks
            // past the chord series: c > 1/2, θ > 2 asin(1/4) = 29°
            assert!(
                widest > 2.0 * (0.5 * CHORD_MAX_C2.sqrt()).asin(),
                "{widest}"
            );
            let fastest = qs
                .iter()
                .flat_map(|q| {
                    obj.rot.iter().zip(&obj.dt).map(|(r, &dt)| {
                        let u = *r;
                        let t: Vec<f64> = (0..3)
                            .map(|r| (0..3).map(|c| q[3 * r + c] * (u[c] - q[9 + c] * dt)).sum())
                            .collect();
                        t.iter().map(|x| x * x).sum::<f64>()
                    })
                })
                .fold(0.0, f64::max);
            assert!(fastest > SERIES_MAX_PHI2, "{fastest}");
        }
    }

    /// A log with a time gap and a saturated run: the track drops the epochs touching
    /// them and restarts gravity after each; the fast path (windowed and point epochs)
    /// agrees with the exact one, and the truth still fits.
    #[test]
    fn faults_restart_gravity_on_both_paths() {
        let mut log = wobble_log(3000, 100.0);
        for t in &mut log.t[1201..] {
            *t += 0.4;
        }
        let ext = log.gyro.iter().map(|g| g[2].abs()).fold(0.0f64, f64::max);
        let clip = 0.95 * ext;
        let mut clipped = 0;
        for g in &mut log.gyro {
            if g[2].abs() > clip {
                g[2] = clip.copysign(g[2]);
                clipped += 1;
            }
        }
        assert!(clipped >= 5, "{clipped}");
        for opts in [
            ObjectiveOptions::default(),
            ObjectiveOptions {
                epoch_every: Some(2),
                accel_window_s: 0.0,
                ..Default::default()
            },
        ] {
            let obj = Track::build(&log, &opts).unwrap();
            assert!(obj.resets.len() >= 2, "{:?}", obj.resets);
            assert!(obj.warnings.iter().any(|w| w.contains("gap")));
            assert!(obj.warnings.iter().any(|w| w.contains("saturates")));
            for e in &obj.epochs {
                assert!(!(e.lo <= 1201 && 1200 <= e.hi), "an epoch spans the gap");
            }
            for qs in populations() {
                let mut out = vec![0.0; qs.len()];
                eval_batch(&obj, &qs, &mut out, None);
                for (i, q) in qs.iter().enumerate() {
                    let r = obj.eval_reference(q);
                    assert!(
                        (out[i] - r).abs() <= 1e-11 * r.max(1e-3),
                        "{i}: {} vs {r}",
                        out[i]
                    );
                }
            }
            // the nominal model is the truth of wobble_log: near zero away from the faults
            let j = obj.eval_reference(&crate::model::ErrorModel::nominal().to_q());
            assert!(j.to_degrees() < 0.05, "J = {} deg", j.to_degrees());
        }
    }

    #[test]
    fn dispatch_matches_portable_and_threads_do_not_matter() {
        let log = wobble_log(2000, 100.0);
        for opts in options() {
            let obj = Track::build(&log, &opts).unwrap();
            for qs in populations() {
                for c in qs.chunks(LANES) {
                    let a = eval_chunk_dispatch::<true>(&obj, c);
                    let b = eval_chunk_portable::<true>(&obj, c);
                    assert_eq!(bits(&a), bits(&b));
                    #[cfg(target_arch = "x86_64")]
                    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
                    {
                        // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                        let narrow = unsafe { eval_chunk_avx2::<true>(&obj, c) };
                        assert_eq!(bits(&narrow), bits(&b));
                    }
                    // a lane's result does not depend on its neighbours
                    for (l, q) in c.iter().enumerate() {
                        let alone = eval_chunk_dispatch::<true>(&obj, std::slice::from_ref(q));
                        assert_eq!(alone.0[0].to_bits(), a.0[l].to_bits());
                        assert_eq!(alone.1[0].to_bits(), a.1[l].to_bits());
                    }
                }
                let run = |threads| {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .unwrap();
                    let mut out = vec![0.0; qs.len()];
                    pool.install(|| eval_batch(&obj, &qs, &mut out, None));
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
    }
}
