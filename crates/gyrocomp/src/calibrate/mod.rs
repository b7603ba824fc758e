//! Calibration: any [`Method`] on an [`Objective`], and everything `params.json` holds.
//!
//! The parts, each importing only those listed before it:
//! - [`scaled`]: the optimisers' coordinates ([`Bounds`]) and the gyro objective as an
//!   optimiser problem;
//! - [`refine`]: Levenberg-Marquardt on the residual form;
//! - [`ident`]: what the log determines (singular values, standard errors);
//! - [`pose_fit`]: LM and the identifiability on the pose-to-pose objective;
//! - [`method`]: one [`Method`] for every optimiser, and how each runs.

pub mod ident;
pub mod method;
pub mod pose_fit;
pub mod refine;
pub mod scaled;

pub use ident::{
    identifiability, scaled_factor, spectrum, Identifiability, Spectrum, IDENT_SE_LIMIT,
};
pub use method::{ImoaReference, ImoaSettings, Method, MethodKind, MethodSet, RunContext, Stage};
pub use refine::{
    active_nuisance, lm_refine, lm_refine_warm, LmMode, LmOutcome, LmSettings, LmStop, WarmStart,
    LM_REL_THRESHOLD, WARM_DAMPING,
};
pub use scaled::{Bounds, GyroProblem};

use crate::model::{ErrorModel, NQ};
use crate::objective::{Objective, ObjectiveError, NNUIS};
use crate::optim::Observer;
use crate::optim::{HistoryPoint, ParamError, Termination};
use crate::spelling::opt;
use std::time::Instant;

/// Errors of a calibration.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// An optimiser parameter is out of range.
    #[error(transparent)]
    Optim(#[from] ParamError),
    /// The objective could not be built.
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    /// A calibration option is out of range (the message names the option).
    #[error("{0}")]
    Option(String),
}

/// Options of [`calibrate`]. Checked once by [`CalibOptions::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct CalibOptions {
    /// The method with its parameters (default: IMOA, population 50).
    pub method: Method,
    /// When the metaheuristics stop (default 500 iterations); the iteration count is
    /// also the horizon T of their schedules.
    pub budget: Termination,
    /// Seed of the metaheuristics.
    pub seed: u64,
    /// The box.
    pub bounds: Bounds,
    /// Relative singular-value threshold of the identifiability report.
    pub ident_threshold: f64,
    /// Evaluate the metaheuristics' batches on a [`crate::objective::Team`] of the
    /// pool's size (helpers that stay awake between batches) rather than handing each
    /// batch to rayon. Same results either way; turn it off when calibrations run side
    /// by side.
    pub team: bool,
    /// Where LM starts on the gravity objective, when a fit of part of the same log is
    /// at hand ([`WarmStart`]); `None` (the default): the box's centre, nuisance zero.
    pub start: Option<WarmStart>,
}

impl Default for CalibOptions {
    fn default() -> Self {
        Self {
            method: Method::default(),
            budget: Termination::default(),
            seed: 1,
            bounds: Bounds::default(),
            ident_threshold: IDENT_SE_LIMIT,
            team: true,
            start: None,
        }
    }
}

impl CalibOptions {
    /// Reject options out of range.
    pub fn check(&self) -> Result<(), CalibError> {
        self.bounds.check().map_err(CalibError::Option)?;
        self.method.check()?;
        if !(self.ident_threshold > 0.0 && self.ident_threshold.is_finite()) {
            return Err(CalibError::Option(format!(
                "{} must be a standard error > 0 (a fraction of the box half-width), got {}",
                opt("ident_se"),
                self.ident_threshold
            )));
        }
        if let Some(t) = self.budget.target {
            if t.is_nan() {
                return Err(CalibError::Option(format!(
                    "{} must be a number",
                    opt("target_deg")
                )));
            }
        }
        Ok(())
    }
}

/// Everything a calibration produces (the content of `params.json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// The method.
    pub method: MethodKind,
    /// The seed.
    pub seed: u64,
    /// The estimated model.
    pub model: ErrorModel,
    /// J at the nominal model, rad.
    pub objective_initial: f64,
    /// J at the estimate, rad.
    pub objective: f64,
    /// Objective evaluations (metaheuristics) plus residual evaluations (LM).
    pub evaluations: u64,
    /// Iterations (metaheuristic iterations plus LM iterations).
    pub iterations: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// The box.
    pub bounds: Bounds,
    /// The identifiability at the estimate.
    pub identifiability: Identifiability,
    /// Best J (rad) and evaluations after each iteration.
    pub history: Vec<HistoryPoint>,
    /// Estimated nuisance values (rad; LM methods only): initial attitude offset about
    /// body x, y, then the reference direction's offset along body x, y, z.
    pub nuisance: [f64; NNUIS],
}

/// Run one calibration method on an objective. `observer` sees the metaheuristic's state
/// after every iteration (for progress bars).
///
/// The run happens on a worker of the current rayon pool (the global one when called
/// from outside any): the worker then evaluates its share of every batch itself, which
/// on the 2-core machine is about 10 % faster and much steadier than handing each batch
/// to the pool from outside.
pub fn calibrate(
    obj: &Objective,
    opts: &CalibOptions,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<Calibration, CalibError> {
    opts.check()?;
    let run = move || {
        let start = Instant::now();
        let j0 = obj.eval(&ErrorModel::nominal().to_q());
        let mut cx = RunContext {
            obj,
            bounds: opts.bounds,
            budget: opts.budget,
            seed: opts.seed,
            team: opts.team,
            start: opts.start,
            observer: observer.map(|o| o as &mut dyn Observer),
        };
        let stage = opts.method.run(&mut cx)?;
        Ok(finish(obj, opts, stage, j0, start.elapsed().as_secs_f64()))
    };
    if rayon::current_thread_index().is_some() {
        run()
    } else {
        rayon::scope(|_| run())
    }
}

/// The calibration of a finished stage: the model, the identifiability at the estimate
/// (with the stage's nuisance unknowns projected out) and the bookkeeping.
fn finish(
    obj: &Objective,
    opts: &CalibOptions,
    stage: Stage,
    objective_initial: f64,
    elapsed_s: f64,
) -> Calibration {
    let identifiability = match obj.poses() {
        Some(po) => pose_fit::pose_identifiability(
            po,
            &stage.q,
            stage.g.as_ref(),
            &opts.bounds,
            stage.g.is_some(),
            opts.ident_threshold,
        ),
        None => identifiability(
            obj,
            &stage.q,
            &stage.att,
            &opts.bounds,
            &stage.active,
            opts.ident_threshold,
        ),
    };
    let model = ErrorModel::from_q(&stage.q);
    Calibration {
        method: opts.method.kind(),
        seed: opts.seed,
        model: match &stage.g {
            Some(g) => model.with_g(g),
            None => model,
        },
        objective_initial,
        objective: stage.objective,
        evaluations: stage.evaluations,
        iterations: stage.iterations,
        elapsed_s,
        bounds: opts.bounds,
        identifiability,
        history: stage.history,
        nuisance: stage.att,
    }
}

/// IMOA+LM from a finished IMOA calibration: LM (`lm`) from IMOA's estimate, exactly
/// what [`calibrate`] does for [`Method::ImoaLm`] after its IMOA stage (so experiments
/// need not run the same IMOA twice). `opts` gives the box and the report's threshold.
pub fn refine_with_lm(
    obj: &Objective,
    imoa: &Calibration,
    lm: &LmSettings,
    opts: &CalibOptions,
) -> Calibration {
    let start = Instant::now();
    let stage = Stage {
        q: imoa.model.to_q(),
        att: [0.0; NNUIS],
        g: None,
        active: Vec::new(),
        evaluations: imoa.evaluations,
        iterations: imoa.iterations,
        history: imoa.history.clone(),
        objective: imoa.objective,
    };
    let refined = method::refine(obj, &opts.bounds, stage, lm);
    let opts = CalibOptions {
        seed: imoa.seed,
        ..opts.clone()
    };
    let mut cal = finish(
        obj,
        &opts,
        refined,
        imoa.objective_initial,
        imoa.elapsed_s + start.elapsed().as_secs_f64(),
    );
    cal.method = MethodKind::ImoaLm;
    cal
}

impl Calibration {
    /// Each of the 12 parameters: its value, whether the log determines it, and its
    /// standard error (only when determined: an undetermined value is not an estimate).
    pub fn parameters_json(&self) -> Vec<serde_json::Value> {
        let q = self.model.to_q();
        let id = &self.identifiability;
        (0..NQ)
            .map(|k| {
                let det = id.determined.get(k).copied().unwrap_or(false);
                let mut v = serde_json::json!({
                    "name": crate::model::Q_NAMES[k],
                    "value": q[k],
                    "determined": det,
                });
                if let Some(Some(se)) = id.standard_errors.get(k).filter(|_| det) {
                    v["standard_error"] = serde_json::json!(se);
                }
                v
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::tests_support::wobble_log;
    use crate::objective::ObjectiveOptions;

    #[test]
    fn defaults() {
        let o = CalibOptions::default();
        assert_eq!(o.method.kind(), MethodKind::Imoa);
        assert_eq!(MethodSet::default().pop(), 50);
        assert_eq!(o.budget.max_iters, 500);
        assert!(o.check().is_ok());
        let bad = CalibOptions {
            method: MethodSet::default().with_pop(1).method(MethodKind::Moa),
            ..CalibOptions::default()
        };
        assert!(matches!(bad.check(), Err(CalibError::Optim(_))));
        for k in MethodKind::ALL {
            assert_eq!(MethodSet::default().method(k).kind(), k);
        }
    }

    #[test]
    fn a_calibration_on_a_team_equals_one_on_rayon() {
        let log = wobble_log(800, 100.0);
        let obj = Objective::new(&log, &ObjectiveOptions::default()).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut set = MethodSet::default().with_pop(20);
        set.imoa.reference = ImoaReference::Best;
        for kind in [MethodKind::Pso, MethodKind::Moa, MethodKind::Imoa] {
            let run = |team| {
                let opts = CalibOptions {
                    method: set.method(kind),
                    budget: Termination::iters(15),
                    team,
                    ..Default::default()
                };
                pool.install(|| calibrate(&obj, &opts, None).unwrap())
            };
            let (a, b) = (run(true), run(false));
            let bits = |c: &Calibration| {
                c.model
                    .to_q()
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&a), bits(&b), "{kind:?}");
            assert_eq!(a.evaluations, b.evaluations);
            assert_eq!(a.objective.to_bits(), b.objective.to_bits());
        }
    }

    #[test]
    fn derived_imoa_lm_equals_calibrate() {
        let log = wobble_log(600, 30.0);
        let obj = Objective::new(&log, &ObjectiveOptions::default()).unwrap();
        let set = MethodSet::default().with_pop(8);
        let opts = |kind| CalibOptions {
            method: set.method(kind),
            budget: Termination::iters(4),
            seed: 5,
            ..Default::default()
        };
        let imoa = calibrate(&obj, &opts(MethodKind::Imoa), None).unwrap();
        let direct = calibrate(&obj, &opts(MethodKind::ImoaLm), None).unwrap();
        let derived = refine_with_lm(&obj, &imoa, &set.lm, &opts(MethodKind::ImoaLm));
        assert_eq!(direct.model, derived.model);
        assert_eq!(direct.method, derived.method);
        assert_eq!(direct.objective, derived.objective);
        assert_eq!(direct.evaluations, derived.evaluations);
        assert_eq!(direct.iterations, derived.iterations);
        assert_eq!(direct.history, derived.history);
        assert_eq!(direct.identifiability, derived.identifiability);
    }
}
