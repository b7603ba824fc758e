//! Validation of the optimisers on the test functions (numbers in docs/optimisers.md).
//!
//! Accuracy thresholds were set from measured runs (pop 50, default parameters, seeds
//! 0..20), error = best_f - f*:
//! - D = 12, 500 iterations: sphere PSO worst 1.0e-9, MOA and IMOA exactly 0; shifted
//!   sphere PSO worst 3.2e-9 (MOA mean 6.1e2, IMOA 2.8e2 over 10 seeds: origin bias, see
//!   below); Rosenbrock PSO worst 22, MOA worst 9.6, IMOA worst 9.7 (best 8e-7); Ackley
//!   PSO worst 1.1e-5, MOA and IMOA 4.4e-16.
//! - D = 30: sphere PSO at 2000 iterations worst 1.3e-11 (at 500 iterations mean 0.23:
//!   PSO needs the longer budget at D = 30), MOA and IMOA at 500 iterations exactly 0;
//!   shifted sphere PSO at 2000 iterations below 1e-6 in 17 of 20 seeds (9 of seeds
//!   0..10), the other three stagnate near 1.1e3.
//! - MOA's moves Eq4, Eq7 and Eq9 pull toward the coordinate origin (docs/algorithms.md): it
//!   reaches exactly 0 on sphere, Rastrigin and Griewank (Ackley 4.4e-16), and is far
//!   worse once the optimum is shifted: shifted sphere D = 12 after 300 iterations, all
//!   20 seeds above 4e2; shifted Rastrigin all above 29. IMOA inherits Eq7 and behaves
//!   alike.
//!
//! Regenerate the table of docs/optimisers.md with
//! `cargo test --lib optim::validation::measure_table -- --ignored --nocapture`.
use super::core::Observer;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use super::*;

/// The three metaheuristics, for these tests (a calibration picks its method with
/// `crate::calibrate::Method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Method {
    Pso,
    Moa,
    Imoa,
}

impl Method {
    const ALL: [Method; 3] = [Method::Pso, Method::Moa, Method::Imoa];
}

/// Run `method` with its default parameters and population `pop` under `termination`.
fn optimise(
    method: Method,
    f: &dyn Problem,
    pop: usize,
    termination: Termination,
    seed: u64,
    observer: Option<&mut dyn Observer>,
) -> Result<OptimResult, ParamError> {
    Ok(match method {
        Method::Pso => {
            let solver = Pso::new(PsoParams::default().with_pop(pop).check()?);
            run(solver, f, termination, seed, observer)
        }
        Method::Moa => {
            let solver = Moa::new(MoaParams::default().with_pop(pop).check()?);
            run(solver, f, termination, seed, observer)
        }
        Method::Imoa => {
            let solver = Imoa::new(ImoaParams::default().with_pop(pop).check()?);
            run(solver, f, termination, seed, observer)
        }
    })
}

/// Run `method` (default parameters) and return the result.
fn go(method: Method, f: &dyn Problem, pop: usize, iters: u64, seed: u64) -> OptimResult {
    optimise(method, f, pop, Termination::iters(iters), seed, None).unwrap()
}

/// Errors `best_f - f*` of `method` on `f` over seeds `0..seeds`.
fn errors(method: Method, f: &TestFunction, iters: u64, seeds: u64) -> Vec<f64> {
    (0..seeds)
        .map(|s| go(method, f, 50, iters, s).best_f - f.optimum_f())
        .collect()
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// best_x, best_f, iterations, evaluations and history, as bits.
type Fingerprint = (Vec<u64>, u64, u64, u64, Vec<(u64, u64, u64)>);

/// Everything of a result that must be reproducible, as bits.
fn fingerprint(r: &OptimResult) -> Fingerprint {
    (
        r.best_x.iter().map(|v| v.to_bits()).collect(),
        r.best_f.to_bits(),
        r.iterations,
        r.evaluations,
        r.history
            .iter()
            .map(|h| (h.iter, h.evals, h.best_f.to_bits()))
            .collect(),
    )
}

/// A test function wrapper with its own box, an independent evaluation count, a record
/// of out-of-box evaluations, and optional native quality / reference estimate.
struct Probe {
    f: TestFunction,
    lower: Vec<f64>,
    upper: Vec<f64>,
    count: AtomicU64,
    outside: AtomicU64,
    quality: Option<f64>,
    reference: Option<Vec<f64>>,
    sleep: Option<Duration>,
}

impl Probe {
    fn new(f: TestFunction) -> Self {
        Self {
            lower: f.lower().to_vec(),
            upper: f.upper().to_vec(),
            f,
            count: AtomicU64::new(0),
            outside: AtomicU64::new(0),
            quality: None,
            reference: None,
            sleep: None,
        }
    }
}

impl Problem for Probe {
    fn dim(&self) -> usize {
        self.lower.len()
    }
    fn lower(&self) -> &[f64] {
        &self.lower
    }
    fn upper(&self) -> &[f64] {
        &self.upper
    }
    fn eval_batch(&self, xs: &[Vec<f64>], values: &mut [f64], quality: Option<&mut [f64]>) -> bool {
        if let Some(d) = self.sleep {
            std::thread::sleep(d);
        }
        self.count.fetch_add(xs.len() as u64, Ordering::Relaxed);
        for x in xs {
            assert_eq!(x.len(), self.dim());
            let inside = x
                .iter()
                .zip(&self.lower)
                .zip(&self.upper)
                .all(|((v, l), u)| v >= l && v <= u);
            if !inside {
                self.outside.fetch_add(1, Ordering::Relaxed);
            }
        }
        self.f.eval_batch(xs, values, None);
        match (self.quality, quality) {
            (Some(q), Some(out)) => {
                out.iter_mut().for_each(|o| *o = q);
                true
            }
            _ => false,
        }
    }
    fn reference(&self) -> Option<Vec<f64>> {
        self.reference.clone()
    }
}

#[test]
fn unimodal_accuracy_d12() {
    let (sphere, shifted, rosen) = (
        TestFunction::sphere(12),
        TestFunction::shifted_sphere(12),
        TestFunction::rosenbrock(12),
    );
    for m in Method::ALL {
        let e = errors(m, &sphere, 500, 5);
        assert!(worst(&e) < 1e-6, "{m:?} sphere D=12: {e:?}");
    }
    let e = errors(Method::Pso, &shifted, 500, 5);
    assert!(worst(&e) < 1e-6, "pso shifted sphere D=12: {e:?}");
    for (m, bound) in [
        (Method::Pso, 40.0),
        (Method::Moa, 15.0),
        (Method::Imoa, 15.0),
    ] {
        let e = errors(m, &rosen, 500, 5);
        assert!(worst(&e) < bound, "{m:?} rosenbrock D=12: {e:?}");
    }
}

#[test]
fn unimodal_accuracy_d30() {
    let sphere = TestFunction::sphere(30);
    let e = errors(Method::Pso, &sphere, 2000, 3);
    assert!(worst(&e) < 1e-8, "pso sphere D=30: {e:?}");
    for m in [Method::Moa, Method::Imoa] {
        let e = errors(m, &sphere, 500, 3);
        assert!(worst(&e) < 1e-6, "{m:?} sphere D=30: {e:?}");
    }
    let e = errors(Method::Pso, &TestFunction::shifted_sphere(30), 2000, 10);
    let hits = e.iter().filter(|&&v| v < 1e-6).count();
    assert!(hits >= 7, "pso shifted sphere D=30: {e:?}");
}

#[test]
fn multimodal_centred_d12() {
    for f in [
        TestFunction::rastrigin(12),
        TestFunction::ackley(12),
        TestFunction::griewank(12),
    ] {
        for m in [Method::Moa, Method::Imoa] {
            let e = errors(m, &f, 500, 3);
            assert!(worst(&e) < 1e-10, "{m:?} {}: {e:?}", f.name());
        }
    }
    let e = errors(Method::Pso, &TestFunction::ackley(12), 500, 5);
    assert!(worst(&e) < 1e-4, "pso ackley D=12: {e:?}");
}

/// The known property of MOA (docs/algorithms.md): exact on centred functions, poor once the
/// optimum is shifted away from the origin.
#[test]
fn moa_origin_bias_on_shifted_functions() {
    let centred = errors(Method::Moa, &TestFunction::sphere(12), 300, 5);
    let shifted = errors(Method::Moa, &TestFunction::shifted_sphere(12), 300, 5);
    assert!(worst(&centred) < 1e-12, "{centred:?}");
    assert!(shifted.iter().all(|&v| v > 1.0), "{shifted:?}");
    assert!(
        mean(&shifted) < 1e4,
        "still far better than random: {shifted:?}"
    );
    let r = errors(Method::Moa, &TestFunction::rastrigin(12), 300, 3);
    let sr = errors(Method::Moa, &TestFunction::shifted_rastrigin(12), 300, 3);
    assert!(
        worst(&r) < 1e-10 && sr.iter().all(|&v| v > 1.0),
        "{r:?} {sr:?}"
    );
}

#[test]
fn same_seed_same_result_different_seed_different() {
    let f = TestFunction::shifted_rastrigin(12);
    for m in Method::ALL {
        let a = go(m, &f, 30, 60, 42);
        let b = go(m, &f, 30, 60, 42);
        let c = go(m, &f, 30, 60, 43);
        assert_eq!(fingerprint(&a), fingerprint(&b), "{m:?}");
        assert_ne!(fingerprint(&a).0, fingerprint(&c).0, "{m:?}");
    }
}

#[test]
fn serial_and_parallel_are_bit_identical() {
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let (p1, p2) = (pool(1), pool(2));
    let f = TestFunction::shifted_sphere(30);
    let mut q = Probe::new(TestFunction::rosenbrock(12));
    q.quality = Some(0.7);
    for m in Method::ALL {
        let a = p1.install(|| go(m, &f, 50, 80, 7));
        let b = p2.install(|| go(m, &f, 50, 80, 7));
        assert_eq!(fingerprint(&a), fingerprint(&b), "{m:?}");
        let a = p1.install(|| go(m, &q, 20, 40, 9));
        let b = p2.install(|| go(m, &q, 20, 40, 9));
        assert_eq!(fingerprint(&a), fingerprint(&b), "{m:?} with quality");
    }
}

#[test]
fn evaluations_are_counted() {
    for m in Method::ALL {
        let p = Probe::new(TestFunction::griewank(12));
        let r = go(m, &p, 20, 37, 3);
        assert_eq!(r.evaluations, p.count.load(Ordering::Relaxed), "{m:?}");
        assert_eq!(r.iterations, 37);
        assert_eq!(r.stop_reason, StopReason::MaxIters);
        assert_eq!(r.history.len(), 38);
        assert_eq!(r.history.last().unwrap().evals, r.evaluations);
        assert_eq!(r.history[0].iter, 0);
        assert_eq!(r.history[0].evals, 20, "{m:?}: initial population");
        for w in r.history.windows(2) {
            assert_eq!(w[1].iter, w[0].iter + 1);
            assert!(w[1].evals > w[0].evals, "{m:?}");
            assert!(w[1].best_f <= w[0].best_f, "{m:?}: best only improves");
        }
        assert_eq!(r.best_f, r.history.last().unwrap().best_f);
        assert_eq!(r.best_f, p.f.value(&r.best_x), "{m:?}: best_f is f(best_x)");
    }
    let r = go(Method::Pso, &TestFunction::sphere(5), 17, 23, 0);
    assert_eq!(r.evaluations, 17 * (23 + 1));
}

#[test]
fn imoa_reward_step_counts_its_evaluations() {
    // IMOA makes D evaluations per meerkat taking part in a reward exchange: at D = 30
    // it uses several times MOA's evaluations for the same iterations.
    let f = TestFunction::sphere(30);
    let moa = go(Method::Moa, &f, 50, 50, 1).evaluations;
    let imoa = go(Method::Imoa, &f, 50, 50, 1).evaluations;
    assert!(imoa > 3 * moa, "imoa {imoa} vs moa {moa}");
}

#[test]
fn stops_on_max_evals() {
    let f = TestFunction::sphere(12);
    let t = Termination::iters(1_000).with_max_evals(1_000);
    let r = optimise(Method::Pso, &f, 50, t, 0, None).unwrap();
    assert_eq!(r.stop_reason, StopReason::MaxEvals);
    assert_eq!((r.evaluations, r.iterations), (1_000, 19));
    for m in [Method::Moa, Method::Imoa] {
        let r = optimise(m, &f, 50, t, 0, None).unwrap();
        assert_eq!(r.stop_reason, StopReason::MaxEvals, "{m:?}");
        let before = r.history[r.history.len() - 2].evals;
        assert!(
            before < 1_000 && r.evaluations >= 1_000,
            "{m:?}: {before} {}",
            r.evaluations
        );
    }
}

#[test]
fn stops_on_target() {
    let f = TestFunction::sphere(12);
    for m in Method::ALL {
        let t = Termination::iters(10_000).with_target(1e-3);
        let r = optimise(m, &f, 30, t, 5, None).unwrap();
        assert_eq!(r.stop_reason, StopReason::Target, "{m:?}");
        assert!(r.best_f <= 1e-3 && r.iterations < 10_000, "{m:?}");
        assert!(
            r.history[r.history.len() - 2].best_f > 1e-3,
            "{m:?}: stopped at once"
        );
    }
}

#[test]
fn stops_on_time() {
    let mut p = Probe::new(TestFunction::sphere(3));
    p.sleep = Some(Duration::from_millis(2));
    for m in Method::ALL {
        let t = Termination::iters(1_000_000).with_max_time(Duration::from_millis(30));
        let r = optimise(m, &p, 10, t, 0, None).unwrap();
        assert_eq!(r.stop_reason, StopReason::MaxTime, "{m:?}");
        assert!(r.elapsed >= Duration::from_millis(30), "{m:?}");
        assert!(r.elapsed < Duration::from_secs(2), "{m:?}");
    }
}

#[test]
fn candidates_stay_in_the_box() {
    // A box that excludes the origin, so MOA's origin-pulling moves leave it all the time,
    // and functions whose optimum is at or outside the border.
    let mut cases = Vec::new();
    let mut p = Probe::new(TestFunction::sphere(8));
    p.lower = (0..8).map(|k| 1.0 + 0.5 * k as f64).collect();
    p.upper = (0..8).map(|k| 3.0 + 2.0 * k as f64).collect();
    cases.push(p);
    cases.push(Probe::new(TestFunction::schwefel226(8)));
    cases.push(Probe::new(TestFunction::shifted_rastrigin(8)));
    for p in &cases {
        for m in Method::ALL {
            let mut states = 0;
            let mut check = |s: &State| {
                states += 1;
                for x in &s.population {
                    assert!(x
                        .iter()
                        .zip(&p.lower)
                        .zip(&p.upper)
                        .all(|((v, l), u)| v >= l && v <= u));
                }
                assert!(s.fitness.iter().all(|f| f.is_finite()));
            };
            let r = optimise(m, p, 20, Termination::iters(100), 11, Some(&mut check)).unwrap();
            assert_eq!(states, 101, "observer sees init and every iteration");
            assert_eq!(p.outside.load(Ordering::Relaxed), 0, "{m:?} {}", p.f.name());
            assert!(r.best_x.iter().zip(&p.lower).all(|(v, l)| v >= l));
        }
    }
}

#[test]
fn imoa_uses_native_quality_when_given() {
    // With every quality = b, the working eq. 6 uses beta_i = b for all i, which is the
    // printed form with printed_beta = b: the runs must be identical.
    for b in [0.0, 1.0] {
        let mut p = Probe::new(TestFunction::shifted_sphere(6));
        p.quality = Some(b);
        let term = Termination::iters(60);
        let working = run(
            Imoa::new(ImoaParams::default().with_pop(20).check().unwrap()),
            &p,
            term,
            4,
            None,
        );
        let printed = ImoaParams {
            printed_beta: b,
            ..ImoaParams::default()
                .with_pop(20)
                .with_eq6(Eq6Form::Printed)
        };
        let printed = run(Imoa::new(printed.check().unwrap()), &p, term, 4, None);
        assert_eq!(fingerprint(&working), fingerprint(&printed), "b = {b}");
        // Without native quality, the rank-based beta gives a different run.
        let plain = Probe::new(TestFunction::shifted_sphere(6));
        let rank = run(
            Imoa::new(ImoaParams::default().with_pop(20).check().unwrap()),
            &plain,
            term,
            4,
            None,
        );
        assert_ne!(fingerprint(&rank).0, fingerprint(&working).0, "b = {b}");
    }
}

#[test]
fn imoa_uses_the_reference_estimate() {
    // Non-separable on purpose: for a separable f, F(X_ik) - F(X_jk) does not depend on
    // Q_ref, so the reward scores (and the run) are the same with or without it.
    let f = TestFunction::rosenbrock(12);
    let mut p = Probe::new(f.clone());
    let without = go(Method::Imoa, &p, 30, 100, 2);
    p.reference = Some(f.optimum_x());
    let with = go(Method::Imoa, &p, 30, 100, 2);
    assert_ne!(fingerprint(&without).0, fingerprint(&with).0);
    assert_eq!(
        with.evaluations,
        p.count.load(Ordering::Relaxed) - without.evaluations
    );
    // A reference outside the box is clamped into it (no out-of-box evaluation).
    let mut q = Probe::new(f);
    q.reference = Some(vec![1e6; 12]);
    go(Method::Imoa, &q, 20, 30, 2);
    assert_eq!(q.outside.load(Ordering::Relaxed), 0);
}

#[test]
fn population_checks_and_zero_iterations() {
    let f = TestFunction::sphere(2);
    assert!(optimise(Method::Moa, &f, 1, Termination::iters(1), 0, None).is_err());
    assert!(optimise(Method::Pso, &f, 1, Termination::iters(1), 0, None).is_ok());
    let r = optimise(Method::Imoa, &f, 5, Termination::iters(0), 0, None).unwrap();
    assert_eq!((r.iterations, r.evaluations, r.history.len()), (0, 5, 1));
}

/// Summary statistics of a sample: mean, sd, best, worst.
fn stats(v: &[f64]) -> (f64, f64, f64, f64) {
    let n = v.len() as f64;
    let m = mean(v);
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let best = v.iter().copied().fold(f64::INFINITY, f64::min);
    (m, var.sqrt(), best, worst(v))
}

/// Best value of a run at an evaluation budget, read from its convergence curve.
fn best_at_evals(r: &OptimResult, budget: u64) -> f64 {
    r.history
        .iter()
        .take_while(|h| h.evals <= budget)
        .last()
        .map_or(f64::INFINITY, |h| h.best_f)
}

#[test]
#[ignore = "prints the measured table of docs/optimisers.md (about 30 s)"]
fn measure_table() {
    const SEEDS: u64 = 10;
    const POP: usize = 50;
    const ITERS: u64 = 500;
    let budget = POP as u64 * (ITERS + 1);
    let printed = ImoaParams::default()
        .with_pop(POP)
        .with_eq6(Eq6Form::Printed)
        .check()
        .unwrap();
    println!(
        "pop {POP}, {ITERS} iterations, seeds 0..{SEEDS}; error = best_f - f*; last column: \
         mean error at {budget} evaluations (PSO's budget), read from the convergence curve"
    );
    println!("| D | function | method | mean | sd | best | worst | mean evals | mean at {budget} evals |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for d in [12, 30] {
        for f in TestFunction::all(d) {
            for (label, method) in [
                ("pso", Some(Method::Pso)),
                ("moa", Some(Method::Moa)),
                ("imoa", Some(Method::Imoa)),
                ("imoa (printed eq. 6)", None),
            ] {
                let mut errs = Vec::new();
                let mut at_budget = Vec::new();
                let mut evals = 0u64;
                for seed in 0..SEEDS {
                    let term = Termination::iters(ITERS);
                    let r = match method {
                        None => run(Imoa::new(printed), &f, term, seed, None),
                        Some(m) => optimise(m, &f, POP, term, seed, None).unwrap(),
                    };
                    errs.push(r.best_f - f.optimum_f());
                    at_budget.push(best_at_evals(&r, budget) - f.optimum_f());
                    evals += r.evaluations;
                }
                let (m, sd, best, worst) = stats(&errs);
                println!(
                    "| {d} | {} | {label} | {m:.2e} | {sd:.1e} | {best:.2e} | {worst:.2e} | {} | {:.2e} |",
                    f.name(),
                    evals / SEEDS,
                    mean(&at_budget)
                );
            }
        }
    }
}
