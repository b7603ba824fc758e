//! The problem interfaces the optimisers minimise: a box-bounded objective
//! ([`Problem`], for PSO, MOA and IMOA) and a least-squares problem with an exact
//! Jacobian ([`LeastSquares`], for LM).

use nalgebra::{DMatrix, DVector};

/// A box-bounded minimisation problem f: R^D -> R.
///
/// Invariant: `lower().len() == upper().len() == dim()` and `lower()[k] < upper()[k]`.
/// `eval_batch` must be a pure function of its inputs (same inputs, same outputs, whatever
/// the thread count), so that optimisers are reproducible when they evaluate in parallel.
pub trait Problem: Sync {
    /// Dimension D.
    fn dim(&self) -> usize;
    /// Lower bounds of the box.
    fn lower(&self) -> &[f64];
    /// Upper bounds of the box.
    fn upper(&self) -> &[f64];
    /// Evaluate every candidate `xs[i]` (each of length D) into `values[i]`.
    ///
    /// When `quality` is `Some`, the problem may also fill `quality[i]` with a native
    /// quality in [0, 1] (1 = perfect; for the gyro objective the mean cos of the gravity
    /// angles, the guidance factor beta of IMOA eq. 6) and return `true`; a problem
    /// without one leaves it untouched and returns `false`.
    fn eval_batch(&self, xs: &[Vec<f64>], values: &mut [f64], quality: Option<&mut [f64]>) -> bool;
    /// A reference estimate (IMOA eq. 8: the least-squares estimate), if one exists.
    fn reference(&self) -> Option<Vec<f64>> {
        None
    }
}

/// Gauss-Newton normal equations of a residual vector: `r`, `JᵀJ` and `Jᵀr`.
///
/// Invariant: `jtj` is square and symmetric with as many columns as `jtr` has rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Normal {
    /// The residuals.
    pub r: Vec<f64>,
    /// `JᵀJ`.
    pub jtj: DMatrix<f64>,
    /// `Jᵀr`.
    pub jtr: DVector<f64>,
}

impl Normal {
    /// The normal equations of a held Jacobian `j` of the residuals `r`.
    pub fn of_jacobian(r: Vec<f64>, j: &DMatrix<f64>) -> Self {
        let jt = j.transpose();
        let jtr = &jt * DVector::from_column_slice(&r);
        Normal {
            jtj: &jt * j,
            jtr,
            r,
        }
    }

    /// The normal equations in the coordinates `y` with `x[cols[i]] = y[i] / scale[i]`:
    /// the columns `cols` of J, column `i` scaled by `scale[i]`.
    pub fn select_scaled(self, cols: &[usize], scale: &[f64]) -> Self {
        let n = cols.len();
        Normal {
            r: self.r,
            jtj: DMatrix::from_fn(n, n, |a, b| {
                self.jtj[(cols[a], cols[b])] * scale[a] * scale[b]
            }),
            jtr: DVector::from_fn(n, |a, _| self.jtr[cols[a]] * scale[a]),
        }
    }
}

/// A least-squares problem with an exact Jacobian.
pub trait LeastSquares {
    /// Number of unknowns.
    fn n_params(&self) -> usize;
    /// The residual vector r(x).
    fn residuals(&self, x: &[f64]) -> Vec<f64>;
    /// r(x) and its Jacobian ∂r/∂x (rows: residuals, columns: unknowns).
    fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>);
    /// r(x) and the normal equations `JᵀJ`, `Jᵀr` (what LM steps from; by default from
    /// [`LeastSquares::residuals_jacobian`], a problem with many residuals accumulates
    /// them without holding J).
    fn normal_equations(&self, x: &[f64]) -> Normal {
        let (r, j) = self.residuals_jacobian(x);
        Normal::of_jacobian(r, &j)
    }
}
