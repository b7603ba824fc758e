//! What a log can determine about Q: the singular values of the residual Jacobian in
//! the optimisers' scaled coordinates, the identifiable subspace, each parameter's
//! visibility and standard error (docs/design.md §5: gravity never sees a rotation about itself).

use super::refine::NUIS_SCALE;
use super::scaled::Bounds;
use crate::model::{NQ, Q_NAMES};
use crate::objective::{Objective, NNUIS};
use crate::optim::lm::Normal;
use crate::stats::integrated_autocorr_time;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

/// Default standard-error limit of the identifiability report, in scaled coordinates (a
/// fraction of the box half-width): a direction, or a parameter, is determined when the
/// standard error the log's own residual noise implies for it is at most a tenth of the
/// error the box allows (0.01 on a P entry, 0.2 deg/s on a bias with the default box).
/// A statistical criterion: a log with more samples or less noise determines more,
/// whatever the ratio of its singular values.
pub const IDENT_SE_LIMIT: f64 = 0.1;

/// Which combinations of Q the log determines and how well: the spectrum of the scaled
/// residual Jacobian at the solution, with the standard errors the log's residual noise
/// implies, judged against a fraction of the box ([`IDENT_SE_LIMIT`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identifiability {
    /// Singular values of the residual Jacobian in scaled coordinates, descending.
    pub singular_values: Vec<f64>,
    /// The standard-error limit used (scaled coordinates: a fraction of the box).
    pub se_limit: f64,
    /// Each eigen-direction's standard error in scaled coordinates, `σ / sqrt(λ_i)`, in
    /// the order of `singular_values` (infinite for λ = 0).
    pub direction_standard_errors: Vec<f64>,
    /// Number of determined directions: those with a standard error at most `se_limit`.
    pub identifiable: usize,
    /// The parameters that are not determined.
    pub poorly_determined: Vec<String>,
    /// Per parameter: determined, i.e. its marginal standard error (over every
    /// direction) is at most `se_limit` times its half-width.
    pub determined: Vec<bool>,
    /// Per parameter: the fraction (0-1) of its axis inside the determined subspace.
    pub visibility: Vec<f64>,
    /// Standard errors in natural units (P unitless, bias rad/s), from `σ² (JᵀJ)⁻¹`;
    /// `None` for the parameters that are not determined. Epochs are treated as
    /// independent, which is optimistic when filter windows overlap.
    pub standard_errors: Vec<Option<f64>>,
    /// Residual RMS per component (rad), the σ of the covariance.
    pub residual_rms: f64,
    /// True if the nuisance unknowns (initial roll/pitch, reference offset) were
    /// treated as unknown and projected out.
    pub with_nuisance: bool,
    /// The residuals' integrated autocorrelation time the standard errors carry (1:
    /// independent residuals).
    pub autocorr_time: f64,
    /// Per parameter: the marginal standard error in scaled coordinates (infinite when
    /// not determined at all).
    #[serde(skip)]
    pub scaled_standard_errors: Vec<f64>,
    /// The parameters' names.
    #[serde(skip)]
    pub names: Vec<String>,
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
    se_limit: f64,
) -> Identifiability {
    let nuisance = !active.is_empty();
    // the normal equations, accumulated without holding the Jacobian (3 rows an epoch)
    let full = obj.normal_equations(q, att, nuisance);
    let h = bounds.half_widths();
    let qcols: Vec<usize> = (0..NQ).collect();
    let mut ata = full.select_scaled(&qcols, &h).jtj;
    if nuisance {
        let acols: Vec<usize> = active.iter().map(|&k| NQ + k).collect();
        let scale = vec![NUIS_SCALE; acols.len()];
        let mut cols = qcols.clone();
        cols.extend(&acols);
        let mut sc = h.to_vec();
        sc.extend(&scale);
        let both = full.select_scaled(&cols, &sc).jtj;
        ata = schur_out(&both, NQ);
    }
    let names: Vec<&str> = Q_NAMES.to_vec();
    let tau = residual_correlation_time(obj, &full.r);
    let mut id = report_gram(&full.r, ata, &h, &names, se_limit, nuisance);
    id.inflate(tau);
    id
}

/// What the Gram matrix `[[A_qq, A_qa], [A_aq, A_aa]]` of the columns `[Jq, Ja]` (the
/// first `nq` being Jq) leaves of Jq's once Ja's unknowns are projected out:
/// `A_qq - A_qa A_aa⁺ A_aq`, the Gram matrix of `(I - Ja Ja⁺) Jq` ([`project_out`] on the
/// normal equations; the pseudo-inverse drops the directions of `A_aa` below 1e-18 of its
/// largest eigenvalue, the square of `project_out`'s singular-value cut).
pub fn schur_out(both: &DMatrix<f64>, nq: usize) -> DMatrix<f64> {
    let na = both.ncols() - nq;
    let aqq = both.view((0, 0), (nq, nq)).into_owned();
    if na == 0 {
        return aqq;
    }
    let aqa = both.view((0, nq), (nq, na)).into_owned();
    let aaa = both.view((nq, nq), (na, na)).into_owned();
    let eig = SymmetricEigen::new(aaa);
    let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let mut out = aqq;
    for (k, &l) in eig.eigenvalues.iter().enumerate() {
        if lmax > 0.0 && l > 1e-18 * lmax {
            let u = &aqa * eig.eigenvectors.column(k);
            out -= &u * u.transpose() / l;
        }
    }
    // symmetric to the last bit (the eigen-decomposition and the SE read it so)
    (&out + out.transpose()) * 0.5
}

/// The identifiability report of a residual vector `r` and its Jacobian `jq` in scaled
/// coordinates (columns scaled by the half-widths `h`, named `names`): the residual
/// noise `σ² = RSS / (m - p)`, each direction's standard error `σ / sqrt(λ_i)`, each
/// parameter's `σ sqrt(Σ_i v_ki² / λ_i)`, each against `se_limit`.
pub fn report(
    r: &[f64],
    jq: &DMatrix<f64>,
    h: &[f64],
    names: &[&str],
    se_limit: f64,
    with_nuisance: bool,
) -> Identifiability {
    report_gram(r, jq.transpose() * jq, h, names, se_limit, with_nuisance)
}

/// [`report`] from the Gram matrix `JqᵀJq` instead of the Jacobian.
pub fn report_gram(
    r: &[f64],
    jtj: DMatrix<f64>,
    h: &[f64],
    names: &[&str],
    se_limit: f64,
    with_nuisance: bool,
) -> Identifiability {
    let np = jtj.ncols();
    let spec = spectrum(jtj, 0.0);
    let m = r.len();
    let dof = m.saturating_sub(np).max(1);
    let sigma2 = r.iter().map(|v| v * v).sum::<f64>() / dof as f64;
    let sigma = sigma2.sqrt();
    let lmax = spec.eigenvalues.first().copied().unwrap_or(0.0);
    // an eigenvalue at rounding level of the largest is a zero: the direction is unseen
    let positive = |l: f64| l > 1e-13 * lmax && l > 0.0;
    let direction_se: Vec<f64> = spec
        .eigenvalues
        .iter()
        .map(|&l| {
            if positive(l) {
                sigma / l.sqrt()
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let ident: Vec<usize> = (0..np).filter(|&i| direction_se[i] <= se_limit).collect();
    let visibility: Vec<f64> = (0..np)
        .map(|k| {
            ident
                .iter()
                .map(|&i| spec.vectors[(k, i)].powi(2))
                .sum::<f64>()
        })
        .collect();
    let marginal: Vec<f64> = (0..np)
        .map(|k| {
            let var: f64 = (0..np)
                .map(|i| {
                    let w = spec.vectors[(k, i)].powi(2);
                    if w < 1e-24 {
                        0.0
                    } else if positive(spec.eigenvalues[i]) {
                        w / spec.eigenvalues[i]
                    } else {
                        f64::INFINITY
                    }
                })
                .sum::<f64>()
                * sigma2;
            var.sqrt()
        })
        .collect();
    let determined: Vec<bool> = marginal.iter().map(|&se| se <= se_limit).collect();
    Identifiability {
        singular_values: spec.singular_values,
        se_limit,
        direction_standard_errors: direction_se,
        identifiable: ident.len(),
        poorly_determined: (0..np)
            .filter(|&k| !determined[k])
            .map(|k| names[k].to_string())
            .collect(),
        standard_errors: (0..np)
            .map(|k| determined[k].then(|| marginal[k] * h[k]))
            .collect(),
        determined,
        visibility,
        residual_rms: (sigma2 * dof as f64 / m.max(1) as f64).sqrt(),
        with_nuisance,
        autocorr_time: 1.0,
        scaled_standard_errors: marginal,
        names: names.iter().map(|n| n.to_string()).collect(),
    }
}

/// Project the columns of `ja` out of `jq`: `(I - Ja Ja⁺) Jq`, with a pseudo-inverse (a
/// nuisance the log cannot see, e.g. the reference offset along gravity, is a zero
/// column). What remains is what the data determine about `jq`'s unknowns when `ja`'s
/// are unknown too.
pub fn project_out(jq: &mut DMatrix<f64>, ja: &DMatrix<f64>) {
    if ja.ncols() == 0 {
        return;
    }
    let svd = ja.clone().svd(true, false);
    if let Some(u) = svd.u {
        let smax = svd.singular_values.max();
        for (k, sv) in svd.singular_values.iter().enumerate() {
            if *sv > 1e-9 * smax && smax > 0.0 {
                let uk = u.column(k).into_owned();
                let proj = uk.transpose() * &*jq;
                *jq -= &uk * proj;
            }
        }
    }
}

/// How many consecutive epochs' residuals carry one epoch's worth of independent
/// information: the larger of what the filter makes certain (epochs whose windows
/// overlap share their samples: a moving average over w samples of white noise has an
/// autocorrelation time of w, in epochs w / spacing) and what the residuals themselves
/// show (the largest integrated autocorrelation time of the three components).
fn residual_correlation_time(obj: &Objective, r: &[f64]) -> f64 {
    let ep = obj.epochs();
    let by_filter = if ep.len() > 1 {
        let window = ep.iter().map(|e| (e.hi - e.lo + 1) as f64).sum::<f64>() / ep.len() as f64;
        let spacing = (ep[ep.len() - 1].sample - ep[0].sample) as f64 / (ep.len() - 1) as f64;
        (window / spacing.max(1.0)).max(1.0)
    } else {
        1.0
    };
    let measured = (0..3)
        .map(|c| {
            let series: Vec<f64> = r.iter().skip(c).step_by(3).copied().collect();
            integrated_autocorr_time(&series)
        })
        .fold(1.0, f64::max);
    by_filter.max(measured)
}

impl Identifiability {
    /// Scale every standard error by `sqrt(tau)` for residuals correlated over `tau`
    /// samples (their integrated autocorrelation time), and re-judge them.
    pub fn inflate(&mut self, tau: f64) {
        let f = tau.max(1.0).sqrt();
        self.autocorr_time = tau.max(1.0);
        for se in &mut self.direction_standard_errors {
            *se *= f;
        }
        self.identifiable = self
            .direction_standard_errors
            .iter()
            .filter(|se| **se <= self.se_limit)
            .count();
        let mut poorly = Vec::new();
        for (k, se) in self.standard_errors.iter_mut().enumerate() {
            // a stored SE is natural units; its scaled value is marginal / half-width
            if let Some(v) = se {
                *v *= f;
            }
            let scaled = self.scaled_standard_errors[k] * f;
            self.scaled_standard_errors[k] = scaled;
            self.determined[k] = scaled <= self.se_limit;
            if !self.determined[k] {
                *se = None;
                poorly.push(self.names[k].clone());
            }
        }
        self.poorly_determined = poorly;
    }
}

/// The normal equations at `q` (nuisance values zero and fixed) in the optimisers'
/// scaled coordinates: the Q columns scaled by the box half-widths.
pub fn scaled_normal(obj: &Objective, q: &[f64; NQ], bounds: &Bounds) -> Normal {
    let cols: Vec<usize> = (0..NQ).collect();
    obj.normal_equations(q, &[0.0; NNUIS], false)
        .select_scaled(&cols, &bounds.half_widths())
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

    /// Projecting Ja out of Jq and then forming the Gram matrix equals the Schur
    /// complement of the Gram matrix of both, also with a column Ja cannot see (zero).
    #[test]
    fn schur_complement_equals_the_projection() {
        let m = 40;
        let f = |i: usize, k: usize| ((i * 7 + k * 13) % 17) as f64 / 17.0 - 0.4 + 0.01 * k as f64;
        let jq = DMatrix::from_fn(m, 4, f);
        let mut ja = DMatrix::from_fn(m, 3, |i, k| f(i + 3, k + 5) * (1.0 + i as f64 / m as f64));
        ja.column_mut(2).fill(0.0);
        let mut both = DMatrix::zeros(m, 7);
        both.columns_mut(0, 4).copy_from(&jq);
        both.columns_mut(4, 3).copy_from(&ja);
        let mut projected = jq.clone();
        project_out(&mut projected, &ja);
        let want = projected.transpose() * &projected;
        let got = schur_out(&(both.transpose() * &both), 4);
        assert!(
            (&got - &want).amax() < 1e-12 * want.amax(),
            "{got} vs {want}"
        );
    }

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
