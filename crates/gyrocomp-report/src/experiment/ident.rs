//! Parameter error against the truth, split into the directions the log identifies and
//! those it does not.
//!
//! In the optimisers' scaled coordinates `x = (Q - Q_nominal) / h` (h = box half-widths),
//! the identifiable subspace is spanned by the eigenvectors of `JᵀJ` whose
//! standard error `σ / sqrt(λ)` is at most the report's limit, with `J` the residual
//! Jacobian (columns scaled by h) at the true Q and the aligned initial attitude. The
//! error `e = x_est - x_true` is projected onto that subspace (`e_id = V Vᵀ e`) and its
//! complement (`e_un = e - e_id`). Norms are in half-widths: 1 = one box half-width.

use gyrocomp::calibrate::Bounds;
use gyrocomp::model::{NQ, Q_NAMES};
use gyrocomp::objective::Objective;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The identifiable subspace of a log at a point.
#[derive(Clone, Debug)]
pub struct Subspace {
    /// Orthonormal basis (12 x k) of the identifiable directions, scaled coordinates.
    pub basis: DMatrix<f64>,
    /// Singular values of the scaled Jacobian, descending.
    pub singular_values: Vec<f64>,
}

impl Subspace {
    /// Number of identifiable directions.
    pub fn rank(&self) -> usize {
        self.basis.ncols()
    }

    /// Each identifiable direction in words: its components above 0.25 in magnitude,
    /// e.g. `+0.71 P13 -0.70 bx` (scaled coordinates), with its singular value.
    pub fn describe(&self) -> Vec<String> {
        (0..self.rank())
            .map(|c| {
                let col = self.basis.column(c);
                // sign convention: largest component positive
                let big = (0..NQ)
                    .max_by(|&a, &b| col[a].abs().total_cmp(&col[b].abs()))
                    .unwrap_or(0);
                let sgn = if col[big] < 0.0 { -1.0 } else { 1.0 };
                let mut idx: Vec<usize> = (0..NQ).filter(|&k| col[k].abs() > 0.25).collect();
                idx.sort_by(|&a, &b| col[b].abs().total_cmp(&col[a].abs()));
                let terms: Vec<String> = idx
                    .iter()
                    .map(|&k| format!("{:+.2} {}", sgn * col[k], Q_NAMES[k]))
                    .collect();
                format!("σ = {:.2e}: {}", self.singular_values[c], terms.join(" "))
            })
            .collect()
    }

    /// Number of directions whose singular value is within a factor 10 of the largest.
    pub fn strong(&self) -> usize {
        let smax = self.singular_values.first().copied().unwrap_or(0.0);
        self.singular_values
            .iter()
            .filter(|&&s| smax > 0.0 && s > 0.1 * smax)
            .count()
    }

    /// Split a scaled-coordinate vector into its identifiable and unidentifiable parts.
    pub fn split(&self, e: &[f64]) -> Split {
        let v = DVector::from_column_slice(e);
        let id = &self.basis * (self.basis.transpose() * &v);
        let un = &v - &id;
        Split {
            total: v.norm(),
            identifiable: id.norm(),
            unidentifiable: un.norm(),
        }
    }
}

/// Norms of a vector and of its two parts, in scaled units (box half-widths).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Split {
    /// |e|.
    pub total: f64,
    /// |e_id|, the part the log determines.
    pub identifiable: f64,
    /// |e_un|, the part the log cannot see.
    pub unidentifiable: f64,
}

/// The determined subspace at `q` (usually the truth), Q columns only: the directions
/// whose standard error from the residual noise at `q` is at most `se_limit` (scaled
/// coordinates, as the calibration's report).
pub fn subspace_at(obj: &Objective, q: &[f64; NQ], bounds: &Bounds, se_limit: f64) -> Subspace {
    let (r, jq) = gyrocomp::calibrate::scaled_factor(obj, q, bounds);
    let h = bounds.half_widths();
    let names = gyrocomp::model::Q_NAMES.to_vec();
    let id = gyrocomp::calibrate::ident::report(&r, &jq, &h, &names, se_limit, false);
    let spec = gyrocomp::calibrate::ident::spectrum_of(&jq);
    let basis = spec.vectors.columns(0, id.identifiable).into_owned();
    let sv = spec.singular_values;
    Subspace {
        basis,
        singular_values: sv,
    }
}

/// The error of `q_est` against `q_true` in scaled coordinates, split by `sub`.
pub fn param_error(
    sub: &Subspace,
    bounds: &Bounds,
    q_est: &[f64; NQ],
    q_true: &[f64; NQ],
) -> Split {
    let a = bounds.x_of(q_est);
    let b = bounds.x_of(q_true);
    let e: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    sub.split(&e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_is_orthogonal() {
        let mut basis = DMatrix::zeros(NQ, 2);
        basis[(0, 0)] = 1.0;
        basis[(1, 1)] = 1.0;
        let sub = Subspace {
            basis,
            singular_values: vec![1.0; NQ],
        };
        assert_eq!(sub.rank(), 2);
        let mut e = vec![0.0; NQ];
        e[0] = 3.0;
        e[5] = 4.0;
        let s = sub.split(&e);
        assert!((s.total - 5.0).abs() < 1e-12);
        assert!((s.identifiable - 3.0).abs() < 1e-12);
        assert!((s.unidentifiable - 4.0).abs() < 1e-12);
    }
}
