//! Standard box-bounded test functions (any dimension D) with their known optimum, as
//! [`Problem`]s evaluated in parallel with rayon (each candidate independently, so the
//! values do not depend on the thread count).
//!
//! | function | box | x* | f* |
//! |---|---|---|---|
//! | sphere | [-100, 100]^D | 0 | 0 |
//! | shifted sphere | [-100, 100]^D | o (fixed, in [-80, 80]^D) | 0 |
//! | Rosenbrock | [-30, 30]^D | 1 | 0 |
//! | Rastrigin | [-5.12, 5.12]^D | 0 | 0 |
//! | Ackley | [-32, 32]^D | 0 | 0 |
//! | Griewank | [-600, 600]^D | 0 | 0 |
//! | Schwefel 2.26 | [-500, 500]^D | 420.9687... | 0 (`418.98288727 D - sum x sin sqrt|x|`) |
//! | shifted Rastrigin | [-5.12, 5.12]^D | o (fixed, in [-4.096, 4.096]^D) | 0 |
//!
//! The shift vectors o come from a fixed `ChaCha8Rng` stream, uniform in 80 % of the box,
//! so the shift at D = 12 is the first 12 coordinates of the shift at D = 30.

use std::f64::consts::{E, PI};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::problem::Problem;

/// Which test function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TestFnKind {
    /// sum x_k^2.
    Sphere,
    /// sum (x_k - o_k)^2.
    ShiftedSphere,
    /// sum 100 (x_{k+1} - x_k^2)^2 + (1 - x_k)^2.
    Rosenbrock,
    /// 10 D + sum x_k^2 - 10 cos(2 pi x_k).
    Rastrigin,
    /// -20 exp(-0.2 sqrt(mean x^2)) - exp(mean cos 2 pi x) + 20 + e.
    Ackley,
    /// 1 + sum x_k^2 / 4000 - prod cos(x_k / sqrt(k)).
    Griewank,
    /// Schwefel 2.26: 418.9828872724338 D - sum x_k sin(sqrt |x_k|).
    Schwefel226,
    /// Rastrigin of x - o.
    ShiftedRastrigin,
}

impl TestFnKind {
    /// All eight kinds, in table order.
    pub const ALL: [TestFnKind; 8] = [
        TestFnKind::Sphere,
        TestFnKind::ShiftedSphere,
        TestFnKind::Rosenbrock,
        TestFnKind::Rastrigin,
        TestFnKind::Ackley,
        TestFnKind::Griewank,
        TestFnKind::Schwefel226,
        TestFnKind::ShiftedRastrigin,
    ];

    /// Short name, e.g. "shifted_sphere".
    pub fn name(&self) -> &'static str {
        match self {
            TestFnKind::Sphere => "sphere",
            TestFnKind::ShiftedSphere => "shifted_sphere",
            TestFnKind::Rosenbrock => "rosenbrock",
            TestFnKind::Rastrigin => "rastrigin",
            TestFnKind::Ackley => "ackley",
            TestFnKind::Griewank => "griewank",
            TestFnKind::Schwefel226 => "schwefel226",
            TestFnKind::ShiftedRastrigin => "shifted_rastrigin",
        }
    }

    /// Half-width of the (symmetric) standard box.
    fn half_width(&self) -> f64 {
        match self {
            TestFnKind::Sphere | TestFnKind::ShiftedSphere => 100.0,
            TestFnKind::Rosenbrock => 30.0,
            TestFnKind::Rastrigin | TestFnKind::ShiftedRastrigin => 5.12,
            TestFnKind::Ackley => 32.0,
            TestFnKind::Griewank => 600.0,
            TestFnKind::Schwefel226 => 500.0,
        }
    }
}

/// Schwefel 2.26 per-dimension optimum value, `-min_x x sin(sqrt|x|)`.
const SCHWEFEL_C: f64 = 418.982_887_272_433_8;
/// Schwefel 2.26 optimum coordinate.
const SCHWEFEL_X: f64 = 420.968_746_359_982;
/// Seed of the shift vectors.
const SHIFT_SEED: u64 = 0x5eed_0f5b;

/// A test function in dimension D, with its box and known optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct TestFunction {
    kind: TestFnKind,
    lower: Vec<f64>,
    upper: Vec<f64>,
    shift: Vec<f64>,
}

impl TestFunction {
    /// The function `kind` in dimension `dim` (>= 1) on its standard box.
    pub fn new(kind: TestFnKind, dim: usize) -> Self {
        assert!(dim >= 1, "dimension must be at least 1");
        let h = kind.half_width();
        let shift = match kind {
            TestFnKind::ShiftedSphere | TestFnKind::ShiftedRastrigin => {
                let mut rng = ChaCha8Rng::seed_from_u64(SHIFT_SEED);
                (0..dim)
                    .map(|_| 0.8 * h * (2.0 * rng.gen::<f64>() - 1.0))
                    .collect()
            }
            _ => vec![0.0; dim],
        };
        Self {
            kind,
            lower: vec![-h; dim],
            upper: vec![h; dim],
            shift,
        }
    }

    /// Sphere on [-100, 100]^D.
    pub fn sphere(dim: usize) -> Self {
        Self::new(TestFnKind::Sphere, dim)
    }
    /// Shifted sphere on [-100, 100]^D.
    pub fn shifted_sphere(dim: usize) -> Self {
        Self::new(TestFnKind::ShiftedSphere, dim)
    }
    /// Rosenbrock on [-30, 30]^D.
    pub fn rosenbrock(dim: usize) -> Self {
        Self::new(TestFnKind::Rosenbrock, dim)
    }
    /// Rastrigin on [-5.12, 5.12]^D.
    pub fn rastrigin(dim: usize) -> Self {
        Self::new(TestFnKind::Rastrigin, dim)
    }
    /// Ackley on [-32, 32]^D.
    pub fn ackley(dim: usize) -> Self {
        Self::new(TestFnKind::Ackley, dim)
    }
    /// Griewank on [-600, 600]^D.
    pub fn griewank(dim: usize) -> Self {
        Self::new(TestFnKind::Griewank, dim)
    }
    /// Schwefel 2.26 on [-500, 500]^D.
    pub fn schwefel226(dim: usize) -> Self {
        Self::new(TestFnKind::Schwefel226, dim)
    }
    /// Shifted Rastrigin on [-5.12, 5.12]^D.
    pub fn shifted_rastrigin(dim: usize) -> Self {
        Self::new(TestFnKind::ShiftedRastrigin, dim)
    }

    /// All eight functions in dimension `dim`.
    pub fn all(dim: usize) -> Vec<Self> {
        TestFnKind::ALL.iter().map(|&k| Self::new(k, dim)).collect()
    }

    /// Which function this is.
    pub fn kind(&self) -> TestFnKind {
        self.kind
    }

    /// Short name, e.g. "rastrigin".
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// The known minimiser x*.
    pub fn optimum_x(&self) -> Vec<f64> {
        let d = self.lower.len();
        match self.kind {
            TestFnKind::Rosenbrock => vec![1.0; d],
            TestFnKind::Schwefel226 => vec![SCHWEFEL_X; d],
            _ => self.shift.clone(),
        }
    }

    /// The known minimum f* = f(x*) (0 for all; Schwefel's constant makes it 0 to ~1e-12 D).
    pub fn optimum_f(&self) -> f64 {
        0.0
    }

    /// f(x) for one candidate.
    pub fn value(&self, x: &[f64]) -> f64 {
        let d = x.len() as f64;
        match self.kind {
            TestFnKind::Sphere => x.iter().map(|v| v * v).sum(),
            TestFnKind::ShiftedSphere => x
                .iter()
                .zip(&self.shift)
                .map(|(v, o)| (v - o) * (v - o))
                .sum(),
            TestFnKind::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            TestFnKind::Rastrigin => rastrigin(x.iter().copied()),
            TestFnKind::ShiftedRastrigin => {
                rastrigin(x.iter().zip(&self.shift).map(|(v, o)| v - o))
            }
            TestFnKind::Ackley => {
                let s2 = x.iter().map(|v| v * v).sum::<f64>() / d;
                let sc = x.iter().map(|v| (2.0 * PI * v).cos()).sum::<f64>() / d;
                -20.0 * (-0.2 * s2.sqrt()).exp() - sc.exp() + 20.0 + E
            }
            TestFnKind::Griewank => {
                let s = x.iter().map(|v| v * v).sum::<f64>() / 4000.0;
                let p: f64 = x
                    .iter()
                    .enumerate()
                    .map(|(k, v)| (v / ((k + 1) as f64).sqrt()).cos())
                    .product();
                1.0 + s - p
            }
            TestFnKind::Schwefel226 => {
                SCHWEFEL_C * d - x.iter().map(|v| v * v.abs().sqrt().sin()).sum::<f64>()
            }
        }
    }
}

/// Rastrigin of the (possibly shifted) coordinates z.
fn rastrigin(z: impl Iterator<Item = f64>) -> f64 {
    z.map(|v| 10.0 + v * v - 10.0 * (2.0 * PI * v).cos()).sum()
}

impl Problem for TestFunction {
    fn dim(&self) -> usize {
        self.lower.len()
    }
    fn lower(&self) -> &[f64] {
        &self.lower
    }
    fn upper(&self) -> &[f64] {
        &self.upper
    }
    /// Parallel over candidates (rayon); no native quality (returns `false`).
    fn eval_batch(
        &self,
        xs: &[Vec<f64>],
        values: &mut [f64],
        _quality: Option<&mut [f64]>,
    ) -> bool {
        xs.par_iter()
            .zip(values.par_iter_mut())
            .for_each(|(x, v)| *v = self.value(x));
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optimum_values() {
        for d in [1, 2, 12, 30] {
            for f in TestFunction::all(d) {
                let x = f.optimum_x();
                assert_eq!(x.len(), d);
                let v = f.value(&x);
                assert!(
                    (v - f.optimum_f()).abs() < 1e-9 * d as f64,
                    "{} D={d}: f(x*) = {v}",
                    f.name()
                );
                assert!(x
                    .iter()
                    .zip(f.lower())
                    .zip(f.upper())
                    .all(|((v, l), u)| v >= l && v <= u));
                // x* is a minimum: small perturbations do not go lower
                let mut y = x.clone();
                y[0] += 1e-3;
                assert!(f.value(&y) >= v, "{}", f.name());
            }
        }
    }

    #[test]
    fn known_values_away_from_optimum() {
        let ones = vec![1.0; 3];
        assert_eq!(TestFunction::sphere(3).value(&ones), 3.0);
        assert_eq!(TestFunction::rastrigin(3).value(&ones), 3.0);
        assert_eq!(TestFunction::rosenbrock(3).value(&[0.0; 3]), 2.0);
        assert!(
            (TestFunction::griewank(1).value(&[PI / 2.0]) - (1.0 + PI * PI / 16000.0)).abs()
                < 1e-15
        );
        // The shift of D = 12 is the prefix of the shift of D = 30.
        let s12 = TestFunction::shifted_sphere(12).optimum_x();
        let s30 = TestFunction::shifted_sphere(30).optimum_x();
        assert_eq!(&s30[..12], &s12[..]);
        assert!(s30.iter().all(|v| v.abs() <= 80.0));
    }

    #[test]
    fn batch_equals_single() {
        let f = TestFunction::ackley(5);
        let xs: Vec<Vec<f64>> = (0..17).map(|i| vec![i as f64 * 0.3 - 2.0; 5]).collect();
        let mut v = vec![0.0; xs.len()];
        assert!(!f.eval_batch(&xs, &mut v, None));
        for (x, vi) in xs.iter().zip(&v) {
            assert_eq!(f.value(x).to_bits(), vi.to_bits());
        }
    }
}
