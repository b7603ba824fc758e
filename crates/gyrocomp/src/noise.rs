//! The noise of a static log (`gyrocomp allan`): the overlapping Allan deviation of each
//! gyro and accelerometer axis ([`crate::stats::allan`]) and the noise terms read off its
//! slopes, in the units data sheets use.
//!
//! | term | gyro | accelerometer |
//! |---|---|---|
//! | quantisation `Q` (slope −1) | deg | m/s |
//! | white `N` (slope −½) | angle random walk, deg/√h | velocity random walk, m/s/√h |
//! | flicker `B` (flat) | bias instability, deg/h | bias instability, mg |
//! | random walk `K` (slope +½) | rate random walk, deg/h/√h | acceleration random walk, m/s²/√h |
//!
//! The curve is in deg/h (gyro) or mg (accelerometer) and the terms are fitted to it
//! ([`noise_terms`]); then `N` per √s over 60 is per √h, `K` per √s times 60 is per √h,
//! `Q` in deg/h·s over 3600 is deg.
//!
//! The deviation assumes uniform sampling at the log's mean rate (steps more than 1 % from
//! their median are warned about) and a tool at rest (a log the static detector finds at
//! rest in less than 90 % of its samples is warned about).

use crate::imu::{ImuLog, G0};
use crate::spelling::opt;
use crate::stats::allan::{noise_terms, overlapping_adev, AllanPoint, NoiseTerm, NoiseTerms};
use rayon::prelude::*;
use serde::Serialize;

const RAD_S_TO_DEG_H: f64 = 180.0 / std::f64::consts::PI * 3600.0;

/// One axis: its curve and noise terms, in display units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisNoise {
    /// `gyro x` ... `accel z`.
    pub axis: String,
    /// The curve's unit (`deg/h` or `mg`).
    pub unit: &'static str,
    /// The overlapping Allan deviation, in `unit`.
    pub curve: Vec<AllanPoint>,
    /// The fit in the curve's unit and s (what the figure draws).
    pub fit: NoiseTerms,
    /// Quantisation: deg (gyro) or m/s (accelerometer).
    pub quantisation: Option<NoiseTerm>,
    /// Its unit.
    pub quantisation_unit: &'static str,
    /// White noise: deg/√h (gyro) or m/s/√h (accelerometer).
    pub white: Option<NoiseTerm>,
    /// Its unit.
    pub white_unit: &'static str,
    /// Bias instability: deg/h (gyro) or mg (accelerometer).
    pub bias_instability: Option<NoiseTerm>,
    /// Random walk: deg/h/√h (gyro) or m/s²/√h (accelerometer).
    pub random_walk: Option<NoiseTerm>,
    /// Its unit.
    pub random_walk_unit: &'static str,
}

/// The noise of a log's six axes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseReport {
    /// The log.
    pub log: String,
    /// Samples.
    pub samples: usize,
    /// Mean sample rate, Hz.
    pub rate_hz: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Gyro x, y, z, then accelerometer x, y, z.
    pub axes: Vec<AxisNoise>,
    /// One-line warnings.
    pub warnings: Vec<String>,
}

fn scaled(t: Option<NoiseTerm>, k: f64) -> Option<NoiseTerm> {
    t.map(|t| NoiseTerm {
        value: t.value * k,
        standard_error: t.standard_error * k,
        ..t
    })
}

/// The Allan deviation and noise terms of every axis of `log` (axes in parallel; the
/// result does not depend on the thread count).
pub fn analyse(log: &ImuLog) -> NoiseReport {
    let tau0 = 1.0 / log.rate_hz();
    let names = [
        "gyro x", "gyro y", "gyro z", "accel x", "accel y", "accel z",
    ];
    let axes: Vec<AxisNoise> = (0..6)
        .into_par_iter()
        .map(|c| {
            let gyro = c < 3;
            let y: Vec<f64> = if gyro {
                log.gyro.iter().map(|g| g[c]).collect()
            } else {
                log.accel.iter().map(|a| a[c - 3]).collect()
            };
            let si = overlapping_adev(&y, tau0);
            // the curve in deg/h or mg, and the terms fitted to it
            let k = if gyro { RAD_S_TO_DEG_H } else { 1e3 / G0 };
            let curve: Vec<AllanPoint> = si
                .iter()
                .map(|p| AllanPoint {
                    adev: p.adev * k,
                    err: p.err * k,
                    ..*p
                })
                .collect();
            let fit = noise_terms(&curve, y.len());
            // display units (module docs)
            let (kq, kw, kk) = if gyro {
                (1.0 / 3600.0, 1.0 / 60.0, 60.0)
            } else {
                (G0 / 1e3, G0 / 1e3 * 60.0, G0 / 1e3 * 60.0)
            };
            AxisNoise {
                axis: names[c].to_string(),
                unit: if gyro { "deg/h" } else { "mg" },
                curve,
                quantisation: scaled(fit.quantisation, kq),
                quantisation_unit: if gyro { "deg" } else { "m/s" },
                white: scaled(fit.white, kw),
                white_unit: if gyro { "deg/sqrt(h)" } else { "m/s/sqrt(h)" },
                bias_instability: fit.flicker,
                random_walk: scaled(fit.random_walk, kk),
                random_walk_unit: if gyro {
                    "deg/h/sqrt(h)"
                } else {
                    "m/s^2/sqrt(h)"
                },
                fit,
            }
        })
        .collect();
    NoiseReport {
        log: log.name(),
        samples: log.len(),
        rate_hz: log.rate_hz(),
        duration_s: log.duration(),
        axes,
        warnings: uniformity_warning(log)
            .into_iter()
            .chain(rest_warning(log))
            .chain(unit_warning(log))
            .collect(),
    }
}

/// A warning when the static detector finds the tool moving in much of the log (the
/// Allan deviation of a moving log is its motion, not the sensor's noise).
fn rest_warning(log: &ImuLog) -> Option<String> {
    let rep =
        crate::session::detect_statics(log, &crate::session::StaticOptions::default()).ok()?;
    (rep.static_fraction < 0.9).then(|| {
        format!(
            "the static detector finds the tool at rest in only {:.0} % of the log: the \
             Allan deviation of motion is not the sensor's noise (use {}/{} on a static \
             stretch)",
            100.0 * rep.static_fraction,
            opt("start_s"),
            opt("end_s")
        )
    })
}

/// A gyro at rest reads its bias (hobby boards: a few deg/s) and the Earth rate; a mean
/// rate beyond this, deg/s, on a log read as rad/s is a unit error or a turning tool.
pub const REST_RATE_LIMIT_DEG_S: f64 = 20.0;

/// A warning when the mean gyro rate is more than a gyro at rest reads
/// ([`REST_RATE_LIMIT_DEG_S`]): the columns are likely in deg/s read as rad/s (which
/// makes every noise term 57 times too large), or the log turns.
fn unit_warning(log: &ImuLog) -> Option<String> {
    let n = log.len().max(1) as f64;
    let mean: [f64; 3] = core::array::from_fn(|c| log.gyro.iter().map(|g| g[c]).sum::<f64>() / n);
    let norm = (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2])
        .sqrt()
        .to_degrees();
    (norm > REST_RATE_LIMIT_DEG_S).then(|| {
        format!(
            "the gyro reads {norm:.1} deg/s on average, more than a gyro at rest reads \
             (its bias and the Earth rate): if the columns are in deg/s, give {} (read as \
             rad/s, every noise term is 57 times too large); if the tool turns, take a static \
             stretch ({}/{})",
            opt("gyro_unit").is("deg/s"),
            opt("start_s"),
            opt("end_s")
        )
    })
}

/// A number in 4 significant digits, in exponent form when far from 1.
fn num(v: f64) -> String {
    if v == 0.0 || (1e-2..1e4).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

/// A warning when the steps are not uniform (more than 1 % from their median).
fn uniformity_warning(log: &ImuLog) -> Option<String> {
    if log.len() < 2 {
        return None;
    }
    let med = crate::imu::median_step(&log.t);
    let off = log
        .t
        .windows(2)
        .filter(|w| (w[1] - w[0] - med).abs() > 0.01 * med)
        .count();
    (off > 0).then(|| {
        format!(
            "{off} of {} time steps differ from the median {med:.6} s by more than 1 %: \
             the Allan deviation assumes uniform sampling (at the mean rate {:.4} Hz)",
            log.len() - 1,
            log.rate_hz()
        )
    })
}

impl NoiseReport {
    /// The summary table as text, one line per axis; a term the log does not determine
    /// is shown as an upper bound.
    pub fn to_text(&self) -> String {
        let f = |t: &Option<NoiseTerm>, unit: &str| match t {
            Some(t) if t.determined => {
                format!("{} ± {} {unit}", num(t.value), num(t.standard_error))
            }
            Some(t) => format!("< {} {unit} (not determined)", num(t.value)),
            None => "- (too few points)".to_string(),
        };
        let mut s = format!(
            "{}: {} samples, {:.1} s at {:.3} Hz\n",
            self.log, self.samples, self.duration_s, self.rate_hz
        );
        for a in &self.axes {
            s.push_str(&format!(
                "  {:<8} quantisation {}; {}: {}; bias instability {}; {}: {}\n",
                a.axis,
                f(&a.quantisation, a.quantisation_unit),
                if a.unit == "deg/h" { "ARW" } else { "VRW" },
                f(&a.white, a.white_unit),
                f(&a.bias_instability, a.unit),
                if a.unit == "deg/h" {
                    "RRW"
                } else {
                    "random walk"
                },
                f(&a.random_walk, a.random_walk_unit),
            ));
        }
        s
    }

    /// The curves as CSV: `axis,m,tau_s,n,adev,err,unit`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("axis,m,tau_s,n,adev,err,unit\n");
        for a in &self.axes {
            for p in &a.curve {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{}\n",
                    a.axis, p.m, p.tau_s, p.n, p.adev, p.err, a.unit
                ));
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(rate: f64) -> ImuLog {
        let mut log = ImuLog::default();
        for k in 0..3000 {
            let e = 1e-4 * (((k * 7919) % 101) as f64 - 50.0) / 50.0;
            log.t.push(k as f64 * 0.01);
            log.gyro.push([rate + e, rate - e, rate]);
            log.accel.push([e, -e, -G0]);
        }
        log
    }

    #[test]
    fn a_rest_reading_tens_of_deg_s_is_named_as_a_unit_error() {
        // a hobby board's 1.5 deg/s bias per axis written in deg/s and read as rad/s
        let w = analyse(&still(1.5)).warnings;
        assert!(
            w.iter().any(|w| w.contains("option `gyro_unit=deg/s`")),
            "{w:?}"
        );
        // the same bias read right (0.026 rad/s) is a rest
        let w = analyse(&still(1.5f64.to_radians())).warnings;
        assert!(!w.iter().any(|w| w.contains("option `gyro_unit`")), "{w:?}");
    }
}
