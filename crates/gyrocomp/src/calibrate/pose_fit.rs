//! Levenberg-Marquardt on the pose-to-pose objective ([`crate::objective::poses`]) of one
//! or several logs (sessions) of one sensor, for a family of models: one P (and G) for
//! every session, a bias per session.
//!
//! Families, simplest first ([`Family`]): bias only (P kept), bias and the three scale
//! factors (P diagonal), the paper's 12 parameters, and the 12 with the g-sensitivity G
//! (21). The unknowns are scaled: P entries by the box's P half-width, G entries by
//! [`G_SCALE`], each session's bias by the box's bias half-width, all centred on the
//! start, so LM starts at 0. The residuals are already normalised by the logs' own noise
//! floors: at a model that explains the logs their RMS is about 1.

use super::ident::{project_out, report, Identifiability, IDENT_SE_LIMIT};
use super::refine::{LmMode, LmOutcome, LmSettings, LM_REL_THRESHOLD};
use super::scaled::Bounds;
use crate::dual::{Dual, Real};
use crate::model::{NQ, Q_NAMES};
use crate::objective::{Inflation, PoseObjective, NG, NNUIS};
use crate::optim::lm::{levenberg_marquardt, LeastSquares, LmOptions, Regularisation};
use nalgebra::DMatrix;
use serde::Serialize;

/// One scaled unit of a g-sensitivity entry, rad/s per g (0.1 deg/s per g: a MEMS
/// gyro's g-sensitivity is of this order).
pub const G_SCALE: f64 = 0.001_745_329_251_994_329_5;

/// The names of G's entries, row-major.
pub const G_NAMES: [&str; NG] = [
    "G11", "G12", "G13", "G21", "G22", "G23", "G31", "G32", "G33",
];

/// The most sessions one fit takes.
pub const MAX_SESSIONS: usize = 14;

/// A family of gyro models, simplest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// No calibration: P = I, b = 0.
    Nominal,
    /// The bias only (P = I).
    Bias,
    /// The bias and the g-sensitivity G (P = I; 12 parameters).
    BiasG,
    /// The bias and the three scale factors (P diagonal).
    BiasScale,
    /// The bias, the three scale factors and G (15 parameters).
    BiasScaleG,
    /// The paper's 12 parameters: P and b.
    Full,
    /// P, b and the g-sensitivity G (21 parameters).
    FullG,
}

impl Family {
    /// Every family, simplest first.
    pub const ALL: [Family; 7] = [
        Family::Nominal,
        Family::Bias,
        Family::BiasG,
        Family::BiasScale,
        Family::BiasScaleG,
        Family::Full,
        Family::FullG,
    ];

    /// Its name in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Family::Nominal => "nominal",
            Family::Bias => "bias only",
            Family::BiasG => "bias and G",
            Family::BiasScale => "bias + scale",
            Family::BiasScaleG => "bias + scale and G",
            Family::Full => "P and b (12)",
            Family::FullG => "P, b and G (21)",
        }
    }

    /// The P entries it fits (indices into row-major P).
    fn p_free(self) -> &'static [usize] {
        match self {
            Family::Nominal | Family::Bias | Family::BiasG => &[],
            Family::BiasScale | Family::BiasScaleG => &[0, 4, 8],
            Family::Full | Family::FullG => &[0, 1, 2, 3, 4, 5, 6, 7, 8],
        }
    }

    /// True if it fits G.
    pub fn fits_g(self) -> bool {
        matches!(self, Family::BiasG | Family::BiasScaleG | Family::FullG)
    }

    /// True if it fits the biases.
    pub fn fits_bias(self) -> bool {
        self != Family::Nominal
    }

    /// True if it fits any entry of P.
    pub fn fits_p(self) -> bool {
        !self.p_free().is_empty()
    }

    /// The same P with G fitted too (itself when it fits G already; nominal stays).
    pub fn with_g(self) -> Family {
        match self {
            Family::Bias => Family::BiasG,
            Family::BiasScale => Family::BiasScaleG,
            Family::Full => Family::FullG,
            f => f,
        }
    }

    /// The same P without G.
    pub fn without_g(self) -> Family {
        match self {
            Family::BiasG => Family::Bias,
            Family::BiasScaleG => Family::BiasScale,
            Family::FullG => Family::Full,
            f => f,
        }
    }
}

/// A model of several sessions: one P and G, a bias per session.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SessionModels {
    /// P, row-major.
    pub p: [f64; 9],
    /// G, rad/s per g, row-major.
    pub g: [f64; NG],
    /// Each session's bias, rad/s.
    pub biases: Vec<[f64; 3]>,
}

impl SessionModels {
    /// The nominal model of `n` sessions.
    pub fn nominal(n: usize) -> Self {
        Self {
            p: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            g: [0.0; NG],
            biases: vec![[0.0; 3]; n],
        }
    }

    /// Session `s`'s Q.
    pub fn q(&self, s: usize) -> [f64; NQ] {
        core::array::from_fn(|k| {
            if k < 9 {
                self.p[k]
            } else {
                self.biases[s][k - 9]
            }
        })
    }

    /// The model with P and G of `self` reduced to `family` (scale: P's diagonal; bias:
    /// P = I; nominal: everything nominal).
    pub fn within(&self, family: Family) -> Self {
        let mut m = self.clone();
        match family {
            Family::Nominal => return Self::nominal(self.biases.len()),
            Family::Bias | Family::BiasG => m.p = Self::nominal(0).p,
            Family::BiasScale | Family::BiasScaleG => {
                m.p = [
                    self.p[0], 0.0, 0.0, 0.0, self.p[4], 0.0, 0.0, 0.0, self.p[8],
                ];
            }
            Family::Full | Family::FullG => {}
        }
        if !family.fits_g() {
            m.g = [0.0; NG];
        }
        m
    }
}

/// The residuals of every session in scaled coordinates around a start model.
struct PoseProblem<'a> {
    sessions: &'a [&'a PoseObjective],
    inflation: Vec<Inflation>,
    fold: Option<Fold>,
    family: Family,
    start: SessionModels,
    h_p: f64,
    h_b: f64,
}

impl PoseProblem<'_> {
    fn n_params(&self) -> usize {
        let nb = if self.family.fits_bias() {
            3 * self.sessions.len()
        } else {
            0
        };
        self.family.p_free().len() + if self.family.fits_g() { NG } else { 0 } + nb
    }

    /// The model of scaled coordinates `x`, in any [`Real`] (x's entries carry their
    /// own derivative directions).
    fn models<T: Real>(&self, x: &[T]) -> (Vec<[T; NQ]>, [T; NG]) {
        let mut p: [T; 9] = core::array::from_fn(|k| T::cst(self.start.p[k]));
        let pf = self.family.p_free();
        for (j, &k) in pf.iter().enumerate() {
            p[k] = x[j] * self.h_p + self.start.p[k];
        }
        let mut at = pf.len();
        let mut g: [T; NG] = core::array::from_fn(|k| T::cst(self.start.g[k]));
        if self.family.fits_g() {
            for (k, gk) in g.iter_mut().enumerate() {
                *gk = x[at + k] * G_SCALE + self.start.g[k];
            }
            at += NG;
        }
        let qs = (0..self.sessions.len())
            .map(|s| {
                core::array::from_fn(|k| {
                    if k < 9 {
                        p[k]
                    } else if self.family.fits_bias() {
                        x[at + 3 * s + k - 9] * self.h_b + self.start.biases[s][k - 9]
                    } else {
                        T::cst(self.start.biases[s][k - 9])
                    }
                })
            })
            .collect();
        (qs, g)
    }

    fn residuals_of<T: Real>(&self, x: &[T]) -> Vec<T> {
        let (qs, g) = self.models(x);
        let mut r = Vec::new();
        for ((po, q), s) in self.sessions.iter().zip(&qs).zip(&self.inflation) {
            let mut rs = po.residuals_with(q, &g, s);
            if let Some(f) = &self.fold {
                for (i, item) in rs.chunks_mut(3).enumerate() {
                    if f.holds_out(i) {
                        for v in item {
                            *v = *v * 0.0;
                        }
                    }
                }
            }
            r.extend(rs);
        }
        r
    }

    /// Residuals and Jacobian with `N >= n_params` dual directions.
    fn jacobian_n<const N: usize>(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        let xd: Vec<Dual<N>> = x
            .iter()
            .enumerate()
            .map(|(k, v)| Dual::var(*v, k))
            .collect();
        let rd = self.residuals_of(&xd);
        let np = x.len();
        let j = DMatrix::from_fn(rd.len(), np, |i, k| rd[i].d[k]);
        (rd.iter().map(|v| v.v).collect(), j)
    }

    /// The scaled coordinates of `m` (the inverse of [`PoseProblem::models`] on the
    /// entries the family fits).
    fn x_of(&self, m: &SessionModels) -> Vec<f64> {
        let mut x: Vec<f64> = self
            .family
            .p_free()
            .iter()
            .map(|&k| (m.p[k] - self.start.p[k]) / self.h_p)
            .collect();
        if self.family.fits_g() {
            x.extend((0..NG).map(|k| (m.g[k] - self.start.g[k]) / G_SCALE));
        }
        if self.family.fits_bias() {
            for (b, b0) in m.biases.iter().zip(&self.start.biases) {
                x.extend((0..3).map(|c| (b[c] - b0[c]) / self.h_b));
            }
        }
        x
    }

    /// `x` with its components along the directions the (un-held-out) residuals do not
    /// determine at `x` removed: the projection onto the right singular vectors of the
    /// Jacobian the subspace LM steps in (singular values above [`LM_REL_THRESHOLD`] of
    /// the largest, standard errors at most [`IDENT_SE_LIMIT`]).
    fn determined_part(&self, x: &[f64]) -> Vec<f64> {
        if x.is_empty() || x.iter().all(|v| *v == 0.0) {
            return x.to_vec();
        }
        let (_, j) = self.residuals_jacobian(x);
        let svd = j.svd(false, true);
        let Some(vt) = svd.v_t else {
            return x.to_vec();
        };
        let smax = svd.singular_values.max();
        if !(smax.is_finite() && smax > 0.0) {
            return vec![0.0; x.len()];
        }
        // residuals normalised by their (inflated) noise: a direction's standard error
        // is 1 / σ_i
        let floor = (LM_REL_THRESHOLD * smax).max(1.0 / IDENT_SE_LIMIT);
        let xv = nalgebra::DVector::from_column_slice(x);
        let mut out = nalgebra::DVector::zeros(x.len());
        for (i, sv) in svd.singular_values.iter().enumerate() {
            if *sv > floor {
                let v = vt.row(i).transpose();
                out += &v * v.dot(&xv);
            }
        }
        out.iter().copied().collect()
    }

    /// The model at `x` as plain numbers.
    fn at(&self, x: &[f64]) -> SessionModels {
        let (qs, g) = self.models(x);
        SessionModels {
            p: core::array::from_fn(|k| qs.first().map_or(self.start.p[k], |q| q[k])),
            g,
            biases: qs.iter().map(|q| [q[9], q[10], q[11]]).collect(),
        }
    }
}

impl LeastSquares for PoseProblem<'_> {
    fn n_params(&self) -> usize {
        PoseProblem::n_params(self)
    }
    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        self.residuals_of(x)
    }
    fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        match x.len() {
            0..=3 => self.jacobian_n::<3>(x),
            4..=6 => self.jacobian_n::<6>(x),
            7..=12 => self.jacobian_n::<12>(x),
            13..=21 => self.jacobian_n::<21>(x),
            22..=30 => self.jacobian_n::<30>(x),
            _ => self.jacobian_n::<{ 18 + 3 * MAX_SESSIONS }>(x),
        }
    }
}

/// A family fitted to one or several sessions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FamilyFit {
    /// The family.
    pub family: Family,
    /// The fitted model.
    pub model: SessionModels,
    /// Each session's σ inflation (variance components) the fit ended with.
    pub inflation: Vec<Inflation>,
    /// The normalised residual RMS with the inflated σ's (about 1 when the inflation
    /// has converged).
    pub chi: f64,
    /// The normalised residual RMS with the noise floors' σ (1 = the sensor's noise).
    pub floor_chi: f64,
    /// The residuals' sum of squares.
    pub cost: f64,
    /// Residuals.
    pub n_residuals: usize,
    /// Unknowns.
    pub n_params: usize,
    /// LM iterations.
    pub iterations: usize,
    /// Residual evaluations (a Jacobian counts as one).
    pub evaluations: u64,
}

/// Which residual items (transitions, poses, turns, numbered in that order within the
/// session) a cross-validation fold leaves out of the fit: `held[i]` for item `i`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Fold {
    /// One flag per item: true when it is held out.
    pub held: Vec<bool>,
}

impl Fold {
    /// True when item `i` is held out.
    pub fn holds_out(&self, i: usize) -> bool {
        self.held.get(i).copied().unwrap_or(false)
    }
}

/// How [`fit_with`] fits: which fold it leaves out, and whether the σ inflation is
/// iterated or fixed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitControl {
    /// Leave this fold out.
    pub fold: Option<Fold>,
    /// Use these inflations (one per session) instead of iterating them.
    pub inflation: Option<Vec<Inflation>>,
}

/// Rounds of the variance-component iteration (fit, inflate each group by its scatter,
/// refit); it settles in two or three.
const INFLATION_ROUNDS: usize = 4;

/// Fit `family` to `sessions` by LM from `start` (`bounds` gives the scales of P and b),
/// re-weighting each group of residuals by its own scatter between fits (see
/// [`Inflation`]).
///
/// Panics if there are more than [`MAX_SESSIONS`] sessions or `start` has another number.
pub fn fit_family(
    sessions: &[&PoseObjective],
    family: Family,
    start: &SessionModels,
    bounds: &Bounds,
    mode: LmMode,
) -> FamilyFit {
    fit_with(
        sessions,
        family,
        start,
        bounds,
        mode,
        &FitControl::default(),
    )
}

/// [`fit_family`] under `control`: a fold left out, fixed inflations.
///
/// The unknowns are measured from the nominal P and G (with `start`'s biases), and LM
/// starts from `start` projected onto the directions the fitted data determine: along a
/// direction they do not, the fit stays nominal, whatever `start` holds there (a start
/// fitted to other data, or a global search's wandering, would otherwise carry into the
/// fit what these data never measured).
pub fn fit_with(
    sessions: &[&PoseObjective],
    family: Family,
    start: &SessionModels,
    bounds: &Bounds,
    mode: LmMode,
    control: &FitControl,
) -> FamilyFit {
    assert!(sessions.len() <= MAX_SESSIONS && start.biases.len() == sessions.len());
    let fixed = control.inflation.clone();
    let base = SessionModels {
        biases: start.biases.clone(),
        ..SessionModels::nominal(sessions.len())
    };
    let mut prob = PoseProblem {
        sessions,
        inflation: fixed
            .clone()
            .unwrap_or_else(|| vec![Inflation::default(); sessions.len()]),
        fold: control.fold.clone(),
        family,
        start: base.within(family),
        h_p: bounds.p_half,
        h_b: bounds.bias_half_rad_s,
    };
    let mut x = prob.x_of(&start.within(family));
    let (mut iterations, mut evaluations) = (0usize, 0u64);
    let rounds = if fixed.is_some() { 1 } else { INFLATION_ROUNDS };
    for round in 0..rounds {
        // what this round's weights do not determine goes back to nominal
        x = prob.determined_part(&x);
        evaluations += 1;
        let (xn, it, ev) = lm_run(&prob, mode, &x);
        x = xn;
        iterations += it;
        evaluations += ev;
        let model = prob.at(&x);
        let next: Vec<Inflation> = sessions
            .iter()
            .enumerate()
            .map(|(s, po)| po.group_rms(&model.q(s), &model.g).at_least_one())
            .collect();
        let settled = next.iter().zip(&prob.inflation).all(|(a, b)| {
            [
                (a.transitions, b.transitions),
                (a.statics, b.statics),
                (a.turns, b.turns),
            ]
            .iter()
            .all(|(u, v)| (u / v - 1.0).abs() < 0.1)
        });
        if settled || round + 1 == rounds {
            break;
        }
        prob.inflation = next;
    }
    finish_fit(&prob, &x, iterations, evaluations)
}

/// The fit's bookkeeping at `x` (where the last LM ended).
fn finish_fit(prob: &PoseProblem<'_>, x: &[f64], iterations: usize, evaluations: u64) -> FamilyFit {
    let np = prob.n_params();
    let r = prob.residuals_of(x);
    let cost: f64 = r.iter().map(|v| v * v).sum();
    let dof = r.len().saturating_sub(np).max(1);
    let model = prob.at(x);
    let floor: f64 = prob
        .sessions
        .iter()
        .enumerate()
        .map(|(s, po)| {
            po.residuals(&model.q(s), &model.g)
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
        })
        .sum();
    FamilyFit {
        family: prob.family,
        model,
        inflation: prob.inflation.clone(),
        chi: (cost / dof as f64).sqrt(),
        floor_chi: (floor / dof as f64).sqrt(),
        cost,
        n_residuals: r.len(),
        n_params: np,
        iterations,
        evaluations,
    }
}

/// One LM run of `prob` from `x0`; returns x, iterations, evaluations.
fn lm_run(prob: &PoseProblem<'_>, mode: LmMode, x0: &[f64]) -> (Vec<f64>, usize, u64) {
    let np = prob.n_params();
    if np == 0 {
        return (Vec::new(), 0, 1);
    }
    let regularisation = match mode {
        LmMode::Subspace => Regularisation::Subspace {
            rel_threshold: LM_REL_THRESHOLD,
            se_limit: Some(IDENT_SE_LIMIT),
        },
        LmMode::Prior => Regularisation::Prior {
            weight: 1e-2
                * (prob.sessions.iter().map(|p| p.n_residuals()).sum::<usize>() as f64).sqrt(),
            center: vec![0.0; np],
        },
    };
    let res = levenberg_marquardt(
        prob,
        x0,
        &LmOptions {
            regularisation,
            ..Default::default()
        },
    );
    (res.x, res.iterations, res.evaluations)
}

/// LM on one log's pose objective from `q_start` (and `g_start`, default 0): the 12
/// parameters, or the 21 with `lm.g_sensitivity`.
pub fn lm_poses(
    po: &PoseObjective,
    q_start: &[f64; NQ],
    g_start: Option<&[f64; NG]>,
    bounds: &Bounds,
    lm: &LmSettings,
) -> LmOutcome {
    let family = if lm.g_sensitivity {
        Family::FullG
    } else {
        Family::Full
    };
    let start = SessionModels {
        p: core::array::from_fn(|k| q_start[k]),
        g: g_start.copied().unwrap_or([0.0; NG]),
        biases: vec![[q_start[9], q_start[10], q_start[11]]],
    };
    let fit = fit_family(&[po], family, &start, bounds, lm.mode);
    LmOutcome {
        q: fit.model.q(0),
        att: [0.0; NNUIS],
        g: (lm.g_sensitivity || g_start.is_some()).then_some(fit.model.g),
        iterations: fit.iterations,
        evaluations: fit.evaluations,
        history: vec![0.5 * fit.cost],
    }
}

/// What the sessions determine about the paper's 12 parameters of the first session
/// (P and its bias) at `model`, with the g-sensitivity (when `with_g`) and the other
/// sessions' biases unknown too (projected out); and, with `with_g`, what they determine
/// about G with Q unknown too.
pub fn q_identifiability(
    sessions: &[&PoseObjective],
    model: &SessionModels,
    bounds: &Bounds,
    se_limit: f64,
    with_g: bool,
) -> (Identifiability, Option<Identifiability>) {
    let family = if with_g { Family::FullG } else { Family::Full };
    let prob = PoseProblem {
        sessions,
        inflation: vec![Inflation::default(); sessions.len()],
        fold: None,
        family,
        start: model.clone(),
        h_p: bounds.p_half,
        h_b: bounds.bias_half_rad_s,
    };
    let np = prob.n_params();
    let (r, j) = prob.residuals_jacobian(&vec![0.0; np]);
    let ng = if with_g { NG } else { 0 };
    // columns: P (9), G (ng), then 3 biases per session
    let q_cols: Vec<usize> = (0..9).chain(9 + ng..9 + ng + 3).collect();
    let g_cols: Vec<usize> = (9..9 + ng).collect();
    let other_bias: Vec<usize> = (9 + ng + 3..np).collect();
    let pick = |cols: &[usize]| DMatrix::from_fn(j.nrows(), cols.len(), |i, c| j[(i, cols[c])]);
    let mut jq = pick(&q_cols);
    let nuis: Vec<usize> = g_cols.iter().chain(&other_bias).copied().collect();
    project_out(&mut jq, &pick(&nuis));
    let h: Vec<f64> = (0..NQ)
        .map(|k| {
            if k < 9 {
                bounds.p_half
            } else {
                bounds.bias_half_rad_s
            }
        })
        .collect();
    let q_report = report(&r, &jq, &h, &Q_NAMES, se_limit, !nuis.is_empty());
    let g_report = with_g.then(|| {
        let mut jg = pick(&g_cols);
        let rest: Vec<usize> = q_cols.iter().chain(&other_bias).copied().collect();
        project_out(&mut jg, &pick(&rest));
        report(&r, &jg, &[G_SCALE; NG], &G_NAMES, se_limit, true)
    });
    (q_report, g_report)
}

/// The leverage of every residual (transitions, poses, turns of each session in turn;
/// 3 each) of `family` fitted at `model` with σ's inflated by `inflation`: the diagonal
/// of the hat matrix `J (JᵀJ)⁺ Jᵀ` (over the directions the data determine, singular
/// values above [`LM_REL_THRESHOLD`] of the largest). Their sum over a group is the number
/// of unknowns that group spends: `n_g - Σ h` is its residual degrees of freedom.
pub fn leverages(
    sessions: &[&PoseObjective],
    family: Family,
    model: &SessionModels,
    bounds: &Bounds,
    inflation: &[Inflation],
) -> Vec<f64> {
    let prob = PoseProblem {
        sessions,
        inflation: inflation.to_vec(),
        fold: None,
        family,
        start: model.clone(),
        h_p: bounds.p_half,
        h_b: bounds.bias_half_rad_s,
    };
    let np = prob.n_params();
    let (r, j) = prob.residuals_jacobian(&vec![0.0; np]);
    if np == 0 {
        return vec![0.0; r.len()];
    }
    let svd = j.svd(true, false);
    let Some(u) = svd.u else {
        return vec![0.0; r.len()];
    };
    let smax = svd.singular_values.max();
    (0..r.len())
        .map(|i| {
            svd.singular_values
                .iter()
                .enumerate()
                .filter(|(_, sv)| **sv > LM_REL_THRESHOLD * smax)
                .map(|(k, _)| u[(i, k)] * u[(i, k)])
                .sum()
        })
        .collect()
}

/// Where the information on what `family` adds over the nested `smaller` comes from:
/// the trace of `JᵀJ` over the added unknowns (P entries and G; the biases are shared),
/// summed over the residuals of each group of every session (transitions, poses,
/// turns), at `model` with σ's inflated by `inflation`.
pub fn information_by_group(
    sessions: &[&PoseObjective],
    family: Family,
    smaller: Family,
    model: &SessionModels,
    bounds: &Bounds,
    inflation: &[Inflation],
) -> [f64; 3] {
    let prob = PoseProblem {
        sessions,
        inflation: inflation.to_vec(),
        fold: None,
        family,
        start: model.clone(),
        h_p: bounds.p_half,
        h_b: bounds.bias_half_rad_s,
    };
    let np = prob.n_params();
    let mut info = [0.0; 3];
    if np == 0 {
        return info;
    }
    // the added columns: P entries the smaller family keeps fixed, then G if it adds G
    let pf = family.p_free();
    let mut cols: Vec<usize> = pf
        .iter()
        .enumerate()
        .filter(|(_, k)| !smaller.p_free().contains(k))
        .map(|(j, _)| j)
        .collect();
    if family.fits_g() && !smaller.fits_g() {
        cols.extend(pf.len()..pf.len() + NG);
    }
    let (_, j) = prob.residuals_jacobian(&vec![0.0; np]);
    let mut row = 0;
    for po in sessions {
        let (nt, np_, nu) = (po.transitions.len(), po.poses.len(), po.turns.len());
        for (g, n) in [(0, nt), (1, np_), (2, nu)] {
            for i in row..row + 3 * n {
                info[g] += cols.iter().map(|&c| j[(i, c)] * j[(i, c)]).sum::<f64>();
            }
            row += 3 * n;
        }
    }
    info
}

/// What one log's pose objective determines about Q at `q` (with G, when it is
/// fitted, unknown too).
pub fn pose_identifiability(
    po: &PoseObjective,
    q: &[f64; NQ],
    g: Option<&[f64; NG]>,
    bounds: &Bounds,
    fit_g: bool,
    se_limit: f64,
) -> Identifiability {
    let model = SessionModels {
        p: core::array::from_fn(|k| q[k]),
        g: g.copied().unwrap_or([0.0; NG]),
        biases: vec![[q[9], q[10], q[11]]],
    };
    q_identifiability(&[po], &model, bounds, se_limit, fit_g).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::{calibrate, CalibOptions, MethodKind, MethodSet};
    use crate::imu::ImuLog;
    use crate::objective::{Objective, PoseOptions, PoseSpan};
    use crate::sim::handheld::{simulate, HandheldParams};
    use nalgebra::Vector3;

    /// A hand-held session (exact clock, accelerometer corrected by the truth) and its
    /// pose objective from the truth's poses.
    fn session(seed: u64, g_sens: f64, scale_error: f64) -> (crate::sim::SimOutput, Objective) {
        let mut p = HandheldParams {
            poses: 24,
            ..Default::default()
        };
        p.tool.clock_jitter_ms = Some(0.0);
        p.tool.dropouts = Some(0);
        p.tool.g_sensitivity_deg_s_per_g = Some(g_sens);
        p.tool.gyro_scale_error = scale_error;
        let sim = simulate(&p, seed).unwrap();
        let c = sim.truth.consumer.clone().unwrap();
        let tk = c.accel_calibration();
        let b = Vector3::from(sim.truth.accel_bias_m_s2);
        let mut log: ImuLog = sim.log.clone();
        for a in &mut log.accel {
            let v = tk * (Vector3::from(*a) - b);
            *a = [v.x, v.y, v.z];
        }
        let idx = |t: f64| sim.true_t.partition_point(|&x| x < t);
        let poses: Vec<PoseSpan> = sim
            .truth
            .phases
            .iter()
            .filter(|ph| ph.kind == "static")
            .map(|ph| PoseSpan {
                start: idx(ph.t0_s + 0.3),
                end: idx(ph.t1_s - 0.3),
            })
            .collect();
        let obj = Objective::from_poses(&log, &poses, &[], &PoseOptions::default()).unwrap();
        (sim, obj)
    }

    #[test]
    fn lm_on_poses_recovers_p_b_and_g() {
        let (sim, obj) = session(7, 0.05, 0.0);
        let mut set = MethodSet::default();
        set.lm.g_sensitivity = true;
        let opts = CalibOptions {
            method: set.method(MethodKind::Lm),
            ..Default::default()
        };
        let cal = calibrate(&obj, &opts, None).unwrap();
        let (est, truth) = (cal.model.to_q(), sim.truth.model().to_q());
        for k in 0..9 {
            assert!(
                (est[k] - truth[k]).abs() < 2e-3,
                "P[{k}] {} vs {}",
                est[k],
                truth[k]
            );
        }
        for k in 9..12 {
            assert!(
                (est[k] - truth[k]).abs() < 0.01f64.to_radians(),
                "b[{k}] {} vs {} deg/s",
                est[k].to_degrees(),
                truth[k].to_degrees()
            );
        }
        let g = cal.model.g_vec();
        let gt = sim.truth.consumer.unwrap().g_sensitivity_rad_s_per_g;
        for k in 0..NG {
            let t = gt[k / 3][k % 3];
            assert!(
                (g[k] - t).abs() < 0.01f64.to_radians(),
                "G[{k}] {} vs {}",
                g[k],
                t
            );
        }
        // the report is of the paper's 12, with G unknown too: all determined here
        assert_eq!(cal.identifiability.singular_values.len(), 12);
        assert_eq!(cal.identifiability.identifiable, 12);
    }

    #[test]
    fn two_sessions_share_p_and_keep_their_biases() {
        let (sa, oa) = session(8, 0.0, 0.0);
        let (sb, ob) = session(9, 0.0, 0.0);
        let (pa, pb) = (oa.poses().unwrap(), ob.poses().unwrap());
        let start = SessionModels::nominal(2);
        let fit = fit_family(
            &[pa, pb],
            Family::Full,
            &start,
            &Bounds::default(),
            LmMode::Subspace,
        );
        let truth = sa.truth.model().to_q();
        for (k, (p, t)) in fit.model.p.iter().zip(&truth).enumerate() {
            assert!((p - t).abs() < 2e-3, "P[{k}]");
        }
        for (s, sim) in [&sa, &sb].iter().enumerate() {
            let b = sim.truth.bias_rad_s;
            for (c, (fb, tb)) in fit.model.biases[s].iter().zip(&b).enumerate() {
                assert!((fb - tb).abs() < 0.01f64.to_radians(), "session {s} b{c}");
            }
        }
        assert!(fit.chi < 2.0, "{}", fit.chi);
        // the bias-only family keeps P = I and fits worse
        let bias = fit_family(
            &[pa, pb],
            Family::Bias,
            &fit.model,
            &Bounds::default(),
            LmMode::Subspace,
        );
        assert_eq!(bias.model.p, start.p);
        assert!(bias.chi > fit.chi);
    }
}
