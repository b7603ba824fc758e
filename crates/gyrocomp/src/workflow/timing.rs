//! The gyro's lag behind the accelerometer, fitted on the paper's objective (eq. 5):
//! a nuisance parameter profiled out, as Kalibr estimates a camera–IMU offset.
//!
//! Only eq. 5 sees a lag: it compares the propagated gravity with the accelerometer
//! sample by sample, so a gyro that reports the motion λ late tilts the propagated
//! gravity against the reference wherever the rate changes. The pose-to-pose objective
//! integrates the gyro from rest to rest, and a shift in time changes no such integral:
//! it is blind to the lag.
//!
//! **The profile.** For a lag λ the log's gyro is re-timed ([`crate::imu::retime_gyro`])
//! and eq. 5 rebuilt. A coarse grid over `[−max(2T, 20 ms), max(3T, 30 ms)]` screens the
//! cost `½ |r|²` with the model given (one evaluation a lag); a parabola through its best
//! point and their neighbours places the profile's three points a quarter of the grid's
//! step apart, where LM fits P, b and the nuisance values from the model given: the
//! profile cost `C(λ)`. The vertex of their parabola is the estimate;
//! its standard error is `σ / √C''` with `σ² = 2 C(λ̂) / (m − p − 1)` over the `m`
//! residuals and `p` fitted unknowns, inflated by `(1 + ρ)/(1 − ρ)` for the lag-one
//! correlation ρ of the epochs' residuals (neighbouring epochs share their errors).
//!
//! What the lag says: `λ̂ ≈ 0` is gyrocomp's leading convention, `T/2` an instantaneous
//! (centred) sample, `T` an integrating (trailing) gyro, and anything else a group delay
//! on top of the nearest ([`LagFit::reading`]).

use crate::calibrate::{lm_refine, Bounds, LmSettings};
use crate::imu::{median_step, retime_gyro, GyroLag, GyroTiming, ImuLog};
use crate::model::NQ;
use crate::objective::{Objective, ObjectiveOptions, NNUIS};
use serde::{Deserialize, Serialize};

/// Coarse grid points of the profile.
pub const GRID: usize = 11;

/// The timing a calibration applied, and why (params.json's `gyro_timing`, written and
/// read by this type: `compensate` and `survey` apply its `convention` and `delay_s`; a
/// hand-written block may hold those two alone).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingReport {
    /// The convention and delay applied: the gyro was re-timed by their lag.
    #[serde(flatten)]
    pub applied: GyroLag,
    /// The lag applied, s, on the log's clock of step `period_s` (informative).
    #[serde(default)]
    pub lag_s: f64,
    /// The clock's step, s (informative).
    #[serde(default)]
    pub period_s: f64,
    /// The fit of the lag, when one ran (informative).
    #[serde(default)]
    pub fit: Option<LagFitSummary>,
    /// Why this timing, in one line (informative).
    #[serde(default)]
    pub reason: String,
}

/// What params.json keeps of a [`LagFit`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LagFitSummary {
    /// The estimate, s.
    pub lag_s: f64,
    /// Its standard error, s.
    pub se_s: f64,
    /// The convention it is nearest to.
    pub nearest: GyroTiming,
    /// The delay left over beyond it, s.
    pub delay_s: f64,
    /// In words.
    pub reading: String,
}

impl LagFit {
    /// What params.json keeps of it.
    pub fn summary(&self) -> LagFitSummary {
        let (nearest, delay_s) = self.nearest();
        LagFitSummary {
            lag_s: self.lag_s,
            se_s: self.se_s,
            nearest,
            delay_s,
            reading: self.reading(),
        }
    }
}

/// The fitted lag of a log's gyro behind its accelerometer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LagFit {
    /// The estimate λ̂, s (0: gyrocomp's leading convention, no delay).
    pub lag_s: f64,
    /// Its standard error, s.
    pub se_s: f64,
    /// The clock's step T, s.
    pub period_s: f64,
    /// The profile cost at λ̂ and at 0 (½|r|², rad²).
    pub cost: f64,
    /// The profile cost at a lag of 0.
    pub cost_at_zero: f64,
    /// Every (λ, C(λ)) evaluated, in order.
    pub profile: Vec<(f64, f64)>,
}

impl LagFit {
    /// The convention the lag is nearest to, and the delay left over, s.
    pub fn nearest(&self) -> (GyroTiming, f64) {
        let all = [
            GyroTiming::Leading,
            GyroTiming::Centred,
            GyroTiming::Trailing,
        ];
        let best = all
            .into_iter()
            .min_by(|a, b| {
                let d = |c: &GyroTiming| (self.lag_s - c.lag_steps() * self.period_s).abs();
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(GyroTiming::Leading);
        (best, self.lag_s - best.lag_steps() * self.period_s)
    }

    /// What the lag says of the sensor, in one line.
    pub fn reading(&self) -> String {
        let (c, rest) = self.nearest();
        let ms = |s: f64| s * 1e3;
        let head = format!(
            "the gyro lags the accelerometer by {:.2} ± {:.2} ms ({:.2} samples of {:.2} ms)",
            ms(self.lag_s),
            ms(self.se_s),
            self.lag_s / self.period_s,
            ms(self.period_s)
        );
        if rest.abs() <= 3.0 * self.se_s.max(0.02 * self.period_s) {
            format!(
                "{head}: the {} convention fits ({}; or any convention and delay that add up \
                 to the same lag, which is all a log shows)",
                c.name(),
                c.meaning()
            )
        } else {
            format!(
                "{head}: the {} convention with a further group delay of {:.2} ms",
                c.name(),
                ms(rest)
            )
        }
    }
}

/// The cost at one lag: re-time a copy of `log`, rebuild eq. 5, and either LM from `q`
/// (`lm`: the profile) or `q` and the nuisance values `att` as they are (the screen).
/// `None` when eq. 5 cannot be built on the re-timed log.
fn cost_at(
    log: &ImuLog,
    lag: f64,
    q: &[f64; NQ],
    att: &[f64; NNUIS],
    opts: &ObjectiveOptions,
    refit: Option<(&Bounds, &LmSettings)>,
) -> Option<(f64, [f64; NQ], Objective, [f64; NNUIS])> {
    let mut l = log.clone();
    retime_gyro(&mut l, lag);
    let obj = Objective::new_owned(l, opts).ok()?;
    let (q, att) = match refit {
        Some((bounds, lm)) => {
            let out = lm_refine(&obj, q, bounds, lm);
            (out.q, out.att)
        }
        None => (*q, *att),
    };
    let r = obj.residuals(&q, &att);
    let c = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    c.is_finite().then_some((c, q, obj, att))
}

/// The vertex and curvature of the parabola through three points (`None`: not convex).
fn parabola(p: [(f64, f64); 3]) -> Option<(f64, f64)> {
    let [(x0, y0), (x1, y1), (x2, y2)] = p;
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let a = (d12 - d01) / (x2 - x0);
    if a.is_nan() || a <= 0.0 {
        return None;
    }
    // y = a (x - v)^2 + c: slope at the midpoint of x0, x1 is d01 = 2a ((x0 + x1)/2 - v)
    let v = 0.5 * (x0 + x1) - d01 / (2.0 * a);
    Some((v, 2.0 * a))
}

/// The lag-one correlation of the epochs' residuals (3 per epoch), clamped to [0, 0.95].
fn epoch_correlation(r: &[f64]) -> f64 {
    if r.len() < 12 {
        return 0.0;
    }
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..r.len() {
        den += r[k] * r[k];
        if k + 3 < r.len() {
            num += r[k] * r[k + 3];
        }
    }
    if den > 0.0 {
        (num / den).clamp(0.0, 0.95)
    } else {
        0.0
    }
}

/// Fit the lag of `log`'s gyro on eq. 5 from the model `q` (module docs). `None` when
/// the log's clock has no step or eq. 5 cannot be built.
pub fn fit_lag(
    log: &ImuLog,
    q: &[f64; NQ],
    att: &[f64; NNUIS],
    opts: &ObjectiveOptions,
    bounds: &Bounds,
    lm: &LmSettings,
) -> Option<LagFit> {
    let period = median_step(&log.t);
    if !(period.is_finite() && period > 0.0) {
        return None;
    }
    let (lo, hi) = (-(2.0 * period).max(0.02), (3.0 * period).max(0.03));
    let mut profile: Vec<(f64, f64)> = Vec::new();
    // the coarse grid screens with the model as given (one evaluation a lag, no fit): a
    // log whose cost has no interior minimum there costs no LM at all
    let step = (hi - lo) / (GRID - 1) as f64;
    let mut coarse = Vec::with_capacity(GRID);
    for i in 0..GRID {
        let lag = lo + step * i as f64;
        let (c, ..) = cost_at(log, lag, q, att, opts, None)?;
        profile.push((lag, c));
        coarse.push((lag, c));
    }
    let zero = cost_at(log, 0.0, q, att, opts, None)?.0;
    let eval = |lag: f64, start: &[f64; NQ], profile: &mut Vec<(f64, f64)>| {
        let r = cost_at(log, lag, start, att, opts, Some((bounds, lm)))?;
        profile.push((lag, r.0));
        Some(r)
    };
    let i = (0..GRID)
        .min_by(|&a, &b| coarse[a].1.total_cmp(&coarse[b].1))
        .unwrap_or(0)
        .clamp(1, GRID - 2);
    let best_q = *q;
    let (v, _) = parabola([
        (coarse[i - 1].0, coarse[i - 1].1),
        (coarse[i].0, coarse[i].1),
        (coarse[i + 1].0, coarse[i + 1].1),
    ])?;
    let v = v.clamp(lo, hi);
    // refine on a grid a quarter as wide around the vertex
    let h = step / 4.0;
    let mut fine = Vec::with_capacity(3);
    for lag in [v - h, v, v + h] {
        let (c, qf, obj, att) = eval(lag, &best_q, &mut profile)?;
        fine.push((lag, c, qf, obj, att));
    }
    let (lag, curv) = parabola([
        (fine[0].0, fine[0].1),
        (fine[1].0, fine[1].1),
        (fine[2].0, fine[2].1),
    ])?;
    let lag = lag.clamp(v - 2.0 * h, v + 2.0 * h);
    let (_, cost, _, obj, att) = &fine[1];
    let r = obj.residuals(&fine[1].2, att);
    let p = NQ + NNUIS + 1;
    let m = r.len();
    if m <= p + 1 {
        return None;
    }
    let rho = epoch_correlation(&r);
    let sigma2 = 2.0 * cost / (m - p - 1) as f64 * (1.0 + rho) / (1.0 - rho);
    let se = (sigma2 / curv).sqrt();
    Some(LagFit {
        lag_s: lag,
        se_s: se,
        period_s: period,
        cost: *cost,
        cost_at_zero: zero,
        profile,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parabola_of_three_points_is_exact_on_a_parabola() {
        let f = |x: f64| 3.0 * (x - 0.4).powi(2) + 1.0;
        let (v, c) = parabola([(0.0, f(0.0)), (0.5, f(0.5)), (1.5, f(1.5))]).unwrap();
        assert!((v - 0.4).abs() < 1e-12 && (c - 6.0).abs() < 1e-9, "{v} {c}");
        assert!(parabola([(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]).is_none());
    }

    #[test]
    fn the_reading_names_the_nearest_convention() {
        let mut f = LagFit {
            lag_s: 0.0101,
            se_s: 0.0002,
            period_s: 0.01,
            cost: 0.0,
            cost_at_zero: 0.0,
            profile: Vec::new(),
        };
        assert_eq!(f.nearest().0, GyroTiming::Trailing);
        assert!(
            f.reading().contains("trailing convention fits"),
            "{}",
            f.reading()
        );
        f.lag_s = 0.0102 + 0.005;
        assert!(
            f.reading().contains("further group delay of 5.20 ms"),
            "{}",
            f.reading()
        );
        f.lag_s = 0.0049;
        assert_eq!(f.nearest().0, GyroTiming::Centred);
    }
}
