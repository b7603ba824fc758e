//! The optimisers' coordinates and the gyro objective as an optimiser [`Problem`].
//!
//! Every method sees `x = (Q - c) / h` with `h` the box half-widths (docs/design.md §3:
//! 0.1 on each P entry, 2 deg/s on each bias) and `c` the box's centre, so the box is
//! `[-1, 1]^12` and the origin is the centre: the nominal model `P = I, b = 0` unless a
//! calibration centres the box elsewhere (on a real log: on the bias its static poses
//! read; docs/algorithms.md, MOA).

use crate::model::{ErrorModel, NQ};
use crate::objective::{Objective, Team};
use crate::optim::Problem;
use crate::spelling::opt;
use serde::Serialize;

/// A box: half-widths around a centre (the nominal model by default).
///
/// Invariant (after [`Bounds::check`]): both half-widths are finite and positive, the
/// centre finite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bounds {
    /// Half-width on each P entry (unitless), default 0.1.
    pub p_half: f64,
    /// Half-width on each bias, rad/s (default 2 deg/s).
    pub bias_half_rad_s: f64,
    /// The centre, a 12-vector Q (default the nominal model: P = I, b = 0).
    pub center: [f64; NQ],
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            p_half: 0.1,
            bias_half_rad_s: 2f64.to_radians(),
            center: ErrorModel::nominal().to_q(),
        }
    }
}

impl Bounds {
    /// Reject non-positive or non-finite half-widths (the message names the option).
    pub fn check(&self) -> Result<(), String> {
        for (name, unit, v) in [
            ("p_half_width", "", self.p_half),
            (
                "bias_half_width",
                " (deg/s)",
                self.bias_half_rad_s.to_degrees(),
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "{}{unit} must be a finite number > 0, got {v}",
                    opt(name)
                ));
            }
        }
        if !self.center.iter().all(|v| v.is_finite()) {
            return Err("the centre of the box must be finite".into());
        }
        Ok(())
    }

    /// The same box around `center`.
    pub fn around(mut self, center: [f64; NQ]) -> Self {
        self.center = center;
        self
    }

    /// The 12 half-widths h (P entries, then biases).
    pub fn half_widths(&self) -> [f64; NQ] {
        core::array::from_fn(|k| {
            if k < 9 {
                self.p_half
            } else {
                self.bias_half_rad_s
            }
        })
    }

    /// Q of scaled coordinates x: `Q = c + x ⊙ h` (c the centre).
    pub fn q_of(&self, x: &[f64]) -> [f64; NQ] {
        let h = self.half_widths();
        core::array::from_fn(|k| self.center[k] + x[k] * h[k])
    }

    /// Scaled coordinates of Q: `x = (Q - c) / h`.
    pub fn x_of(&self, q: &[f64; NQ]) -> Vec<f64> {
        let h = self.half_widths();
        (0..NQ).map(|k| (q[k] - self.center[k]) / h[k]).collect()
    }
}

/// The gyro objective as a box-bounded problem over scaled coordinates `[-1, 1]^12`.
pub struct GyroProblem<'a> {
    obj: &'a Objective,
    bounds: Bounds,
    lower: Vec<f64>,
    upper: Vec<f64>,
    reference: Option<Vec<f64>>,
    team: Option<&'a Team<'a>>,
}

impl<'a> GyroProblem<'a> {
    /// The problem of `obj` within `bounds`; `reference` is IMOA's Q_ref (eq. 8) in
    /// scaled coordinates, if any.
    pub fn new(obj: &'a Objective, bounds: Bounds, reference: Option<Vec<f64>>) -> Self {
        Self {
            obj,
            bounds,
            lower: vec![-1.0; NQ],
            upper: vec![1.0; NQ],
            reference,
            team: None,
        }
    }

    /// The same problem, its batches evaluated on `team` (whose objective must be this
    /// problem's).
    pub fn on_team(mut self, team: &'a Team<'a>) -> Self {
        self.team = Some(team);
        self
    }
}

impl Problem for GyroProblem<'_> {
    fn dim(&self) -> usize {
        NQ
    }
    fn lower(&self) -> &[f64] {
        &self.lower
    }
    fn upper(&self) -> &[f64] {
        &self.upper
    }
    /// J(Q) in rad; quality = mean cos θ (IMOA's β, the working reading of eq. 6).
    fn eval_batch(&self, xs: &[Vec<f64>], values: &mut [f64], quality: Option<&mut [f64]>) -> bool {
        let qs: Vec<[f64; NQ]> = xs.iter().map(|x| self.bounds.q_of(x)).collect();
        let has_q = quality.is_some();
        self.obj.eval_batch_on(self.team, &qs, values, quality);
        has_q
    }
    fn reference(&self) -> Option<Vec<f64>> {
        self.reference.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_bounds() {
        let b = Bounds::default();
        assert_eq!(b.p_half, 0.1);
        assert!((b.bias_half_rad_s.to_degrees() - 2.0).abs() < 1e-12);
        assert!(b.check().is_ok());
        assert!(Bounds { p_half: 0.0, ..b }.check().is_err());
        assert!(Bounds {
            bias_half_rad_s: f64::NAN,
            ..b
        }
        .check()
        .is_err());
        let q = ErrorModel::nominal().to_q();
        assert!(b.x_of(&q).iter().all(|v| *v == 0.0));
        let x: Vec<f64> = (0..NQ).map(|k| k as f64 / 12.0 - 0.5).collect();
        let back = b.x_of(&b.q_of(&x));
        assert!(x.iter().zip(&back).all(|(a, b)| (a - b).abs() < 1e-12));
    }
}
