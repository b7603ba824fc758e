//! What a log can determine about Q: the singular values of the residual Jacobian in
//! the optimisers' scaled coordinates, the identifiable subspace, each parameter's
//! visibility and standard error (docs/design.md §5: gravity never sees a rotation about itself).

use super::refine::NUIS_SCALE;
use super::scaled::Bounds;
use crate::model::{NQ, Q_NAMES};
use crate::objective::{Objective, NNUIS};
use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

/// Default relative singular-value threshold of the identifiability report: a direction
/// of the scaled residual Jacobian is identifiable when `σ_i > 0.03 σ_max`. Measured on
/// the default simulations (`gyrocomp calibrate --method lm`): the level turntable has
/// σ/σ_max = 1, 1, then 0.022 (a z-scale direction seen only through the accelerometer
/// bias's misalignment) and below 5e-4; the multi-axis log's smallest is 0.095; the
/// drilling log 1, 0.97, 0.25, 0.052, then 0.006. So 0.03 reports 2, 12 and 4, the
/// counts the physics predicts (docs/design.md §5).
pub const IDENT_REL_THRESHOLD: f64 = 0.03;

/// Which combinations of Q the log determines (singular values of the scaled residual
/// Jacobian at the solution) and how well.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identifiability {
    /// Singular values of the residual Jacobian in scaled coordinates, descending.
    pub singular_values: Vec<f64>,
    /// The relative threshold used.
    pub rel_threshold: f64,
    /// Number of identifiable directions (of 12).
    pub identifiable: usize,
    /// Parameters more than half of whose axis lies in the unidentifiable subspace.
    pub poorly_determined: Vec<String>,
    /// Per parameter: the fraction (0-1) of its axis inside the identifiable subspace.
    pub visibility: Vec<f64>,
    /// Standard errors in natural units (P unitless, bias rad/s), from
    /// `σ² (JᵀJ)⁺` on the identifiable subspace, `None` for poorly determined ones.
    /// Epochs are treated as independent, which is optimistic when filter windows
    /// overlap.
    pub standard_errors: Vec<Option<f64>>,
    /// Residual RMS per component (rad), the σ of the covariance.
    pub residual_rms: f64,
    /// True if the nuisance unknowns (initial roll/pitch, reference offset) were
    /// treated as unknown and projected out.
    pub with_nuisance: bool,
}

/// The identifiability of Q on a log at the candidate `q` (nuisance values `att`); with
/// `nuisance`, the nuisance columns are projected out first (what the log determines
/// about Q when those are unknown too).
pub fn identifiability(
    obj: &Objective,
    q: &[f64; NQ],
    att: &[f64; NNUIS],
    bounds: &Bounds,
    active: &[usize],
    rel_threshold: f64,
) -> Identifiability {
    let nuisance = !active.is_empty();
    let (r, j) = scaled_jacobian(obj, q, att, nuisance, bounds);
    let h = bounds.half_widths();
    let mut jq = j.columns(0, NQ).into_owned();
    if nuisance {
        let mut ja = DMatrix::zeros(j.nrows(), active.len());
        for (c, &k) in active.iter().enumerate() {
            ja.set_column(c, &(j.column(NQ + k) * NUIS_SCALE));
        }
        // project out the nuisance columns: (I - Ja Ja⁺) Jq, with a pseudo-inverse (a
        // nuisance the log cannot see, e.g. the reference offset along gravity, is a
        // zero column)
        let svd = ja.clone().svd(true, false);
        if let Some(u) = svd.u {
            let smax = svd.singular_values.max();
            for (k, sv) in svd.singular_values.iter().enumerate() {
                if *sv > 1e-9 * smax && smax > 0.0 {
                    let uk = u.column(k).into_owned();
                    let proj = uk.transpose() * &jq;
                    jq -= &uk * proj;
                }
            }
        }
    }
    let names: Vec<&str> = Q_NAMES.to_vec();
    report(&r, &jq, &h, &names, rel_threshold, nuisance)
}

/// The identifiability report of a residual vector `r` and its Jacobian `jq` in scaled
/// coordinates (columns scaled by the half-widths `h`, named `names`).
pub fn report(
    r: &[f64],
    jq: &DMatrix<f64>,
    h: &[f64],
    names: &[&str],
    rel_threshold: f64,
    with_nuisance: bool,
) -> Identifiability {
    let np = jq.ncols();
    let spec = spectrum(jq.transpose() * jq, rel_threshold);
    let ident: Vec<usize> = (0..spec.identifiable).collect();
    let m = r.len();
    let dof = m.saturating_sub(ident.len()).max(1);
    let sigma2 = r.iter().map(|v| v * v).sum::<f64>() / dof as f64;
    let visibility: Vec<f64> = (0..np)
        .map(|k| {
            ident
                .iter()
                .map(|&i| spec.vectors[(k, i)].powi(2))
                .sum::<f64>()
        })
        .collect();
    let standard_errors = (0..np)
        .map(|k| {
            if visibility[k] < 0.5 {
                return None;
            }
            let var: f64 = ident
                .iter()
                .map(|&i| spec.vectors[(k, i)].powi(2) / spec.eigenvalues[i])
                .sum::<f64>()
                * sigma2;
            Some(var.sqrt() * h[k])
        })
        .collect();
    Identifiability {
        singular_values: spec.singular_values,
        rel_threshold,
        identifiable: ident.len(),
        poorly_determined: (0..np)
            .filter(|&k| visibility[k] < 0.5)
            .map(|k| names[k].to_string())
            .collect(),
        visibility,
        standard_errors,
        residual_rms: (sigma2 * dof as f64 / m.max(1) as f64).sqrt(),
        with_nuisance,
    }
}

/// Residuals and Jacobian at `q` with the Q columns scaled by the box half-widths (the
/// optimisers' coordinates); nuisance columns (when `nuisance`) are left in rad.
pub fn scaled_jacobian(
    obj: &Objective,
    q: &[f64; NQ],
    n: &[f64; NNUIS],
    nuisance: bool,
    bounds: &Bounds,
) -> (Vec<f64>, DMatrix<f64>) {
    let (r, mut j) = obj.residuals_jacobian(q, n, nuisance);
    for (k, hk) in bounds.half_widths().iter().enumerate() {
        j.column_mut(k).scale_mut(*hk);
    }
    (r, j)
}

/// The spectrum of a Gauss-Newton matrix `JᵀJ`, in descending order.
///
/// Invariant: `singular_values[c] = sqrt(max(eigenvalues[c], 0))` is non-increasing in
/// `c`, column `c` of `vectors` is its unit eigenvector, and the first `identifiable`
/// columns are those with `σ_c > rel σ_max` (none if `σ_max = 0`).
pub struct Spectrum {
    /// Singular values of J, descending.
    pub singular_values: Vec<f64>,
    /// Eigenvalues of JᵀJ, in the same order.
    pub eigenvalues: Vec<f64>,
    /// Eigenvectors (columns), in the same order.
    pub vectors: DMatrix<f64>,
    /// How many directions pass the relative threshold.
    pub identifiable: usize,
}

/// Eigen-decompose `JᵀJ` and count the directions with `σ > rel σ_max`.
pub fn spectrum(jtj: DMatrix<f64>, rel: f64) -> Spectrum {
    let n = jtj.nrows();
    let eig = SymmetricEigen::new(jtj);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let eigenvalues: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let singular_values: Vec<f64> = eigenvalues.iter().map(|e| e.max(0.0).sqrt()).collect();
    let mut vectors = DMatrix::zeros(n, n);
    for (c, &i) in order.iter().enumerate() {
        vectors.set_column(c, &eig.eigenvectors.column(i));
    }
    let smax = singular_values.first().copied().unwrap_or(0.0);
    let identifiable = singular_values
        .iter()
        .filter(|&&s| smax > 0.0 && s > rel * smax)
        .count();
    Spectrum {
        singular_values,
        eigenvalues,
        vectors,
        identifiable,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectrum_sorts_and_counts_against_the_threshold() {
        // J = diag(0.5, 10, 0.01) in a rotated basis: JᵀJ = R diag(s²) Rᵀ
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let d = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(0.25, 100.0, 1e-4));
        let m = r.matrix() * d * r.matrix().transpose();
        let s = spectrum(DMatrix::from_column_slice(3, 3, m.as_slice()), 0.03);
        assert!((s.singular_values[0] - 10.0).abs() < 1e-12);
        assert!((s.singular_values[1] - 0.5).abs() < 1e-12);
        assert!((s.singular_values[2] - 0.01).abs() < 1e-9);
        assert_eq!(s.identifiable, 2); // 0.01 < 0.03 * 10 < 0.5
                                       // the leading vector is R's second column
        let v = s.vectors.column(0);
        let e = r.matrix().column(1);
        assert!(
            (v.dot(&nalgebra::DVector::from_column_slice(e.as_slice()))
                .abs()
                - 1.0)
                .abs()
                < 1e-12
        );
        assert_eq!(spectrum(DMatrix::zeros(2, 2), 0.03).identifiable, 0);
    }
}
