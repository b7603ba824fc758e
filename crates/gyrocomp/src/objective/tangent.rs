//! The residual form's exact Jacobian by its tangent-linear propagation: the attitude
//! error's sensitivity to the unknowns carried as a 3 × N matrix beside the attitude,
//! instead of N dual-number directions through every quaternion operation.
//!
//! With the navigation-frame perturbation `q' = exp(ψ/2) ⊗ q` of the attitude, one step
//! `q_{k+1} = q_k ⊗ exp(θ_k/2)` of `θ_k = P (ω_raw,k dt - b dt)` (paper eq. 2) carries
//! it as
//!
//! `ψ_{k+1} = ψ_k + C_{k+1} J_r(θ_k) δθ_k`,  `J_r(θ) = I - α [θ]× + β [θ]×²`,
//! `α = (1 - cos φ)/φ²`, `β = (φ - sin φ)/φ³`, `φ = |θ|`
//!
//! (`C = R(q)`, body to navigation; `J_r` the right Jacobian of SO(3)), with
//! `∂θ_i/∂P_ij = u_j`, `∂θ/∂b = -dt P` (`u = ω_raw dt - b dt`). The propagated gravity
//! `g_k = C_kᵀ d_k` then moves by `δg_k = C_kᵀ (d_k × ψ_k)`. Its window sums come from a
//! running sum (each window the difference of the sums at its ends; rounding stays at
//! about the window's own additions), the values from the same ring of directions as
//! [`Track::for_each_epoch_sum`], so the residuals are the straightforward path's bit for
//! bit. The initial attitude's two rotations (`q0 ⊗ exp(a/2)`) enter as
//! `ψ_0 = C_0 J_r(a) δa`; a reset of the gravity direction zeroes ψ.
//!
//! Per sample about 250 multiply-adds for 14 directions, against about 1,000 for the
//! dual numbers of [`super::exact`], which remain the reference this is tested against.

use super::epochs::Track;
use super::exact::{step_rotation, OpenWindows, StepQuats};
use crate::attitude::{gravity_attitude, Quat};
use crate::model::NQ;

/// `a × b`.
#[inline(always)]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `C J_r(θ)` (rows), `e = exp(θ/2)` the step's quaternion: each row `c` becomes
/// `c - α (c × θ) + β ((c × θ) × θ)`, since `cᵀ [θ]× = (c × θ)ᵀ`. α and β from `e`
/// (`1 - cos φ = 2 sin²(φ/2)`, `sin φ = 2 sin(φ/2) cos(φ/2)`), no sine or cosine of
/// their own; a series below φ = 0.01, where `φ - sin φ` would cancel.
#[inline(always)]
pub(crate) fn times_right_jacobian(
    c: &[[f64; 3]; 3],
    th: &[f64; 3],
    e: &Quat<f64>,
) -> [[f64; 3]; 3] {
    let phi2 = th[0] * th[0] + th[1] * th[1] + th[2] * th[2];
    let (alpha, beta) = if phi2 < 1e-4 {
        // series to φ⁴: error below φ⁶/40320 relative
        (
            0.5 - phi2 / 24.0 + phi2 * phi2 / 720.0,
            1.0 / 6.0 - phi2 / 120.0 + phi2 * phi2 / 5040.0,
        )
    } else {
        let phi = phi2.sqrt();
        let half2 = e.x * e.x + e.y * e.y + e.z * e.z; // sin²(φ/2)
        let sin = 2.0 * half2.sqrt() * e.w;
        (2.0 * half2 / phi2, (phi - sin) / (phi2 * phi))
    };
    core::array::from_fn(|r| {
        let a = cross(&c[r], th);
        let b = cross(&a, th);
        [
            c[r][0] - alpha * a[0] + beta * b[0],
            c[r][1] - alpha * a[1] + beta * b[1],
            c[r][2] - alpha * a[2] + beta * b[2],
        ]
    })
}

/// `cum += δg = Cᵀ (d × ψ)` on the columns ψ can have (Q's and the initial attitude's;
/// the arrays hold the columns `LO..LO + N`): `δg = M ψ` with row i of `M = Cᵀ [d]×`
/// being `c_i × d` (`c_i` column i of C), since `c_i · (d × ψ) = (c_i × d) · ψ`.
#[inline(always)]
fn add_gravity_change<const N: usize, const LO: usize>(
    cum: &mut [[f64; N]; 3],
    c: &[[f64; 3]; 3],
    dn: &[f64; 3],
    psi: &[[f64; N]; 3],
) {
    let live = N.min((NQ + 2).saturating_sub(LO));
    for (i, acc) in cum.iter_mut().enumerate() {
        let mi = cross(&[c[0][i], c[1][i], c[2][i]], dn);
        for (r, &w) in mi.iter().enumerate() {
            for (a, p) in acc[..live].iter_mut().zip(&psi[r][..live]) {
                *a += w * p;
            }
        }
    }
}

/// One step of ψ's sensitivity: `ψ += C_{k+1} J_r(θ) δθ` with `cj = C_{k+1} J_r(θ)`,
/// `∂θ_i/∂P_ij = u_j` (columns `3i + j`) and `∂θ/∂b = -dt P` (columns 9..12), on the
/// columns `LO..LO + N` that `psi` holds.
#[inline(always)]
fn step_sensitivity<const N: usize, const LO: usize>(
    psi: &mut [[f64; N]; 3],
    cj: &[[f64; 3]; 3],
    u: &[f64; 3],
    p: &[[f64; 3]; 3],
    dt: f64,
) {
    for (row, cr) in psi.iter_mut().zip(cj) {
        for (i, ci) in cr.iter().enumerate() {
            for (j, uj) in u.iter().enumerate() {
                if let Some(x) = (3 * i + j).checked_sub(LO).and_then(|c| row.get_mut(c)) {
                    *x += ci * uj;
                }
            }
        }
        let ap: [f64; 3] =
            core::array::from_fn(|j| cr[0] * p[0][j] + cr[1] * p[1][j] + cr[2] * p[2][j]);
        for (j, a) in ap.iter().enumerate() {
            if let Some(x) = (9 + j).checked_sub(LO).and_then(|c| row.get_mut(c)) {
                *x -= dt * a;
            }
        }
    }
}

impl Track {
    /// Each epoch's window sum of the propagated gravity direction at `q` from the
    /// initial attitude rotated by `a` (`q0 ⊗ exp(a/2)`, a = (a_x, a_y, 0)), with its
    /// derivatives along the first `N` unknowns (12 Q; then a_x, a_y; the others zero):
    /// `visit(m, sum, ∂sum)` in epoch order as each window closes. The sums are
    /// [`Track::for_each_epoch_sum`]'s at the same `q` and attitude, bit for bit.
    pub fn for_each_epoch_tangent<const N: usize>(
        &self,
        q: &[f64; NQ],
        a: [f64; 2],
        visit: impl FnMut(usize, [f64; 3], &[[f64; N]; 3]),
    ) {
        self.for_each_epoch_tangent_of::<N, 0>(q, a, visit)
    }

    /// [`Track::for_each_epoch_tangent`] along the unknowns `LO..LO + N` only: each
    /// column's arithmetic is its own, so these are the same bits as those columns of
    /// the whole (what lets two threads share one Jacobian by its columns).
    pub fn for_each_epoch_tangent_of<const N: usize, const LO: usize>(
        &self,
        q: &[f64; NQ],
        a: [f64; 2],
        mut visit: impl FnMut(usize, [f64; 3], &[[f64; N]; 3]),
    ) {
        // the open windows' sums, each marked by the running sum of δg at its opening
        let mut sums: OpenWindows<f64, [[f64; N]; 3]> = OpenWindows::new(self.max_open);
        let zero = [[0.0f64; N]; 3];
        // ψ's sensitivity (3 × N) and the running sum of δg since the start
        let mut psi = zero;
        let mut cum = zero;
        let mut att = self.perturbed_q0([a[0], a[1]]);
        let mut c = att.matrix();
        if LO + N > NQ && LO < NQ + 2 {
            let a3 = [a[0], a[1], 0.0];
            let cj = times_right_jacobian(&c, &a3, &Quat::exp_rotvec(a3));
            for r in 0..3 {
                for (k, col) in (NQ..NQ + 2).enumerate() {
                    if let Some(x) = col.checked_sub(LO).and_then(|c| psi[r].get_mut(c)) {
                        *x = cj[r][k];
                    }
                }
            }
        }
        let mut resets = self.resets.iter().peekable();
        let mut steps = StepQuats::new();
        let p = [[q[0], q[1], q[2]], [q[3], q[4], q[5]], [q[6], q[7], q[8]]];
        for (k, (s, &dt)) in self.rot.iter().zip(&self.dt).enumerate() {
            if let Some(r) = resets.next_if(|r| r.sample == k) {
                att = Quat::from_unit(&gravity_attitude(&r.g));
                c = att.matrix();
                psi = zero;
            }
            // the value, as the straightforward path computes it
            let (d, dn) = match &self.down_n {
                None => (att.down_in_body(), [0.0, 0.0, 1.0]),
                Some(v) => (att.to_body(v[k]), v[k]),
            };
            // δg = Cᵀ (d × ψ), column by column, into the running sum
            sums.open_at(&self.epochs, k, || cum);
            sums.add(&d);
            add_gravity_change::<N, LO>(&mut cum, &c, &dn, &psi);
            sums.close_at(&self.epochs, k, |m, sum, start| {
                let start = start.unwrap_or(zero);
                let deriv: [[f64; N]; 3] = core::array::from_fn(|i| {
                    core::array::from_fn(|col| cum[i][col] - start[i][col])
                });
                visit(m, sum, &deriv);
            });
            let (u, th) = step_rotation(q, s, dt);
            let e = *steps.at(self, q, k);
            att = att.mul(&e);
            c = att.matrix();
            step_sensitivity::<N, LO>(&mut psi, &times_right_jacobian(&c, &th, &e), &u, &p, dt);
        }
        for m in sums.unclosed(&self.epochs) {
            visit(m, [0.0; 3], &zero);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::exact::NNUIS;
    use super::super::tests_support::{windows_and_points, wobble_log};
    use super::*;

    type Rows = (Vec<f64>, Vec<[f64; NQ + NNUIS]>);

    fn rows<const N: usize>(t: &Track, q: &[f64; NQ], n: &[f64; NNUIS], duals: bool) -> Rows {
        let (mut r, mut j) = (Vec::new(), Vec::new());
        let mut push = |v: f64, row: &[f64; NQ + NNUIS]| {
            r.push(v);
            j.push(*row);
        };
        if duals {
            t.rows_with_duals::<N>(q, n, &mut push);
        } else {
            t.rows_with::<N>(q, n, &mut push);
        }
        (r, j)
    }

    /// The tangent-linear Jacobian is the dual numbers' (the independent reference:
    /// forward-mode derivatives through every quaternion operation) to 1e-9 of each
    /// column's scale, and its residuals are theirs bit for bit, on windows and points,
    /// with the Earth rate, across a reset after a gap, along 12, 14 and 17 directions.
    #[test]
    fn it_is_the_dual_numbers_jacobian() {
        let mut checked = 0;
        for rate in [100.0, 1000.0] {
            // (steps of 0.015 rad and, at 1 kHz, of 0.0015 rad: J_r's series)
            checked += dual_numbers_agree(rate);
        }
        assert_eq!(checked, 2 * 2 * (12 + 14 + 17));
    }

    fn dual_numbers_agree(rate: f64) -> usize {
        let mut checked = 0;
        let mut log = wobble_log(3000, rate);
        for (k, t) in log.t.iter_mut().enumerate() {
            *t += if k > 1500 { 0.5 } else { 0.0 };
        }
        let q = [
            1.0, 0.01, -0.02, 0.005, 1.02, 0.004, 0.01, -0.03, 0.97, 1e-3, 2e-3, -5e-4,
        ];
        let n = [1e-3, -2e-3, 3e-4, -1e-4, 2e-4];
        for opts in windows_and_points() {
            let t = Track::build(&log, &opts).expect("track");
            assert!(!t.resets.is_empty() || opts.latitude_deg.is_some());
            let cases = [
                (
                    rows::<12>(&t, &q, &n, false),
                    rows::<12>(&t, &q, &n, true),
                    12,
                ),
                (
                    rows::<14>(&t, &q, &n, false),
                    rows::<14>(&t, &q, &n, true),
                    14,
                ),
                (
                    rows::<17>(&t, &q, &n, false),
                    rows::<17>(&t, &q, &n, true),
                    17,
                ),
            ];
            for ((ra, ja), (rb, jb), dirs) in cases {
                assert_eq!(ra.len(), rb.len());
                assert!(ra.iter().zip(&rb).all(|(a, b)| a.to_bits() == b.to_bits()));
                assert_eq!(ra, t.residuals(&q, &n));
                for col in 0..dirs {
                    let scale = jb.iter().map(|r| r[col].abs()).fold(0.0, f64::max);
                    let worst = ja
                        .iter()
                        .zip(&jb)
                        .map(|(a, b)| (a[col] - b[col]).abs())
                        .fold(0.0, f64::max);
                    assert!(
                        worst <= 1e-9 * scale.max(1e-12),
                        "{dirs} directions, column {col}: {worst:e} of {scale:e}"
                    );
                    checked += 1;
                }
                for col in dirs..NQ + NNUIS {
                    assert!(ja.iter().all(|r| r[col] == 0.0));
                }
            }
        }
        checked
    }
}
