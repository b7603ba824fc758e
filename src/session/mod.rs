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
pub mod sections;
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
pub use sections::{parse_sections, read_sections, Axis, Section, SectionKind};
pub use statics::{
    detect_statics, NoiseFloor, StaticInterval, StaticOptions, StaticReport, Thresholds,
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
    let clock = analyse_clock(log, &opts.clock)?;
    let mut out = clock.apply(log)?;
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
                out = f.model.apply_log(&out);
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
