//! The optimiser framework (argmin style): an evaluation-counting problem wrapper, the
//! solver state, the [`Solver`] trait, termination criteria and the [`run`] loop.
//!
//! Reproducibility contract (docs/algorithms.md): a solver draws all its random numbers
//! serially from one `ChaCha8Rng` seeded with the run's seed, in a fixed program order,
//! and evaluates candidates in batches through [`Problem::eval_batch`]. Because a
//! problem's batch evaluation is a pure function of its inputs, whatever the thread count
//! (see [`Problem`]), and every random draw happens on the calling thread, the whole run
//! is bit-identical for a given seed, serial or parallel.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use nalgebra::DMatrix;

use super::problem::{LeastSquares, Normal, Problem};

/// An invalid optimiser parameter, found by a `check()` call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The population is too small for the method.
    #[error("population size must be at least {min}, got {got}")]
    Population {
        /// The smallest allowed population.
        min: usize,
        /// The population that was asked for.
        got: usize,
    },
    /// A real-valued parameter is outside its allowed range (or not finite).
    #[error("parameter `{name}` must be in {range}, got {value}")]
    OutOfRange {
        /// The parameter's name.
        name: &'static str,
        /// The value that was given.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
}

/// Check that `value` is finite and inside `[lo, hi]`, else a [`ParamError::OutOfRange`].
pub(crate) fn check_closed(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    range: &'static str,
) -> Result<(), ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError::OutOfRange { name, value, range })
    }
}

/// Check that `value` is finite and `> 0`, else a [`ParamError::OutOfRange`].
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::OutOfRange {
            name,
            value,
            range: "(0, inf)",
        })
    }
}

/// Check a population size against a minimum.
pub(crate) fn check_pop(pop: usize, min: usize) -> Result<(), ParamError> {
    if pop >= min {
        Ok(())
    } else {
        Err(ParamError::Population { min, got: pop })
    }
}

/// A problem wrapper that counts every evaluation made through it: each candidate of a
/// [`Problem`]'s batch, and each call of a [`LeastSquares`] problem (residuals, or
/// residuals with their Jacobian or normal equations).
///
/// It also sanitises a [`Problem`]'s values: a NaN objective value is replaced by `+inf`,
/// so that every comparison the solvers make is a total order (a NaN candidate is never
/// preferred). A least-squares problem's residuals are passed on as they are (LM refuses
/// a non-finite cost itself).
pub struct Counted<'a, P: ?Sized> {
    problem: &'a P,
    evals: AtomicU64,
}

impl<'a, P: ?Sized> Counted<'a, P> {
    /// Wrap `problem` with an evaluation count of zero.
    pub fn new(problem: &'a P) -> Self {
        Self {
            problem,
            evals: AtomicU64::new(0),
        }
    }

    /// The wrapped problem.
    pub fn inner(&self) -> &'a P {
        self.problem
    }

    /// Number of evaluations made so far.
    pub fn evals(&self) -> u64 {
        self.evals.load(Ordering::Relaxed)
    }

    fn count(&self, n: u64) {
        self.evals.fetch_add(n, Ordering::Relaxed);
    }
}

impl<P: LeastSquares + ?Sized> LeastSquares for Counted<'_, P> {
    fn n_params(&self) -> usize {
        self.problem.n_params()
    }
    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        self.count(1);
        self.problem.residuals(x)
    }
    fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        self.count(1);
        self.problem.residuals_jacobian(x)
    }
    fn normal_equations(&self, x: &[f64]) -> Normal {
        self.count(1);
        self.problem.normal_equations(x)
    }
}

impl<P: Problem + ?Sized> Counted<'_, P> {
    /// Dimension D of the problem.
    pub fn dim(&self) -> usize {
        self.problem.dim()
    }

    /// Lower bounds of the box.
    pub fn lower(&self) -> &[f64] {
        self.problem.lower()
    }

    /// Upper bounds of the box.
    pub fn upper(&self) -> &[f64] {
        self.problem.upper()
    }

    /// The problem's reference estimate (IMOA eq. 8), if any.
    pub fn reference(&self) -> Option<Vec<f64>> {
        self.problem.reference()
    }

    /// Evaluate a batch (counted as `xs.len()` evaluations); returns whether `quality`
    /// was filled. An empty batch does not call the problem and returns `false`.
    pub fn eval_batch(
        &self,
        xs: &[Vec<f64>],
        values: &mut [f64],
        quality: Option<&mut [f64]>,
    ) -> bool {
        assert_eq!(xs.len(), values.len(), "one value slot per candidate");
        if xs.is_empty() {
            return false;
        }
        if let Some(q) = quality.as_deref() {
            assert_eq!(q.len(), xs.len(), "one quality slot per candidate");
        }
        self.count(xs.len() as u64);
        let filled = self.problem.eval_batch(xs, values, quality);
        for v in values.iter_mut() {
            if v.is_nan() {
                *v = f64::INFINITY;
            }
        }
        filled
    }

    /// Evaluate a batch and return the values (no quality).
    pub fn eval_values(&self, xs: &[Vec<f64>]) -> Vec<f64> {
        let mut values = vec![f64::INFINITY; xs.len()];
        self.eval_batch(xs, &mut values, None);
        values
    }

    /// Evaluate a batch with quality: `(values, Some(quality))` if the problem filled it.
    pub fn eval_with_quality(&self, xs: &[Vec<f64>]) -> (Vec<f64>, Option<Vec<f64>>) {
        let mut values = vec![f64::INFINITY; xs.len()];
        let mut quality = vec![f64::NAN; xs.len()];
        let filled = self.eval_batch(xs, &mut values, Some(&mut quality));
        (values, filled.then_some(quality))
    }
}

/// One point of the convergence curve: the best value after an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HistoryPoint {
    /// Iteration number (0 = after initialisation).
    pub iter: u64,
    /// Evaluations made up to and including this iteration.
    pub evals: u64,
    /// Best objective value found so far.
    pub best_f: f64,
}

/// The state a solver hands from one iteration to the next.
///
/// Per-solver extras (PSO velocities and personal bests, IMOA qualities) live in the
/// solver struct; this is what every population method has in common.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Current positions, each of length D, always inside the box.
    pub population: Vec<Vec<f64>>,
    /// Objective value of each current position.
    pub fitness: Vec<f64>,
    /// Best position found so far (among population members).
    pub best_x: Vec<f64>,
    /// Objective value of `best_x`.
    pub best_f: f64,
    /// Iteration number t (0 after `init`; [`run`] sets it to t before `next_iter`).
    pub iter: u64,
    /// The iteration horizon T used by schedules (PSO inertia, MOA step): `max_iters`.
    pub max_iters: u64,
    /// Evaluations made so far (set by [`run`] after every iteration).
    pub evals: u64,
    /// Convergence curve, one point per completed iteration (set by [`run`]).
    pub history: Vec<HistoryPoint>,
}

impl State {
    /// A state for `population` with values `fitness`; the best member becomes `best_*`.
    pub fn new(population: Vec<Vec<f64>>, fitness: Vec<f64>, max_iters: u64) -> Self {
        assert_eq!(population.len(), fitness.len());
        assert!(!population.is_empty(), "empty population");
        let mut state = Self {
            best_x: population[0].clone(),
            best_f: fitness[0],
            population,
            fitness,
            iter: 0,
            max_iters,
            evals: 0,
            history: Vec::new(),
        };
        state.update_best();
        state
    }

    /// Replace `best_*` by the best population member if it is strictly better (ties keep
    /// the lowest index, so the result does not depend on evaluation order).
    pub fn update_best(&mut self) {
        if let Some(i) = argmin(&self.fitness) {
            if self.fitness[i] < self.best_f {
                self.best_f = self.fitness[i];
                self.best_x.clone_from(&self.population[i]);
            }
        }
    }

    /// The fraction t/T of the iteration budget reached (1 when T = 0).
    pub fn progress(&self) -> f64 {
        if self.max_iters == 0 {
            1.0
        } else {
            self.iter as f64 / self.max_iters as f64
        }
    }
}

/// Index of the smallest value (first one on ties; NaN never wins), `None` if empty.
pub(crate) fn argmin(values: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, &v) in values.iter().enumerate() {
        match best {
            None => best = Some(i),
            Some(b) if v < values[b] || (values[b].is_nan() && !v.is_nan()) => best = Some(i),
            _ => {}
        }
    }
    best
}

/// An optimiser of problems `P`, driven by [`run`]: the population methods (PSO, MOA,
/// IMOA) of any [`Problem`], Levenberg-Marquardt of any [`LeastSquares`] problem.
pub trait Solver<P: ?Sized> {
    /// Short lower-case name ("pso", "moa", "imoa", "lm").
    fn name(&self) -> &'static str;
    /// Create and evaluate the initial population; `max_iters` is the horizon T.
    fn init(&mut self, problem: &Counted<P>, max_iters: u64, rng: &mut ChaCha8Rng) -> State;
    /// Perform iteration `state.iter` (t = 1..=T, set by the caller) and return the new state.
    fn next_iter(&mut self, problem: &Counted<P>, state: State, rng: &mut ChaCha8Rng) -> State;
    /// Whether the solver has met its own convergence test (checked by [`run`] before the
    /// [`Termination`]); a population method never has, and runs to its budget.
    fn converged(&self) -> bool {
        false
    }
}

/// When to stop. Checked after initialisation and after every iteration (never inside
/// one), in the order target, evaluations, time, stall, iterations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Termination {
    /// Iteration budget T (also the horizon of the step/inertia schedules).
    pub max_iters: u64,
    /// Stop once at least this many evaluations have been made. The budget is checked at
    /// iteration boundaries, so a run may exceed it by at most one iteration's evaluations
    /// (the history records the exact count at each iteration).
    pub max_evals: Option<u64>,
    /// Stop once the best value is `<=` this target.
    pub target: Option<f64>,
    /// Stop once this much wall-clock time has elapsed (not reproducible, by nature).
    pub max_time: Option<Duration>,
    /// Stop once the best value has stopped improving ([`Stall`]).
    #[serde(default)]
    pub stall: Option<Stall>,
}

/// A run has stalled when its best value fell by no more than `by` over the last `iters`
/// iterations: `f*(t - iters) - f*(t) <= by` (the caller says what is too little to
/// matter, e.g. a fraction of the noise floor the data predict; with `by = 0`, no gain at
/// all).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stall {
    /// The window, iterations (at least 1).
    pub iters: u64,
    /// The decrease of the best value over the window that is too little to go on (>= 0).
    pub by: f64,
}

impl Termination {
    /// An iteration budget only.
    pub fn iters(max_iters: u64) -> Self {
        Self {
            max_iters,
            max_evals: None,
            target: None,
            max_time: None,
            stall: None,
        }
    }

    /// Add an evaluation budget.
    pub fn with_max_evals(mut self, max_evals: u64) -> Self {
        self.max_evals = Some(max_evals);
        self
    }

    /// Add a target value.
    pub fn with_target(mut self, target: f64) -> Self {
        self.target = Some(target);
        self
    }

    /// Add a time limit.
    pub fn with_max_time(mut self, max_time: Duration) -> Self {
        self.max_time = Some(max_time);
        self
    }

    /// Add a stall stop: the best value fell by no more than `by` over `iters` iterations.
    pub fn with_stall(mut self, iters: u64, by: f64) -> Self {
        self.stall = Some(Stall {
            iters: iters.max(1),
            by: by.max(0.0),
        });
        self
    }

    /// The reason to stop now, if any.
    fn check(&self, state: &State, elapsed: Duration) -> Option<StopReason> {
        if self.target.is_some_and(|t| state.best_f <= t) {
            Some(StopReason::Target)
        } else if self.max_evals.is_some_and(|m| state.evals >= m) {
            Some(StopReason::MaxEvals)
        } else if self.max_time.is_some_and(|m| elapsed >= m) {
            Some(StopReason::MaxTime)
        } else if self.stall.is_some_and(|s| stalled(&s, state)) {
            Some(StopReason::Stalled)
        } else if state.iter >= self.max_iters {
            Some(StopReason::MaxIters)
        } else {
            None
        }
    }
}

/// Whether `state`'s best value fell by no more than `s.by` over the last `s.iters`
/// iterations of its history (never before that many iterations have run; never while
/// the best is not finite).
fn stalled(s: &Stall, state: &State) -> bool {
    let n = state.history.len();
    let Some(then) = usize::try_from(s.iters)
        .ok()
        .and_then(|w| n.checked_sub(w + 1))
        .map(|k| state.history[k].best_f)
    else {
        return false;
    };
    // (infinite then and finite now: a gain without bound; NaN from two infinities: no
    // stall)
    then - state.best_f <= s.by
}

impl Default for Termination {
    /// 500 iterations, as in the paper's experiment, within [`DEFAULT_MAX_TIME`].
    fn default() -> Self {
        Self::iters(500).with_max_time(DEFAULT_MAX_TIME)
    }
}

/// The time limit of the default [`Termination`]: an hour (the defaults take seconds; a
/// run that would take longer was asked for an absurd budget, and stops, saying so).
pub const DEFAULT_MAX_TIME: Duration = Duration::from_secs(3600);

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The solver met its own convergence test ([`Solver::converged`]).
    Converged,
    /// The iteration budget was used up.
    MaxIters,
    /// The evaluation budget was reached.
    MaxEvals,
    /// The best value reached the target.
    Target,
    /// The time limit was reached.
    MaxTime,
    /// The best value stopped improving ([`Stall`]).
    Stalled,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimResult {
    /// Best position found.
    pub best_x: Vec<f64>,
    /// Objective value at `best_x`.
    pub best_f: f64,
    /// Iterations performed (not counting initialisation).
    pub iterations: u64,
    /// Objective evaluations made, all included.
    pub evaluations: u64,
    /// Convergence curve: one point after initialisation and one per iteration.
    pub history: Vec<HistoryPoint>,
    /// Wall-clock time of the run.
    pub elapsed: Duration,
    /// Why the run stopped.
    pub stop_reason: StopReason,
}

/// What watches a run (a progress bar, a convergence log, a checkpoint): called with the
/// state after initialisation and after every iteration, with `evals` and `history` up
/// to date. It sees the state and cannot change it, so an observer never changes a run's
/// result. Every `FnMut(&State)` is one.
pub trait Observer {
    /// Called with the state after each step.
    fn observe(&mut self, state: &State);
}

impl<F: FnMut(&State)> Observer for F {
    fn observe(&mut self, state: &State) {
        self(state)
    }
}

/// Run `solver` on `problem` until it converges or `termination` says stop, from
/// `ChaCha8Rng::seed_from_u64(seed)`.
///
/// The observer, if any, sees the state after initialisation and after every iteration
/// (with `evals` and `history` up to date).
pub fn run<P: ?Sized, S: Solver<P>>(
    mut solver: S,
    problem: &P,
    termination: Termination,
    seed: u64,
    mut observer: Option<&mut dyn Observer>,
) -> OptimResult {
    let start = Instant::now();
    let counted = Counted::new(problem);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut state = solver.init(&counted, termination.max_iters, &mut rng);
    state.iter = 0;
    state.max_iters = termination.max_iters;
    let stop_reason = loop {
        state.evals = counted.evals();
        state.history.push(HistoryPoint {
            iter: state.iter,
            evals: state.evals,
            best_f: state.best_f,
        });
        if let Some(obs) = observer.as_mut() {
            obs.observe(&state);
        }
        if solver.converged() {
            break StopReason::Converged;
        }
        if let Some(reason) = termination.check(&state, start.elapsed()) {
            break reason;
        }
        state.iter += 1;
        let t = state.iter;
        state = solver.next_iter(&counted, state, &mut rng);
        state.iter = t;
    };
    OptimResult {
        best_x: state.best_x,
        best_f: state.best_f,
        iterations: state.iter,
        evaluations: counted.evals(),
        history: state.history,
        elapsed: start.elapsed(),
        stop_reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Line;
    impl Problem for Line {
        fn dim(&self) -> usize {
            1
        }
        fn lower(&self) -> &[f64] {
            &[-1.0]
        }
        fn upper(&self) -> &[f64] {
            &[1.0]
        }
        fn eval_batch(&self, xs: &[Vec<f64>], values: &mut [f64], _q: Option<&mut [f64]>) -> bool {
            for (x, v) in xs.iter().zip(values.iter_mut()) {
                *v = if x[0] == 0.5 { f64::NAN } else { x[0] };
            }
            false
        }
    }

    #[test]
    fn counted_counts_and_sanitises_nan() {
        let c = Counted::new(&Line);
        let v = c.eval_values(&[vec![0.25], vec![0.5], vec![-1.0]]);
        assert_eq!(v, vec![0.25, f64::INFINITY, -1.0]);
        assert_eq!(c.evals(), 3);
        assert!(c.eval_values(&[]).is_empty());
        assert_eq!(c.evals(), 3);
        let (_, q) = c.eval_with_quality(&[vec![0.0]]);
        assert!(q.is_none());
        assert_eq!(c.evals(), 4);
    }

    #[test]
    fn argmin_first_on_ties_and_skips_nan() {
        assert_eq!(argmin(&[]), None);
        assert_eq!(argmin(&[3.0, 1.0, 1.0]), Some(1));
        assert_eq!(argmin(&[f64::NAN, 2.0]), Some(1));
    }

    #[test]
    fn termination_order() {
        let mut s = State::new(vec![vec![0.0]], vec![1.0], 10);
        let t = Termination::iters(10).with_target(1.0).with_max_evals(5);
        s.evals = 5;
        assert_eq!(t.check(&s, Duration::ZERO), Some(StopReason::Target));
        s.best_f = 2.0;
        assert_eq!(t.check(&s, Duration::ZERO), Some(StopReason::MaxEvals));
        s.evals = 4;
        assert_eq!(t.check(&s, Duration::ZERO), None);
        s.iter = 10;
        assert_eq!(t.check(&s, Duration::ZERO), Some(StopReason::MaxIters));
        let t = Termination::iters(100).with_max_time(Duration::from_millis(1));
        s.iter = 0;
        assert_eq!(
            t.check(&s, Duration::from_millis(2)),
            Some(StopReason::MaxTime)
        );
        assert_eq!(Termination::default().max_iters, 500);
        assert_eq!(Termination::default().stall, None);
    }

    /// A solver whose best value after iteration t is `curve(t)`.
    struct Curve(fn(u64) -> f64);
    impl Solver<Line> for Curve {
        fn name(&self) -> &'static str {
            "curve"
        }
        fn init(&mut self, _: &Counted<Line>, max_iters: u64, _: &mut ChaCha8Rng) -> State {
            State::new(vec![vec![0.0]], vec![(self.0)(0)], max_iters)
        }
        fn next_iter(&mut self, _: &Counted<Line>, mut s: State, _: &mut ChaCha8Rng) -> State {
            s.fitness[0] = (self.0)(s.iter);
            s.update_best();
            s
        }
    }

    /// The stall stop ends a run the window after its best stops falling by the
    /// threshold, and never one that keeps falling by more: checked against the
    /// iteration it must stop at, worked out by hand for each curve.
    #[test]
    fn a_stalled_run_stops_a_window_after_its_last_real_gain() {
        let stall = |curve: fn(u64) -> f64| {
            let t = Termination::iters(1000).with_stall(10, 0.1);
            run(Curve(curve), &Line, t, 0, None)
        };
        // falls by 1 an iteration until t = 30, then flat: stops at t = 40 (f*(30) - f*(40) = 0)
        let r = stall(|t| -(t.min(30) as f64));
        assert_eq!((r.stop_reason, r.iterations), (StopReason::Stalled, 40));
        // falls by 0.011 an iteration: 0.11 a window, never stalls
        let r = stall(|t| -0.011 * t as f64);
        assert_eq!((r.stop_reason, r.iterations), (StopReason::MaxIters, 1000));
        // falls by 0.009 an iteration: 0.09 a window, stalls at the first full window
        let r = stall(|t| -0.009 * t as f64);
        assert_eq!((r.stop_reason, r.iterations), (StopReason::Stalled, 10));
        // infinite until t = 5 (every candidate outside the domain), then finite and flat
        let r = stall(|t| if t < 5 { f64::INFINITY } else { 1.0 });
        assert_eq!((r.stop_reason, r.iterations), (StopReason::Stalled, 15));
        // a window of 0 is a window of 1; a negative threshold is 0 (stalls when flat)
        let t = Termination::iters(100).with_stall(0, -1.0);
        assert_eq!(t.stall, Some(Stall { iters: 1, by: 0.0 }));
        let r = run(Curve(|t| -(t.min(3) as f64)), &Line, t, 0, None);
        assert_eq!((r.stop_reason, r.iterations), (StopReason::Stalled, 4));
    }
}
