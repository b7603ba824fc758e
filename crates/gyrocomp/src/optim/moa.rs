//! MOA: the Meerkat Optimization Algorithm (Xian & Feng 2023, ESWA 120482), as
//! reconstructed in docs/algorithms.md (equations Eq1-Eq11 there).
//!
//! Box rule (Eq11, border check and rebirth): every coordinate of a candidate that lies
//! outside the box (or is not finite) is redrawn as in Eq1. docs/algorithms.md places Eq11 at
//! the end of the iteration; here it is applied to *every* candidate before it is
//! evaluated (safe moves, Eq7 trial points, Eq9 flights, Eq10 Levy moves), so that the
//! objective is never called outside the box. Eq1's N(0.5, 0.3) is truncated to [0, 1] by
//! redrawing, so Eq1 and Eq11 always land inside the box.
//!
//! Batching (synchronous reading, documented reordering): the sequential reading of
//! Algorithm 1 updates X_gb after every meerkat. Here one iteration is
//! 1. Eq2/Eq3 at the start; all safe moves (Eq4/Eq5) and all Eq7 emergency trial points
//!    are computed from the *start-of-iteration* state: X_gb is the best at the start of
//!    the iteration, and the partner X_j of Eq5 is its Eq2 copy;
//! 2. batch A: the Eq7 trial points of all emergency meerkats;
//! 3. Eq8 (accept the trial, its value is reused, not re-evaluated) or Eq6 + Eq9 (flee),
//!    in index order;
//! 4. batch B: all safe-moved and fled meerkats; X_gb updated;
//! 5. the Eq10 Levy move (one draw per iteration decides it), then batch C: the whole
//!    population (so that every position has a current value for the next Eq7 test);
//!    X_gb updated.
//!
//! Random numbers are drawn serially in program order (meerkat by meerkat, each use of
//! `rand` a fresh uniform scalar), so a seed fixes the run whatever the thread count.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

use super::core::{check_closed, check_pop, check_positive, Counted, ParamError};
use super::core::{Solver, State};
use super::problem::Problem;

/// MOA parameters, unchecked (see [`MoaParams::check`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MoaParams {
    /// Population N (default 50).
    pub pop: usize,
    /// Probability of the safe (sentry) branch (default 0.3).
    pub sentry: f64,
    /// Probability P of Eq4 within the safe branch, and of the Levy move (default 0.5).
    pub p: f64,
    /// Step scale r of Eq3 (default 1).
    pub r: f64,
    /// Levy exponent beta of Mantegna's method (default 1.5).
    pub levy_beta: f64,
}

impl Default for MoaParams {
    fn default() -> Self {
        Self {
            pop: 50,
            sentry: 0.3,
            p: 0.5,
            r: 1.0,
            levy_beta: 1.5,
        }
    }
}

impl MoaParams {
    /// Set the population size.
    pub fn with_pop(mut self, pop: usize) -> Self {
        self.pop = pop;
        self
    }

    /// Validate: `pop >= 2` (Eq5 needs a partner), sentry and P in [0, 1], r > 0,
    /// levy_beta in (0, 2).
    pub fn check(&self) -> Result<ValidMoaParams, ParamError> {
        check_moa_common(self)?;
        Ok(ValidMoaParams(*self))
    }
}

/// The checks shared by MOA and IMOA.
pub(crate) fn check_moa_common(p: &MoaParams) -> Result<(), ParamError> {
    check_pop(p.pop, 2)?;
    check_closed("sentry", p.sentry, 0.0, 1.0, "[0, 1]")?;
    check_closed("p", p.p, 0.0, 1.0, "[0, 1]")?;
    check_positive("r", p.r)?;
    if !(p.levy_beta.is_finite() && p.levy_beta > 0.0 && p.levy_beta < 2.0) {
        return Err(ParamError::OutOfRange {
            name: "levy_beta",
            value: p.levy_beta,
            range: "(0, 2)",
        });
    }
    Ok(())
}

/// MOA parameters that passed [`MoaParams::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidMoaParams(MoaParams);

impl ValidMoaParams {
    /// The validated values.
    pub fn params(&self) -> &MoaParams {
        &self.0
    }
}

/// Eq1 for one coordinate: `lb + (ub - lb) * z`, z ~ N(0.5, 0.3) redrawn until in [0, 1].
pub(crate) fn eq1_coord(rng: &mut ChaCha8Rng, lb: f64, ub: f64) -> f64 {
    let normal = Normal::new(0.5, 0.3).expect("valid normal");
    loop {
        let z: f64 = normal.sample(rng);
        if (0.0..=1.0).contains(&z) {
            return lb + (ub - lb) * z;
        }
    }
}

/// Eq1 for a whole point, dimension by dimension.
pub(crate) fn eq1_point(rng: &mut ChaCha8Rng, lb: &[f64], ub: &[f64]) -> Vec<f64> {
    lb.iter()
        .zip(ub)
        .map(|(&l, &u)| eq1_coord(rng, l, u))
        .collect()
}

/// Eq11 border check and rebirth: each coordinate outside [lb, ub] (or NaN) is redrawn
/// as in Eq1; coordinates inside are kept.
pub(crate) fn rebirth(rng: &mut ChaCha8Rng, x: &mut [f64], lb: &[f64], ub: &[f64]) {
    for k in 0..x.len() {
        if !(lb[k]..=ub[k]).contains(&x[k]) {
            x[k] = eq1_coord(rng, lb[k], ub[k]);
        }
    }
}

/// A random partner j != i, uniform over the other N - 1 meerkats.
pub(crate) fn partner(rng: &mut ChaCha8Rng, i: usize, n: usize) -> usize {
    let j = rng.gen_range(0..n - 1);
    if j >= i {
        j + 1
    } else {
        j
    }
}

/// Mantegna's sigma_u = [Gamma(1+b) sin(pi b/2) / (Gamma((1+b)/2) b 2^((b-1)/2))]^(1/b).
pub fn levy_sigma(beta: f64) -> f64 {
    let num = libm::tgamma(1.0 + beta) * (std::f64::consts::PI * beta / 2.0).sin();
    let den = libm::tgamma((1.0 + beta) / 2.0) * beta * 2f64.powf((beta - 1.0) / 2.0);
    (num / den).powf(1.0 / beta)
}

/// Levy(D) by Mantegna's method: per dimension u ~ N(0, sigma_u) then v ~ N(0, 1),
/// Levy = u / |v|^(1/beta).
pub(crate) fn levy(rng: &mut ChaCha8Rng, d: usize, beta: f64, sigma_u: f64) -> Vec<f64> {
    (0..d)
        .map(|_| {
            let u: f64 = sigma_u * Distribution::<f64>::sample(&StandardNormal, rng);
            let v: f64 = StandardNormal.sample(rng);
            u / v.abs().powf(1.0 / beta)
        })
        .collect()
}

/// Eq10 Levy move, with its one per-iteration draw: if `rand < P`, for every meerkat
/// `X_i = X_i + (2 rand - 1) * (X_i + rand * Levy(D)) * step` (the two scalars then the
/// Levy vector), followed by the Eq11 rebirth. Returns whether the move happened.
pub(crate) fn eq10_levy_phase(
    rng: &mut ChaCha8Rng,
    population: &mut [Vec<f64>],
    step: f64,
    params: &MoaParams,
    lb: &[f64],
    ub: &[f64],
) -> bool {
    if rng.gen::<f64>() >= params.p {
        return false;
    }
    let sigma = levy_sigma(params.levy_beta);
    for x in population.iter_mut() {
        let a: f64 = rng.gen();
        let b: f64 = rng.gen();
        let l = levy(rng, x.len(), params.levy_beta, sigma);
        for k in 0..x.len() {
            x[k] += (2.0 * a - 1.0) * (x[k] + b * l[k]) * step;
        }
        rebirth(rng, x, lb, ub);
    }
    true
}

/// Eq1 initial population of `n` meerkats (meerkat by meerkat, dimension by dimension).
pub(crate) fn eq1_population(
    rng: &mut ChaCha8Rng,
    n: usize,
    lb: &[f64],
    ub: &[f64],
) -> Vec<Vec<f64>> {
    (0..n).map(|_| eq1_point(rng, lb, ub)).collect()
}

/// The MOA solver.
#[derive(Debug, Clone)]
pub struct Moa {
    params: MoaParams,
}

impl Moa {
    /// A solver with validated parameters.
    pub fn new(params: ValidMoaParams) -> Self {
        Self { params: params.0 }
    }
}

impl<P: Problem + ?Sized> Solver<P> for Moa {
    fn name(&self) -> &'static str {
        "moa"
    }

    /// Eq1: X_i = lb + (ub - lb) * N(0.5, 0.3) per dimension; evaluate; X_gb = best.
    fn init(&mut self, problem: &Counted<P>, max_iters: u64, rng: &mut ChaCha8Rng) -> State {
        let xs = eq1_population(rng, self.params.pop, problem.lower(), problem.upper());
        let f = problem.eval_values(&xs);
        State::new(xs, f, max_iters)
    }

    /// One MOA iteration t (see the module doc for the batching):
    /// - Eq2 `direct_i = X_i` (copy at the start of the iteration);
    /// - Eq3 `step = (1 - t/T) * r`;
    /// - safe branch (`rand < sentry`): Eq4 `X_i = X_i + step * direct_i` if `rand < P`,
    ///   else Eq5 `X_i = X_i + step * (X_j - (rand + 0.5) * X_i)`, j != i uniform, X_j
    ///   its Eq2 copy;
    /// - emergency branch: Eq7 `X_em = X_i + (2 rand X_gb - X_i)`; Eq8 `X_i = X_em` if
    ///   `f(X_em) < f(X_i)` (the only greedy move), else Eq6 `div = rand + 0.1` and Eq9
    ///   `X_i = div * X_i - (2 rand X_gb - X_i)` (flee), X_gb the start-of-iteration best;
    /// - Eq10 Levy move of the whole population with probability P (one draw);
    /// - Eq11 rebirth of every candidate before its evaluation.
    fn next_iter(&mut self, problem: &Counted<P>, mut state: State, rng: &mut ChaCha8Rng) -> State {
        let prm = self.params;
        let (lb, ub) = (problem.lower(), problem.upper());
        let n = state.population.len();
        // Eq2 / Eq3
        let direct = state.population.clone();
        let step = (1.0 - state.progress()) * prm.r;
        let gb = state.best_x.clone();

        let mut moved: Vec<usize> = Vec::with_capacity(n);
        let mut emergency: Vec<usize> = Vec::new();
        let mut trials: Vec<Vec<f64>> = Vec::new();
        for i in 0..n {
            if rng.gen::<f64>() < prm.sentry {
                let x = &mut state.population[i];
                if rng.gen::<f64>() < prm.p {
                    // Eq4: hunting
                    for k in 0..x.len() {
                        x[k] += step * direct[i][k];
                    }
                } else {
                    // Eq5: foraging with a random partner
                    let j = partner(rng, i, n);
                    let a: f64 = rng.gen();
                    for k in 0..x.len() {
                        x[k] += step * (direct[j][k] - (a + 0.5) * x[k]);
                    }
                }
                rebirth(rng, x, lb, ub);
                moved.push(i);
            } else {
                // Eq7: emergency trial point
                let x = &state.population[i];
                let a: f64 = rng.gen();
                let mut em: Vec<f64> = (0..x.len())
                    .map(|k| x[k] + (2.0 * a * gb[k] - x[k]))
                    .collect();
                rebirth(rng, &mut em, lb, ub);
                trials.push(em);
                emergency.push(i);
            }
        }
        // batch A
        let f_trial = problem.eval_values(&trials);
        for (e, (&i, em)) in emergency.iter().zip(trials).enumerate() {
            if f_trial[e] < state.fitness[i] {
                // Eq8: accept (value reused)
                state.population[i] = em;
                state.fitness[i] = f_trial[e];
            } else {
                // Eq6 / Eq9: flee
                let div = rng.gen::<f64>() + 0.1;
                let a: f64 = rng.gen();
                let x = &mut state.population[i];
                for k in 0..x.len() {
                    x[k] = div * x[k] - (2.0 * a * gb[k] - x[k]);
                }
                rebirth(rng, x, lb, ub);
                moved.push(i);
            }
        }
        // batch B
        moved.sort_unstable();
        evaluate_subset(problem, &mut state, &moved);
        state.update_best();
        // Eq10 + Eq11, batch C
        if eq10_levy_phase(rng, &mut state.population, step, &prm, lb, ub) {
            state.fitness = problem.eval_values(&state.population);
            state.update_best();
        }
        state
    }
}

/// Evaluate the members `idx` of the population in one batch and store their values.
pub(crate) fn evaluate_subset<P: Problem + ?Sized>(
    problem: &Counted<P>,
    state: &mut State,
    idx: &[usize],
) {
    let xs: Vec<Vec<f64>> = idx.iter().map(|&i| state.population[i].clone()).collect();
    let f = problem.eval_values(&xs);
    for (&i, v) in idx.iter().zip(f) {
        state.fitness[i] = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn defaults_are_the_documented_ones() {
        let p = MoaParams::default();
        assert_eq!(p.pop, 50);
        assert_eq!((p.sentry, p.p, p.r, p.levy_beta), (0.3, 0.5, 1.0, 1.5));
        assert!(p.check().is_ok());
    }

    #[test]
    fn invalid_values_are_rejected() {
        assert!(matches!(
            MoaParams::default().with_pop(1).check(),
            Err(ParamError::Population { min: 2, got: 1 })
        ));
        for bad in [
            MoaParams {
                sentry: 1.1,
                ..Default::default()
            },
            MoaParams {
                p: -0.5,
                ..Default::default()
            },
            MoaParams {
                r: 0.0,
                ..Default::default()
            },
            MoaParams {
                levy_beta: 2.0,
                ..Default::default()
            },
            MoaParams {
                levy_beta: f64::NAN,
                ..Default::default()
            },
        ] {
            assert!(matches!(bad.check(), Err(ParamError::OutOfRange { .. })));
        }
    }

    #[test]
    fn mantegna_sigma_for_beta_1_5() {
        // Standard value used in cuckoo search, beta = 1.5.
        assert!((levy_sigma(1.5) - 0.696_574_502_557_208_7).abs() < 1e-12);
    }

    #[test]
    fn eq1_and_rebirth_stay_in_the_box() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (lb, ub) = ([2.0, -1.0], [3.0, 5.0]);
        for _ in 0..1000 {
            let x = eq1_point(&mut rng, &lb, &ub);
            assert!(x
                .iter()
                .zip(&lb)
                .zip(&ub)
                .all(|((v, l), u)| v >= l && v <= u));
        }
        let mut x = vec![2.5, 7.0];
        rebirth(&mut rng, &mut x, &lb, &ub);
        assert_eq!(x[0], 2.5);
        assert!((-1.0..=5.0).contains(&x[1]));
        let mut x = vec![f64::NAN, f64::NEG_INFINITY];
        rebirth(&mut rng, &mut x, &lb, &ub);
        assert!((2.0..=3.0).contains(&x[0]) && (-1.0..=5.0).contains(&x[1]));
    }

    #[test]
    fn partner_is_never_self() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut seen = [false; 4];
        for _ in 0..200 {
            let j = partner(&mut rng, 2, 4);
            assert_ne!(j, 2);
            seen[j] = true;
        }
        assert_eq!(seen, [true, true, false, true]);
    }
}
