//! The objective of the paper (eq. 5, docs/design.md §5): the angle between the reference
//! gravity from the accelerometer and the gravity propagated by the compensated gyro.
//!
//! For each reference epoch m (a sample index e_m with a window `[lo_m, hi_m]`):
//! `G_m` = unit direction of the negated mean specific force over the window (low-pass
//! accelerometer gravity), `g_m` = the same window's mean of the gyro-propagated gravity
//! direction `C_n^b (0, 0, 1)` (matched filtering, so the filter's lag cancels), and
//! `θ_m = atan2(|G_m × g_m|, G_m · g_m)` (equal to the paper's arcsin form below 90°).
//! `J(Q) = mean_m θ_m` (or RMS), in rad.
//!
//! The parts, each importing only those listed before it:
//! - [`options`]: the settings and their check;
//! - [`faults`]: gaps, saturation, a disturbed start, found in the log;
//! - [`epochs`]: the log as the objective sees it ([`Track`]);
//! - [`simd`]: f64 lanes (AVX-512, AVX2, portable; bit-identical);
//! - [`kernel`]: the fast path, a whole population in one pass over the log per SIMD
//!   chunk of candidates;
//! - [`opcount`]: the kernel's operations per sample, counted by a tallying lane type
//!   run through the same generic kernel (what `gyrocomp bench` states its limit from);
//! - [`team`]: threads that stay awake between an optimiser's batches;
//! - [`exact`]: the straightforward path (exact exponential map, generic over
//!   [`crate::dual::Real`]) for the residuals, their exact Jacobian and as the
//!   reference the fast path is tested against;
//! - [`poses`]: the pose-to-pose objective of logs made of static poses (imu_tk), its
//!   transitions evaluated by the same kernel.
//!
//! [`Objective`] is the façade the rest of the library uses.

pub mod epochs;
pub mod exact;
pub mod faults;
pub mod kernel;
pub mod opcount;
pub mod options;
pub mod poses;
pub mod simd;
pub mod tangent;
pub mod team;
#[cfg(test)]
pub(crate) mod tests_support;

pub use epochs::{Epoch, Reset, Track};
pub use exact::{aggregate, angle, directions_for, NNUIS};
pub use options::{Aggregate, ObjectiveError, ObjectiveOptions, DEFAULT_RESIDUAL_FLOOR_DEG};
pub use poses::{
    pose_stats, rebias, Inflation, KnownTurn, PoseObjective, PoseOptions, PoseSpan, PoseStats, NG,
};
pub use team::Team;

use crate::attitude::Quat;
use crate::dual::Real;
use crate::imu::ImuLog;
use crate::model::NQ;
use crate::optim::lm::{Normal, RowQr};
use nalgebra::{DMatrix, UnitQuaternion};

/// Which objective: the paper's gravity angle over the whole log (eq. 5), or the
/// pose-to-pose objective of a log of static poses.
#[derive(Clone, Debug)]
// the track is the hot object of every evaluation; boxing it would add an indirection
// for the sake of a size that does not matter (one Objective per log)
#[allow(clippy::large_enum_variant)]
enum Form {
    Gravity(Track),
    Poses(Box<PoseObjective>),
}

/// The objective J(Q) of one log, precomputed for fast repeated evaluation.
///
/// Invariant: at least one reference epoch (see [`Track`]), or for the pose form at least
/// one transition or known turn.
#[derive(Clone, Debug)]
pub struct Objective {
    form: Form,
    name: String,
}

impl Objective {
    /// Build the objective of a log: epochs, reference gravity, initial attitude.
    pub fn new(log: &ImuLog, opts: &ObjectiveOptions) -> Result<Self, ObjectiveError> {
        Ok(Self {
            form: Form::Gravity(Track::build(log, opts)?),
            name: log.name(),
        })
    }

    /// [`Objective::new`] of a log it may keep: the track takes over the samples it
    /// needs and releases the rest ([`Track::build_owned`]), so the log and its track
    /// are not both held.
    pub fn new_owned(log: ImuLog, opts: &ObjectiveOptions) -> Result<Self, ObjectiveError> {
        let name = log.name();
        Ok(Self {
            form: Form::Gravity(Track::build_owned(log, opts)?),
            name,
        })
    }

    /// The paper's objective on the samples before `cut` and on those from `cut` on, each
    /// alone, sharing this objective's steps ([`Track::parts`]): this objective stays
    /// whole, so that it can be fitted beside its parts. `None` (the pose objective, the
    /// Earth rate, a part without an epoch) where it cannot be split.
    pub fn parts(&self, cut: usize) -> Option<(Objective, Objective)> {
        let Form::Gravity(t) = &self.form else {
            return None;
        };
        let (head, tail) = t.parts(cut)?;
        let wrap = |t: Track| Objective {
            form: Form::Gravity(t),
            name: self.name.clone(),
        };
        Some((wrap(head), wrap(tail)))
    }

    /// The faults found in the log, one line each (eq. 5 only; see [`faults`]).
    pub fn warnings(&self) -> &[String] {
        match &self.form {
            Form::Gravity(t) => &t.warnings,
            Form::Poses(_) => &[],
        }
    }

    /// The pose-to-pose objective of a log of static `poses` (and known `turns`).
    pub fn from_poses(
        log: &ImuLog,
        poses: &[PoseSpan],
        turns: &[KnownTurn],
        opts: &PoseOptions,
    ) -> Result<Self, ObjectiveError> {
        Ok(Self {
            form: Form::Poses(Box::new(PoseObjective::new(log, poses, turns, opts)?)),
            name: log.name(),
        })
    }

    /// The track, to change in tests.
    #[cfg(test)]
    pub(crate) fn track_mut(&mut self) -> &mut Track {
        match &mut self.form {
            Form::Gravity(t) => t,
            Form::Poses(p) => &mut p.track,
        }
    }

    /// The pose-to-pose terms, when this is the pose objective.
    pub fn poses(&self) -> Option<&PoseObjective> {
        match &self.form {
            Form::Poses(p) => Some(p),
            Form::Gravity(_) => None,
        }
    }

    /// The precomputed log (what both evaluation paths read; for the pose objective the
    /// transitions' samples only).
    pub fn track(&self) -> &Track {
        match &self.form {
            Form::Gravity(t) => t,
            Form::Poses(p) => &p.track,
        }
    }

    /// The reference epochs.
    pub fn epochs(&self) -> &[Epoch] {
        &self.track().epochs
    }

    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.track().dt.len()
    }

    /// The initial attitude q_nb(t_0) from the alignment.
    pub fn initial_attitude(&self) -> UnitQuaternion<f64> {
        self.track().q0
    }

    /// The log's name (for messages).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The aggregation in use.
    pub fn aggregate(&self) -> Aggregate {
        self.track().aggregate
    }

    /// The per-epoch weights of the residual form (RMS 1).
    pub fn weights(&self) -> &[f64] {
        &self.track().weights
    }

    /// J(Q) (rad) of one candidate, on the fast path.
    pub fn eval(&self, q: &[f64; NQ]) -> f64 {
        let mut out = [0.0];
        self.eval_batch(std::slice::from_ref(q), &mut out, None);
        out[0]
    }

    /// J (rad) of every candidate `qs[i]` into `out[i]`, in one pass over the log per
    /// SIMD chunk of candidates, chunks in parallel (rayon). With `quality`, also the
    /// mean cos θ_m of each candidate, clamped to [0, 1] (IMOA's guidance factor β).
    /// Results do not depend on the thread count or on a candidate's batch neighbours.
    /// Called in a loop, it is fastest from a rayon worker (inside `ThreadPool::install`,
    /// as [`crate::calibrate::calibrate`] does): the caller then evaluates its share of
    /// each batch instead of waking the pool and waiting.
    pub fn eval_batch(&self, qs: &[[f64; NQ]], out: &mut [f64], quality: Option<&mut [f64]>) {
        self.eval_batch_on(None, qs, out, quality);
    }

    /// [`Objective::eval_batch`] with the kernel's work on `team` when there is one (the
    /// team must be this objective's, from [`Objective::with_team`]).
    pub fn eval_batch_on(
        &self,
        team: Option<&Team<'_>>,
        qs: &[[f64; NQ]],
        out: &mut [f64],
        quality: Option<&mut [f64]>,
    ) {
        match team {
            Some(t) => t.eval_batch(qs, out, quality),
            None => kernel::eval_batch(self.track(), qs, out, quality),
        }
        if let Form::Poses(p) = &self.form {
            p.combine(qs, out);
        }
    }

    /// Run `f` with a [`Team`] of `threads` evaluating this objective's batches.
    pub fn with_team<R>(&self, threads: usize, f: impl FnOnce(&Team<'_>) -> R) -> R {
        Team::run(self.track(), threads, f)
    }

    /// Per-epoch angles θ_m (rad) of one candidate Q, on the straightforward path.
    pub fn angles(&self, q: &[f64; NQ]) -> Vec<f64> {
        self.track().angles(q)
    }

    /// J(Q) (rad) of one candidate on the straightforward path (the reference the fast
    /// path is tested against).
    pub fn eval_reference(&self, q: &[f64; NQ]) -> f64 {
        match &self.form {
            Form::Gravity(t) => t.eval_reference(q),
            Form::Poses(p) => p.eval_reference(q, &[0.0; NG]),
        }
    }

    /// Window sums of the propagated gravity direction, one per epoch, from `q0`
    /// ([`Track::epoch_sums`]).
    pub fn epoch_sums<T: Real>(&self, q: &[T; NQ], q0: Quat<T>) -> Vec<[T; 3]> {
        self.track().epoch_sums(q, q0)
    }

    /// Weighted residuals and their exact Jacobian ([`Track::residuals_jacobian`]).
    pub fn residuals_jacobian(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        nuisance: bool,
    ) -> (Vec<f64>, DMatrix<f64>) {
        self.track().residuals_jacobian(q, n, nuisance)
    }

    /// The residuals' normal equations ([`Track::normal_equations`]).
    pub fn normal_equations(&self, q: &[f64; NQ], n: &[f64; NNUIS], nuisance: bool) -> Normal {
        self.track().normal_equations(q, n, nuisance)
    }

    /// [`Track::normal_equations_of`]: the normal equations with derivatives along the
    /// first `dirs` of the 17 unknowns only.
    pub fn normal_equations_of(&self, q: &[f64; NQ], n: &[f64; NNUIS], dirs: usize) -> Normal {
        self.track().normal_equations_of(q, n, dirs)
    }

    /// The residuals and their Jacobian's triangular factor on the columns `cols`
    /// ([`Track::r_factor`]).
    pub fn r_factor(&self, q: &[f64; NQ], n: &[f64; NNUIS], cols: &[usize]) -> (Vec<f64>, RowQr) {
        self.track().r_factor(q, n, cols)
    }

    /// Weighted residuals (3 per epoch) of one candidate with nuisance values `n`.
    pub fn residuals(&self, q: &[f64; NQ], n: &[f64; NNUIS]) -> Vec<f64> {
        self.track().residuals(q, n)
    }

    /// Per-block normal equations of the residuals ([`Track::block_normals`]).
    pub fn block_normals(
        &self,
        q: &[f64; NQ],
        n: &[f64; NNUIS],
        cols: &[usize],
        scale: &[f64],
        blocks: usize,
    ) -> Vec<(DMatrix<f64>, nalgebra::DVector<f64>)> {
        self.track().block_normals(q, n, cols, scale, blocks)
    }

    /// J (rad) of one candidate with nuisance values `n` (straightforward path).
    pub fn eval_with_nuisance(&self, q: &[f64; NQ], n: &[f64; NNUIS]) -> f64 {
        self.track().eval_with_nuisance(q, n)
    }

    /// The initial attitude rotated by small body-x and body-y angles.
    pub fn perturbed_q0<T: Real>(&self, a: [T; 2]) -> Quat<T> {
        self.track().perturbed_q0(a)
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::{windows_and_points, wobble_log};
    use super::*;
    use crate::attitude::from_euler;
    use nalgebra::Vector3;

    fn nominal() -> [f64; NQ] {
        crate::model::ErrorModel::nominal().to_q()
    }

    #[test]
    fn perfect_gyro_gives_zero_objective() {
        let log = wobble_log(2000, 100.0);
        let opts = ObjectiveOptions {
            epoch_every: Some(1),
            accel_window_s: 0.0,
            ..Default::default()
        };
        let obj = Objective::new(&log, &opts).unwrap();
        let q0 = obj.initial_attitude();
        // the alignment of a moving start is not exact: use the true q0 via nuisance-free
        // check: J is tiny but the alignment error (the tool moves in the first second)
        // leaves a residual; the exact start leaves none.
        let j = obj.eval_reference(&nominal());
        assert!(j.is_finite());
        let _ = q0;
        let mut o2 = obj.clone();
        o2.track_mut().q0 = from_euler(0.0, 0.2 - 0.1, 0.0);
        let j2 = o2.eval_reference(&nominal());
        assert!(j2 < 1e-10, "{j2}");
        // and the fast path agrees
        assert!((o2.eval(&nominal()) - j2).abs() < 1e-12);
    }

    #[test]
    fn earth_rate_correction_makes_a_static_tool_consistent() {
        // A static tilted tool at 60 deg N: an ideal gyro senses only the Earth rate.
        let lat = 60.0;
        let q = from_euler(0.05, -0.03, 0.8);
        let wb = q.inverse() * crate::attitude::earth_rate_ned(lat);
        let g = q.inverse() * Vector3::new(0.0, 0.0, 9.80665);
        let n = 7201;
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.5).collect(),
            gyro: vec![[wb.x, wb.y, wb.z]; n],
            accel: vec![[-g.x, -g.y, -g.z]; n],
            ..Default::default()
        };
        let base = ObjectiveOptions {
            epoch_every: Some(10),
            accel_window_s: 0.0,
            ..Default::default()
        };
        let mut with = Objective::new(
            &log,
            &ObjectiveOptions {
                latitude_deg: Some(lat),
                ..base
            },
        )
        .unwrap();
        with.track_mut().q0 = q; // the true heading matters for the Earth-rate direction
        let mut without = Objective::new(&log, &base).unwrap();
        without.track_mut().q0 = q;
        let nom = nominal();
        assert!(with.eval(&nom) < 1e-12, "{}", with.eval(&nom));
        assert!(with.eval_reference(&nom) < 1e-12);
        assert!(without.eval(&nom) > 1e-3); // an hour of 7.5 deg/h of horizontal Earth rate
    }

    #[test]
    fn biased_gyro_objective_matches_closed_form() {
        // Static level tool, gyro bias bx on x: the gravity direction tilts about x at
        // rate bx, so θ(t) = bx t exactly and J (mean over every sample) = bx * mean(t).
        let n = 1001;
        let bx = 1e-3;
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: vec![[bx, 0.0, 0.0]; n],
            accel: vec![[0.0, 0.0, -9.80665]; n],
            ..Default::default()
        };
        let opts = ObjectiveOptions {
            epoch_every: Some(1),
            accel_window_s: 0.0,
            ..Default::default()
        };
        let obj = Objective::new(&log, &opts).unwrap();
        let mean_t = (0..n).map(|k| k as f64 * 0.01).sum::<f64>() / n as f64;
        let j = obj.eval(&nominal());
        assert!((j - bx * mean_t).abs() < 1e-12, "{j} vs {}", bx * mean_t);
        // compensating the bias removes it
        let mut q = nominal();
        q[9] = bx;
        assert!(obj.eval(&q) < 1e-14);
        // RMS: sqrt(mean t^2) * bx
        let o = Objective::new(
            &log,
            &ObjectiveOptions {
                aggregate: Aggregate::Rms,
                ..opts
            },
        )
        .unwrap();
        let rms_t = ((0..n).map(|k| (k as f64 * 0.01).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((o.eval(&nominal()) - bx * rms_t).abs() < 1e-12);
    }

    #[test]
    fn fast_path_matches_reference_on_a_population() {
        let log = wobble_log(3000, 100.0);
        for opts in [
            ObjectiveOptions::default(),
            ObjectiveOptions {
                epoch_every: Some(1),
                accel_window_s: 0.0,
                ..Default::default()
            },
            ObjectiveOptions {
                epoch_every: Some(7),
                accel_window_s: 0.37,
                latitude_deg: Some(52.0),
                aggregate: Aggregate::Rms,
                ..Default::default()
            },
        ] {
            let obj = Objective::new(&log, &opts).unwrap();
            let qs: Vec<[f64; NQ]> = (0..37)
                .map(|i| {
                    let mut q = nominal();
                    for (k, v) in q.iter_mut().enumerate() {
                        *v += 0.01 * (((i * 13 + k * 7) % 11) as f64 - 5.0) / 5.0;
                    }
                    q
                })
                .collect();
            let mut out = vec![0.0; qs.len()];
            let mut qual = vec![0.0; qs.len()];
            obj.eval_batch(&qs, &mut out, Some(&mut qual));
            for (i, q) in qs.iter().enumerate() {
                let r = obj.eval_reference(q);
                assert!(
                    (out[i] - r).abs() <= 1e-11 * r.max(1e-3),
                    "{i}: {} vs {r}",
                    out[i]
                );
                let th = obj.angles(q);
                let c = th.iter().map(|t| t.cos()).sum::<f64>() / th.len() as f64;
                assert!((qual[i] - c).abs() < 1e-11);
                // a candidate alone gives bit-identical results to the batch
                assert_eq!(obj.eval(q).to_bits(), out[i].to_bits());
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let log = wobble_log(1500, 100.0);
        let obj = Objective::new(&log, &ObjectiveOptions::default()).unwrap();
        let mut q = nominal();
        q[1] = 0.01;
        q[4] = 1.02;
        q[10] = 2e-3;
        let att = [1e-3, -2e-3, 3e-4, -1e-4, 2e-4];
        let (r, jac) = obj.residuals_jacobian(&q, &att, true);
        assert_eq!(r, obj.residuals(&q, &att));
        for k in 0..NQ + NNUIS {
            let h = 1e-6;
            let (mut qp, mut qm, mut ap, mut am) = (q, q, att, att);
            if k < 12 {
                qp[k] += h;
                qm[k] -= h;
            } else {
                ap[k - 12] += h;
                am[k - 12] -= h;
            }
            let rp = obj.residuals(&qp, &ap);
            let rm = obj.residuals(&qm, &am);
            let mut worst: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for i in 0..r.len() {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                worst = worst.max((fd - jac[(i, k)]).abs());
                scale = scale.max(jac[(i, k)].abs());
            }
            assert!(
                worst < 1e-6 * scale.max(1e-3),
                "column {k}: {worst} (scale {scale})"
            );
        }
    }

    /// A track built from a log it takes over is the track built from a borrowed log,
    /// bit for bit (jittered times, a reset after a gap, windows and points).
    #[test]
    fn a_track_built_in_place_equals_the_borrowed_build() {
        let mut log = wobble_log(3000, 100.0);
        for (k, t) in log.t.iter_mut().enumerate() {
            *t += 1e-4 * ((k * 7919) % 13) as f64 / 13.0 + if k > 1500 { 0.5 } else { 0.0 };
        }
        for opts in windows_and_points() {
            let a = Track::build(&log, &opts).unwrap();
            let b = Track::build_owned(log.clone(), &opts).unwrap();
            assert_eq!(format!("{a:?}"), format!("{b:?}"));
            assert_eq!(a.dt.len(), log.len());
        }
    }

    /// Without the Earth rate the objective does not depend on the magnetometer (the
    /// heading it gives is invisible to gravity): a calibration may drop the column.
    #[test]
    fn the_objective_ignores_the_heading_without_earth_rate() {
        let mut log = wobble_log(2000, 100.0);
        let j = |log: &ImuLog, lat: Option<f64>| {
            let o = ObjectiveOptions {
                latitude_deg: lat,
                ..Default::default()
            };
            Objective::new(log, &o).unwrap().eval(&nominal())
        };
        let without = (j(&log, None), j(&log, Some(45.0)));
        log.mag = Some(vec![[0.3, -0.2, 0.4]; log.len()]);
        assert_eq!(j(&log, None).to_bits(), without.0.to_bits());
        assert_ne!(j(&log, Some(45.0)).to_bits(), without.1.to_bits());
    }

    /// On a log long enough for two threads to share the 14 directions, the normal
    /// equations are the one thread's bit for bit, and the 17-direction pass's (always on
    /// one thread) on those columns, on windows and points; so are the residuals in two
    /// parts at once.
    #[test]
    fn two_threads_give_one_threads_normal_equations() {
        let log = wobble_log(exact::SPLIT_MIN_SAMPLES + 5000, 100.0);
        let mut q = nominal();
        q[2] = -0.02;
        q[8] = 0.97;
        q[11] = -1e-3;
        let att = [2e-3, 1e-3, -3e-4, 2e-4, 1e-4];
        let pool = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("pool")
        };
        let bits = |n: &Normal| -> Vec<u64> {
            let mut v: Vec<u64> = n.r.iter().map(|x| x.to_bits()).collect();
            v.extend(n.jtr.iter().map(|x| x.to_bits()));
            v.extend(n.jtj.iter().map(|x| x.to_bits()));
            v
        };
        for opts in windows_and_points() {
            let obj = Objective::new(&log, &opts).unwrap();
            let one = pool(1).install(|| obj.normal_equations_of(&q, &att, 14));
            let two = pool(2).install(|| obj.normal_equations_of(&q, &att, 14));
            assert_eq!(bits(&one), bits(&two));
            // the residuals in two parts at once (the attitude carried through the first
            // by the second part's thread) are the one thread's and the Jacobian pass's
            let r2 = pool(2).install(|| obj.residuals(&q, &att));
            let r1 = pool(1).install(|| obj.residuals(&q, &att));
            let as_bits = |r: &[f64]| r.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(as_bits(&r2), as_bits(&r1));
            assert_eq!(as_bits(&r2), as_bits(&one.r));
            let all = obj.normal_equations(&q, &att, true);
            assert_eq!(one.r, all.r);
            for a in 0..14 {
                assert_eq!(one.jtr[a].to_bits(), all.jtr[a].to_bits());
                for b in 0..14 {
                    assert_eq!(one.jtj[(a, b)].to_bits(), all.jtj[(a, b)].to_bits());
                }
            }
        }
    }

    #[test]
    fn normal_equations_equal_the_held_jacobians_products() {
        let log = wobble_log(1500, 100.0);
        let obj = Objective::new(&log, &ObjectiveOptions::default()).unwrap();
        let mut q = nominal();
        q[2] = -0.02;
        q[8] = 0.97;
        q[11] = -1e-3;
        let att = [2e-3, 1e-3, -3e-4, 2e-4, 1e-4];
        for nuisance in [false, true] {
            let (r, jac) = obj.residuals_jacobian(&q, &att, nuisance);
            let want = Normal::of_jacobian(r, &jac);
            let got = obj.normal_equations(&q, &att, nuisance);
            assert_eq!(got.r, want.r);
            let scale = want.jtj.amax();
            assert!((&got.jtj - &want.jtj).amax() <= 1e-12 * scale);
            assert!((&got.jtr - &want.jtr).amax() <= 1e-12 * scale.sqrt() * want.jtr.amax().sqrt());
            assert_eq!(got.jtj, got.jtj.transpose());
        }
        // fewer directions carried: the same bits on the ones carried, zeros elsewhere
        let all = obj.normal_equations(&q, &att, true);
        for dirs in [12, 14] {
            let some = obj.normal_equations_of(&q, &att, dirs);
            assert_eq!(some.r, all.r);
            for a in 0..some.jtr.len() {
                let kept = a < dirs;
                assert_eq!(
                    some.jtr[a].to_bits(),
                    if kept { all.jtr[a] } else { 0.0 }.to_bits()
                );
                for b in 0..some.jtj.ncols() {
                    let want = if kept && b < dirs {
                        all.jtj[(a, b)]
                    } else {
                        0.0
                    };
                    assert_eq!(
                        some.jtj[(a, b)].to_bits(),
                        want.to_bits(),
                        "{dirs}: {a},{b}"
                    );
                }
            }
        }
    }

    #[test]
    fn static_only_selects_quiet_epochs() {
        let mut log = wobble_log(2000, 100.0);
        // shake the second half
        for (k, a) in log.accel.iter_mut().enumerate().skip(1000) {
            a[0] += 3.0 * ((k as f64) * 1.7).sin();
        }
        let o = ObjectiveOptions {
            static_only: true,
            ..Default::default()
        };
        let obj = Objective::new(&log, &o).unwrap();
        assert!(obj.epochs().iter().all(|e| e.sample < 1000));
        assert!(!obj.epochs().is_empty());
        assert!(Objective::new(
            &log,
            &ObjectiveOptions {
                epoch_every: Some(0),
                ..Default::default()
            }
        )
        .is_err());
    }
}
