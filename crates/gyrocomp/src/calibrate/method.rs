//! The calibration methods: one [`Method`] for every optimiser, each variant carrying its
//! parameters, and [`Method::run`], the one place that knows how each one runs.
//!
//! To add a method: a variant here and in [`MethodKind`] (its name and label), and its
//! arm in [`Method::run`]. Everything else (the command line's `--method`, params.json,
//! the experiments' tables) goes through these two types.

use super::pose_fit::lm_poses;
use super::refine::{
    active_nuisance, lm_refine, lm_refine_warm, LmOutcome, LmSettings, LmStop, WarmStart,
};
use super::scaled::{Bounds, GyroProblem};
use crate::model::NQ;
use crate::objective::{Objective, NG, NNUIS};
use crate::optim::Observer;
use crate::optim::{
    self, HistoryPoint, Imoa, ImoaParams, Moa, MoaParams, OptimResult, ParamError, Pso, PsoParams,
    Solver, Termination,
};
use serde::Serialize;

/// Which method, without its parameters (names, labels, the command line's choice).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
pub enum MethodKind {
    /// Particle swarm.
    #[serde(rename = "pso")]
    Pso,
    /// Meerkat optimisation.
    #[serde(rename = "moa")]
    Moa,
    /// The paper's improved MOA.
    #[serde(rename = "imoa")]
    Imoa,
    /// Levenberg-Marquardt from the nominal model.
    #[serde(rename = "lm")]
    Lm,
    /// IMOA, then LM from its result.
    #[serde(rename = "imoa+lm")]
    ImoaLm,
}

impl MethodKind {
    /// Every method, in report order.
    pub const ALL: [MethodKind; 5] = [
        MethodKind::Pso,
        MethodKind::Moa,
        MethodKind::Imoa,
        MethodKind::Lm,
        MethodKind::ImoaLm,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Pso => "pso",
            MethodKind::Moa => "moa",
            MethodKind::Imoa => "imoa",
            MethodKind::Lm => "lm",
            MethodKind::ImoaLm => "imoa+lm",
        }
    }

    /// The name in tables and legends.
    pub fn label(self) -> &'static str {
        match self {
            MethodKind::Pso => "PSO",
            MethodKind::Moa => "MOA",
            MethodKind::Imoa => "IMOA",
            MethodKind::Lm => "LM",
            MethodKind::ImoaLm => "IMOA+LM",
        }
    }

    /// One line for `--help`.
    pub fn help(self) -> &'static str {
        match self {
            MethodKind::Pso => "particle swarm (Shi & Eberhart)",
            MethodKind::Moa => "Meerkat Optimization Algorithm",
            MethodKind::Imoa => "the paper's improved MOA",
            MethodKind::Lm => "Levenberg-Marquardt from the nominal model",
            MethodKind::ImoaLm => "IMOA, then Levenberg-Marquardt from its result",
        }
    }

    /// True for the methods that draw random numbers.
    pub fn is_stochastic(self) -> bool {
        !matches!(self, MethodKind::Lm)
    }
}

impl crate::choice::Choice for MethodKind {
    const ALL: &'static [Self] = &MethodKind::ALL;
    fn name(self) -> &'static str {
        MethodKind::name(self)
    }
    fn help(self) -> &'static str {
        MethodKind::help(self)
    }
}

impl std::fmt::Display for MethodKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(MethodKind::name(*self))
    }
}

/// IMOA's reference estimate Q_ref (paper eq. 8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ImoaReference {
    /// The least-squares (LM) estimate from the nominal model (the paper's eq. 8).
    Lm,
    /// The current global best.
    Best,
}

crate::choice::choices!(ImoaReference {
    Lm => "lm", "the least-squares (LM) estimate (paper eq. 8)";
    Best => "best", "the current global best";
});

/// IMOA's parameters and its Q_ref.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImoaSettings {
    /// The optimiser's parameters (population, eq. 6 form ...).
    pub params: ImoaParams,
    /// Where Q_ref comes from; with [`ImoaReference::Lm`] it is LM with `lm`.
    pub reference: ImoaReference,
    /// The LM settings of the reference estimate.
    pub lm: LmSettings,
}

impl Default for ImoaSettings {
    fn default() -> Self {
        Self {
            params: ImoaParams::default(),
            reference: ImoaReference::Lm,
            lm: LmSettings::default(),
        }
    }
}

/// A calibration method with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Particle swarm.
    Pso(PsoParams),
    /// Meerkat optimisation.
    Moa(MoaParams),
    /// The paper's improved MOA.
    Imoa(ImoaSettings),
    /// Levenberg-Marquardt from the nominal model.
    Lm(LmSettings),
    /// IMOA, then LM (with the second settings) from its result.
    ImoaLm(ImoaSettings, LmSettings),
}

impl Default for Method {
    fn default() -> Self {
        Method::Imoa(ImoaSettings::default())
    }
}

/// One set of parameters for every method, from which any [`MethodKind`] is built (what
/// the command line's options and an experiment's settings hold).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct MethodSet {
    /// PSO's parameters.
    pub pso: PsoParams,
    /// MOA's parameters.
    pub moa: MoaParams,
    /// IMOA's parameters and Q_ref.
    pub imoa: ImoaSettings,
    /// LM's settings (also of IMOA+LM's refinement).
    pub lm: LmSettings,
}

impl MethodSet {
    /// The same population for every metaheuristic.
    pub fn with_pop(mut self, pop: usize) -> Self {
        self.pso.pop = pop;
        self.moa.pop = pop;
        self.imoa.params.pop = pop;
        self
    }

    /// The metaheuristics' population (PSO's; [`MethodSet::with_pop`] sets all three).
    pub fn pop(&self) -> usize {
        self.pso.pop
    }

    /// The method `kind` with these parameters.
    pub fn method(&self, kind: MethodKind) -> Method {
        match kind {
            MethodKind::Pso => Method::Pso(self.pso),
            MethodKind::Moa => Method::Moa(self.moa),
            MethodKind::Imoa => Method::Imoa(self.imoa),
            MethodKind::Lm => Method::Lm(self.lm),
            MethodKind::ImoaLm => Method::ImoaLm(self.imoa, self.lm),
        }
    }
}

/// What a method's run hands back to [`super::calibrate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// The estimate.
    pub q: [f64; NQ],
    /// The nuisance values (rad) LM estimated, zero otherwise.
    pub att: [f64; NNUIS],
    /// The g-sensitivity (rad/s per g) of the pose objective's LM, if fitted or given.
    pub g: Option<[f64; NG]>,
    /// The nuisance unknowns the estimate was made with (indices into the NNUIS-vector).
    pub active: Vec<usize>,
    /// Objective evaluations plus residual evaluations.
    pub evaluations: u64,
    /// Metaheuristic iterations plus LM iterations.
    pub iterations: u64,
    /// Best J (rad) and evaluations after each iteration.
    pub history: Vec<HistoryPoint>,
    /// J (rad) at the estimate: on the fast path for a metaheuristic; on the exact path
    /// with the nuisance values after LM (LM alone uses the fast path when it estimated
    /// no nuisance).
    pub objective: f64,
}

/// Everything a method's run needs besides its own parameters.
pub struct RunContext<'a, 'o> {
    /// The objective.
    pub obj: &'a Objective,
    /// The box.
    pub bounds: Bounds,
    /// When the metaheuristics stop.
    pub budget: Termination,
    /// Seed of the metaheuristics.
    pub seed: u64,
    /// Evaluate batches on a team of the pool's size.
    pub team: bool,
    /// Where LM starts on the gravity objective (`None`: the box's centre).
    pub start: Option<WarmStart>,
    /// Sees every metaheuristic iteration.
    pub observer: Option<&'o mut dyn Observer>,
}

impl Method {
    /// The same method with its LM settings (of LM itself, of IMOA's reference, or of
    /// IMOA+LM's polish) stopping at `stop`.
    pub fn with_lm_stop(self, stop: LmStop) -> Method {
        let mut m = self;
        match &mut m {
            Method::Lm(l) | Method::ImoaLm(_, l) => l.stop = stop,
            Method::Imoa(s) => s.lm.stop = stop,
            Method::Pso(_) | Method::Moa(_) => {}
        }
        m
    }

    /// Which method this is.
    pub fn kind(&self) -> MethodKind {
        match self {
            Method::Pso(_) => MethodKind::Pso,
            Method::Moa(_) => MethodKind::Moa,
            Method::Imoa(_) => MethodKind::Imoa,
            Method::Lm(_) => MethodKind::Lm,
            Method::ImoaLm(..) => MethodKind::ImoaLm,
        }
    }

    /// Check the parameters (population sizes, ranges).
    pub fn check(&self) -> Result<(), ParamError> {
        match self {
            Method::Pso(p) => p.check().map(drop),
            Method::Moa(p) => p.check().map(drop),
            Method::Imoa(s) | Method::ImoaLm(s, _) => s.params.check().map(drop),
            Method::Lm(_) => Ok(()),
        }
    }

    /// Run the method from the box's centre (the nominal model unless a calibration
    /// centres it on what the log shows, e.g. the bias its static poses read).
    pub fn run(&self, cx: &mut RunContext<'_, '_>) -> Result<Stage, ParamError> {
        match self {
            Method::Pso(p) => Ok(meta_stage(run_meta(cx, Pso::new(p.check()?), None), cx)),
            Method::Moa(p) => Ok(meta_stage(run_meta(cx, Moa::new(p.check()?), None), cx)),
            Method::Imoa(s) => imoa_stage(s, cx),
            Method::Lm(l) => Ok(lm_stage(cx.obj, &cx.bounds, cx.start.as_ref(), l)),
            Method::ImoaLm(s, l) => {
                let imoa = imoa_stage(s, cx)?;
                Ok(refine(cx.obj, &cx.bounds, imoa, l))
            }
        }
    }
}

/// IMOA, with its reference estimate first when it is LM's.
fn imoa_stage(s: &ImoaSettings, cx: &mut RunContext<'_, '_>) -> Result<Stage, ParamError> {
    let solver = Imoa::new(s.params.check()?);
    let (reference, reference_evals) = match s.reference {
        ImoaReference::Lm => {
            let lm = lm_any(cx.obj, &cx.bounds.center, None, &cx.bounds, &s.lm);
            (Some(cx.bounds.x_of(&lm.q)), lm.evaluations)
        }
        ImoaReference::Best => (None, 0),
    };
    let mut stage = meta_stage(run_meta(cx, solver, reference), cx);
    stage.evaluations += reference_evals;
    Ok(stage)
}

/// LM on either form of the objective: the gravity residuals with their nuisance
/// unknowns, or the pose residuals with the g-sensitivity (from `g_start`).
pub fn lm_any(
    obj: &Objective,
    q_start: &[f64; NQ],
    g_start: Option<&[f64; NG]>,
    bounds: &Bounds,
    l: &LmSettings,
) -> LmOutcome {
    match obj.poses() {
        Some(po) => lm_poses(po, q_start, g_start, bounds, l),
        None => lm_refine(obj, q_start, bounds, l),
    }
}

/// J (rad) after an LM stage: the pose objective with its g-sensitivity on the exact
/// path; the gravity objective with LM's nuisance values on the exact path (`exact`), or
/// on the fast path when LM estimated none.
fn lm_objective(obj: &Objective, lm: &LmOutcome, exact: bool) -> f64 {
    match obj.poses() {
        Some(po) => po.eval_reference(&lm.q, &lm.g.unwrap_or([0.0; NG])),
        None if exact || lm.att != [0.0; NNUIS] => obj.eval_with_nuisance(&lm.q, &lm.att),
        None => obj.eval(&lm.q),
    }
}

/// LM from the box's centre, or on the gravity objective from `start`; its history is
/// the final point.
fn lm_stage(obj: &Objective, bounds: &Bounds, start: Option<&WarmStart>, l: &LmSettings) -> Stage {
    let lm = match (start, obj.poses()) {
        (Some(s), None) => lm_refine_warm(obj, s, bounds, l),
        _ => lm_any(obj, &bounds.center, None, bounds, l),
    };
    let objective = lm_objective(obj, &lm, false);
    let iterations = lm.iterations as u64;
    Stage {
        q: lm.q,
        att: lm.att,
        g: lm.g,
        active: active_nuisance(l),
        evaluations: lm.evaluations,
        iterations,
        history: vec![HistoryPoint {
            iter: iterations,
            evals: lm.evaluations,
            best_f: objective,
        }],
        objective,
    }
}

/// LM from a finished stage's estimate: evaluations and iterations add up, the history
/// gets LM's final point.
pub fn refine(obj: &Objective, bounds: &Bounds, stage: Stage, l: &LmSettings) -> Stage {
    let lm = lm_any(obj, &stage.q, stage.g.as_ref(), bounds, l);
    let objective = lm_objective(obj, &lm, true);
    let mut out = Stage {
        q: lm.q,
        att: lm.att,
        g: lm.g,
        active: active_nuisance(l),
        evaluations: stage.evaluations + lm.evaluations,
        iterations: stage.iterations + lm.iterations as u64,
        history: stage.history,
        objective,
    };
    out.history.push(HistoryPoint {
        iter: out.iterations,
        evals: out.evaluations,
        best_f: objective,
    });
    out
}

/// A metaheuristic's result as a stage.
fn meta_stage(res: OptimResult, cx: &RunContext<'_, '_>) -> Stage {
    let mut q = cx.bounds.q_of(&res.best_x);
    let mut objective = cx.obj.eval(&q);
    // a metaheuristic minimises J: it never returns a model worse than the box's centre
    // it could have kept (with no iterations its random initial best can be)
    let centre = cx.bounds.center;
    let j0 = cx.obj.eval(&centre);
    if objective.is_nan() || objective > j0 {
        q = centre;
        objective = j0;
    }
    Stage {
        objective,
        q,
        att: [0.0; NNUIS],
        g: None,
        active: Vec::new(),
        evaluations: res.evaluations,
        iterations: res.iterations,
        history: res.history,
    }
}

/// Run a metaheuristic on the gyro problem, its batches on a team when the calibration
/// has the pool to itself.
fn run_meta<S: for<'p> Solver<GyroProblem<'p>>>(
    cx: &mut RunContext<'_, '_>,
    solver: S,
    reference: Option<Vec<f64>>,
) -> OptimResult {
    let threads = rayon::current_num_threads();
    let (obj, bounds, budget, seed) = (cx.obj, cx.bounds, cx.budget, cx.seed);
    let observer = cx.observer.take();
    if cx.team && threads > 1 {
        obj.with_team(threads, |team| {
            let problem = GyroProblem::new(obj, bounds, reference).on_team(team);
            optim::run(solver, &problem, budget, seed, observer)
        })
    } else {
        let problem = GyroProblem::new(obj, bounds, reference);
        optim::run(solver, &problem, budget, seed, observer)
    }
}
