//! Levenberg-Marquardt for nonlinear least squares `min ½ |r(x)|²`, with an exact
//! Jacobian supplied by the problem, restricted to the identifiable subspace or damped
//! toward a prior so it does not wander along directions the data cannot see
//! (docs/algorithms.md, LM).
//!
//! Step (Marquardt 1963, in the eigenbasis of the Gauss-Newton matrix `JᵀJ = V Λ Vᵀ`):
//! `δ = -Σ_{i ∈ I} v_i (v_iᵀ Jᵀ r) / (λ_i + μ)`, where `I` is every direction for
//! [`Regularisation::Prior`] (with `JᵀJ + w² I` and the prior's gradient added) and only
//! the identifiable ones `λ_i > (rel · σ_max)²` for [`Regularisation::Subspace`]. A step
//! is accepted when the cost falls; then `μ ← μ/10` where the gain ratio `ρ` (actual over
//! predicted decrease) exceeds 3/4, else `μ ← μ/3`; a rejected step sets `μ ← 4μ` and
//! retries. Where `ρ > 1.25` (large residuals: `JᵀJ` overstates the curvature) the step
//! is doubled while that lowers the cost. With [`LmOptions::secant`] the step uses
//! `JᵀJ + S` instead, `S` a secant estimate of the curvature Gauss-Newton leaves out
//! (NL2SOL's, `Secant`), in each iteration where that model predicted the last step's
//! decrease better than `JᵀJ` did. The iterations stop when the undamped step
//! could lower `χ²` by less than [`LmOptions::chi2_tol`] (the residuals' own variance as
//! the unit), or on the relative-cost and step tolerances.

use nalgebra::{DMatrix, DVector, Dyn, SymmetricEigen};
use rand_chacha::ChaCha8Rng;

use super::core::{run, Counted, Solver, State, StopReason, Termination};
pub use super::problem::{LeastSquares, Normal};

/// The triangular factor `R` of a Jacobian's QR decomposition (`J = Q R`), built row by
/// row with Givens rotations, so that a Jacobian of many rows is never held: `RᵀR = JᵀJ`
/// and `R` has `J`'s singular values and right singular vectors, without the squared
/// condition number of `JᵀJ` (the weakest directions keep their accuracy).
///
/// Invariant: `r` is `p × p` and upper triangular with a non-negative diagonal.
#[derive(Clone, Debug, PartialEq)]
pub struct RowQr {
    /// The factor R.
    pub r: DMatrix<f64>,
}

impl RowQr {
    /// The factor of a Jacobian with `p` columns and no rows yet (zero).
    pub fn new(p: usize) -> Self {
        RowQr {
            r: DMatrix::zeros(p, p),
        }
    }

    /// Append one row of the Jacobian (its entries in column order; consumed).
    pub fn push(&mut self, row: &mut [f64]) {
        let p = self.r.ncols();
        for j in 0..p {
            let a = row[j];
            if a == 0.0 {
                continue;
            }
            let d = self.r[(j, j)];
            let h = d.hypot(a);
            let (c, s) = (d / h, a / h);
            self.r[(j, j)] = h;
            for (k, y) in row.iter_mut().enumerate().skip(j + 1) {
                let x = self.r[(j, k)];
                self.r[(j, k)] = c * x + s * *y;
                *y = c * *y - s * x;
            }
        }
    }
}

/// How LM keeps away from unidentifiable directions.
#[derive(Clone, Debug, PartialEq)]
pub enum Regularisation {
    /// Step only in the directions with singular value above `rel_threshold · σ_max`
    /// and, with `se_limit`, whose standard error `1 / σ_i` is at most `se_limit`: the
    /// directions the data determine statistically, for residuals normalised by their
    /// noise (unit variance).
    Subspace {
        /// Relative singular-value threshold.
        rel_threshold: f64,
        /// Largest standard error of a direction stepped in, in the problem's
        /// coordinates (`None`: no statistical limit).
        se_limit: Option<f64>,
    },
    /// Add the prior residuals `weight · (x - center)`, damping toward `center`.
    Prior {
        /// Weight of the prior residuals.
        weight: f64,
        /// The prior's centre (e.g. the nominal model).
        center: Vec<f64>,
    },
}

/// Options of [`levenberg_marquardt`].
#[derive(Clone, Debug, PartialEq)]
pub struct LmOptions {
    /// Most iterations (Jacobian evaluations).
    pub max_iters: usize,
    /// Stop when the relative cost decrease of an accepted step is below this.
    pub ftol: f64,
    /// Stop when the step norm is below this (in the problem's coordinates).
    pub xtol: f64,
    /// Stop when the full Gauss-Newton step (in the directions stepped in) would lower
    /// `χ² = |r|² / σ²` by less than this, with `σ² = |r|² / (m - p)` the residuals' own
    /// variance: the estimate is then within about `√chi2_tol` standard errors of the
    /// linearised minimum, closer than the data can tell (with correlated residuals the
    /// true standard errors are larger still, so the rule is conservative).
    pub chi2_tol: f64,
    /// The regularisation.
    pub regularisation: Regularisation,
    /// Step with `JᵀJ + S` where that predicted the last step better than `JᵀJ` alone,
    /// `S` the secant estimate of the curvature Gauss-Newton leaves out (NL2SOL's
    /// adaptive model): for large residuals, where Gauss-Newton converges slowly.
    pub secant: bool,
    /// The first damping `μ₀ = τ λ_max` of the matrix LM steps with (`JᵀJ`, plus `w² I`
    /// with a prior): this `τ` (Marquardt's 1e-3 from an arbitrary start; smaller where
    /// the start is believed close).
    pub initial_damping: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iters: 50,
            ftol: 1e-12,
            xtol: 1e-10,
            chi2_tol: 1e-4,
            regularisation: Regularisation::Subspace {
                rel_threshold: 1e-3,
                se_limit: None,
            },
            secant: false,
            initial_damping: 1e-3,
        }
    }
}

/// The outcome of [`levenberg_marquardt`].
#[derive(Clone, Debug, PartialEq)]
pub struct LmResult {
    /// The solution.
    pub x: Vec<f64>,
    /// `½ |r(x)|²` at the solution (data part only, without a prior).
    pub cost: f64,
    /// Iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Residual evaluations (each Jacobian evaluation counts as one too).
    pub evaluations: u64,
    /// Cost after each iteration.
    pub history: Vec<f64>,
    /// True if a tolerance was met (not the iteration limit).
    pub converged: bool,
}

/// The eigenvalue of `JᵀJ` a direction must exceed to be stepped in.
fn subspace_floor(reg: &Regularisation, lmax: f64) -> f64 {
    match reg {
        Regularisation::Subspace {
            rel_threshold,
            se_limit,
        } => {
            let numeric = rel_threshold * rel_threshold * lmax;
            se_limit.map_or(numeric, |lim| numeric.max(1.0 / (lim * lim)))
        }
        Regularisation::Prior { .. } => 0.0,
    }
}

fn half_sq(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// The prior's cost `½ w² |x - center|²` at `x` (0 without a prior).
fn prior_cost(reg: &Regularisation, x: &[f64]) -> f64 {
    match reg {
        Regularisation::Prior { weight, center } => {
            0.5 * weight
                * weight
                * x.iter()
                    .zip(center)
                    .map(|(a, c)| (a - c) * (a - c))
                    .sum::<f64>()
        }
        _ => 0.0,
    }
}

/// The cost LM minimises at `x`: the data's `½ |r|²` plus the prior's.
fn total_cost<P: LeastSquares + ?Sized>(problem: &P, reg: &Regularisation, x: &[f64]) -> f64 {
    half_sq(&problem.residuals(x)) + prior_cost(reg, x)
}

/// One iteration's eigenbasis of the (regularised) Gauss-Newton matrix: its
/// decomposition, largest eigenvalue, the directions stepped in and the gradient's
/// projections on them.
struct StepBasis {
    eig: SymmetricEigen<f64, Dyn>,
    lmax: f64,
    keep: Vec<usize>,
    proj: Vec<f64>,
    /// VᵀSV in the kept basis (None: Gauss-Newton).
    s_kept: Option<DMatrix<f64>>,
    /// Step with the secant model (else Gauss-Newton; `s_kept` still scores both).
    use_secant: bool,
}

impl StepBasis {
    /// The basis of the normal equations `normal` at `x` (the prior's terms added).
    fn new(normal: &Normal, x: &[f64], reg: &Regularisation) -> Self {
        let p = x.len();
        let (mut a, mut g) = (normal.jtj.clone(), normal.jtr.clone());
        if let Regularisation::Prior { weight, center } = reg {
            for k in 0..p {
                a[(k, k)] += weight * weight;
                g[k] += weight * weight * (x[k] - center[k]);
            }
        }
        let eig = SymmetricEigen::new(a);
        let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let floor = subspace_floor(reg, lmax);
        let keep: Vec<usize> = (0..p).filter(|&i| eig.eigenvalues[i] > floor).collect();
        let proj: Vec<f64> = keep
            .iter()
            .map(|&i| eig.eigenvectors.column(i).dot(&g))
            .collect();
        StepBasis {
            eig,
            lmax,
            keep,
            proj,
            s_kept: None,
            use_secant: false,
        }
    }

    /// The basis with the secant curvature `sm` projected on the kept directions, stepping
    /// with it where `use_secant`.
    fn with_secant(mut self, sm: &DMatrix<f64>, use_secant: bool) -> Self {
        let n = self.keep.len();
        let v = DMatrix::from_fn(sm.nrows(), n, |a, j| {
            self.eig.eigenvectors[(a, self.keep[j])]
        });
        let sk = v.transpose() * sm * &v;
        self.s_kept = Some((&sk + sk.transpose()) * 0.5);
        self.use_secant = use_secant;
        self
    }

    /// Whether the secant model predicted the decrease `actual` of `step` better than
    /// Gauss-Newton did.
    fn secant_predicted_better(&self, step: &DVector<f64>, actual: f64) -> bool {
        let Some(sk) = &self.s_kept else {
            return false;
        };
        let z = DVector::from_iterator(
            self.keep.len(),
            self.keep
                .iter()
                .map(|&i| self.eig.eigenvectors.column(i).dot(step)),
        );
        let mut gn = 0.0;
        for (j, &i) in self.keep.iter().enumerate() {
            gn -= self.proj[j] * z[j] + 0.5 * self.eig.eigenvalues[i] * z[j] * z[j];
        }
        let aug = gn - 0.5 * z.dot(&(sk * &z));
        (aug - actual).abs() < (gn - actual).abs()
    }

    /// What the undamped step could still gain: `Σ ½ (v_iᵀ g)² / λ_i` over the kept
    /// directions.
    fn gn_gain(&self) -> f64 {
        self.keep
            .iter()
            .zip(&self.proj)
            .map(|(&i, pj)| 0.5 * pj * pj / self.eig.eigenvalues[i])
            .sum()
    }

    /// The step damped by `mu`, and the decrease the model predicts for it: Gauss-Newton's
    /// in the eigenbasis, or with the secant term `(Λ + VᵀSV + μ I) z = -Vᵀg` solved by
    /// Cholesky (Gauss-Newton's where that is not positive definite at `mu` or predicts
    /// no decrease).
    fn damped_step(&self, mu: f64) -> (DVector<f64>, f64) {
        if let (Some(sk), true) = (&self.s_kept, self.use_secant) {
            let mut a = sk.clone();
            let mut h = sk.clone();
            for (j, &i) in self.keep.iter().enumerate() {
                h[(j, j)] += self.eig.eigenvalues[i];
                a[(j, j)] += self.eig.eigenvalues[i] + mu;
            }
            let g = DVector::from_column_slice(&self.proj);
            if let Some(ch) = a.cholesky() {
                let z = -ch.solve(&g);
                let predicted = -g.dot(&z) - 0.5 * z.dot(&(&h * &z));
                if predicted > 0.0 && predicted.is_finite() {
                    let mut step = DVector::zeros(self.eig.eigenvalues.len());
                    for (j, &i) in self.keep.iter().enumerate() {
                        step += self.eig.eigenvectors.column(i) * z[j];
                    }
                    return (step, predicted);
                }
            }
            // not positive definite at this damping, or no decrease predicted: the
            // Gauss-Newton step below
        }
        let mut step = DVector::zeros(self.eig.eigenvalues.len());
        let mut predicted = 0.0;
        for (j, &i) in self.keep.iter().enumerate() {
            let (l, pj) = (self.eig.eigenvalues[i], self.proj[j]);
            step -= self.eig.eigenvectors.column(i) * (pj / (l + mu));
            predicted += pj * pj * (l + 2.0 * mu) / (2.0 * (l + mu) * (l + mu));
        }
        (step, predicted)
    }
}

/// The secant estimate `S` of the curvature Gauss-Newton leaves out, `Σ r_i ∇²r_i`
/// (after Dennis, Gay & Welsch 1981, NL2SOL): after each step `s = x₊ - x` with gradient
/// change `y = J₊ᵀr₊ - Jᵀr`, `S` is sized down by `τ = min(1, |sᵀy#| / |sᵀSs|)` and given
/// the symmetric rank-two update that makes `S₊ s = y#`, with `y# = y - J₊ᵀJ₊ s` (the
/// part of the gradient's change `JᵀJ` does not explain; NL2SOL's `(J₊ - J)ᵀ r₊` needs
/// the last Jacobian, which LM does not hold, and differs from it at second order):
/// `S₊ = S + (w yᵀ + y wᵀ)/(yᵀs) - (wᵀs) y yᵀ/(yᵀs)²`, `w = y# - S s`; skipped where
/// `yᵀs ≤ 1e-8 |y| |s|`, and `S` set to zero should it ever not be finite.
///
/// Invariant: `s` is symmetric `p × p`.
struct Secant {
    s: DMatrix<f64>,
    /// The last estimate and its gradient `Jᵀr` (the data's).
    prev: Option<(Vec<f64>, DVector<f64>)>,
}

impl Secant {
    fn new(p: usize) -> Self {
        Secant {
            s: DMatrix::zeros(p, p),
            prev: None,
        }
    }

    /// Update for the step to `x`, whose normal equations are `normal`.
    fn update(&mut self, x: &[f64], normal: &Normal) {
        if let Some((xp, gp)) = &self.prev {
            let step = DVector::from_iterator(x.len(), x.iter().zip(xp).map(|(a, b)| a - b));
            let y = &normal.jtr - gp;
            let y_sharp = &y - &normal.jtj * &step;
            let ys = y.dot(&step);
            // (a step nearly orthogonal to the gradient's change says nothing of the
            // curvature and would blow the update up)
            if ys > 1e-8 * y.norm() * step.norm() {
                let sss = step.dot(&(&self.s * &step));
                if sss != 0.0 {
                    self.s *= (step.dot(&y_sharp).abs() / sss.abs()).min(1.0);
                }
                let w = &y_sharp - &self.s * &step;
                self.s += (&w * y.transpose() + &y * w.transpose()) / ys
                    - (&y * y.transpose()) * (w.dot(&step) / (ys * ys));
                if !self.s.iter().all(|v| v.is_finite()) {
                    self.s.fill(0.0);
                }
            }
        }
        self.prev = Some((x.to_vec(), normal.jtr.clone()));
    }
}

/// Where LM stands: the estimate, its cost and the damping (negative: not set yet).
struct Iterate {
    x: Vec<f64>,
    cost: f64,
    mu: f64,
    /// The last iteration's first step was taken.
    first_taken: bool,
    /// The secant model predicted the last step better than Gauss-Newton.
    prefer_secant: bool,
    /// Whether each of the last four accepted steps was extended (bit 0 the latest).
    extended: u8,
}

impl Iterate {
    /// Whether the next first step is tried with its normal equations: where the last
    /// first step was taken and fewer than two of the last four steps were extended (an
    /// extended step's normal equations hold at a point LM leaves, and are made again at
    /// the one it takes).
    fn first_with_normals(&self) -> bool {
        self.first_taken && (self.extended & 0b1111).count_ones() < 2
    }
}

/// Further along an accepted `step` from `x` (to `k = 2, 4, 8` times it) while that keeps
/// lowering the cost below `cn`, the cost at `xn = x + step`; the point and cost kept.
fn extend_step<P: LeastSquares + ?Sized>(
    problem: &P,
    reg: &Regularisation,
    it: &mut Iterate,
    step: &DVector<f64>,
    (mut xn, mut cn): (Vec<f64>, f64),
) -> (Vec<f64>, f64) {
    let mut k = 2.0;
    while k <= 8.0 {
        let xk: Vec<f64> =
            it.x.iter()
                .zip(step.iter())
                .map(|(a, b)| a + k * b)
                .collect();
        let ck = total_cost(problem, reg, &xk);
        if !(ck.is_finite() && ck < cn) {
            break;
        }
        (xn, cn) = (xk, ck);
        k *= 2.0;
    }
    (xn, cn)
}

/// Up to 30 damped steps from `it`, the damping rising by 4 on each rejected one, until
/// one lowers the cost; that one is taken (see the module docs). `None`: none did, else
/// whether the taken step met the relative-cost or step tolerance, and the normal
/// equations at the new estimate when they were evaluated on the way.
///
/// Where the last iteration's first step was taken (as nearly every step is near the
/// minimum), the first step is tried with its normal equations, whose residuals are the
/// ones the test needs: taken, they are the next iteration's, and the residuals are not
/// evaluated twice; same steps, same estimate.
fn take_step<P: LeastSquares + ?Sized>(
    problem: &P,
    opts: &LmOptions,
    basis: &StepBasis,
    it: &mut Iterate,
) -> Option<(bool, Option<Normal>)> {
    let reg = &opts.regularisation;
    for attempt in 0..30 {
        let (step, predicted) = basis.damped_step(it.mu);
        let xn: Vec<f64> = it.x.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
        let (data, normal) = if attempt == 0 && it.first_with_normals() {
            let n = problem.normal_equations(&xn);
            (half_sq(&n.r), Some(n))
        } else {
            (half_sq(&problem.residuals(&xn)), None)
        };
        let cn = data + prior_cost(reg, &xn);
        if cn.is_finite() && cn <= it.cost {
            it.first_taken = attempt == 0;
            let rel = (it.cost - cn) / it.cost.max(1e-300);
            let small_step = step.norm() < opts.xtol;
            // the gain ratio ρ: where the linear model held (ρ > 3/4) the damping
            // falls by 10, else by 3 (it rose by 4 on a rejected step)
            let rho = (it.cost - cn) / predicted.max(1e-300);
            // the data gained more than the model predicted (large residuals, where
            // JᵀJ overstates the curvature): further along the same step while that
            // keeps lowering the cost (one residual evaluation each, up to 8 times)
            let (xk, ck) = if rho > 1.25 {
                extend_step(problem, reg, it, &step, (xn, cn))
            } else {
                (xn, cn)
            };
            // the normal equations evaluated hold at xn only: where the step was not
            // extended (an extension is kept only at a strictly lower cost)
            it.prefer_secant = basis.secant_predicted_better(&step, it.cost - cn);
            let normal = normal.filter(|_| ck == cn);
            it.extended = (it.extended << 1) | u8::from(ck != cn);
            it.x = xk;
            it.cost = ck;
            let shrink = if rho > 0.75 { 10.0 } else { 3.0 };
            it.mu = (it.mu / shrink).max(1e-15 * basis.lmax);
            return Some((rel < opts.ftol || small_step, normal));
        }
        it.mu *= 4.0;
    }
    it.first_taken = false;
    None
}

/// Levenberg-Marquardt as a [`Solver`] of [`LeastSquares`] problems under [`run`]: a
/// population of one, the estimate, whose value is the cost LM minimises (the data's
/// `½ |r|²` plus the prior's). Each iteration is one Gauss-Newton basis, the statistical
/// stop, and one accepted step (see the module docs); the normal equations for the next
/// iteration are evaluated at its end. It converges when the statistical stop or a
/// tolerance is met ([`Solver::converged`]); the iteration budget is the driver's.
///
/// It draws no random numbers: the seed [`run`] is given does not matter.
pub struct Lm {
    opts: LmOptions,
    x0: Vec<f64>,
    it: Option<Iterate>,
    normal: Option<Normal>,
    converged: bool,
    sec: Option<Secant>,
}

impl Lm {
    /// LM from `x0` with `opts` (under [`run`] the [`Termination`] bounds the iterations,
    /// not `opts.max_iters`, which is [`levenberg_marquardt`]'s budget).
    pub fn new(x0: &[f64], opts: &LmOptions) -> Self {
        Lm {
            opts: opts.clone(),
            x0: x0.to_vec(),
            it: None,
            normal: None,
            converged: false,
            sec: None,
        }
    }

    /// `state` with the estimate of `it` as its one member and its best.
    fn state(it: &Iterate, mut state: State) -> State {
        state.population[0].clone_from(&it.x);
        state.fitness[0] = it.cost;
        state.best_x.clone_from(&it.x);
        state.best_f = it.cost;
        state
    }
}

impl<P: LeastSquares + ?Sized> Solver<P> for Lm {
    fn name(&self) -> &'static str {
        "lm"
    }

    fn init(&mut self, problem: &Counted<P>, max_iters: u64, _rng: &mut ChaCha8Rng) -> State {
        assert_eq!(
            self.x0.len(),
            problem.n_params(),
            "x0 has the problem's dimension"
        );
        let x = self.x0.clone();
        let normal = problem.normal_equations(&x);
        let cost = half_sq(&normal.r) + prior_cost(&self.opts.regularisation, &x);
        self.normal = Some(normal);
        self.converged = false;
        let state = State::new(vec![x.clone()], vec![cost], max_iters);
        self.it = Some(Iterate {
            x,
            cost,
            mu: -1.0,
            first_taken: false,
            extended: 0,
            prefer_secant: false,
        });
        state
    }

    fn next_iter(&mut self, problem: &Counted<P>, state: State, _rng: &mut ChaCha8Rng) -> State {
        let (Some(it), Some(normal)) = (self.it.as_mut(), self.normal.as_ref()) else {
            panic!("Lm::next_iter before Lm::init");
        };
        let p = it.x.len();
        let mut basis = StepBasis::new(normal, &it.x, &self.opts.regularisation);
        if self.opts.secant {
            let sec = self.sec.get_or_insert_with(|| Secant::new(p));
            sec.update(&it.x, normal);
            basis = basis.with_secant(&sec.s, it.prefer_secant);
        }
        if it.mu < 0.0 {
            it.mu = self.opts.initial_damping * basis.lmax.max(1e-300);
        }
        // the statistical stop: what the undamped step could still gain, in χ²
        let gn_gain = basis.gn_gain();
        let sigma2 = 2.0 * it.cost / normal.r.len().saturating_sub(p).max(1) as f64;
        if sigma2 > 0.0 && 2.0 * gn_gain / sigma2 < self.opts.chi2_tol {
            self.converged = true;
            return Self::state(it, state);
        }
        match take_step(problem, &self.opts, &basis, it) {
            // no step lowered the cost, or the one taken met a tolerance
            None | Some((true, _)) => self.converged = true,
            Some((false, Some(normal))) => self.normal = Some(normal),
            Some((false, None)) => self.normal = Some(problem.normal_equations(&it.x)),
        }
        Self::state(it, state)
    }

    fn converged(&self) -> bool {
        self.converged
    }
}

/// Minimise `½ |r(x)|²` from `x0` (see the module docs for the step): [`Lm`] under
/// [`run`] for at most `opts.max_iters` iterations, and the data's cost at the end.
pub fn levenberg_marquardt<P: LeastSquares + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &LmOptions,
) -> LmResult {
    let budget = Termination::iters(opts.max_iters as u64);
    let res = run(Lm::new(x0, opts), problem, budget, 0, None);
    let data_cost = half_sq(&problem.residuals(&res.best_x));
    LmResult {
        cost: data_cost,
        x: res.best_x,
        iterations: res.iterations as usize,
        evaluations: res.evaluations + 1,
        history: res.history.iter().skip(1).map(|h| h.best_f).collect(),
        converged: res.stop_reason == StopReason::Converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exponential fit y = a exp(b t) + c, plus an unidentifiable direction d (absent from
    /// the model): LM must fit a, b, c and leave d where it started.
    struct ExpFit {
        t: Vec<f64>,
        y: Vec<f64>,
    }
    impl LeastSquares for ExpFit {
        fn n_params(&self) -> usize {
            4
        }
        fn residuals(&self, x: &[f64]) -> Vec<f64> {
            self.t
                .iter()
                .zip(&self.y)
                .map(|(t, y)| x[0] * (x[1] * t).exp() + x[2] - y)
                .collect()
        }
        fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
            let r = self.residuals(x);
            let j = DMatrix::from_fn(self.t.len(), 4, |i, k| {
                let t = self.t[i];
                match k {
                    0 => (x[1] * t).exp(),
                    1 => x[0] * t * (x[1] * t).exp(),
                    2 => 1.0,
                    _ => 0.0,
                }
            });
            (r, j)
        }
    }

    #[test]
    fn fits_exactly_and_leaves_unseen_directions_alone() {
        let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let y = t.iter().map(|t| 2.0 * (-0.7 * t).exp() + 0.3).collect();
        let p = ExpFit { t, y };
        let res = levenberg_marquardt(&p, &[1.0, -0.1, 0.0, 0.42], &LmOptions::default());
        assert!((res.x[0] - 2.0).abs() < 1e-8, "{:?}", res.x);
        assert!((res.x[1] + 0.7).abs() < 1e-8);
        assert!((res.x[2] - 0.3).abs() < 1e-8);
        assert_eq!(res.x[3], 0.42);
        assert!(res.cost < 1e-20 && res.converged);
        let prior = LmOptions {
            regularisation: Regularisation::Prior {
                weight: 1e-6,
                center: vec![0.0; 4],
            },
            ..Default::default()
        };
        let res = levenberg_marquardt(&p, &[1.0, -0.1, 0.0, 0.42], &prior);
        assert!((res.x[0] - 2.0).abs() < 1e-5, "{:?}", res.x);
        assert!(
            res.x[3].abs() < 0.42,
            "prior pulls the unseen direction home"
        );
    }

    /// Dennis & Schnabel's large-residual example (1983, Example 10.2.4):
    /// `r_i = exp(t_i x) - y_i` at `(t, y) = (1, 2), (2, 4), (3, y₃)`; the further `y₃`
    /// is below 8, the larger the residuals and the slower Gauss-Newton converges. With
    /// the secant term LM reaches the same minimum, where `Σ r_i t_i exp(t_i x) = 0`
    /// (found here by bisection, the independent reference), in fewer iterations.
    #[test]
    fn the_secant_model_converges_faster_on_large_residuals() {
        struct Exp3(f64);
        impl LeastSquares for Exp3 {
            fn n_params(&self) -> usize {
                1
            }
            fn residuals(&self, x: &[f64]) -> Vec<f64> {
                [(1.0, 2.0), (2.0, 4.0), (3.0, self.0)]
                    .iter()
                    .map(|&(t, y)| (t * x[0]).exp() - y)
                    .collect()
            }
            fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
                let j = DMatrix::from_fn(3, 1, |i, _| {
                    let t = (i + 1) as f64;
                    t * (t * x[0]).exp()
                });
                (self.residuals(x), j)
            }
        }
        for y3 in [-1.0, -4.0] {
            let p = Exp3(y3);
            // the gradient's zero, bracketed in [-2, 1] (it is negative at -2, positive at 1)
            let grad = |x: f64| -> f64 {
                let r = p.residuals(&[x]);
                (0..3)
                    .map(|i| {
                        let t = (i + 1) as f64;
                        r[i] * t * (t * x).exp()
                    })
                    .sum()
            };
            let (mut lo, mut hi) = (-2.0, 1.0);
            assert!(grad(lo) < 0.0 && grad(hi) > 0.0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if grad(mid) < 0.0 {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            let opts = |secant| LmOptions {
                secant,
                chi2_tol: 0.0,
                ftol: 1e-15,
                xtol: 1e-12,
                max_iters: 200,
                ..Default::default()
            };
            let gn = levenberg_marquardt(&p, &[1.0], &opts(false));
            let sec = levenberg_marquardt(&p, &[1.0], &opts(true));
            for r in [&gn, &sec] {
                assert!(
                    r.converged && (r.x[0] - lo).abs() < 1e-6,
                    "y3 {y3}: {r:?} vs {lo}"
                );
            }
            assert!(
                sec.iterations < gn.iterations,
                "y3 {y3}: secant {} iterations, Gauss-Newton {}",
                sec.iterations,
                gn.iterations
            );
        }
    }

    #[test]
    fn lm_under_the_driver_is_observed_and_bounded() {
        let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let y = t.iter().map(|t| 2.0 * (-0.7 * t).exp() + 0.3).collect();
        let p = ExpFit { t, y };
        let x0 = [1.0, -0.1, 0.0, 0.42];
        let opts = LmOptions::default();
        let mut seen = Vec::new();
        let mut watch = |s: &State| seen.push((s.iter, s.evals, s.best_f));
        let res = run(
            Lm::new(&x0, &opts),
            &p,
            Termination::iters(50),
            7,
            Some(&mut watch),
        );
        assert_eq!(res.stop_reason, StopReason::Converged);
        let direct = levenberg_marquardt(&p, &x0, &opts);
        assert_eq!(res.best_x, direct.x, "the wrapper is the driver");
        assert_eq!(res.evaluations + 1, direct.evaluations);
        assert_eq!(
            seen.len() as u64,
            res.iterations + 1,
            "init and every iteration"
        );
        assert!(seen.windows(2).all(|w| w[1].2 <= w[0].2 && w[1].1 > w[0].1));
        // an iteration budget and a time limit stop it, unconverged
        let one = run(Lm::new(&x0, &opts), &p, Termination::iters(1), 0, None);
        assert_eq!((one.stop_reason, one.iterations), (StopReason::MaxIters, 1));
        let short = LmOptions {
            max_iters: 1,
            ..opts.clone()
        };
        assert!(!levenberg_marquardt(&p, &x0, &short).converged);
        let now = Termination::iters(50).with_max_time(std::time::Duration::ZERO);
        let none = run(Lm::new(&x0, &opts), &p, now, 0, None);
        assert_eq!(
            (none.stop_reason, none.iterations),
            (StopReason::MaxTime, 0)
        );
        assert_eq!(none.best_x, x0.to_vec());
    }
}
