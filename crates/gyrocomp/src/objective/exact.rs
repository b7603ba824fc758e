//! The straightforward path of the objective, generic over [`Real`]: the exact
//! exponential map with libm sin/cos per sample. It serves the residual form (three
//! components of `G_m × ĝ_m` per epoch, whose norm is `sin θ_m`), its exact Jacobian
//! (dual numbers) and the reference the fast path ([`super::kernel`]) is tested against.

use super::epochs::{Epoch, Track};
use super::options::Aggregate;
use crate::attitude::{gravity_attitude, Quat};
use crate::dual::{Dual, Real};
use crate::model::NQ;
use crate::optim::lm::{Normal, RowQr};
use nalgebra::{DMatrix, DVector, Vector3};

/// Number of nuisance unknowns of the residual form: initial roll/pitch offsets (2) and
/// the reference direction's body-frame offset (3).
pub const NNUIS: usize = 5;

/// Derivative directions of the residual form: the 12 Q entries, then the nuisance ones.
const ND: usize = NQ + NNUIS;

/// Half of LM's 14 directions (Q and the initial attitude): what each of two threads
/// carries in [`Track::normal_equations_of`] on a long log.
const HALF: usize = 7;

/// The shortest log whose passes are shared by two threads, samples: long logs only, a
/// single calibration's wait (the second thread is an OS thread beside rayon's, so
/// calibrations run side by side on short logs do not crowd the cores with it).
pub(crate) const SPLIT_MIN_SAMPLES: usize = 100_000;

/// Rows in each chunk the second thread sends.
const SPLIT_CHUNK: usize = 4096;

/// Where [`Track::epoch_sums_f64`] cuts a long log, as a fraction of its samples: the
/// part after the cut costs its samples and the attitude's carry through the part before
/// (the step quaternions' sines and cosines and their products: about 0.6 of a sample
/// summed), so the two take about as long (on 1e6 samples 0.7 and 0.8 were best,
/// 0.038 -> 0.031 s; 0.9 is slower than one thread).
const SKIM_SPLIT: f64 = 0.75;

impl Track {
    /// Window sums of the propagated gravity direction, one per epoch, on the
    /// straightforward path: exact exponential map (libm sin/cos) per sample, from the
    /// initial attitude `q0`, with compensation `ω = P (ω_raw - b)` (paper eq. 2).
    ///
    /// Memory: the samples of the widest window only (a ring of `max(hi - lo + 1)`
    /// directions), not one direction per sample (with dual numbers of 17 derivatives
    /// that was 432 bytes a sample); each window is summed in sample order, as before.
    pub fn epoch_sums<T: Real>(&self, q: &[T; NQ], q0: Quat<T>) -> Vec<[T; 3]> {
        let mut out: Vec<[T; 3]> = Vec::with_capacity(self.epochs.len());
        self.for_each_epoch_sum(q, q0, |_, s| out.push(s));
        out
    }

    /// [`Track::epoch_sums`] handed to `visit(m, sum)` in epoch order as each window
    /// closes, instead of collected (a dual number of 17 derivatives is 144 bytes; the
    /// normal equations need one epoch's sum at a time).
    pub fn for_each_epoch_sum<T: Real>(
        &self,
        q: &[T; NQ],
        q0: Quat<T>,
        visit: impl FnMut(usize, [T; 3]),
    ) {
        self.for_each_epoch_sum_in(q, q0, 0..self.epochs.len(), visit)
    }

    /// [`Track::for_each_epoch_sum`] for the epochs `ms` only: the attitude is carried
    /// from the first sample through the samples before their first window without
    /// summing (the same chain of products, so the same bits), and the pass ends where
    /// their last window closes.
    fn for_each_epoch_sum_in<T: Real>(
        &self,
        q: &[T; NQ],
        q0: Quat<T>,
        ms: std::ops::Range<usize>,
        mut visit: impl FnMut(usize, [T; 3]),
    ) {
        let zero = T::cst(0.0);
        let epochs = &self.epochs[ms.clone()];
        let (Some(first), Some(last)) = (epochs.first(), epochs.last()) else {
            return;
        };
        let end = if ms.end == self.epochs.len() {
            self.rot.len()
        } else {
            (last.hi + 1).min(self.rot.len())
        };
        let mut sums: OpenWindows<T> = OpenWindows::new(self.max_open);
        let mut att = q0;
        let mut resets = self.resets.iter().peekable();
        let mut steps = StepQuats::new();
        for k in 0..end {
            if let Some(r) = resets.next_if(|r| r.sample == k) {
                att = Quat::from_unit(&gravity_attitude(&r.g));
            }
            if k >= first.lo {
                let d = match &self.down_n {
                    None => att.down_in_body(),
                    Some(v) => att.to_body([T::cst(v[k][0]), T::cst(v[k][1]), T::cst(v[k][2])]),
                };
                sums.open_at(epochs, k, || ());
                sums.add(&d);
                sums.close_at(epochs, k, |m, sum, _| visit(ms.start + m, sum));
            }
            att = att.mul(steps.at(self, q, k));
        }
        for m in sums.unclosed(epochs) {
            visit(ms.start + m, [zero; 3]);
        }
    }

    /// [`Track::epoch_sums`] of the plain values, on a log of at least
    /// [`SPLIT_MIN_SAMPLES`] and a rayon pool of two threads or more in two parts at
    /// once: the epochs before [`SKIM_SPLIT`] of the log on one thread; the rest on
    /// another, which first carries the attitude through the samples before them (no
    /// window sums: the cheaper part). Every window is summed by one thread in sample
    /// order from the same attitudes: the serial pass's bits.
    pub fn epoch_sums_f64(&self, q: &[f64; NQ], q0: Quat<f64>) -> Vec<[f64; 3]> {
        let ne = self.epochs.len();
        if self.rot.len() < SPLIT_MIN_SAMPLES || ne < 2 || rayon::current_num_threads() < 2 {
            return self.epoch_sums(q, q0);
        }
        let target = (self.rot.len() as f64 * SKIM_SPLIT) as usize;
        let cut = self
            .epochs
            .partition_point(|e| e.lo < target)
            .clamp(1, ne - 1);
        let collect = |ms: std::ops::Range<usize>| {
            let mut out = Vec::with_capacity(ms.len());
            self.for_each_epoch_sum_in(q, q0, ms, |_, s| out.push(s));
            out
        };
        let (mut head, tail) = rayon::join(|| collect(0..cut), || collect(cut..ne));
        head.extend(tail);
        head
    }

    /// Per-epoch angles θ_m (rad) of one candidate Q, on the straightforward path.
    pub fn angles(&self, q: &[f64; NQ]) -> Vec<f64> {
        let sums = self.epoch_sums_f64(q, Quat::from_unit(&self.q0));
        self.epochs
            .iter()
            .zip(sums.iter())
            .map(|(ep, g)| angle(&ep.g_ref, g))
            .collect()
    }

    /// J(Q) (rad) of one candidate on the straightforward path (the reference the fast
    /// path is tested against).
    pub fn eval_reference(&self, q: &[f64; NQ]) -> f64 {
        aggregate(self.aggregate, &self.angles(q))
    }

    /// Weighted residuals (3 per epoch: `w_m (G_m + δ) × ĝ_m`, ĝ unit) and their exact
    /// Jacobian (dual numbers), with respect to Q and, when `nuisance` is true, also to
    /// the [`NNUIS`] nuisance unknowns `n` (columns 12..17): two small rotations (rad) of
    /// the initial attitude about body x and y (the initial roll and pitch estimated
    /// jointly, docs/algorithms.md LM), and a constant body-frame offset `δ` of the reference
    /// direction (rad; the accelerometer bias over g, which otherwise masquerades as gyro
    /// errors: on a level turntable it makes the z scale look visible).
    pub fn residuals_jacobian(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        nuisance: bool,
    ) -> (Vec<f64>, DMatrix<f64>) {
        let ncol = if nuisance { ND } else { NQ };
        let rows = 3 * self.epochs.len();
        let mut r = Vec::with_capacity(rows);
        let mut jac = DMatrix::zeros(rows, ncol);
        self.for_each_row(q, n, nuisance, |rv, row| {
            for (k, d) in row[..ncol].iter().enumerate() {
                jac[(r.len(), k)] = *d;
            }
            r.push(rv);
        });
        (r, jac)
    }

    /// The Gauss-Newton normal equations of the weighted residuals at `q`, `n`: the
    /// residuals `r`, `JᵀJ` and `Jᵀr`, with the columns of [`Track::residuals_jacobian`],
    /// accumulated epoch by epoch from the exact derivatives (dual numbers) so that the
    /// Jacobian (3 rows an epoch) is never held: memory is `O(columns²)` beside `r`, and
    /// equal to the products of the held Jacobian up to the order of summation.
    pub fn normal_equations(&self, q: &[f64; NQ], n: &[f64; NNUIS], nuisance: bool) -> Normal {
        self.normal_equations_of(q, n, if nuisance { ND } else { NQ })
    }

    /// [`Track::normal_equations`] with derivatives along the first `dirs` unknowns (of
    /// the 17) only; the other rows and columns are zero. What LM asks for when it
    /// estimates the initial attitude but not the reference offset (14 directions, 18 %
    /// less arithmetic than 17). With 14 directions on a log of at least
    /// [`SPLIT_MIN_SAMPLES`] and a rayon pool of two threads or more, two threads share
    /// the pass by its columns, with the same bits.
    pub fn normal_equations_of(&self, q: &[f64; NQ], n: &[f64; NNUIS], dirs: usize) -> Normal {
        let ncol = if dirs > NQ { ND } else { NQ };
        let used = dirs.clamp(1, ND); // at most ncol
        if used == 2 * HALF
            && self.rot.len() >= SPLIT_MIN_SAMPLES
            && rayon::current_num_threads() > 1
        {
            return self.normal_equations_split(q, n);
        }
        let mut r = Vec::with_capacity(3 * self.epochs.len());
        let mut ata = [[0.0f64; ND]; ND];
        let mut atr = [0.0f64; ND];
        self.for_each_row_in(q, n, used, |rv, row| {
            r.push(rv);
            add_row(&mut ata, &mut atr, &row[..used], rv);
        });
        symmetric_normal(r, &ata, &atr, ncol)
    }

    /// [`Track::normal_equations_of`] along 14 directions on two threads, each carrying
    /// seven of them through the log (and the attitude itself): the calling thread
    /// columns 0..7, a second one 7..14, which sends its rows in chunks for the products
    /// across the two halves. Every element of `JᵀJ` and `Jᵀr` is summed in row order as
    /// on one thread, from the same columns (each direction's arithmetic is its own), so
    /// the result is the one thread's bit for bit; memory: a few chunks of rows.
    fn normal_equations_split(&self, q: &[f64; NQ], n: &[f64; NNUIS]) -> Normal {
        let mut r = Vec::with_capacity(3 * self.epochs.len());
        let mut ata = [[0.0f64; ND]; ND];
        let mut atr = [0.0f64; ND];
        std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<[f64; HALF]>>(4);
            let upper = scope.spawn(move || {
                let mut ata = [[0.0f64; HALF]; HALF];
                let mut atr = [0.0f64; HALF];
                let mut chunk = Vec::with_capacity(SPLIT_CHUNK);
                self.rows_with_of::<HALF, HALF>(q, n, |rv, row| {
                    let d: [f64; HALF] = core::array::from_fn(|a| row[HALF + a]);
                    add_row(&mut ata, &mut atr, &d, rv);
                    chunk.push(d);
                    if chunk.len() == SPLIT_CHUNK {
                        let full = std::mem::replace(&mut chunk, Vec::with_capacity(SPLIT_CHUNK));
                        // the receiver gone: the calling thread failed, and says so
                        let _ = tx.send(full);
                    }
                });
                if !chunk.is_empty() {
                    let _ = tx.send(chunk);
                }
                (ata, atr)
            });
            let mut mine: Vec<[f64; HALF]> = Vec::with_capacity(SPLIT_CHUNK);
            let across = |mine: &mut Vec<[f64; HALF]>, ata: &mut [[f64; ND]; ND]| {
                let theirs = rx.recv().expect("the other half's rows, as many as these");
                debug_assert_eq!(mine.len(), theirs.len(), "chunks of the same rows");
                for (x, y) in mine.iter().zip(&theirs) {
                    for a in 0..HALF {
                        for b in 0..HALF {
                            ata[a][HALF + b] += x[a] * y[b];
                        }
                    }
                }
                mine.clear();
            };
            self.rows_with_of::<HALF, 0>(q, n, |rv, row| {
                r.push(rv);
                let d: [f64; HALF] = core::array::from_fn(|a| row[a]);
                add_row(&mut ata, &mut atr, &d, rv);
                mine.push(d);
                if mine.len() == SPLIT_CHUNK {
                    across(&mut mine, &mut ata);
                }
            });
            if !mine.is_empty() {
                across(&mut mine, &mut ata);
            }
            let (ub, ur) = upper.join().expect("the other half's thread");
            for a in 0..HALF {
                atr[HALF + a] = ur[a];
                for b in a..HALF {
                    ata[HALF + a][HALF + b] = ub[a][b];
                }
            }
        });
        symmetric_normal(r, &ata, &atr, ND)
    }

    /// The weighted residuals at `q`, `n` and the triangular factor of their Jacobian
    /// restricted to the columns `cols` (indices into [`Track::residuals_jacobian`]'s 17
    /// with `nuisance`), in that order, accumulated epoch by epoch ([`RowQr`]): the
    /// Jacobian's singular values and right singular vectors without holding it or
    /// squaring its condition number.
    pub fn r_factor(&self, q: &[f64; NQ], n: &[f64; NNUIS], cols: &[usize]) -> (Vec<f64>, RowQr) {
        let mut r = Vec::with_capacity(3 * self.epochs.len());
        let mut qr = RowQr::new(cols.len());
        let mut picked = vec![0.0; cols.len()];
        self.for_each_row_in(q, n, directions_for(cols), |rv, row| {
            r.push(rv);
            for (x, &c) in picked.iter_mut().zip(cols) {
                *x = row[c];
            }
            qr.push(&mut picked);
        });
        (r, qr)
    }

    /// Each weighted residual at `q`, `n` in order (3 per epoch, as each epoch's window
    /// closes) with its exact derivatives (dual numbers) by the 12 Q entries and the
    /// [`NNUIS`] nuisance unknowns (zero without `nuisance`): `visit(r_i, ∂r_i)`. The one
    /// pass the Jacobian, its normal equations and its triangular factor are made from.
    fn for_each_row(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        nuisance: bool,
        visit: impl FnMut(f64, &[f64; ND]),
    ) {
        self.for_each_row_in(q, n, if nuisance { ND } else { NQ }, visit)
    }

    /// [`Track::for_each_row`] with derivatives along the first `dirs` unknowns only (12:
    /// Q; 14: Q and the initial attitude; 17: all), the others zero in `visit`'s row: the
    /// dual numbers carry no direction a caller does not use (each direction's arithmetic
    /// is its own, so the ones carried have the same bits at every `dirs`).
    fn for_each_row_in(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        dirs: usize,
        visit: impl FnMut(f64, &[f64; ND]),
    ) {
        match dirs {
            0..=NQ => self.rows_with::<NQ>(q, n, visit),
            13..=14 => self.rows_with::<14>(q, n, visit),
            _ => self.rows_with::<ND>(q, n, visit),
        }
    }

    /// The rows of [`Track::for_each_row_in`] with `N` directions: the epoch sums and
    /// their derivatives by the tangent-linear propagation ([`super::tangent`]), then
    /// each epoch's residual `w (G + δ) × ĝ` with its derivatives as dual numbers.
    pub(crate) fn rows_with<const N: usize>(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        visit: impl FnMut(f64, &[f64; ND]),
    ) {
        self.rows_with_of::<N, 0>(q, n, visit)
    }

    /// [`Track::rows_with`] along the unknowns `LO..LO + N` only (the row's other
    /// entries zero): those columns' bits.
    pub(crate) fn rows_with_of<const N: usize, const LO: usize>(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        mut visit: impl FnMut(f64, &[f64; ND]),
    ) {
        let nd = nuisance_duals::<N, LO>(n);
        self.for_each_epoch_tangent_of::<N, LO>(q, [n[0], n[1]], |i, s, ds| {
            let g: [Dual<N>; 3] = core::array::from_fn(|c| Dual { v: s[c], d: ds[c] });
            self.epoch_rows::<N, LO>(i, &nd, &g, &mut visit);
        });
    }

    /// [`Track::rows_with`] by dual numbers through every sample (the reference the
    /// tangent-linear path is tested against).
    #[cfg(test)]
    pub(crate) fn rows_with_duals<const N: usize>(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        mut visit: impl FnMut(f64, &[f64; ND]),
    ) {
        let qd: [Dual<N>; NQ] = core::array::from_fn(|k| Dual::var(q[k], k));
        let nd = nuisance_duals::<N, 0>(n);
        let q0 = self.perturbed_q0([nd[0], nd[1]]);
        self.for_each_epoch_sum(&qd, q0, |i, g| {
            self.epoch_rows::<N, 0>(i, &nd, &g, &mut visit)
        });
    }

    /// The three weighted residuals of epoch `i` from its window sum `g` (and the
    /// nuisance unknowns `nd`), with their derivatives (along the unknowns `LO..LO + N`,
    /// the row's other entries zero): `visit(r, ∂r)` each.
    fn epoch_rows<const N: usize, const LO: usize>(
        &self,
        i: usize,
        nd: &[Dual<N>; NNUIS],
        g: &[Dual<N>; 3],
        visit: &mut impl FnMut(f64, &[f64; ND]),
    ) {
        let ep = &self.epochs[i];
        let gr = [
            nd[2] + ep.g_ref[0],
            nd[3] + ep.g_ref[1],
            nd[4] + ep.g_ref[2],
        ];
        let w = self.weights[i];
        for v in cross_unit_ref(&gr, g) {
            let mut row = [0.0; ND];
            for (r, d) in row[LO..].iter_mut().zip(v.d) {
                *r = d * w;
            }
            visit(v.v * w, &row);
        }
    }

    /// The normal equations of `blocks` contiguous blocks of epochs on the columns
    /// `cols` (of Q's 12 and the nuisance unknowns after them), each column scaled by
    /// `scale`: per block `(J_bᵀ J_b, J_bᵀ r_b)` in one pass, no Jacobian held. Epoch m is in
    /// block `m · blocks / epochs`.
    pub fn block_normals(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        cols: &[usize],
        scale: &[f64],
        blocks: usize,
    ) -> Vec<(DMatrix<f64>, nalgebra::DVector<f64>)> {
        let p = cols.len();
        let blocks = blocks.max(1);
        let ne = self.epochs.len().max(1);
        let mut out = vec![(DMatrix::zeros(p, p), nalgebra::DVector::zeros(p)); blocks];
        let mut row = 0usize;
        let mut d = vec![0.0; p];
        self.for_each_row_in(q, n, directions_for(cols), |rv, dr| {
            let b = ((row / 3) * blocks / ne).min(blocks - 1);
            row += 1;
            for (i, &c) in cols.iter().enumerate() {
                d[i] = dr[c] * scale[i];
            }
            let (a, g) = &mut out[b];
            for i in 0..p {
                g[i] += d[i] * rv;
                for k in 0..=i {
                    a[(i, k)] += d[i] * d[k];
                }
            }
        });
        for (a, _) in &mut out {
            for i in 0..p {
                for k in 0..i {
                    a[(k, i)] = a[(i, k)];
                }
            }
        }
        out
    }

    /// Weighted residuals (3 per epoch) of one candidate with nuisance values `n`.
    pub fn residuals(&self, q: &[f64; NQ], n: &[f64; NNUIS]) -> Vec<f64> {
        let sums = self.epoch_sums_f64(q, self.perturbed_q0([n[0], n[1]]));
        self.epochs
            .iter()
            .zip(sums.iter())
            .zip(&self.weights)
            .flat_map(|((ep, g), w)| {
                let gr = [n[2] + ep.g_ref[0], n[3] + ep.g_ref[1], n[4] + ep.g_ref[2]];
                cross_unit_ref(&gr, g).map(|v| v * *w)
            })
            .collect()
    }

    /// J (rad) of one candidate with nuisance values `n` (straightforward path): the
    /// angles between the offset references `G_m + δ` and the propagated gravity.
    pub fn eval_with_nuisance(&self, q: &[f64; NQ], n: &[f64; NNUIS]) -> f64 {
        let sums = self.epoch_sums_f64(q, self.perturbed_q0([n[0], n[1]]));
        let th: Vec<f64> = self
            .epochs
            .iter()
            .zip(sums.iter())
            .map(|(ep, g)| {
                let v = Vector3::new(n[2] + ep.g_ref[0], n[3] + ep.g_ref[1], n[4] + ep.g_ref[2])
                    .normalize();
                angle(&[v.x, v.y, v.z], g)
            })
            .collect();
        aggregate(self.aggregate, &th)
    }

    /// The initial attitude rotated by small body-x and body-y angles:
    /// `q0 ⊗ exp((a_x, a_y, 0))`.
    pub fn perturbed_q0<T: Real>(&self, a: [T; 2]) -> Quat<T> {
        let q0 = Quat::<T>::from_unit(&self.q0);
        q0.mul(&Quat::exp_rotvec([a[0], a[1], T::cst(0.0)]))
    }
}

/// The samples' step quaternions `exp(θ_k/2)` (paper eq. 2), made a block ahead of the
/// attitude: they do not depend on it, so the sines and cosines of a block run back to
/// back instead of each waiting on the attitude's chain of products (the same values).
pub(crate) struct StepQuats<T> {
    quats: Vec<Quat<T>>,
    first: usize,
}

/// Samples per block of [`StepQuats`].
const STEP_BLOCK: usize = 64;

impl<T: Real> StepQuats<T> {
    /// None made yet (the first [`StepQuats::at`] makes the first block).
    pub(crate) fn new() -> Self {
        Self {
            quats: Vec::with_capacity(STEP_BLOCK),
            first: 0,
        }
    }

    /// Sample `k`'s step quaternion at `q` (`k` counting up from 0 by one).
    #[inline(always)]
    pub(crate) fn at(&mut self, t: &Track, q: &[T; NQ], k: usize) -> &Quat<T> {
        if k >= self.first + self.quats.len() {
            self.first = k;
            let end = (k + STEP_BLOCK).min(t.rot.len());
            self.quats.clear();
            self.quats.extend(
                t.rot[k..end]
                    .iter()
                    .zip(&t.dt[k..end])
                    .map(|(s, &dt)| Quat::exp_rotvec(step_rotation(q, s, dt).1)),
            );
        }
        &self.quats[k - self.first]
    }
}

/// The epoch windows open at a sample, oldest first, walked through the samples in
/// order (windows open and close in epoch order: `lo` and `hi` non-decreasing): each
/// window opens empty with a mark of its opening (`X`: what the caller needs at its close,
/// `()` for nothing), every sample's direction is added into each open window, and the
/// windows closing at a sample are handed over with their sums and marks. Each window is
/// summed in sample order, as one sum over its samples would be (the same bits), but all
/// open windows at once: no chain of additions as long as a window, and no ring of the
/// samples' directions.
pub(crate) struct OpenWindows<T, X = ()> {
    sums: std::collections::VecDeque<[T; 3]>,
    marks: std::collections::VecDeque<X>,
    /// The next epoch to open, and the next to close.
    next_open: usize,
    done: usize,
}

impl<T: Real, X> OpenWindows<T, X> {
    /// No window open; room for `capacity` at once without a reallocation.
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            sums: std::collections::VecDeque::with_capacity(capacity.max(1)),
            marks: std::collections::VecDeque::with_capacity(capacity.max(1)),
            next_open: 0,
            done: 0,
        }
    }

    /// The windows of `epochs` that open at sample `k` open, each marked by `mark()`.
    #[inline(always)]
    pub(crate) fn open_at(&mut self, epochs: &[Epoch], k: usize, mut mark: impl FnMut() -> X) {
        while epochs.get(self.next_open).is_some_and(|e| e.lo == k) {
            self.sums.push_back([T::cst(0.0); 3]);
            self.marks.push_back(mark());
            self.next_open += 1;
        }
    }

    /// A sample's direction `d` into every open window.
    #[inline(always)]
    pub(crate) fn add(&mut self, d: &[T; 3]) {
        let (a, b) = self.sums.as_mut_slices();
        for acc in a.iter_mut().chain(b) {
            acc[0] += d[0];
            acc[1] += d[1];
            acc[2] += d[2];
        }
    }

    /// The windows of `epochs` that close at sample `k`: `visit(m, sum, mark)` each, in
    /// epoch order (a window closing unopened, which no track builds, sums to zero and
    /// has no mark).
    #[inline(always)]
    pub(crate) fn close_at(
        &mut self,
        epochs: &[Epoch],
        k: usize,
        mut visit: impl FnMut(usize, [T; 3], Option<X>),
    ) {
        while epochs.get(self.done).is_some_and(|e| e.hi == k) {
            let sum = self.sums.pop_front().unwrap_or([T::cst(0.0); 3]);
            visit(self.done, sum, self.marks.pop_front());
            self.done += 1;
        }
    }

    /// The epochs of `epochs` whose windows never closed (past the last sample: not built
    /// so, but never silently dropped).
    pub(crate) fn unclosed(&self, epochs: &[Epoch]) -> std::ops::Range<usize> {
        self.done..epochs.len()
    }
}

/// One sample's compensated rotation (paper eq. 2): `u = ω_raw dt - b dt` (`s` the raw
/// rotation ω_raw dt) and `θ = P u`, with Q = (P row-major, b).
#[inline(always)]
pub(crate) fn step_rotation<T: Real>(q: &[T; NQ], s: &[f64; 3], dt: f64) -> ([T; 3], [T; 3]) {
    let u = [
        q[9] * (-dt) + s[0],
        q[10] * (-dt) + s[1],
        q[11] * (-dt) + s[2],
    ];
    (u, p_times(q, &u))
}

/// `θ = P u`, P the first nine entries of Q (row-major): a compensated increment's
/// rotation vector.
#[inline(always)]
pub(crate) fn p_times<T: Real>(q: &[T; NQ], u: &[T; 3]) -> [T; 3] {
    [
        q[0] * u[0] + q[1] * u[1] + q[2] * u[2],
        q[3] * u[0] + q[4] * u[1] + q[5] * u[2],
        q[6] * u[0] + q[7] * u[1] + q[8] * u[2],
    ]
}

/// One Jacobian row `d` with residual `rv` into its normal equations: `atr += d rv`, and
/// `ata += d dᵀ` on and above the diagonal (the first `d.len()` rows and columns), each
/// element in turn, so that rows added in order sum every element in row order.
#[inline(always)]
fn add_row<const M: usize>(ata: &mut [[f64; M]], atr: &mut [f64], d: &[f64], rv: f64) {
    for (a, &da) in d.iter().enumerate() {
        atr[a] += da * rv;
        for (x, &db) in ata[a][a..d.len()].iter_mut().zip(&d[a..]) {
            *x += da * db;
        }
    }
}

/// The normal equations of `ncol` columns from the upper triangle `ata` and `atr`
/// ([`add_row`]'s), `JᵀJ` mirrored below the diagonal.
fn symmetric_normal(r: Vec<f64>, ata: &[[f64; ND]; ND], atr: &[f64; ND], ncol: usize) -> Normal {
    let jtj = DMatrix::from_fn(ncol, ncol, |a, b| ata[a.min(b)][a.max(b)]);
    let jtr = DVector::from_fn(ncol, |a, _| atr[a]);
    Normal { r, jtj, jtr }
}

/// The nuisance unknowns as dual numbers: variables along directions 12.. where those are
/// among the `N` carried, constants beyond.
fn nuisance_duals<const N: usize, const LO: usize>(n: &[f64; NNUIS]) -> [Dual<N>; NNUIS] {
    core::array::from_fn(|k| match (NQ + k).checked_sub(LO) {
        Some(c) if c < N => Dual::var(n[k], c),
        _ => Dual::cst(n[k]),
    })
}

/// The derivative directions (the first so many of the 17 unknowns) that columns `cols`
/// of the residuals' Jacobian need: what [`Track::normal_equations_of`] is given.
pub fn directions_for(cols: &[usize]) -> usize {
    cols.iter().map(|&c| c + 1).max().unwrap_or(0)
}

/// `atan2(|G × g|, G · g)` for a unit reference G and any non-zero g.
#[inline]
pub fn angle(g_ref: &[f64; 3], g: &[f64; 3]) -> f64 {
    let c = cross(g_ref, g);
    let s = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let d = g_ref[0] * g[0] + g_ref[1] * g[1] + g_ref[2] * g[2];
    s.atan2(d)
}

fn cross<T: Real>(a: &[f64; 3], b: &[T; 3]) -> [T; 3] {
    [
        b[2] * a[1] - b[1] * a[2],
        b[0] * a[2] - b[2] * a[0],
        b[1] * a[0] - b[0] * a[1],
    ]
}

/// `a × b / |b|` with a reference `a` that carries derivatives too.
fn cross_unit_ref<T: Real>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    let n = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    let inv = T::cst(1.0) / n;
    [
        (b[2] * a[1] - b[1] * a[2]) * inv,
        (b[0] * a[2] - b[2] * a[0]) * inv,
        (b[1] * a[0] - b[0] * a[1]) * inv,
    ]
}

/// Aggregate per-epoch angles: mean, or RMS.
pub fn aggregate(a: Aggregate, theta: &[f64]) -> f64 {
    let m = theta.len().max(1) as f64;
    match a {
        Aggregate::Mean => theta.iter().sum::<f64>() / m,
        Aggregate::Rms => (theta.iter().map(|t| t * t).sum::<f64>() / m).sqrt(),
    }
}
