//! Session preparation: make a real log ready for gyro calibration, the way imu_tk,
//! imucal and Tedaldi et al. (2014) do.
//!
//! The pipeline of [`prepare`]:
//!
//! 1. **Clock** ([`clock`]): fit `t_k = a + T n_k + d_k` (jitter `d_k`, integer sample
//!    numbers `n_k` that skip dropped samples) by robust least squares; replace jittered
//!    host times by the fit, keep times that are uniform already or not uniform at all,
//!    and list the gaps.
//! 2. **Statics** ([`statics`]): static intervals where, over a moving window, every
//!    axis' std is within `θ_c = σ_c + k σ_s,c` of the log's own noise floor and the mean
//!    gyro rate within `ρ_c = k σ_m,c` of the rough bias, or the static sections of an
//!    imucal section file ([`sections`]).
//! 3. **Accelerometer** ([`accel`]): `a_cal = T K (a_raw - b)` from the poses by
//!    `|a_cal(m_i)| = g` (or `a_cal(m_i) = g u_i` when the up directions `u_i` are known),
//!    Levenberg-Marquardt with covariance `σ² (JᵀJ)⁻¹`, falling back 9 → 6 → 3 parameters
//!    when the poses do not determine the larger model.
//!
//! ```
//! use gyrocomp::imu::ImuLog;
//! use gyrocomp::session::{prepare, PrepareOptions};
//!
//! # fn main() -> Result<(), gyrocomp::session::SessionError> {
//! // 40 s at 100 Hz, level and at rest: one static interval, too few poses for a fit
//! let n = 4000;
//! let log = ImuLog {
//!     t: (0..n).map(|k| k as f64 / 100.0).collect(),
//!     gyro: (0..n).map(|k| [1e-4 * ((k * 7919) % 13) as f64, 0.0, 0.0]).collect(),
//!     accel: (0..n).map(|k| [0.0, 1e-3 * ((k * 104729) % 17) as f64, -9.80665]).collect(),
//!     ..Default::default()
//! };
//! let p = prepare(&log, &PrepareOptions::default())?;
//! assert!(p.clock.warnings.is_empty());
//! assert_eq!(p.statics.as_ref().map(|s| s.intervals.len()), Some(1));
//! assert!(p.accel.is_none() && !p.warnings.is_empty());
//! # Ok(())
//! # }
//! ```

pub mod accel;
pub mod clock;
mod error;
pub mod rest;
pub mod sections;
pub mod segments;
pub mod statics;
#[cfg(test)]
pub(crate) mod synth;
mod util;

pub use accel::{
    fit_accel, fit_accel_known, normal_gravity, AccelFit, AccelFitOptions, AccelModel,
    AccelStdErrors, Pose, PriorRange, ResidualStats, Weighting,
};
pub use clock::{analyse_clock, ClockMode, ClockOptions, ClockReport, Gap};
pub use error::SessionError;
pub use rest::RestTally;
pub use sections::{parse_sections, read_sections, Axis, Section, SectionKind};
pub use segments::{ClockSegments, Numbering, CLOCK_SEGMENT};
pub use statics::{
    detect_statics, NoiseFloor, StaticInterval, StaticOptions, StaticReport, Thresholds,
    PLAUSIBLE_BIAS_DEG_S,
};

use crate::imu::ImuLog;

/// Options of [`prepare`]: one block per step, plus where the poses come from.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PrepareOptions {
    /// The clock step.
    pub clock: ClockOptions,
    /// The static detection (always run: its thresholds also check given sections).
    pub statics: StaticOptions,
    /// The accelerometer fit.
    pub accel: AccelFitOptions,
    /// Given sections (e.g. from [`read_sections`]); their static ones are the poses
    /// instead of the detected intervals. `None`: detect.
    pub sections: Option<Vec<Section>>,
    /// Skip the accelerometer fit.
    pub no_accel_fit: bool,
    /// With given sections whose poses all have known up directions, use the
    /// norm fit anyway instead of the known-direction fit.
    pub ignore_directions: bool,
}

impl PrepareOptions {
    /// Check every step's options.
    pub fn check(&self) -> Result<(), SessionError> {
        self.clock.check()?;
        self.statics.check()?;
        self.accel.check()
    }
}

/// Where the poses of the accelerometer fit came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// The detected static intervals.
    Detected,
    /// The static sections given in the options.
    Sections,
}

/// A prepared log and every step's report.
#[derive(Clone, Debug, PartialEq)]
pub struct Prepared {
    /// The log with the clock decision applied and, when fitted, the accelerometer
    /// calibrated (gyro untouched).
    pub log: ImuLog,
    /// The clock step's report (its gap list refers to this log's samples).
    pub clock: ClockReport,
    /// The static detection; `None` when the log had no static part to measure.
    pub statics: Option<StaticReport>,
    /// The poses (raw accelerometer means) offered to the accelerometer fit.
    pub poses: Vec<Pose>,
    /// Where they came from.
    pub pose_source: PoseSource,
    /// The accelerometer fit; `None` when skipped or not determined (see `warnings`).
    pub accel: Option<AccelFit>,
    /// Every step's warnings, each prefixed by its step (`clock:`, `statics:`, `accel:`).
    pub warnings: Vec<String>,
}

/// Run clock → statics → accelerometer on `log` (module docs).
///
/// Errors for invalid options, a log that breaks the `ImuLog` invariants, sections that
/// do not fit the log, or a forced clock fit of a non-uniform clock; a log without static
/// parts or whose poses do not determine the accelerometer gives warnings instead.
pub fn prepare(log: &ImuLog, opts: &PrepareOptions) -> Result<Prepared, SessionError> {
    opts.check()?;
    prepare_owned(log.clone(), opts)
}

/// [`prepare`] on a log it may keep (the prepared log is this one, changed in place: no
/// copy of the samples).
pub fn prepare_owned(log: ImuLog, opts: &PrepareOptions) -> Result<Prepared, SessionError> {
    opts.check()?;
    let mut out = log;
    let clock = if out.len() <= 2 * CLOCK_SEGMENT {
        let c = analyse_clock(&out, &opts.clock)?;
        c.apply_in_place(&mut out)?;
        c
    } else {
        // a long log's clock in segments, as the streaming commands analyse it (the
        // whole-log analysis holds several numbers a sample; this, two segments' worth)
        error::check_log(&out, crate::imu::MIN_SAMPLES)?;
        let mut seg = ClockSegments::new(&opts.clock, CLOCK_SEGMENT)?;
        for chunk in out.t.chunks(CLOCK_SEGMENT) {
            seg.push(chunk);
        }
        let c = seg.finish(&out.name())?;
        Numbering::new(&c).fit_times(&c, 0, &mut out.t);
        c
    };
    let mut warnings: Vec<String> = clock
        .warnings
        .iter()
        .map(|w| format!("clock: {w}"))
        .collect();
    let statics = match detect_statics(&out, &opts.statics) {
        Ok(r) => {
            warnings.extend(r.warnings.iter().map(|w| format!("statics: {w}")));
            Some(r)
        }
        Err(e @ SessionError::NoStatics { .. }) => {
            warnings.push(format!("statics: {e}"));
            None
        }
        Err(e) => return Err(e),
    };
    let (poses, pose_source) = match &opts.sections {
        Some(sections) => (
            section_poses(&out, sections, statics.as_ref(), &mut warnings)?,
            PoseSource::Sections,
        ),
        None => {
            let ivs = statics.as_ref().map_or(&[][..], |s| &s.intervals[..]);
            (
                ivs.iter().map(|iv| Pose::from_interval(iv, None)).collect(),
                PoseSource::Detected,
            )
        }
    };
    let mut accel = None;
    if !opts.no_accel_fit {
        let known =
            !opts.ignore_directions && !poses.is_empty() && poses.iter().all(|p| p.up.is_some());
        let fit = if known {
            fit_accel_known(&poses, &opts.accel)
        } else {
            fit_accel(&poses, &opts.accel)
        };
        match fit {
            Ok(f) => {
                warnings.extend(f.warnings.iter().map(|w| format!("accel: {w}")));
                f.model.apply_in_place(&mut out);
                accel = Some(f);
            }
            Err(
                e @ (SessionError::TooFewPoses { .. } | SessionError::AccelNotDetermined { .. }),
            ) => {
                warnings.push(format!("accel: {e}; the accelerometer is not calibrated"));
            }
            Err(e) => return Err(e),
        }
    }
    Ok(Prepared {
        log: out,
        clock,
        statics,
        poses,
        pose_source,
        accel,
        warnings,
    })
}

/// The static sections as poses, each checked against the detector's thresholds.
fn section_poses(
    log: &ImuLog,
    sections: &[Section],
    statics: Option<&StaticReport>,
    warnings: &mut Vec<String>,
) -> Result<Vec<Pose>, SessionError> {
    let mut poses = Vec::new();
    for s in sections.iter().filter(|s| s.kind() == SectionKind::Static) {
        let iv = StaticInterval::from_range(log, s.start, s.end)?;
        if let Some(r) = statics {
            if !r.is_static(log, s.start..s.end)? {
                warnings.push(format!(
                    "statics: section `{}` ({:.2}-{:.2} s) is not static under the detector's thresholds",
                    s.name, iv.t_start, iv.t_end
                ));
            }
        }
        let mut p = Pose::from_interval(&iv, s.up_direction());
        p.label = s.name.clone();
        poses.push(p);
    }
    Ok(poses)
}

#[cfg(test)]
mod tests {
    use super::synth::{ferraris, simulate, Rng, SynthSpec};
    use super::*;
    use crate::imu::G0;

    fn norm(a: [f64; 3]) -> f64 {
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
    }

    /// A log longer than two clock segments has its clock analysed in segments (as the
    /// streaming commands do): the same drops as the whole-log analysis, fitted times
    /// within a small fraction of the 1.2 ms jitter of it.
    #[test]
    fn a_long_logs_clock_is_analysed_in_segments() {
        let n = 2 * CLOCK_SEGMENT + 5_000;
        let mut rng = Rng::new(11);
        let drops = [1_000, CLOCK_SEGMENT, 2 * CLOCK_SEGMENT + 17];
        let mut num = 0u64;
        let t: Vec<f64> = (0..n)
            .map(|k| {
                if drops.contains(&k) {
                    num += 2;
                }
                num += 1;
                0.01 * (num - 1) as f64 + 0.004 * rng.uniform()
            })
            .collect();
        let log = ImuLog {
            t,
            gyro: vec![[0.0; 3]; n],
            accel: vec![[0.0, 0.0, -G0]; n],
            ..Default::default()
        };
        let whole = analyse_clock(&log, &ClockOptions::default()).unwrap();
        let p = prepare(&log, &PrepareOptions::default()).unwrap();
        assert_eq!(p.clock.applied, ClockMode::Fit);
        assert!(p.clock.sample_numbers.is_empty(), "analysed in segments");
        let gaps = |c: &ClockReport| -> Vec<(usize, u64)> {
            c.gaps.iter().map(|g| (g.after_sample, g.missing)).collect()
        };
        assert_eq!(gaps(&p.clock), gaps(&whole));
        let mut fitted = log.clone();
        whole.apply_in_place(&mut fitted).unwrap();
        let worst = fitted
            .t
            .iter()
            .zip(&p.log.t)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-5, "{worst}");
    }

    /// The real Ferraris log end to end, with detected statics and with its sections.
    #[test]
    fn ferraris_end_to_end() {
        let (log, secs) = ferraris();
        let p = prepare(&log, &PrepareOptions::default()).unwrap();
        eprintln!(
            "detected: {} poses, warnings {:#?}",
            p.poses.len(),
            p.warnings
        );
        assert_eq!(p.clock.applied, ClockMode::AsIs);
        assert!(p.clock.warnings.is_empty() && p.clock.gaps.is_empty());
        assert!((p.clock.rate_hz - 102.4).abs() < 1e-9);
        assert_eq!(p.log.t, log.t);
        assert_eq!(p.log.gyro, log.gyro);
        assert_eq!(p.pose_source, PoseSource::Detected);
        let statics = p.statics.as_ref().unwrap();
        assert_eq!(p.poses.len(), statics.intervals.len());
        assert!(p.poses.len() >= 9, "{}", p.poses.len());
        let fit = p.accel.as_ref().unwrap();
        eprintln!(
            "fit: {} params, before {:?}, after {:?}, model {}",
            fit.parameters,
            fit.norm_before,
            fit.norm_after,
            serde_json::to_string(&fit.model).unwrap()
        );
        // every pose of a second or more within 5 mm/s^2 of g (a short stop's mean is
        // worth less, and weighted so: its residual scales with its standard error)
        assert!(fit.norm_after.rms_m_s2 < 0.005, "{:?}", fit.norm_after);
        for (q, iv) in p.poses.iter().zip(&statics.intervals) {
            let a = fit.model.apply(q.mean_accel);
            let err = norm(a) - G0;
            let se = norm(iv.accel_se);
            assert!(
                err.abs() < 0.005 || (iv.duration() < 1.0 && err.abs() < 3.0 * se),
                "{}: {err} (se {se})",
                q.label
            );
        }
        // the corrected log itself: |a| over every labelled static section is g
        for s in secs.iter().filter(|s| s.kind() == SectionKind::Static) {
            let m = StaticInterval::from_range(&p.log, s.start, s.end).unwrap();
            let err = norm(m.mean_accel) - G0;
            eprintln!("section {}: |a_cal| - g = {err:+.5} m/s^2", s.name);
            assert!(err.abs() < 0.005, "{}: {err}", s.name);
        }
        // with the sections: the six poses with their up directions
        let opts = PrepareOptions {
            sections: Some(secs),
            ..Default::default()
        };
        let q = prepare(&log, &opts).unwrap();
        eprintln!("sections: warnings {:#?}", q.warnings);
        assert_eq!(q.pose_source, PoseSource::Sections);
        assert_eq!(q.poses.len(), 6);
        assert!(q.poses.iter().all(|p| p.up.is_some()));
        let fit = q.accel.as_ref().unwrap();
        assert!(
            fit.uses_directions && fit.norm_after.max_m_s2 < 0.005,
            "{:?}",
            fit.norm_after
        );
        assert!(
            !q.warnings.iter().any(|w| w.contains("not static")),
            "{:?}",
            q.warnings
        );
    }

    /// A synthetic session with a 9-parameter accelerometer error, host-time jitter and
    /// two dropped runs: the clock is fitted with both gaps, every rest is a pose, and the
    /// accelerometer comes back within 4 standard errors.
    #[test]
    fn synthetic_end_to_end() {
        let truth = AccelModel::new(
            [0.008, -0.012, 0.005],
            [1.01, 0.985, 1.02],
            [0.25, -0.4, 0.15],
        )
        .unwrap();
        let spec = SynthSpec {
            poses: 30,
            accel_truth: Some(truth.clone()),
            ..Default::default()
        };
        let sim = simulate(&spec, 11);
        let mut log = sim.log.clone();
        let mut rng = Rng::new(5);
        let drops = [(4_000usize, 2u64), (9_000, 4)];
        let mut num = 0u64;
        let mut prev = f64::NEG_INFINITY;
        for k in 0..log.len() {
            if k > 0 {
                num += 1 + drops.iter().find(|d| d.0 + 1 == k).map_or(0, |d| d.1);
            }
            let t = num as f64 / 100.0 + 0.012 * rng.uniform();
            prev = t.max(prev + 1e-6);
            log.t[k] = prev;
        }
        let p = prepare(&log, &PrepareOptions::default()).unwrap();
        assert_eq!(p.clock.applied, ClockMode::Fit, "{:?}", p.clock.warnings);
        let gaps: Vec<(usize, u64)> = p
            .clock
            .gaps
            .iter()
            .map(|g| (g.after_sample, g.missing))
            .collect();
        assert_eq!(gaps.len(), 2, "{gaps:?}");
        for (g, d) in gaps.iter().zip(&drops) {
            assert!(g.0.abs_diff(d.0) <= 2 && g.1 == d.1, "{gaps:?}");
        }
        assert!((p.clock.period_s - 0.01).abs() < 1e-6);
        assert_eq!(p.poses.len(), sim.rests.len());
        let fit = p.accel.as_ref().unwrap();
        assert_eq!(fit.parameters, 9, "{:?}", fit.warnings);
        let got = [
            fit.model.bias(),
            fit.model.scale(),
            fit.model.misalignment(),
        ];
        let want = [truth.bias(), truth.scale(), truth.misalignment()];
        let se = [
            fit.std_errors.bias_m_s2,
            fit.std_errors.scale,
            fit.std_errors.misalignment_rad,
        ];
        for g in 0..3 {
            for c in 0..3 {
                let s = se[g][c].unwrap();
                assert!(
                    (got[g][c] - want[g][c]).abs() <= 4.0 * s,
                    "group {g} axis {c}: {} vs {} (se {s})",
                    got[g][c],
                    want[g][c]
                );
            }
        }
        // the corrected log reads g at every rest
        for &(s, e) in &sim.rests {
            let m = StaticInterval::from_range(&p.log, s + 20, e - 20).unwrap();
            assert!((norm(m.mean_accel) - G0).abs() < 0.003);
        }
    }

    #[test]
    fn prepare_rejects_bad_input_and_warns_on_what_it_cannot_do() {
        let (log, _) = ferraris();
        let bad = PrepareOptions {
            statics: StaticOptions {
                window_s: -1.0,
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(matches!(
            prepare(&log, &bad),
            Err(SessionError::InvalidOption { .. })
        ));
        let off = vec![Section::custom_static("late", 10_000, 20_000)];
        let e = prepare(
            &log,
            &PrepareOptions {
                sections: Some(off),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(matches!(e, SessionError::RangeOutOfLog { .. }), "{e}");
        let no_fit = prepare(
            &log,
            &PrepareOptions {
                no_accel_fit: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(no_fit.accel.is_none() && no_fit.log.accel == log.accel);
        // a log in motion throughout: no poses, warnings instead of an error
        let mut spin = log.slice(6_800..7_090);
        spin.t
            .iter_mut()
            .enumerate()
            .for_each(|(k, t)| *t = k as f64 / 102.4);
        let p = prepare(&spin, &PrepareOptions::default()).unwrap();
        assert!(p.accel.is_none());
        assert!(
            p.warnings
                .iter()
                .any(|w| w.starts_with("statics:") || w.starts_with("accel:")),
            "{:?}",
            p.warnings
        );
    }

    /// Small and odd logs (empty, a few samples, time jumps, constant or wild values,
    /// mismatched lengths): `prepare` answers `Ok` or `Err`, never panics.
    #[test]
    fn prepare_never_panics_on_odd_logs() {
        assert!(matches!(
            prepare(&ImuLog::default(), &PrepareOptions::default()),
            Err(SessionError::BadLog { .. })
        ));
        let mut rng = Rng::new(42);
        for case in 0..300 {
            let n = (rng.uniform() * 400.0) as usize;
            let mut t = 0.0;
            let scale = [1e-6, 1e-2, 1.0, 1e3][case % 4];
            let mut log = ImuLog::default();
            for _ in 0..n {
                t += match case % 5 {
                    0 => 0.01,
                    1 => 0.01 + 0.02 * rng.uniform(),
                    2 => {
                        if rng.uniform() < 0.01 {
                            1e6
                        } else {
                            0.01
                        }
                    }
                    3 => 1e-9 + rng.uniform(),
                    _ => 0.005 * (1 + (rng.uniform() * 3.0) as usize) as f64,
                };
                log.t.push(t);
                let c = if case % 7 == 0 { 0.0 } else { scale };
                log.gyro.push([0, 1, 2].map(|_| c * rng.normal()));
                log.accel
                    .push([c * rng.normal(), c * rng.normal(), -9.8 + c * rng.normal()]);
            }
            if case % 11 == 0 {
                log.accel.pop();
            }
            let opts = PrepareOptions {
                sections: (case % 3 == 0 && n > 50)
                    .then(|| vec![Section::custom_static("s", 5, 45)]),
                ..Default::default()
            };
            let _ = prepare(&log, &opts);
        }
    }

    /// Timing of statics + accelerometer fit on a 512 s, 100 Hz session (run with
    /// `cargo test --release session::tests::timing -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn timing_512_s_log() {
        let spec = SynthSpec {
            init_s: 50.0,
            poses: 36,
            pose_s: (7.0, 9.0),
            move_s: (3.0, 6.0),
            ..Default::default()
        };
        let sim = simulate(&spec, 3);
        eprintln!(
            "log: {} samples, {:.1} s",
            sim.log.len(),
            sim.log.duration()
        );
        for _ in 0..3 {
            let t0 = std::time::Instant::now();
            let rep = detect_statics(&sim.log, &StaticOptions::default()).unwrap();
            let t1 = std::time::Instant::now();
            let poses: Vec<Pose> = rep
                .intervals
                .iter()
                .map(|iv| Pose::from_interval(iv, None))
                .collect();
            let fit = fit_accel(&poses, &AccelFitOptions::default()).unwrap();
            let t2 = std::time::Instant::now();
            let clock = analyse_clock(&sim.log, &ClockOptions::default()).unwrap();
            let t3 = std::time::Instant::now();
            let all = prepare(&sim.log, &PrepareOptions::default()).unwrap();
            let t4 = std::time::Instant::now();
            eprintln!(
                "statics {:.1} ms ({} intervals), accel fit {:.1} ms ({} params, {} iterations), clock {:.1} ms ({:?}), prepare {:.1} ms ({} warnings)",
                (t1 - t0).as_secs_f64() * 1e3,
                rep.intervals.len(),
                (t2 - t1).as_secs_f64() * 1e3,
                fit.parameters,
                fit.iterations,
                (t3 - t2).as_secs_f64() * 1e3,
                clock.applied,
                (t4 - t3).as_secs_f64() * 1e3,
                all.warnings.len()
            );
        }
        let mut jittered = sim.log.clone();
        let mut rng = Rng::new(1);
        let mut prev = f64::NEG_INFINITY;
        for t in jittered.t.iter_mut() {
            prev = (*t + 0.015 * rng.uniform()).max(prev + 1e-6);
            *t = prev;
        }
        let t0 = std::time::Instant::now();
        let c = analyse_clock(&jittered, &ClockOptions::default()).unwrap();
        eprintln!(
            "clock on 15 ms jitter: {:.1} ms ({:?}, {} gaps)",
            t0.elapsed().as_secs_f64() * 1e3,
            c.applied,
            c.gaps.len()
        );
    }
}
