//! What a log can determine about Q: the singular values of the residual Jacobian in
//! the optimisers' scaled coordinates, the identifiable subspace, each parameter's
//! visibility and standard error (docs/design.md §5: gravity never sees a rotation about itself).

use super::refine::NUIS_SCALE;
use super::scaled::Bounds;
use crate::model::{NQ, Q_NAMES};
use crate::objective::{Objective, NNUIS};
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
    /// Blocks of the delete-a-block jackknife that widened the standard errors (0: not
    /// run, [`jackknife_scaled`]).
    pub jackknife_blocks: usize,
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
    // the Jacobian's triangular factor, accumulated epoch by epoch (J = Q R: R has J's
    // singular values and right singular vectors, and Q is orthonormal, so projecting
    // the nuisance columns out of R's is projecting them out of J's); the Jacobian
    // itself (3 rows an epoch) is never held
    let mut cols: Vec<usize> = (0..NQ).collect();
    cols.extend(active.iter().map(|&k| NQ + k));
    let h = bounds.half_widths();
    // the factor's pass and the jackknife's are independent: one on each core
    let ((r, qr), jk) = rayon::join(
        || obj.r_factor(q, att, &cols),
        || jackknife_scaled(obj, q, att, &h, active),
    );
    let mut rf = qr.r;
    for (c, mut col) in rf.column_iter_mut().enumerate() {
        col *= if c < NQ { h[c] } else { NUIS_SCALE };
    }
    let mut jq = rf.columns(0, NQ).into_owned();
    if nuisance {
        let ja = rf.columns(NQ, active.len()).into_owned();
        project_out(&mut jq, &ja);
    }
    let names: Vec<&str> = Q_NAMES.to_vec();
    let tau = residual_correlation_time(obj, &r);
    let mut id = report(&r, &jq, &h, &names, se_limit, nuisance);
    id.inflate(tau);
    if let Some(jk) = jk {
        id.widen(&jk, &h, JACKKNIFE_BLOCKS);
    }
    id
}

/// Blocks of eq. 5's delete-a-block jackknife.
pub const JACKKNIFE_BLOCKS: usize = 16;

/// The delete-a-block jackknife standard errors of Q in scaled coordinates on eq. 5
/// (`None` with fewer than four epochs a block). The epochs are cut into
/// [`JACKKNIFE_BLOCKS`] contiguous blocks; the fit without block b is one Gauss-Newton
/// step from the whole fit, `Δ_b = −(A − A_b)⁺ (g − g_b)` with `A_b = J_bᵀ J_b`,
/// `g_b = J_bᵀ r_b` (scaled columns, the nuisance unknowns fitted too; the pseudo-inverse
/// on eigenvalues above 1e-6 of the largest, LM's subspace), and
/// `var_k = (B − 1)/B Σ_b (Δ_bk − Δ̄_k)²` (Efron's jackknife). Residuals correlated over
/// a block or more (a wandering bias, a random walk of the attitude) widen it where the
/// autocorrelation time of a short log does not see them.
pub fn jackknife_scaled(
    obj: &Objective,
    q: &[f64; NQ],
    att: &[f64; NNUIS],
    h: &[f64],
    active: &[usize],
) -> Option<Vec<f64>> {
    let b = JACKKNIFE_BLOCKS;
    if obj.poses().is_some() || obj.epochs().len() < 4 * b {
        return None;
    }
    let mut cols: Vec<usize> = (0..NQ).collect();
    cols.extend(active.iter().map(|&k| NQ + k));
    let scale: Vec<f64> = cols
        .iter()
        .map(|&c| if c < NQ { h[c] } else { NUIS_SCALE })
        .collect();
    let parts = obj.block_normals(q, att, &cols, &scale, b);
    let p = cols.len();
    let mut a = DMatrix::<f64>::zeros(p, p);
    let mut g = nalgebra::DVector::<f64>::zeros(p);
    for (ab, gb) in &parts {
        a += ab;
        g += gb;
    }
    let mut deltas: Vec<Vec<f64>> = Vec::with_capacity(b);
    for (ab, gb) in &parts {
        let m = &a - ab;
        let eig = SymmetricEigen::new(m);
        let lmax = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
        if !(lmax > 0.0 && lmax.is_finite()) {
            return None;
        }
        let rhs = -(&g - gb);
        let mut d = nalgebra::DVector::<f64>::zeros(p);
        for (i, &l) in eig.eigenvalues.iter().enumerate() {
            if l > 1e-6 * lmax {
                let v = eig.eigenvectors.column(i);
                d += v * (v.dot(&rhs) / l);
            }
        }
        deltas.push(d.iter().take(NQ).copied().collect());
    }
    let bf = b as f64;
    Some(
        (0..NQ)
            .map(|k| {
                let mean = deltas.iter().map(|d| d[k]).sum::<f64>() / bf;
                let ss = deltas.iter().map(|d| (d[k] - mean).powi(2)).sum::<f64>();
                ((bf - 1.0) / bf * ss).sqrt()
            })
            .collect(),
    )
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
    let np = jq.ncols();
    let spec = spectrum_of(jq);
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
        jackknife_blocks: 0,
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
    /// Widen each parameter's standard error to at least `jk` (scaled coordinates, the
    /// jackknife's, [`jackknife_scaled`]; `h` the half-widths), and re-judge it.
    pub fn widen(&mut self, jk: &[f64], h: &[f64], blocks: usize) {
        self.jackknife_blocks = blocks;
        for k in 0..self.scaled_standard_errors.len().min(jk.len()) {
            let scaled = self.scaled_standard_errors[k].max(jk[k]);
            self.judge(k, scaled, scaled * h[k]);
        }
        self.list_poorly_determined();
    }

    /// Parameter `k`'s scaled standard error is now `scaled`, `natural` in its own unit:
    /// determined when `scaled` is within the limit (and only then given a value).
    fn judge(&mut self, k: usize, scaled: f64, natural: f64) {
        self.scaled_standard_errors[k] = scaled;
        self.determined[k] = scaled <= self.se_limit;
        self.standard_errors[k] = self.determined[k].then_some(natural);
    }

    /// `poorly_determined` from `determined`.
    fn list_poorly_determined(&mut self) {
        self.poorly_determined = (0..self.determined.len())
            .filter(|&k| !self.determined[k])
            .map(|k| self.names[k].clone())
            .collect();
    }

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
        for k in 0..self.standard_errors.len() {
            // a stored SE is natural units (none when undetermined, which widening by
            // f >= 1 keeps undetermined)
            let natural = self.standard_errors[k].map_or(f64::NAN, |v| v * f);
            self.judge(k, self.scaled_standard_errors[k] * f, natural);
        }
        self.list_poorly_determined();
    }
}

/// The residuals at `q` (nuisance values zero and fixed) and their Jacobian's
/// triangular factor in the optimisers' scaled coordinates (the Q columns scaled by the
/// box half-widths): `R` with `RᵀR = JᵀJ`, `p × p`, accumulated without holding J.
pub fn scaled_factor(obj: &Objective, q: &[f64; NQ], bounds: &Bounds) -> (Vec<f64>, DMatrix<f64>) {
    let cols: Vec<usize> = (0..NQ).collect();
    let (r, qr) = obj.r_factor(q, &[0.0; NNUIS], &cols);
    let mut rf = qr.r;
    for (mut col, h) in rf.column_iter_mut().zip(bounds.half_widths()) {
        col *= h;
    }
    (r, rf)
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

/// The spectrum of `JᵀJ` from an SVD of `J` itself (or of any matrix with its Gram
/// matrix, such as its triangular factor R), without the squared condition number of
/// forming `JᵀJ`: the weakest directions' singular values and vectors keep their
/// accuracy. Counts nothing as identifiable (`identifiable` is 0); a `J` with fewer rows
/// than columns (its null space needs the full eigenbasis) or a non-finite entry goes
/// through [`spectrum`].
pub fn spectrum_of(j: &DMatrix<f64>) -> Spectrum {
    let n = j.ncols();
    // (nalgebra's SVD panics on a NaN singular value; a degenerate fit's non-finite
    // Jacobian goes the eigen way, which reports it without panicking)
    if j.nrows() < n || !j.iter().all(|v| v.is_finite()) {
        return spectrum(j.transpose() * j, 0.0);
    }
    let svd = j.clone().svd(false, true);
    let Some(vt) = svd.v_t else {
        return spectrum(j.transpose() * j, 0.0);
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let singular_values: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let mut vectors = DMatrix::zeros(n, n);
    for (c, &i) in order.iter().enumerate() {
        vectors.set_column(c, &vt.row(i).transpose());
    }
    Spectrum {
        eigenvalues: singular_values.iter().map(|s| s * s).collect(),
        singular_values,
        vectors,
        identifiable: 0,
    }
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

    /// The SVD spectrum of J equals the eigen-decomposition of JᵀJ on a well-conditioned
    /// J, and keeps the weak direction that forming JᵀJ loses to rounding.
    #[test]
    fn the_svd_spectrum_keeps_the_weak_directions() {
        let m = 60;
        let f = |i: usize, k: usize| ((i * 7 + k * 13) % 17) as f64 / 17.0 - 0.4 + 0.01 * k as f64;
        let j = DMatrix::from_fn(m, 4, f);
        let (a, b) = (spectrum_of(&j), spectrum(j.transpose() * &j, 0.0));
        for (x, y) in a.singular_values.iter().zip(&b.singular_values) {
            assert!((x - y).abs() < 1e-12 * a.singular_values[0], "{x} {y}");
        }
        // a column nearly a combination of the others: σ_min = 1e-9 σ_max is at the
        // rounding level of JᵀJ (1e-16 of σ_max²) but exact in the SVD
        let mut weak = j.clone();
        let c = j.column(0) + j.column(1) * 0.5;
        let e = DMatrix::from_fn(m, 1, |i, _| if i % 2 == 0 { 1e-9 } else { -1e-9 });
        weak.set_column(3, &(c + e.column(0)));
        let s = spectrum_of(&weak);
        let svd = weak.clone().svd(false, false);
        let smallest = svd.singular_values.min();
        assert!((s.singular_values[3] - smallest).abs() < 1e-6 * smallest);
        assert!(s.singular_values[3] > 1e-10 && s.singular_values[3] < 1e-7);
        // a non-finite Jacobian does not panic
        weak[(0, 0)] = f64::NAN;
        assert_eq!(spectrum_of(&weak).singular_values.len(), 4);
    }

    /// The triangular factor built row by row has the Jacobian's Gram matrix, and the
    /// nuisance columns projected out of it leave the spectrum of the projected Jacobian.
    #[test]
    fn the_row_factor_stands_for_the_jacobian() {
        use crate::optim::lm::RowQr;
        let m = 50;
        let f = |i: usize, k: usize| ((i * 11 + k * 5) % 23) as f64 / 23.0 - 0.5 + 0.02 * k as f64;
        let j = DMatrix::from_fn(m, 6, f);
        let mut qr = RowQr::new(6);
        for i in 0..m {
            let mut row: Vec<f64> = j.row(i).iter().copied().collect();
            qr.push(&mut row);
        }
        let (g1, g2) = (qr.r.transpose() * &qr.r, j.transpose() * &j);
        assert!((&g1 - &g2).amax() < 1e-12 * g2.amax());
        let mut jq = j.columns(0, 4).into_owned();
        project_out(&mut jq, &j.columns(4, 2).into_owned());
        let mut rq = qr.r.columns(0, 4).into_owned();
        project_out(&mut rq, &qr.r.columns(4, 2).into_owned());
        let (a, b) = (spectrum_of(&jq), spectrum_of(&rq));
        for (x, y) in a.singular_values.iter().zip(&b.singular_values) {
            assert!((x - y).abs() < 1e-12 * a.singular_values[0], "{x} {y}");
        }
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
