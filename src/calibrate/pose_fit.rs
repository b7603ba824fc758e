//! Levenberg-Marquardt on the pose-to-pose objective ([`crate::objective::poses`]): the
//! 12 Q coordinates scaled by the box half-widths and, when asked, the 9 entries of the
//! g-sensitivity G in units of [`G_SCALE`]; the residuals are already normalised by
//! the log's own noise floors, so the cost at a model that explains the log is about
//! half the number of residuals.

use super::ident::{report, Identifiability};
use super::refine::{LmMode, LmOutcome, LmSettings, LM_REL_THRESHOLD};
use super::scaled::Bounds;
use crate::dual::{Dual, Real};
use crate::model::{NQ, Q_NAMES};
use crate::objective::{PoseObjective, NG, NNUIS};
use crate::optim::lm::{levenberg_marquardt, LeastSquares, LmOptions, Regularisation};
use nalgebra::DMatrix;

/// One scaled unit of a g-sensitivity entry, rad/s per g (0.1 deg/s per g: a MEMS
/// gyro's g-sensitivity is of this order).
pub const G_SCALE: f64 = 0.001_745_329_251_994_329_5;

/// The names of G's entries, row-major.
pub const G_NAMES: [&str; NG] = [
    "G11", "G12", "G13", "G21", "G22", "G23", "G31", "G32", "G33",
];

/// The pose residuals in scaled coordinates: Q, then (with `fit_g`) G.
struct PoseLeastSquares<'a> {
    po: &'a PoseObjective,
    bounds: Bounds,
    fit_g: bool,
    g_fixed: [f64; NG],
}

impl PoseLeastSquares<'_> {
    fn split(&self, x: &[f64]) -> ([f64; NQ], [f64; NG]) {
        let q = self.bounds.q_of(&x[..NQ]);
        let g = if self.fit_g {
            core::array::from_fn(|k| x[NQ + k] * G_SCALE)
        } else {
            self.g_fixed
        };
        (q, g)
    }

    /// Residuals and their Jacobian in scaled coordinates (dual numbers).
    fn jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        const N: usize = NQ + NG;
        let (q, g) = self.split(x);
        let qd: [Dual<N>; NQ] = core::array::from_fn(|k| Dual::var(q[k], k));
        let gd: [Dual<N>; NG] = core::array::from_fn(|k| {
            if self.fit_g {
                Dual::var(g[k], NQ + k)
            } else {
                <Dual<N> as Real>::cst(g[k])
            }
        });
        let rd = self.po.residuals(&qd, &gd);
        let h = self.bounds.half_widths();
        let np = self.n_params();
        let mut j = DMatrix::zeros(rd.len(), np);
        for (i, v) in rd.iter().enumerate() {
            for k in 0..np {
                let scale = if k < NQ { h[k] } else { G_SCALE };
                j[(i, k)] = v.d[k] * scale;
            }
        }
        (rd.iter().map(|v| v.v).collect(), j)
    }
}

impl LeastSquares for PoseLeastSquares<'_> {
    fn n_params(&self) -> usize {
        NQ + if self.fit_g { NG } else { 0 }
    }
    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        let (q, g) = self.split(x);
        self.po.residuals(&q, &g)
    }
    fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        self.jacobian(x)
    }
}

/// LM on the pose objective from `q_start` (and `g_start`, default 0); G is fitted when
/// `lm.g_sensitivity`, else kept at `g_start`.
pub fn lm_poses(
    po: &PoseObjective,
    q_start: &[f64; NQ],
    g_start: Option<&[f64; NG]>,
    bounds: &Bounds,
    lm: &LmSettings,
) -> LmOutcome {
    let g0 = g_start.copied().unwrap_or([0.0; NG]);
    let ls = PoseLeastSquares {
        po,
        bounds: *bounds,
        fit_g: lm.g_sensitivity,
        g_fixed: g0,
    };
    let mut x0 = bounds.x_of(q_start);
    if ls.fit_g {
        x0.extend(g0.iter().map(|v| v / G_SCALE));
    }
    let regularisation = match lm.mode {
        LmMode::Subspace => Regularisation::Subspace {
            rel_threshold: LM_REL_THRESHOLD,
        },
        LmMode::Prior => Regularisation::Prior {
            // the residuals are in noise units: one scaled unit costs as much as a
            // hundredth of the noise per residual
            weight: 1e-2 * (po.n_residuals() as f64).sqrt(),
            center: vec![0.0; x0.len()],
        },
    };
    let res = levenberg_marquardt(
        &ls,
        &x0,
        &LmOptions {
            regularisation,
            ..Default::default()
        },
    );
    let (q, g) = ls.split(&res.x);
    LmOutcome {
        q,
        att: [0.0; NNUIS],
        g: (ls.fit_g || g_start.is_some()).then_some(g),
        iterations: res.iterations,
        evaluations: res.evaluations,
        history: res.history,
    }
}

/// What the pose objective determines about Q (and G when it is fitted) at `q`, `g`.
pub fn pose_identifiability(
    po: &PoseObjective,
    q: &[f64; NQ],
    g: Option<&[f64; NG]>,
    bounds: &Bounds,
    fit_g: bool,
    rel_threshold: f64,
) -> Identifiability {
    let ls = PoseLeastSquares {
        po,
        bounds: *bounds,
        fit_g,
        g_fixed: g.copied().unwrap_or([0.0; NG]),
    };
    let mut x = bounds.x_of(q);
    if fit_g {
        x.extend(ls.g_fixed.iter().map(|v| v / G_SCALE));
    }
    let (r, j) = ls.jacobian(&x);
    let mut h: Vec<f64> = bounds.half_widths().to_vec();
    let mut names: Vec<&str> = Q_NAMES.to_vec();
    if fit_g {
        h.extend([G_SCALE; NG]);
        names.extend(G_NAMES);
    }
    report(&r, &j, &h, &names, rel_threshold, false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::{calibrate, CalibOptions, MethodKind, MethodSet};
    use crate::imu::ImuLog;
    use crate::objective::{Objective, PoseOptions, PoseSpan};
    use crate::sim::handheld::{simulate, HandheldParams};
    use nalgebra::Vector3;

    /// A hand-held session (exact clock, accelerometer corrected by the truth) and its
    /// pose objective from the truth's poses.
    fn session(g_sens: f64, scale_error: f64) -> (crate::sim::SimOutput, Objective) {
        let mut p = HandheldParams {
            poses: 24,
            ..Default::default()
        };
        p.tool.clock_jitter_ms = Some(0.0);
        p.tool.dropouts = Some(0);
        p.tool.g_sensitivity_deg_s_per_g = Some(g_sens);
        p.tool.gyro_scale_error = scale_error;
        let sim = simulate(&p, 7).unwrap();
        let c = sim.truth.consumer.clone().unwrap();
        let tk = c.accel_calibration();
        let b = Vector3::from(sim.truth.accel_bias_m_s2);
        let mut log: ImuLog = sim.log.clone();
        for a in &mut log.accel {
            let v = tk * (Vector3::from(*a) - b);
            *a = [v.x, v.y, v.z];
        }
        let idx = |t: f64| sim.true_t.partition_point(|&x| x < t);
        let poses: Vec<PoseSpan> = sim
            .truth
            .phases
            .iter()
            .filter(|ph| ph.kind == "static")
            .map(|ph| PoseSpan {
                start: idx(ph.t0_s + 0.3),
                end: idx(ph.t1_s - 0.3),
            })
            .collect();
        let obj = Objective::from_poses(&log, &poses, &[], &PoseOptions::default()).unwrap();
        (sim, obj)
    }

    #[test]
    fn lm_on_poses_recovers_p_b_and_g() {
        let (sim, obj) = session(0.05, 0.0);
        let mut set = MethodSet::default();
        set.lm.g_sensitivity = true;
        let opts = CalibOptions {
            method: set.method(MethodKind::Lm),
            ..Default::default()
        };
        let cal = calibrate(&obj, &opts, None).unwrap();
        let (est, truth) = (cal.model.to_q(), sim.truth.model().to_q());
        for k in 0..9 {
            assert!(
                (est[k] - truth[k]).abs() < 2e-3,
                "P[{k}] {} vs {}",
                est[k],
                truth[k]
            );
        }
        for k in 9..12 {
            assert!(
                (est[k] - truth[k]).abs() < 0.01f64.to_radians(),
                "b[{k}] {} vs {} deg/s",
                est[k].to_degrees(),
                truth[k].to_degrees()
            );
        }
        let g = cal.model.g_vec();
        let gt = sim.truth.consumer.unwrap().g_sensitivity_rad_s_per_g;
        for k in 0..NG {
            let t = gt[k / 3][k % 3];
            assert!(
                (g[k] - t).abs() < 0.01f64.to_radians(),
                "G[{k}] {} vs {}",
                g[k],
                t
            );
        }
        assert_eq!(cal.identifiability.singular_values.len(), 21);
        assert!(cal.identifiability.singular_values.iter().all(|s| *s > 0.0));
    }
}
