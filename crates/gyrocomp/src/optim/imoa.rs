//! IMOA: the seed paper's improved MOA (Li & Yang, section 2, paper eqs. 6-12), as fixed
//! in docs/algorithms.md. It is MOA (see [`super::moa`]) with three moves replaced:
//! - MOA Eq4 -> paper eq. 6, guided spiral global update;
//! - MOA Eq5 -> paper eqs. 7-10, dimension-by-dimension reward exchange (eq. 8 the
//!   reference estimate Q_ref);
//! - MOA Eq9 -> paper eqs. 11-12, whole-route local migration.
//!
//! Everything else is MOA's: Eq1 initialisation, Eq2 copy, Eq3 step, the sentry split,
//! the Eq7/Eq8 greedy emergency move, the Eq10 Levy move and the Eq11 rebirth, which is
//! the box rule here too (applied to every candidate before it is evaluated; the reward
//! step's substituted candidates are inside the box by construction).
//!
//! Batching (synchronous reading, as for MOA): within an iteration all decisions are
//! taken from the start-of-iteration state, X_gb is the best at the start of the
//! iteration and partners are their Eq2 copies. Per iteration:
//! 1. in meerkat order: sentry draw; eq. 6 moves are made at once; eq. 7 partners are
//!    drawn; Eq7 trial points are computed;
//! 2. batch A, ONE call: the D substituted candidates `Q_ref with dimension k replaced by
//!    X_mk` for every meerkat m that takes part in a reward exchange (as i or as partner
//!    j), each meerkat's D values computed once per iteration and reused (cached), then
//!    all Eq7 trial points. All of them count as evaluations;
//! 3. in meerkat order: eq. 7 reward moves, Eq8 acceptances (value reused) or eq. 11
//!    migrations;
//! 4. batch B: every moved meerkat; X_gb updated;
//! 5. Eq10 Levy move with probability P, then batch C: the whole population.
//!
//! The guidance factor beta_i of eq. 6 (form [`Eq6Form::Working`]) is the problem's
//! native quality of member i when `Problem::eval_batch` provides it (returns `true`),
//! clamped to [0, 1], else a rank-based quality: best member 1, worst 0, linear in rank
//! (ties broken by index).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::core::{check_closed, Counted, ParamError, Solver, State};
use super::moa::MoaParams;
use super::moa::{check_moa_common, eq10_levy_phase, eq1_population, partner, rebirth};
use super::problem::Problem;

/// Which guidance factor beta eq. 6 uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Eq6Form {
    /// beta_i = native quality of candidate i (gyro: mean cos of the gravity angles), else
    /// rank-based; the reading that keeps the paper's stated intent (docs/algorithms.md).
    #[default]
    Working,
    /// beta as printed, `|g_b| / |g_hat_b|`: for a rotation-propagated gravity vector this
    /// ratio does not depend on the candidate; it is the constant `printed_beta` (default
    /// 1, equal moduli), the same for every meerkat.
    Printed,
}

crate::choice::choices!(Eq6Form {
    Working => "working", "(1-β)² e^β cos(2π a) + β X_gb with β = mean cos θ (the stated intent)";
    Printed => "printed", "as printed: β = |g_b| / |ĝ_b|, which is 1 for every candidate";
});

/// IMOA parameters, unchecked (see [`ImoaParams::check`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImoaParams {
    /// Population N (default 50).
    pub pop: usize,
    /// Probability of the safe (sentry) branch (default 0.3).
    pub sentry: f64,
    /// Probability P of eq. 6 within the safe branch, and of the Levy move (default 0.5).
    pub p: f64,
    /// Step scale r of MOA Eq3 (default 1).
    pub r: f64,
    /// Levy exponent beta of Mantegna's method (default 1.5).
    pub levy_beta: f64,
    /// The eq. 6 guidance factor form (default [`Eq6Form::Working`]).
    pub eq6: Eq6Form,
    /// The constant beta of [`Eq6Form::Printed`], in [0, 1] (default 1).
    pub printed_beta: f64,
}

impl Default for ImoaParams {
    fn default() -> Self {
        let m = MoaParams::default();
        Self {
            pop: m.pop,
            sentry: m.sentry,
            p: m.p,
            r: m.r,
            levy_beta: m.levy_beta,
            eq6: Eq6Form::Working,
            printed_beta: 1.0,
        }
    }
}

impl ImoaParams {
    /// Set the population size.
    pub fn with_pop(mut self, pop: usize) -> Self {
        self.pop = pop;
        self
    }

    /// Set the eq. 6 form.
    pub fn with_eq6(mut self, eq6: Eq6Form) -> Self {
        self.eq6 = eq6;
        self
    }

    /// The MOA part of the parameters.
    pub fn moa(&self) -> MoaParams {
        MoaParams {
            pop: self.pop,
            sentry: self.sentry,
            p: self.p,
            r: self.r,
            levy_beta: self.levy_beta,
        }
    }

    /// Validate: the MOA checks plus `printed_beta` in [0, 1].
    pub fn check(&self) -> Result<ValidImoaParams, ParamError> {
        check_moa_common(&self.moa())?;
        check_closed("printed_beta", self.printed_beta, 0.0, 1.0, "[0, 1]")?;
        Ok(ValidImoaParams(*self))
    }
}

/// IMOA parameters that passed [`ImoaParams::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidImoaParams(ImoaParams);

impl ValidImoaParams {
    /// The validated values.
    pub fn params(&self) -> &ImoaParams {
        &self.0
    }
}

/// The IMOA solver; holds the members' native qualities and the fixed reference estimate.
#[derive(Debug, Clone)]
pub struct Imoa {
    params: ImoaParams,
    quality: Vec<f64>,
    has_quality: Vec<bool>,
    reference: Option<Vec<f64>>,
}

/// Rank-based quality in [0, 1]: best 1, worst 0, linear in rank, ties by index.
pub fn rank_quality(fitness: &[f64]) -> Vec<f64> {
    let n = fitness.len();
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]).then(a.cmp(&b)));
    let mut q = vec![1.0; n];
    if n > 1 {
        for (rank, &i) in idx.iter().enumerate() {
            q[i] = 1.0 - rank as f64 / (n - 1) as f64;
        }
    }
    q
}

/// Paper eqs. 9-10: `tau_ik = 1 if F(X_ik) <= F(X_jk) else 0`, likewise tau_jk;
/// returns `(T_i, T_j)`, the sums over k.
pub(crate) fn reward_scores(f_i: &[f64], f_j: &[f64]) -> (usize, usize) {
    let ti = f_i.iter().zip(f_j).filter(|(a, b)| a <= b).count();
    let tj = f_i.iter().zip(f_j).filter(|(a, b)| b <= a).count();
    (ti, tj)
}

/// Paper eq. 7 weights `(T_i/(T_i+T_j), T_j/(T_i+T_j))`, or (1/2, 1/2) if T_i + T_j = 0.
pub(crate) fn reward_weights(ti: usize, tj: usize) -> (f64, f64) {
    if ti + tj == 0 {
        (0.5, 0.5)
    } else {
        let s = (ti + tj) as f64;
        (ti as f64 / s, tj as f64 / s)
    }
}

/// What meerkat i does this iteration, decided in phase 1.
enum Plan {
    /// Moved by eq. 6 already.
    Spiral,
    /// Reward exchange (eq. 7) with partner j.
    Reward(usize),
    /// Emergency: Eq7 trial point number `trial` of batch A.
    Emergency(usize),
}

/// The start-of-iteration values every move of an IMOA iteration reads.
struct Moves<'a> {
    /// The box's lower bounds.
    lb: &'a [f64],
    /// The box's upper bounds.
    ub: &'a [f64],
    /// The dimension D.
    d: usize,
    /// MOA Eq2 `direct_i = X_i`.
    direct: Vec<Vec<f64>>,
    /// MOA Eq3 `step = (1 - t/T) * r`.
    step: f64,
    /// The iteration fraction t/T.
    frac: f64,
    /// X_gb, the best at the start of the iteration.
    gb: Vec<f64>,
}

/// Phase 1's outcome: each meerkat's plan, the Eq7 trial points, the meerkats moved so
/// far, and which meerkats' substituted candidates batch A evaluates.
struct Decisions {
    plans: Vec<Plan>,
    trials: Vec<Vec<f64>>,
    moved: Vec<usize>,
    needs_f: Vec<bool>,
}

/// Batch A evaluated: its candidates, where each meerkat's D substituted candidates
/// start (`usize::MAX`: none), where the Eq7 trial points start, values and qualities.
struct BatchA {
    batch: Vec<Vec<f64>>,
    offset: Vec<usize>,
    trial_start: usize,
    f: Vec<f64>,
    q: Option<Vec<f64>>,
}

/// Paper eq. 6 (guided spiral) on `x` with guidance factor `b`, then the rebirth.
fn eq6_spiral(rng: &mut ChaCha8Rng, x: &mut [f64], b: f64, mv: &Moves) {
    let a1: f64 = rng.gen();
    let spiral = (1.0 - b).powi(2) * b.exp() * (2.0 * std::f64::consts::PI * a1).cos();
    let gb = &mv.gb;
    for k in 0..mv.d {
        x[k] += mv.step * (spiral + b * gb[k]);
    }
    rebirth(rng, x, mv.lb, mv.ub);
}

/// MOA Eq7's trial point of `x` (rebirth applied).
fn eq7_trial(rng: &mut ChaCha8Rng, x: &[f64], mv: &Moves) -> Vec<f64> {
    let a: f64 = rng.gen();
    let mut em: Vec<f64> = (0..mv.d)
        .map(|k| x[k] + (2.0 * a * mv.gb[k] - x[k]))
        .collect();
    rebirth(rng, &mut em, mv.lb, mv.ub);
    em
}

/// Paper eq. 7 on `x` towards partner `j` with the eqs. 9-10 weights `w`, then the
/// rebirth.
fn eq7_reward(rng: &mut ChaCha8Rng, x: &mut [f64], j: usize, w: (f64, f64), mv: &Moves) {
    let (wi, wj) = w;
    let xj = &mv.direct[j];
    for k in 0..mv.d {
        x[k] += mv.step * (wj * xj[k] - wi * x[k]);
    }
    rebirth(rng, x, mv.lb, mv.ub);
}

/// Paper eqs. 11-12 (whole-route local migration) on `x`, then the rebirth.
fn eq11_migrate(rng: &mut ChaCha8Rng, x: &mut [f64], mv: &Moves) {
    let gb = &mv.gb;
    let div = x
        .iter()
        .zip(gb)
        .map(|(v, g)| (v - g) * (v - g))
        .sum::<f64>()
        .sqrt();
    let route = 1.0 - (2.0 * mv.frac).sin();
    let r: f64 = rng.gen();
    for k in 0..mv.d {
        x[k] = route * div * x[k] - (2.0 * r * gb[k] - x[k]);
    }
    rebirth(rng, x, mv.lb, mv.ub);
}

/// Batch A (paper eqs. 8-10): for every meerkat that `needs_f`, the D candidates
/// `q_ref` with dimension k replaced by its `direct` value, then the Eq7 `trials`, all
/// evaluated in one call.
fn eval_batch_a<P: Problem + ?Sized>(
    problem: &Counted<P>,
    q_ref: &[f64],
    direct: &[Vec<f64>],
    needs_f: &[bool],
    trials: Vec<Vec<f64>>,
) -> BatchA {
    let n = needs_f.len();
    let d = problem.dim();
    let mut offset = vec![usize::MAX; n];
    let mut batch: Vec<Vec<f64>> = Vec::new();
    for m in (0..n).filter(|&m| needs_f[m]) {
        offset[m] = batch.len();
        for k in 0..d {
            let mut c = q_ref.to_vec();
            c[k] = direct[m][k];
            batch.push(c);
        }
    }
    let trial_start = batch.len();
    batch.extend(trials);
    let (f, q) = problem.eval_with_quality(&batch);
    BatchA {
        batch,
        offset,
        trial_start,
        f,
        q,
    }
}

impl Imoa {
    /// A solver with validated parameters.
    pub fn new(params: ValidImoaParams) -> Self {
        Self {
            params: params.0,
            quality: Vec::new(),
            has_quality: Vec::new(),
            reference: None,
        }
    }

    /// Evaluate the members `idx` in one batch, storing values and qualities.
    fn evaluate_members<P: Problem + ?Sized>(
        &mut self,
        problem: &Counted<P>,
        state: &mut State,
        idx: &[usize],
    ) {
        let xs: Vec<Vec<f64>> = idx.iter().map(|&i| state.population[i].clone()).collect();
        let (f, q) = problem.eval_with_quality(&xs);
        for (n, &i) in idx.iter().enumerate() {
            state.fitness[i] = f[n];
            self.set_quality(i, q.as_ref().map(|q| q[n]));
        }
    }

    fn set_quality(&mut self, i: usize, q: Option<f64>) {
        match q {
            Some(v) => {
                self.quality[i] = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
                self.has_quality[i] = true;
            }
            None => self.has_quality[i] = false,
        }
    }

    /// The eq. 6 guidance factors beta_i of the current population.
    fn betas(&self, fitness: &[f64]) -> Vec<f64> {
        match self.params.eq6 {
            Eq6Form::Printed => vec![self.params.printed_beta; fitness.len()],
            Eq6Form::Working if self.has_quality.iter().all(|&h| h) => self.quality.clone(),
            Eq6Form::Working => rank_quality(fitness),
        }
    }

    /// Phase 1, in meerkat order: the sentry draw, eq. 6 moves made at once, eq. 7
    /// partners drawn, Eq7 trial points computed.
    fn decide(&self, state: &mut State, mv: &Moves, rng: &mut ChaCha8Rng) -> Decisions {
        let prm = self.params;
        let n = state.population.len();
        let beta = self.betas(&state.fitness);
        let mut plans: Vec<Plan> = Vec::with_capacity(n);
        let mut trials: Vec<Vec<f64>> = Vec::new();
        let mut moved: Vec<usize> = Vec::with_capacity(n);
        let mut needs_f = vec![false; n];
        for i in 0..n {
            if rng.gen::<f64>() < prm.sentry {
                if rng.gen::<f64>() < prm.p {
                    // paper eq. 6
                    eq6_spiral(rng, &mut state.population[i], beta[i], mv);
                    moved.push(i);
                    plans.push(Plan::Spiral);
                } else {
                    let j = partner(rng, i, n);
                    needs_f[i] = true;
                    needs_f[j] = true;
                    plans.push(Plan::Reward(j));
                }
            } else {
                // MOA Eq7
                let em = eq7_trial(rng, &state.population[i], mv);
                plans.push(Plan::Emergency(trials.len()));
                trials.push(em);
            }
        }
        Decisions {
            plans,
            trials,
            moved,
            needs_f,
        }
    }

    /// Phase 2, in meerkat order: eq. 7 reward moves, Eq8 acceptances (batch A's value
    /// and quality reused) or eq. 11 migrations; the meerkats moved are added to `moved`.
    fn reward_or_migrate(
        &mut self,
        state: &mut State,
        mv: &Moves,
        plans: &[Plan],
        a: &BatchA,
        moved: &mut Vec<usize>,
        rng: &mut ChaCha8Rng,
    ) {
        let d = mv.d;
        for (i, plan) in plans.iter().enumerate() {
            match *plan {
                Plan::Spiral => {}
                Plan::Reward(j) => {
                    let f_i = &a.f[a.offset[i]..a.offset[i] + d];
                    let f_j = &a.f[a.offset[j]..a.offset[j] + d];
                    let (ti, tj) = reward_scores(f_i, f_j); // eqs. 9-10
                    let w = reward_weights(ti, tj);
                    eq7_reward(rng, &mut state.population[i], j, w, mv); // eq. 7
                    moved.push(i);
                }
                Plan::Emergency(e) => {
                    let k = a.trial_start + e;
                    if a.f[k] < state.fitness[i] {
                        // MOA Eq8 (value and quality reused)
                        state.population[i].clone_from(&a.batch[k]);
                        state.fitness[i] = a.f[k];
                        self.set_quality(i, a.q.as_ref().map(|q| q[k]));
                    } else {
                        // paper eqs. 11-12
                        eq11_migrate(rng, &mut state.population[i], mv);
                        moved.push(i);
                    }
                }
            }
        }
    }
}

impl<P: Problem + ?Sized> Solver<P> for Imoa {
    fn name(&self) -> &'static str {
        "imoa"
    }

    /// MOA Eq1 initialisation (one batch, with qualities); fixes Q_ref = the problem's
    /// reference estimate (paper eq. 8) clamped to the box, if it has one.
    fn init(&mut self, problem: &Counted<P>, max_iters: u64, rng: &mut ChaCha8Rng) -> State {
        let (lb, ub) = (problem.lower(), problem.upper());
        self.reference = problem.reference().map(|q| {
            assert_eq!(q.len(), problem.dim(), "reference of the wrong dimension");
            q.iter()
                .enumerate()
                .map(|(k, v)| v.clamp(lb[k], ub[k]))
                .collect()
        });
        let n = self.params.pop;
        let xs = eq1_population(rng, n, lb, ub);
        self.quality = vec![0.0; n];
        self.has_quality = vec![false; n];
        let mut state = State::new(xs, vec![f64::INFINITY; n], max_iters);
        let all: Vec<usize> = (0..n).collect();
        self.evaluate_members(problem, &mut state, &all);
        state.best_f = f64::INFINITY;
        state.update_best();
        state
    }

    /// One IMOA iteration t (see the module doc for the batching):
    /// - MOA Eq2 `direct_i = X_i`, Eq3 `step = (1 - t/T) * r`;
    /// - safe branch (`rand < sentry`), with `rand < P`, paper eq. 6 (guided spiral):
    ///   `X_i = X_i + step * [(1 - beta_i)^2 e^beta_i cos(2 pi a1) + beta_i X_gb]`,
    ///   a1 = rand (the printed `(1 - beta)_2` read as a square), the scalar term added
    ///   to every coordinate;
    /// - safe branch otherwise, paper eqs. 7-10 (reward exchange) with a random partner
    ///   j != i: `F(X_ik) = f(Q_ref with dimension k replaced by X_ik)`, Q_ref = paper
    ///   eq. 8's estimate (`Problem::reference`) if any, else X_gb; eq. 10 `tau_ik = 1 if
    ///   F(X_ik) <= F(X_jk)`, eq. 9 `T_i = sum_k tau_ik` (likewise T_j), eq. 7
    ///   `X_i = X_i + step * (T_j/(T_i+T_j) X_j - T_i/(T_i+T_j) X_i)` (1/2, 1/2 if the
    ///   sum is 0);
    /// - emergency branch: MOA Eq7 trial, Eq8 greedy acceptance, else paper eq. 11
    ///   (whole-route local migration)
    ///   `X_i = [1 - sin(2t/T)] * div * X_i - (2 rand X_gb - X_i)` with eq. 12
    ///   `div = sqrt(sum_k (X_ik - X_gb,k)^2)` (Euclidean distance to the best so far)
    ///   and t/T the iteration fraction (sin of radians);
    /// - MOA Eq10 Levy move with probability P; MOA Eq11 rebirth before evaluation.
    fn next_iter(&mut self, problem: &Counted<P>, mut state: State, rng: &mut ChaCha8Rng) -> State {
        let prm = self.params;
        let (lb, ub) = (problem.lower(), problem.upper());
        let n = state.population.len();
        let frac = state.progress();
        let mv = Moves {
            lb,
            ub,
            d: problem.dim(),
            direct: state.population.clone(), // MOA Eq2
            step: (1.0 - frac) * prm.r,       // MOA Eq3
            frac,
            gb: state.best_x.clone(),
        };
        let q_ref = self.reference.clone().unwrap_or_else(|| mv.gb.clone()); // eq. 8

        // Phase 1: decisions, eq. 6 moves, Eq7 trial points.
        let Decisions {
            plans,
            trials,
            mut moved,
            needs_f,
        } = self.decide(&mut state, &mv, rng);

        // Batch A: substituted candidates (paper eqs. 8-10), then Eq7 trial points.
        let a = eval_batch_a(problem, &q_ref, &mv.direct, &needs_f, trials);

        // Phase 2: reward moves, Eq8 or eq. 11, in meerkat order.
        self.reward_or_migrate(&mut state, &mv, &plans, &a, &mut moved, rng);

        // Batch B.
        moved.sort_unstable();
        self.evaluate_members(problem, &mut state, &moved);
        state.update_best();

        // MOA Eq10 + Eq11, batch C.
        if eq10_levy_phase(rng, &mut state.population, mv.step, &prm.moa(), lb, ub) {
            let all: Vec<usize> = (0..n).collect();
            self.evaluate_members(problem, &mut state, &all);
            state.update_best();
        }
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_documented_ones() {
        let p = ImoaParams::default();
        assert_eq!(p.pop, 50);
        assert_eq!((p.sentry, p.p, p.r, p.levy_beta), (0.3, 0.5, 1.0, 1.5));
        assert_eq!(p.eq6, Eq6Form::Working);
        assert_eq!(p.printed_beta, 1.0);
        assert!(p.check().is_ok());
        assert!(p.with_eq6(Eq6Form::Printed).check().is_ok());
    }

    #[test]
    fn invalid_values_are_rejected() {
        assert!(matches!(
            ImoaParams::default().with_pop(0).check(),
            Err(ParamError::Population { min: 2, got: 0 })
        ));
        for bad in [
            ImoaParams {
                printed_beta: 1.5,
                ..Default::default()
            },
            ImoaParams {
                sentry: f64::NAN,
                ..Default::default()
            },
            ImoaParams {
                r: -1.0,
                ..Default::default()
            },
            ImoaParams {
                levy_beta: 0.0,
                ..Default::default()
            },
        ] {
            assert!(matches!(bad.check(), Err(ParamError::OutOfRange { .. })));
        }
    }

    #[test]
    fn rank_quality_best_one_worst_zero() {
        assert_eq!(rank_quality(&[3.0, 1.0, 2.0]), vec![0.0, 1.0, 0.5]);
        assert_eq!(rank_quality(&[5.0]), vec![1.0]);
        // ties broken by index
        assert_eq!(rank_quality(&[1.0, 1.0]), vec![1.0, 0.0]);
    }

    #[test]
    fn reward_scores_and_weights() {
        let (ti, tj) = reward_scores(&[1.0, 5.0, 2.0, 3.0], &[2.0, 4.0, 2.0, 9.0]);
        assert_eq!((ti, tj), (3, 2)); // the tie at k = 2 scores for both
        assert_eq!(reward_weights(3, 1), (0.75, 0.25));
        assert_eq!(reward_weights(0, 0), (0.5, 0.5));
        assert_eq!(reward_scores(&[], &[]), (0, 0));
    }
}
