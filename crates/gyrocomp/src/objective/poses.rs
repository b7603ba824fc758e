//! The pose-to-pose objective (imu_tk; Tedaldi et al. 2014), for logs made of static
//! poses joined by rotations.
//!
//! Each static pose i gives a reference gravity direction `G_i` (the unit mean of its
//! negated specific force, from the calibrated accelerometer) and its mean raw rate. Each
//! transition from pose i to pose i+1 restarts the propagated gravity at `G_i` at the last
//! sample of pose i, carries it through the compensated gyro `ω = P (ω_raw - b - G f)` to
//! the first sample of pose i+1, and compares it with `G_{i+1}`: residual
//! `(ĝ - G_{i+1}) / σ_t` (norm `2 sin(θ_t / 2) / σ_t`, monotonic in the angle θ_t up to
//! a half turn). Each pose adds a static-rate residual: its
//! mean compensated rate `P (m_i - b - G f̄_i)` is zero (or the vertical Earth rate with
//! a latitude); its residual is taken in raw units, `(m_i - b - G f̄_i - P⁻¹ target_i) /
//! σ_i`, so that a fit cannot shrink it by shrinking P. Each section known to be one rotation of a given angle
//! about a body axis (imucal's `x_rot`) adds the residual of the integrated compensated
//! rate against it, `(P (Σ ω_raw dt - b T - G Σ f dt) - angle e_axis) / σ_j`; these are
//! what let a log see the scale about a near-vertical axis, which gravity cannot.
//!
//! The σ's are the noise floors the log's own poses predict: a pose's direction error
//! is its accelerometer scatter over `g sqrt(n)`, its rate error the gyro scatter over
//! `sqrt(n)`, and a transition's angle error adds the gyro's angle random walk over its
//! duration, `σ_ω² dt T`. A model that explains the log leaves normalised residuals of
//! about 1.
//!
//! The metaheuristics minimise the scalar `J = sqrt((Σ θ_t² + τ² Σ |r_i|² + Σ e_j²) /
//! (N_t + N_i + N_j))` (rad): the transition angles from the fast kernel (a track of the
//! transitions only, with a reset at each start), the static rates `r_i` turned into
//! angles over the mean transition duration τ, and the turn errors `e_j`.

use super::epochs::{Epoch, Reset, Track};
use super::exact::p_times;
use super::options::{Aggregate, ObjectiveError};
use super::tangent::times_right_jacobian;
use crate::attitude::gravity_attitude;
use crate::attitude::{earth_rate_ned, Quat};
use crate::dual::Real;
use crate::imu::{ImuLog, G0};
use crate::model::NQ;
use nalgebra::{UnitQuaternion, Vector3};

/// Entries of the g-sensitivity matrix G (rad/s per g, row-major).
pub const NG: usize = 9;

/// The model unknowns a transition depends on: the 12 of Q, then the 9 of G.
const NM: usize = NQ + NG;

/// Factors (>= 1) that inflate each group's predicted σ to the scatter a fit leaves
/// (a variance-component estimate): the noise floors of the poses are what the sensor's
/// noise alone would leave, but real logs carry errors the model does not have
/// (accelerometer non-orthogonality, hand motion at the pose edges) in one group more
/// than another; inflating each group by its own scatter keeps one group from drowning
/// the others in the fit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Inflation {
    /// Of the transitions.
    pub transitions: f64,
    /// Of the static poses.
    pub statics: f64,
    /// Of the known turns.
    pub turns: f64,
}

impl Default for Inflation {
    fn default() -> Self {
        Self {
            transitions: 1.0,
            statics: 1.0,
            turns: 1.0,
        }
    }
}

impl Inflation {
    /// Each factor at least 1.
    pub fn at_least_one(self) -> Self {
        Self {
            transitions: self.transitions.max(1.0),
            statics: self.statics.max(1.0),
            turns: self.turns.max(1.0),
        }
    }
}

/// A static pose: samples `[start, end)` at rest.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PoseSpan {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
}

/// A section of the log known to be one rotation of `angle_rad` (its sign is the raw
/// gyro's) about body axis `axis` (0 = x).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct KnownTurn {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// Body axis.
    pub axis: usize,
    /// Rotation angle, rad (e.g. 2π for a full turn).
    pub angle_rad: f64,
}

/// Options of the pose-to-pose objective.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseOptions {
    /// Samples after which samples are missing (dropped): a transition across one is
    /// left out, since nothing measured the rotation in the gap.
    pub gaps: Vec<usize>,
    /// Latitude for the Earth rate in the static residuals (its vertical component;
    /// the horizontal one, unknown without a heading, is left in the noise), deg.
    pub latitude_deg: Option<f64>,
    /// Transitions longer than this are left out, s (too much angle random walk).
    pub max_transition_s: f64,
    /// The accelerometer calibration's own uncertainty of a pose's gravity direction,
    /// rad (0: the accelerometer is exact), added to every pose's direction error.
    pub reference_sigma_rad: f64,
}

impl Default for PoseOptions {
    fn default() -> Self {
        Self {
            gaps: Vec::new(),
            latitude_deg: None,
            max_transition_s: 60.0,
            reference_sigma_rad: 0.0,
        }
    }
}

/// What one static pose measured.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PoseStats {
    /// The samples.
    pub span: PoseSpan,
    /// Unit gravity direction, tool frame (of the pose's mean attitude).
    pub g_ref: [f64; 3],
    /// The gravity direction at the pose's first sample: `g_ref` turned by the attitude
    /// the gyro shows there against the pose's mean (a hand's tremor).
    pub g_first: [f64; 3],
    /// The same at its last sample.
    pub g_last: [f64; 3],
    /// Mean raw rate, rad/s.
    pub mean_rate: [f64; 3],
    /// Mean specific force, g.
    pub mean_force_g: [f64; 3],
    /// Standard error of `g_ref`, rad.
    pub dir_sigma: f64,
    /// Standard error of each component of the mean rate, rad/s.
    pub rate_sigma: f64,
    /// Per-sample standard deviation of the gyro (mean over the axes), rad/s.
    pub gyro_sd: f64,
    /// The rate the pose should read (the vertical Earth rate, or 0), rad/s.
    pub rate_target: [f64; 3],
}

/// One pose-to-pose transition.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Transition {
    /// The pose it starts from and the one it ends in (indices into the poses).
    pub from: usize,
    /// The pose it ends in.
    pub to: usize,
    /// Its first sample in the compact track.
    pub local_start: usize,
    /// Its last sample (the epoch) in the compact track.
    pub local_end: usize,
    /// Duration, s.
    pub duration_s: f64,
    /// The predicted standard error of its angle, rad.
    pub sigma: f64,
}

/// One known rotation, summed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TurnStats {
    /// The section.
    pub turn: KnownTurn,
    /// `Σ ω_raw dt`, rad.
    pub sum_rate_dt: [f64; 3],
    /// `Σ f dt`, g s.
    pub sum_force_dt: [f64; 3],
    /// Duration, s.
    pub duration_s: f64,
    /// The target: `angle` about the axis with the raw integral's sign, rad.
    pub target: [f64; 3],
    /// Standard error of each integrated component, rad.
    pub sigma: f64,
}

/// The pose-to-pose objective of one log.
///
/// Invariant: at least one transition or one known turn; `track` holds only the
/// transitions' samples (each starts with a [`Reset`] and ends with a point epoch),
/// `force_dt[k]` is the specific force (g) times the step of the track's sample k.
#[derive(Clone, Debug)]
pub struct PoseObjective {
    /// The transitions' samples, for the fast kernel.
    pub track: Track,
    /// Specific force (g) times dt of every track sample.
    pub force_dt: Vec<[f64; 3]>,
    /// The poses.
    pub poses: Vec<PoseStats>,
    /// The transitions, in log order.
    pub transitions: Vec<Transition>,
    /// The known turns.
    pub turns: Vec<TurnStats>,
    /// Mean transition duration, s (turns a static rate into an angle in J).
    pub tau_s: f64,
}

fn mean_sd(v: impl Iterator<Item = [f64; 3]> + Clone, n: usize) -> ([f64; 3], [f64; 3]) {
    let k = n.max(1) as f64;
    let mut m = [0.0; 3];
    for x in v.clone() {
        for c in 0..3 {
            m[c] += x[c] / k;
        }
    }
    let mut s = [0.0; 3];
    for x in v {
        for c in 0..3 {
            s[c] += (x[c] - m[c]).powi(2) / (k - 1.0).max(1.0);
        }
    }
    (m, s.map(f64::sqrt))
}

/// The gravity directions at the first and last samples of the pose `span` of `log`
/// whose mean gravity direction is `u`: the attitude the raw gyro integrates less the
/// pose's own mean rate `mean_rate` (its bias, whatever the model: a pose returns to
/// where it was) wobbles by `φ(t)` about its mean `φ̄`, and the body-frame gravity at
/// `t` is `exp(-(φ(t) - φ̄)) u` (first order in the wobble, a few hundredths of a
/// degree for a hand).
fn wobble_ends(
    log: &ImuLog,
    span: PoseSpan,
    mean_rate: [f64; 3],
    u: Vector3<f64>,
) -> ([f64; 3], [f64; 3]) {
    let (a, b) = (span.start, span.end);
    let mut phi = Vector3::zeros();
    let mut sum = Vector3::zeros();
    for k in a..b {
        sum += phi;
        if k + 1 < b {
            let w = Vector3::from(log.gyro[k]) - Vector3::from(mean_rate);
            phi += w * (log.t[k + 1] - log.t[k]);
        }
    }
    let mean = sum / (b - a) as f64;
    let turn = |d: Vector3<f64>| {
        let v = UnitQuaternion::from_scaled_axis(-d) * u;
        [v.x, v.y, v.z]
    };
    (turn(-mean), turn(phi - mean))
}

/// The statistics of one pose of `log` (its span must hold at least 2 samples).
///
/// Its direction's and mean rate's standard errors come from batch means (tremor and a
/// slow sway count), the direction's with the accelerometer calibration's own direction
/// uncertainty `reference_sigma_rad` added in quadrature.
pub fn pose_stats(
    log: &ImuLog,
    span: PoseSpan,
    latitude_deg: Option<f64>,
    reference_sigma_rad: f64,
) -> PoseStats {
    let n = span.end - span.start;
    let (acc, gyr) = (
        &log.accel[span.start..span.end],
        &log.gyro[span.start..span.end],
    );
    let (mf, _) = mean_sd(acc.iter().copied(), n);
    let (mr, sr) = mean_sd(gyr.iter().copied(), n);
    let g = -Vector3::from(mf);
    let gn = g.norm().max(1e-12);
    let u = g / gn;
    let gyro_sd = (sr[0] + sr[1] + sr[2]) / 3.0;
    let fa = crate::stats::batch_means_se(acc);
    let ra = crate::stats::batch_means_se(gyr);
    // the direction's error: the mean's error across gravity (two of three components)
    let along = [u.x, u.y, u.z];
    let across = (0..3)
        .map(|c| fa[c] * fa[c] * (1.0 - along[c] * along[c]))
        .sum::<f64>()
        / 2.0;
    let rate_target = match latitude_deg {
        // the vertical (down) component of the Earth rate: ω_ie^n · down = -Ω sin(lat)
        Some(lat) => (u * earth_rate_ned(lat).z).into(),
        None => [0.0; 3],
    };
    let (g_first, g_last) = wobble_ends(log, span, mr, u);
    PoseStats {
        span,
        g_ref: [u.x, u.y, u.z],
        g_first,
        g_last,
        mean_rate: mr,
        mean_force_g: mf.map(|v| v / G0),
        dir_sigma: (across.max(0.0).sqrt() / gn).hypot(reference_sigma_rad),
        rate_sigma: (ra[0] + ra[1] + ra[2]) / 3.0,
        gyro_sd,
        rate_target,
    }
}

impl PoseObjective {
    /// Build the objective of `log` (its accelerometer already calibrated) from its
    /// static `poses` (sorted, disjoint) and its `turns`.
    pub fn new(
        log: &ImuLog,
        poses: &[PoseSpan],
        turns: &[KnownTurn],
        opts: &PoseOptions,
    ) -> Result<Self, ObjectiveError> {
        let valid = |s: &PoseSpan| s.start + 2 <= s.end && s.end <= log.len();
        let poses: Vec<PoseStats> = poses
            .iter()
            .filter(|s| valid(s))
            .map(|s| pose_stats(log, *s, opts.latitude_deg, opts.reference_sigma_rad))
            .collect();
        let mut b = TrackBuilder::default();
        let mut transitions = Vec::new();
        for (i, w) in poses.windows(2).enumerate() {
            let (s, e) = (w[0].span.end - 1, w[1].span.start);
            let duration = log.t[e] - log.t[s];
            let crosses_gap = opts.gaps.iter().any(|&g| g >= s && g < e);
            if e <= s || crosses_gap || duration > opts.max_transition_s {
                continue;
            }
            let local_start = b.push(log, s, e, w[0].g_last, w[1].g_first);
            let sd = 0.5 * (w[0].gyro_sd + w[1].gyro_sd);
            let dt = duration / (e - s) as f64;
            let sigma =
                (w[0].dir_sigma.powi(2) + w[1].dir_sigma.powi(2) + sd * sd * dt * duration).sqrt();
            transitions.push(Transition {
                from: i,
                to: i + 1,
                local_start,
                local_end: local_start + (e - s),
                duration_s: duration,
                sigma,
            });
        }
        let gyro_sd = median(poses.iter().map(|p| p.gyro_sd).collect());
        let turns: Vec<TurnStats> = turns
            .iter()
            .filter(|t| t.start < t.end && t.end <= log.len() && t.axis < 3)
            .map(|t| turn_stats(log, *t, gyro_sd))
            .collect();
        if transitions.is_empty() && turns.is_empty() {
            return Err(ObjectiveError::NoEpochs(
                log.name(),
                format!(
                    "{} static poses give no pose-to-pose transition and there is no known turn",
                    poses.len()
                ),
            ));
        }
        let tau_s = if transitions.is_empty() {
            1.0
        } else {
            transitions.iter().map(|t| t.duration_s).sum::<f64>() / transitions.len() as f64
        };
        let (track, force_dt) = b.finish();
        Ok(Self {
            track,
            force_dt,
            poses,
            transitions,
            turns,
            tau_s,
        })
    }

    /// Number of residuals of the least-squares form.
    pub fn n_residuals(&self) -> usize {
        3 * (self.transitions.len() + self.poses.len() + self.turns.len())
    }

    /// J of each candidate from the kernel's RMS transition angle `rms[i]` (rad): adds
    /// the static and turn terms (see the module docs); G = 0.
    pub fn combine(&self, qs: &[[f64; NQ]], rms: &mut [f64]) {
        let nt = self.transitions.len() as f64;
        let m = nt + (self.poses.len() + self.turns.len()) as f64;
        for (q, j) in qs.iter().zip(rms.iter_mut()) {
            let mut ss = if nt > 0.0 { *j * *j * nt } else { 0.0 };
            for p in &self.poses {
                let r = static_residual(q, &[0.0; NG], p);
                ss += self.tau_s * self.tau_s * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
            }
            for t in &self.turns {
                let r = turn_residual(q, &[0.0; NG], t);
                ss += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            }
            *j = (ss / m).sqrt();
        }
    }

    /// The weighted residuals (transitions, then poses, then turns; 3 each) of model
    /// `q` with g-sensitivity `g` (rad/s per g), generic over [`Real`] (dual numbers give
    /// the exact Jacobian).
    pub fn residuals<T: Real>(&self, q: &[T; NQ], g: &[T; NG]) -> Vec<T> {
        self.residuals_with(q, g, &Inflation::default())
    }

    /// [`PoseObjective::residuals`] with each group's σ inflated by `s`.
    pub fn residuals_with<T: Real>(&self, q: &[T; NQ], g: &[T; NG], s: &Inflation) -> Vec<T> {
        let mut r = Vec::with_capacity(self.n_residuals());
        for (i, tr) in self.transitions.iter().enumerate() {
            let end = self.carry(q, g, i);
            let gt = self.track.epochs[i].g_ref;
            let n = (end[0] * end[0] + end[1] * end[1] + end[2] * end[2]).sqrt();
            // the difference of the unit vectors, |d| = 2 sin(θ/2): monotonic in θ up to
            // 180° (a cross product, sin θ, would call a half-turn error a match)
            let w = 1.0 / (tr.sigma * s.transitions);
            let inv = T::cst(w) / n;
            r.extend(core::array::from_fn::<T, 3, _>(|c| {
                end[c] * inv + -(gt[c] * w)
            }));
        }
        for p in &self.poses {
            let w = 1.0 / (p.rate_sigma.max(1e-12) * s.statics);
            r.extend(static_residual(q, g, p).map(|v| v * w));
        }
        for t in &self.turns {
            let e = turn_residual(q, g, t);
            r.extend(e.map(|v| v * (1.0 / (t.sigma * s.turns))));
        }
        r
    }

    /// The RMS normalised residual of each group (transitions, poses, turns) under `q`,
    /// `g` with the noise floors' σ: 1 where the model explains the group to its noise,
    /// larger where an error the model does not have (or a misfit) remains.
    pub fn group_rms(&self, q: &[f64; NQ], g: &[f64; NG]) -> Inflation {
        let r = self.residuals(q, g);
        let (nt, np) = (3 * self.transitions.len(), 3 * self.poses.len());
        let rms = |v: &[f64]| {
            if v.is_empty() {
                1.0
            } else {
                (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
            }
        };
        Inflation {
            transitions: rms(&r[..nt]),
            statics: rms(&r[nt..nt + np]),
            turns: rms(&r[nt + np..]),
        }
    }

    /// The gravity direction carried through transition `i` (exact path; transition i
    /// is the track's reset i and epoch i). Values as [`PoseObjective::carry_plain`]
    /// computes them, bit for bit; with derivatives, those of the tangent-linear pass
    /// ([`PoseObjective::carry_tangent`]) chained into `T`'s directions.
    fn carry<T: Real>(&self, q: &[T; NQ], g: &[T; NG], i: usize) -> [T; 3] {
        if !T::CARRIES_DERIVATIVES {
            return self.carry_plain(q, g, i);
        }
        let (end, jac) = self.carry_tangent(&q.map(|v| v.value()), &g.map(|v| v.value()), i);
        let args: [T; NM] = core::array::from_fn(|m| if m < NQ { q[m] } else { g[m - NQ] });
        core::array::from_fn(|c| T::with_gradient(end[c], &jac[c], &args))
    }

    /// [`PoseObjective::carry`] by the straightforward propagation in `T` (dual numbers
    /// through every quaternion operation: the reference the tangent pass is tested
    /// against).
    fn carry_plain<T: Real>(&self, q: &[T; NQ], g: &[T; NG], i: usize) -> [T; 3] {
        let tr = &self.transitions[i];
        let start = self.track.resets[i].g;
        let mut att = Quat::<T>::from_unit(&gravity_attitude(&start));
        for k in tr.local_start..tr.local_end {
            let (_, th) = self.step(q, g, k);
            att = att.mul(&Quat::exp_rotvec(th));
        }
        att.down_in_body()
    }

    /// Track sample `k`'s compensated increment before P, `u = ω_raw dt - b dt - G f dt`,
    /// and its rotation vector `θ = P u` (rad).
    #[inline(always)]
    fn step<T: Real>(&self, q: &[T; NQ], g: &[T; NG], k: usize) -> ([T; 3], [T; 3]) {
        let s = self.track.rot[k];
        let f = self.force_dt[k];
        let dt = self.track.dt[k];
        let u: [T; 3] = core::array::from_fn(|c| {
            q[9 + c] * (-dt) + s[c] + -(g[3 * c] * f[0] + g[3 * c + 1] * f[1] + g[3 * c + 2] * f[2])
        });
        (u, p_times(q, &u))
    }

    /// The gravity direction `d` carried through transition `i` (the same bits as
    /// [`PoseObjective::carry_plain`] on `f64`) and its derivatives `∂d/∂(Q, G)` (rows:
    /// d's components; columns: the 12 of Q, then the 9 of G), by the tangent-linear
    /// propagation of `objective::tangent`: the navigation-frame attitude error
    /// `ψ = Σ_k C_k J_r(θ_k) δθ_k` (C_k after step k; ψ starts at 0, the start pose's
    /// gravity being data), with `∂θ_i/∂P_ij = u_j`, `∂θ/∂b = -dt P` and
    /// `∂θ/∂G_cj = -P e_c (f dt)_j`; then `δd = Cᵀ (e_z × ψ)`. Since P is constant along
    /// the transition, ψ's b and G columns are sums of `C J_r` times dt and times `f dt`,
    /// multiplied by P once at the end: about 90 multiply-adds a sample, against about
    /// 1,500 for 21 dual directions.
    fn carry_tangent(&self, q: &[f64; NQ], g: &[f64; NG], i: usize) -> ([f64; 3], [[f64; NM]; 3]) {
        let tr = &self.transitions[i];
        let mut att = Quat::<f64>::from_unit(&gravity_attitude(&self.track.resets[i].g));
        // per row r of ψ: Σ (C J_r)[r][m] u_j at 3m + j, Σ (C J_r)[r][m] f_j at 3m + j,
        // and Σ dt (C J_r)[r][m]
        let mut by_u = [[0.0f64; 9]; 3];
        let mut by_f = [[0.0f64; 9]; 3];
        let mut by_dt = [[0.0f64; 3]; 3];
        for k in tr.local_start..tr.local_end {
            let (u, th) = self.step(q, g, k);
            let e = Quat::exp_rotvec(th);
            att = att.mul(&e);
            let cj = times_right_jacobian(&att.matrix(), &th, &e);
            let f = self.force_dt[k];
            let dt = self.track.dt[k];
            for r in 0..3 {
                for m in 0..3 {
                    let c = cj[r][m];
                    for j in 0..3 {
                        by_u[r][3 * m + j] += c * u[j];
                        by_f[r][3 * m + j] += c * f[j];
                    }
                    by_dt[r][m] += dt * c;
                }
            }
        }
        let p = [[q[0], q[1], q[2]], [q[3], q[4], q[5]], [q[6], q[7], q[8]]];
        let psi: [[f64; NM]; 3] = core::array::from_fn(|r| {
            core::array::from_fn(|col| match col {
                0..9 => by_u[r][col],
                9..12 => {
                    let c = col - 9;
                    -(by_dt[r][0] * p[0][c] + by_dt[r][1] * p[1][c] + by_dt[r][2] * p[2][c])
                }
                _ => {
                    let (c, j) = ((col - NQ) / 3, (col - NQ) % 3);
                    -(by_f[r][j] * p[0][c] + by_f[r][3 + j] * p[1][c] + by_f[r][6 + j] * p[2][c])
                }
            })
        });
        // δd_i = (Cᵀ (e_z × ψ))_i = C[1][i] ψ_x - C[0][i] ψ_y
        let c = att.matrix();
        let jac = core::array::from_fn(|i| {
            core::array::from_fn(|col| c[1][i] * psi[0][col] - c[0][i] * psi[1][col])
        });
        (att.down_in_body(), jac)
    }

    /// Each transition's angle θ_t (rad) under `q` and `g` (exact path).
    pub fn transition_angles(&self, q: &[f64; NQ], g: &[f64; NG]) -> Vec<f64> {
        (0..self.transitions.len())
            .map(|i| super::exact::angle(&self.track.epochs[i].g_ref, &self.carry(q, g, i)))
            .collect()
    }

    /// Each pose's mean compensated rate minus its target (rad/s).
    pub fn static_rates(&self, q: &[f64; NQ], g: &[f64; NG]) -> Vec<[f64; 3]> {
        self.poses.iter().map(|p| static_rate(q, g, p)).collect()
    }

    /// Each known turn's integrated compensated rate (rad).
    pub fn turn_integrals(&self, q: &[f64; NQ], g: &[f64; NG]) -> Vec<[f64; 3]> {
        self.turns
            .iter()
            .map(|t| {
                let e = turn_residual(q, g, t);
                core::array::from_fn(|c| e[c] + t.target[c])
            })
            .collect()
    }

    /// Each item's share of the sum of squares of the normalised residuals
    /// (transitions, then poses, then turns): what a held-out check compares.
    pub fn item_scores(&self, q: &[f64; NQ], g: &[f64; NG], s: &Inflation) -> Vec<f64> {
        self.residuals_with(q, g, s)
            .chunks(3)
            .map(|c| c.iter().map(|v| v * v).sum())
            .collect()
    }

    /// The bias that zeroes the poses' mean compensated rate ([`rebias`]).
    pub fn rebias(&self, p: &[f64; 9], g: &[f64; NG]) -> Option<[f64; 3]> {
        rebias(&self.poses, p, g)
    }

    /// J (rad, see the module docs) on the exact path, with `g`.
    pub fn eval_reference(&self, q: &[f64; NQ], g: &[f64; NG]) -> f64 {
        let th = self.transition_angles(q, g);
        let mut ss: f64 = th.iter().map(|t| t * t).sum();
        for p in &self.poses {
            let r = static_residual(q, g, p);
            ss += self.tau_s * self.tau_s * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        }
        for t in &self.turns {
            let e = turn_residual(q, g, t);
            ss += e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        }
        let m = (self.transitions.len() + self.poses.len() + self.turns.len()) as f64;
        (ss / m).sqrt()
    }
}

/// The bias that zeroes the mean compensated rate (less its target) of `poses` with
/// compensation matrix `p` (row-major) and g-sensitivity `g`:
/// `b = Σ n_i (m_i - G f̄_i - P⁻¹ target_i) / Σ n_i` (P⁻¹ taken as I if singular);
/// `None` without poses. This is `--rebias`: P and G kept, the bias of a new session
/// from its own static poses.
pub fn rebias(poses: &[PoseStats], p: &[f64; 9], g: &[f64; NG]) -> Option<[f64; 3]> {
    let pinv = nalgebra::Matrix3::from_row_slice(p)
        .try_inverse()
        .unwrap_or_else(nalgebra::Matrix3::identity);
    let gm = nalgebra::Matrix3::from_row_slice(g);
    let mut acc = Vector3::zeros();
    let mut n = 0.0;
    for ps in poses {
        let w = (ps.span.end - ps.span.start) as f64;
        let f = Vector3::from(ps.mean_force_g);
        acc += (Vector3::from(ps.mean_rate) - gm * f - pinv * Vector3::from(ps.rate_target)) * w;
        n += w;
    }
    (n > 0.0).then(|| (acc / n).into())
}

/// A pose's static-rate residual in raw units, `m - b - G f̄ - P⁻¹ target`: zero when
/// the compensated rate `P (m - b - G f̄)` equals the target. In raw units, so that a
/// fit cannot shrink it by shrinking P (P → 0 would zero `P (m - b - G f̄)` whatever b
/// is); `σ_i` is a raw-rate standard error too.
fn static_residual<T: Real>(q: &[T; NQ], g: &[T; NG], p: &PoseStats) -> [T; 3] {
    let f = p.mean_force_g;
    let u: [T; 3] = core::array::from_fn(|c| {
        -q[9 + c] + p.mean_rate[c] + -(g[3 * c] * f[0] + g[3 * c + 1] * f[1] + g[3 * c + 2] * f[2])
    });
    if p.rate_target == [0.0; 3] {
        return u;
    }
    let t = solve3(q, p.rate_target);
    core::array::from_fn(|c| u[c] - t[c])
}

/// A pose's mean compensated rate minus its target: `P (m - b - G f̄) - target` (what a
/// user reads, rad/s).
fn static_rate<T: Real>(q: &[T; NQ], g: &[T; NG], p: &PoseStats) -> [T; 3] {
    let f = p.mean_force_g;
    let u: [T; 3] = core::array::from_fn(|c| {
        -q[9 + c] + p.mean_rate[c] + -(g[3 * c] * f[0] + g[3 * c + 1] * f[1] + g[3 * c + 2] * f[2])
    });
    core::array::from_fn(|r| {
        q[3 * r] * u[0] + q[3 * r + 1] * u[1] + q[3 * r + 2] * u[2] + -p.rate_target[r]
    })
}

/// `P⁻¹ y` for the row-major P in `q[..9]` (Cramer's rule; `y` itself if P is
/// singular).
fn solve3<T: Real>(q: &[T; NQ], y: [f64; 3]) -> [T; 3] {
    let m = |r: usize, c: usize| q[3 * r + c];
    let cof = |r: usize, c: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
        m(r1, c1) * m(r2, c2) - m(r1, c2) * m(r2, c1)
    };
    let det = m(0, 0) * cof(0, 0) + m(0, 1) * cof(0, 1) + m(0, 2) * cof(0, 2);
    if det.value().abs() < 1e-12 {
        return y.map(T::cst);
    }
    // (P⁻¹)_{ij} = cof(j, i) / det
    core::array::from_fn(|i| (cof(0, i) * y[0] + cof(1, i) * y[1] + cof(2, i) * y[2]) / det)
}

/// A turn's integrated compensated rate minus its target:
/// `P (Σ ω dt - b T - G Σ f dt) - target`.
fn turn_residual<T: Real>(q: &[T; NQ], g: &[T; NG], t: &TurnStats) -> [T; 3] {
    let (s, f) = (t.sum_rate_dt, t.sum_force_dt);
    let u: [T; 3] = core::array::from_fn(|c| {
        q[9 + c] * (-t.duration_s)
            + s[c]
            + -(g[3 * c] * f[0] + g[3 * c + 1] * f[1] + g[3 * c + 2] * f[2])
    });
    core::array::from_fn(|r| {
        q[3 * r] * u[0] + q[3 * r + 1] * u[1] + q[3 * r + 2] * u[2] + -t.target[r]
    })
}

/// The sums of one known turn; its σ is the angle random walk over its duration.
fn turn_stats(log: &ImuLog, t: KnownTurn, gyro_sd: f64) -> TurnStats {
    let mut s = [0.0; 3];
    let mut f = [0.0; 3];
    for k in t.start..t.end {
        let dt = log.dt(k);
        for c in 0..3 {
            s[c] += log.gyro[k][c] * dt;
            f[c] += log.accel[k][c] / G0 * dt;
        }
    }
    let duration = log.t[t.end - 1] + log.dt(t.end - 1) - log.t[t.start];
    let mut target = [0.0; 3];
    target[t.axis] = t.angle_rad * if s[t.axis] < 0.0 { -1.0 } else { 1.0 };
    let dt = duration / (t.end - t.start) as f64;
    TurnStats {
        turn: t,
        sum_rate_dt: s,
        sum_force_dt: f,
        duration_s: duration,
        target,
        sigma: (gyro_sd * gyro_sd * dt * duration).sqrt().max(1e-6),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The compact track of the transitions: each one's samples from the last sample of its
/// start pose (a reset) to the first of its end pose (a point epoch).
#[derive(Default)]
struct TrackBuilder {
    rot: Vec<[f64; 3]>,
    dt: Vec<f64>,
    force_dt: Vec<[f64; 3]>,
    epochs: Vec<Epoch>,
    resets: Vec<Reset>,
}

impl TrackBuilder {
    /// Append the transition from global sample `s` to `e`; returns its local start.
    fn push(&mut self, log: &ImuLog, s: usize, e: usize, from: [f64; 3], to: [f64; 3]) -> usize {
        let local = self.dt.len();
        for k in s..e {
            let dt = log.t[k + 1] - log.t[k];
            let w = log.gyro[k];
            let a = log.accel[k];
            self.rot.push([w[0] * dt, w[1] * dt, w[2] * dt]);
            self.dt.push(dt);
            self.force_dt
                .push([a[0] / G0 * dt, a[1] / G0 * dt, a[2] / G0 * dt]);
        }
        // the epoch sample: its step is never taken (the next transition resets)
        self.rot.push([0.0; 3]);
        self.dt.push(0.0);
        self.force_dt.push([0.0; 3]);
        self.resets.push(Reset {
            sample: local,
            g: from,
        });
        let end = local + (e - s);
        self.epochs.push(Epoch {
            sample: end,
            lo: end,
            hi: end,
            g_ref: to,
            std_err: 0.0,
        });
        local
    }

    fn finish(self) -> (Track, Vec<[f64; 3]>) {
        let n = self.dt.len();
        let mut events = vec![[0u32; 2]; n];
        for ep in &self.epochs {
            events[ep.lo][0] += 1;
            events[ep.hi][1] += 1;
        }
        let q0 = self
            .resets
            .first()
            .map_or(UnitQuaternion::identity(), |r| gravity_attitude(&r.g));
        let m = self.epochs.len();
        (
            Track {
                rot: self.rot.into(),
                dt: self.dt.into(),
                epochs: self.epochs,
                down_n: None,
                filtered: false,
                aggregate: Aggregate::Rms,
                q0,
                weights: vec![1.0; m],
                events,
                max_open: 1,
                resets: self.resets,
                warnings: Vec::new(),
            },
            self.force_dt,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::Dual;
    use crate::sim::handheld::{simulate, HandheldParams};
    use crate::sim::SimOutput;

    /// A short hand-held session with a perfect clock, its accelerometer corrected with
    /// the truth, and its poses from the truth's time line (0.3 s trimmed at each end).
    fn session(g_sens: f64) -> (SimOutput, ImuLog, Vec<PoseSpan>) {
        let mut p = HandheldParams {
            poses: 10,
            ..Default::default()
        };
        p.tool.clock_jitter_ms = Some(0.0);
        p.tool.dropouts = Some(0);
        p.tool.g_sensitivity_deg_s_per_g = Some(g_sens);
        let sim = simulate(&p, 4).unwrap();
        let c = sim.truth.consumer.clone().unwrap();
        let tk = c.accel_calibration();
        let b = Vector3::from(sim.truth.accel_bias_m_s2);
        let mut log = sim.log.clone();
        for a in &mut log.accel {
            let v = tk * (Vector3::from(*a) - b);
            *a = [v.x, v.y, v.z];
        }
        let idx = |t: f64| sim.true_t.partition_point(|&x| x < t);
        let poses = sim
            .truth
            .phases
            .iter()
            .filter(|ph| ph.kind == "static")
            .map(|ph| PoseSpan {
                start: idx(ph.t0_s + 0.3),
                end: idx(ph.t1_s - 0.3),
            })
            .collect();
        (sim, log, poses)
    }

    fn truth_g(sim: &SimOutput) -> [f64; NG] {
        let g = sim
            .truth
            .consumer
            .as_ref()
            .unwrap()
            .g_sensitivity_rad_s_per_g;
        core::array::from_fn(|k| g[k / 3][k % 3])
    }

    #[test]
    fn kernel_and_exact_path_agree_on_the_pose_objective() {
        let (_, log, poses) = session(0.05);
        let obj = super::super::Objective::from_poses(&log, &poses, &[], &PoseOptions::default())
            .unwrap();
        let po = obj.poses().unwrap();
        assert_eq!(po.transitions.len(), 10);
        let qs: Vec<[f64; NQ]> = (0..20)
            .map(|i| {
                let mut q = crate::model::ErrorModel::nominal().to_q();
                for (k, v) in q.iter_mut().enumerate() {
                    *v += 0.02 * (((i * 7 + k * 5) % 9) as f64 - 4.0) / 4.0;
                }
                q
            })
            .collect();
        let mut out = vec![0.0; qs.len()];
        obj.eval_batch(&qs, &mut out, None);
        for (q, j) in qs.iter().zip(&out) {
            let r = obj.eval_reference(q);
            assert!((j - r).abs() <= 1e-11 * r, "{j} vs {r}");
        }
    }

    #[test]
    fn the_truth_leaves_residuals_at_the_noise_floor() {
        let (sim, log, poses) = session(0.05);
        let po = PoseObjective::new(&log, &poses, &[], &PoseOptions::default()).unwrap();
        let q = sim.truth.model().to_q();
        let r = po.residuals(&q, &truth_g(&sim));
        let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
        // normalised residuals: 1 is the noise floor (the transition's own residual has
        // 2 of 3 components: about 0.8); the bias instability adds a little
        assert!(rms > 0.3 && rms < 2.0, "{rms}");
        // without the g-sensitivity the static residuals are far above the floor
        let r0 = po.residuals(&q, &[0.0; NG]);
        let rms0 = (r0.iter().map(|v| v * v).sum::<f64>() / r0.len() as f64).sqrt();
        assert!(rms0 > 3.0 * rms, "{rms0} vs {rms}");
        // and the nominal model is far off
        let nom = po.residuals(&crate::model::ErrorModel::nominal().to_q(), &[0.0; NG]);
        let rmsn = (nom.iter().map(|v| v * v).sum::<f64>() / nom.len() as f64).sqrt();
        assert!(rmsn > 20.0 * rms, "{rmsn}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let (sim, log, poses) = session(0.05);
        let po = PoseObjective::new(&log, &poses[..5], &[], &PoseOptions::default()).unwrap();
        let q = sim.truth.model().to_q();
        let g = truth_g(&sim);
        const N: usize = NQ + NG;
        let qd: [Dual<N>; NQ] = core::array::from_fn(|k| Dual::var(q[k], k));
        let gd: [Dual<N>; NG] = core::array::from_fn(|k| Dual::var(g[k], NQ + k));
        let rd = po.residuals(&qd, &gd);
        for k in 0..N {
            let h = if k < NQ { 1e-6 } else { 1e-7 };
            let (mut qp, mut qm, mut gp, mut gm) = (q, q, g, g);
            if k < NQ {
                qp[k] += h;
                qm[k] -= h;
            } else {
                gp[k - NQ] += h;
                gm[k - NQ] -= h;
            }
            let (rp, rm) = (po.residuals(&qp, &gp), po.residuals(&qm, &gm));
            for i in 0..rd.len() {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let an = rd[i].d[k];
                assert!(
                    (fd - an).abs() <= 1e-5 * an.abs().max(1.0),
                    "residual {i}, column {k}: {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn the_tangent_pass_gives_the_dual_numbers_derivatives() {
        let (sim, log, poses) = session(0.05);
        let po = PoseObjective::new(&log, &poses, &[], &PoseOptions::default()).unwrap();
        // away from the truth, so that no term vanishes: 3 % off in P, 0.5 deg/s of bias
        let mut q = sim.truth.model().to_q();
        for (k, v) in q.iter_mut().enumerate() {
            *v += if k < 9 { 0.03 } else { 0.009 } * (((k * 5) % 7) as f64 - 3.0) / 3.0;
        }
        let g = truth_g(&sim).map(|v| v + 2e-3);
        let qd: [Dual<NM>; NQ] = core::array::from_fn(|k| Dual::var(q[k], k));
        let gd: [Dual<NM>; NG] = core::array::from_fn(|k| Dual::var(g[k], NQ + k));
        let mut largest = 0.0f64;
        for i in 0..po.transitions.len() {
            let reference = po.carry_plain(&qd, &gd, i);
            let (end, jac) = po.carry_tangent(&q, &g, i);
            for c in 0..3 {
                assert_eq!(end[c].to_bits(), reference[c].v.to_bits());
                for (col, (&a, &b)) in jac[c].iter().zip(&reference[c].d).enumerate() {
                    largest = largest.max(b.abs());
                    // derivatives of a unit vector by rates of order one over a few
                    // seconds: order one; the two differ by their roundings alone
                    assert!(
                        (a - b).abs() <= 1e-12,
                        "transition {i}, d{c}/d{col}: {a} vs {b}"
                    );
                }
            }
        }
        assert!(largest > 0.1, "{largest}");
    }

    #[test]
    fn a_gap_removes_the_transition_across_it() {
        let (_, log, poses) = session(0.0);
        let all = PoseObjective::new(&log, &poses, &[], &PoseOptions::default()).unwrap();
        let gap = (poses[3].end + poses[4].start) / 2;
        let opts = PoseOptions {
            gaps: vec![gap],
            ..Default::default()
        };
        let some = PoseObjective::new(&log, &poses, &[], &opts).unwrap();
        assert_eq!(some.transitions.len(), all.transitions.len() - 1);
        assert!(some.transitions.iter().all(|t| t.from != 3));
    }
}
