//! Levenberg-Marquardt on the residual form of the objective (docs/algorithms.md, LM): the
//! 12 Q coordinates scaled by the box half-widths, plus the nuisance unknowns LM may
//! estimate jointly (initial roll and pitch; the reference's body-frame offset), in
//! degrees. Steps stay in the identifiable subspace ([`LmMode::Subspace`]) or are damped
//! toward the nominal model ([`LmMode::Prior`]).

use super::scaled::Bounds;
use crate::model::NQ;
use crate::objective::{directions_for, Objective, NNUIS};
use crate::optim::lm::{levenberg_marquardt, LeastSquares, LmOptions, Normal, Regularisation};
use nalgebra::DMatrix;
use serde::Serialize;

/// How LM avoids the unidentifiable directions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LmMode {
    /// Step only in the identifiable subspace (default).
    #[default]
    Subspace,
    /// Damp toward the nominal model with a small prior.
    Prior,
}

crate::choice::choices!(LmMode {
    Subspace => "subspace", "step only in the identifiable subspace (default)";
    Prior => "prior", "damp toward the nominal model with a small prior";
});

/// How close to the linearised minimum LM goes before it stops (the statistical stop,
/// [`LmOptions::chi2_tol`]: the χ² the undamped step could still gain).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LmStop {
    /// A gain below 1e-4: the estimate within about 0.01 standard errors, for a fit that
    /// is reported (default).
    #[default]
    Estimate,
    /// A gain below one unit of χ²: within about one standard error, for a fit that is
    /// only scored on data it did not see (the held-out check's fit of a log's head):
    /// the data place the minimum no closer than that, and going closer moves a score
    /// over m residuals by a relative 1/m or so, far below what the comparison resolves.
    Scored,
}

impl LmStop {
    /// The stop's χ² gain.
    pub fn chi2_tol(self) -> f64 {
        match self {
            LmStop::Estimate => 1e-4,
            LmStop::Scored => 1.0,
        }
    }
}

/// LM's settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct LmSettings {
    /// How LM avoids the unidentifiable directions.
    pub mode: LmMode,
    /// Also estimate the initial roll and pitch (default true).
    pub attitude: bool,
    /// Also estimate a constant body-frame offset of the reference direction (the
    /// accelerometer bias). Off by default: on a level turntable it is confounded with
    /// the gyro's cross-axis errors (both leave a constant body-frame tilt), so freeing
    /// it there hides what the paper's experiment can identify.
    pub reference_offset: bool,
    /// Also fit the gyro's g-sensitivity G (the pose objective only).
    pub g_sensitivity: bool,
    /// Where it stops (the eq. 5 objective; the pose fit has its own rule).
    #[serde(skip)]
    pub stop: LmStop,
}

impl Default for LmSettings {
    fn default() -> Self {
        Self {
            mode: LmMode::Subspace,
            attitude: true,
            reference_offset: false,
            g_sensitivity: false,
            stop: LmStop::Estimate,
        }
    }
}

/// Relative singular-value threshold of LM's subspace steps (`σ_i > 1e-3 σ_max`): looser
/// than the report's, so weakly determined directions still get fitted.
pub const LM_REL_THRESHOLD: f64 = 1e-3;

/// Scale of the nuisance unknowns in LM's coordinates, rad (1 deg).
pub const NUIS_SCALE: f64 = 0.017453292519943295;

/// The nuisance unknowns LM estimates with Q: indices into the [`NNUIS`]-vector
/// (0, 1: initial attitude about body x, y; 2, 3, 4: reference offset along body x, y, z).
pub fn active_nuisance(lm: &LmSettings) -> Vec<usize> {
    let mut v = Vec::new();
    if lm.attitude {
        v.extend([0, 1]);
    }
    if lm.reference_offset {
        v.extend([2, 3, 4]);
    }
    v
}

/// The residual form of the objective in scaled coordinates (12 Q coordinates, plus the
/// active nuisance unknowns in degrees).
struct GyroLeastSquares<'a> {
    obj: &'a Objective,
    bounds: Bounds,
    active: Vec<usize>,
}

impl GyroLeastSquares<'_> {
    fn split(&self, x: &[f64]) -> ([f64; NQ], [f64; NNUIS]) {
        let q = self.bounds.q_of(&x[..NQ]);
        let mut a = [0.0; NNUIS];
        for (j, &k) in self.active.iter().enumerate() {
            a[k] = x[NQ + j] * NUIS_SCALE;
        }
        (q, a)
    }
}

impl LeastSquares for GyroLeastSquares<'_> {
    fn n_params(&self) -> usize {
        NQ + self.active.len()
    }
    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        let (q, a) = self.split(x);
        self.obj.residuals(&q, &a)
    }
    /// (LM steps from [`GyroLeastSquares::normal_equations`]; this is the held form, the
    /// same columns and scales)
    fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        let (q, a) = self.split(x);
        let (r, j) = self.obj.residuals_jacobian(&q, &a, !self.active.is_empty());
        let (cols, scale) = self.columns();
        let picked = DMatrix::from_fn(j.nrows(), cols.len(), |i, c| j[(i, cols[c])] * scale[c]);
        (r, picked)
    }
    fn normal_equations(&self, x: &[f64]) -> Normal {
        let (q, a) = self.split(x);
        let (cols, scale) = self.columns();
        // only the directions of the columns LM steps in are carried
        let full = self.obj.normal_equations_of(&q, &a, directions_for(&cols));
        full.select_scaled(&cols, &scale)
    }
}

impl GyroLeastSquares<'_> {
    /// The unknowns' columns among the objective's (12 Q, then the [`NNUIS`] nuisance
    /// ones) and their scales (half-widths, [`NUIS_SCALE`]).
    fn columns(&self) -> (Vec<usize>, Vec<f64>) {
        let h = self.bounds.half_widths();
        let mut cols: Vec<usize> = (0..NQ).collect();
        let mut scale: Vec<f64> = h.to_vec();
        for &k in &self.active {
            cols.push(NQ + k);
            scale.push(NUIS_SCALE);
        }
        (cols, scale)
    }
}

/// The outcome of an LM run.
#[derive(Clone, Debug, PartialEq)]
pub struct LmOutcome {
    /// The estimate.
    pub q: [f64; NQ],
    /// The estimated nuisance values (rad): initial attitude about body x, y; reference
    /// offset along body x, y, z.
    pub att: [f64; NNUIS],
    /// The g-sensitivity (rad/s per g, row-major), when the pose objective has one.
    pub g: Option<[f64; crate::objective::NG]>,
    /// Iterations.
    pub iterations: usize,
    /// Residual evaluations (a Jacobian counts as one).
    pub evaluations: u64,
    /// Cost ½|r|² after each iteration.
    pub history: Vec<f64>,
}

/// Where LM starts from a fit believed close (of a part of the same log): its estimate
/// and nuisance values, with a light first damping `μ₀ = τ λ_max` of the matrix LM steps
/// with (`JᵀJ`, plus `w² I` with a prior), `τ = 1e-6` against `1e-3` (Madsen, Nielsen &
/// Tingleff 2004, §3.2, give the same two values for `τ max (JᵀJ)_ii`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarmStart {
    /// The estimate.
    pub q: [f64; NQ],
    /// Its nuisance values (rad), as [`LmOutcome::att`].
    pub nuisance: [f64; NNUIS],
}

/// LM's first damping relative to `JᵀJ`'s largest eigenvalue from a warm start.
pub const WARM_DAMPING: f64 = 1e-6;

/// Levenberg-Marquardt on the residual form from `q_start` within `bounds`' coordinates
/// (see [`LmMode`]).
pub fn lm_refine(
    obj: &Objective,
    q_start: &[f64; NQ],
    bounds: &Bounds,
    lm: &LmSettings,
) -> LmOutcome {
    lm_refine_at(obj, q_start, None, bounds, lm)
}

/// [`lm_refine`] from a [`WarmStart`]: its nuisance values too, and the light damping.
pub fn lm_refine_warm(
    obj: &Objective,
    start: &WarmStart,
    bounds: &Bounds,
    lm: &LmSettings,
) -> LmOutcome {
    lm_refine_at(obj, &start.q, Some(&start.nuisance), bounds, lm)
}

fn lm_refine_at(
    obj: &Objective,
    q_start: &[f64; NQ],
    warm: Option<&[f64; NNUIS]>,
    bounds: &Bounds,
    lm: &LmSettings,
) -> LmOutcome {
    let ls = GyroLeastSquares {
        obj,
        bounds: *bounds,
        active: active_nuisance(lm),
    };
    let mut x0 = bounds.x_of(q_start);
    x0.extend(
        ls.active
            .iter()
            .map(|&k| warm.map_or(0.0, |a| a[k] / NUIS_SCALE)),
    );
    let regularisation = match lm.mode {
        LmMode::Subspace => Regularisation::Subspace {
            rel_threshold: LM_REL_THRESHOLD,
            se_limit: None,
        },
        LmMode::Prior => Regularisation::Prior {
            // Small against the data: one scaled unit (a full box half-width) costs
            // as much as a residual of 1e-4 rad per epoch component.
            weight: 1e-4 * (3.0 * obj.epochs().len() as f64).sqrt(),
            center: vec![0.0; x0.len()],
        },
    };
    let res = levenberg_marquardt(
        &ls,
        &x0,
        &LmOptions {
            regularisation,
            // eq. 5's residuals are large where the accelerometer sees motion
            secant: true,
            chi2_tol: lm.stop.chi2_tol(),
            initial_damping: if warm.is_some() {
                WARM_DAMPING
            } else {
                LmOptions::default().initial_damping
            },
            ..Default::default()
        },
    );
    let (q, att) = ls.split(&res.x);
    LmOutcome {
        q,
        att,
        g: None,
        iterations: res.iterations,
        evaluations: res.evaluations,
        history: res.history,
    }
}
