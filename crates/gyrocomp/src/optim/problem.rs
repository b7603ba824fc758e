//! The problem interface every optimiser minimises.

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
