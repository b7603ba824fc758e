//! Each log made ready: the session step (clock, statics, accelerometer), then the
//! objective it can support.

use super::options::{ObjectiveChoice, ObjectiveKind, PipelineOptions};
use crate::error::{Error, Result};
use crate::imu::ImuLog;
use crate::objective::{KnownTurn, Objective, PoseOptions, PoseSpan};
use crate::session::{prepare_owned, AccelModel, Prepared, Section, SectionKind};
use crate::spelling::opt;
use serde::Serialize;

/// The fewest pose-to-pose transitions for the pose objective (with fewer, a log is left
/// to the paper's gravity objective).
pub const MIN_TRANSITIONS: usize = 3;

/// A MEMS accelerometer's typical cross-axis sensitivity, rad (datasheets give 1-2 %):
/// what an accelerometer fit that could not determine its misalignments leaves unknown.
pub const TYPICAL_ACCEL_CROSS_AXIS: f64 = 0.01;

/// A MEMS accelerometer's typical scale error (datasheets give 1-3 %): what a fit that
/// could not determine the scales leaves unknown.
pub const TYPICAL_ACCEL_SCALE: f64 = 0.02;

/// One log, prepared.
#[derive(Clone, Debug)]
pub struct PreparedLog {
    /// The session step's output (the log with its clock applied and its accelerometer
    /// calibrated).
    pub prepared: Prepared,
    /// The accelerometer model applied (fitted here, or given).
    pub accel: Option<AccelModel>,
    /// The static poses (from the detected intervals or the given static sections).
    pub poses: Vec<PoseSpan>,
    /// The known turns of the given sections.
    pub turns: Vec<KnownTurn>,
    /// The log's name.
    pub name: String,
    /// Saturated gyro runs and stuck channels' runs `[start, end)`
    /// ([`crate::objective::faults`]): no transition is carried through one, and no pose
    /// holds one.
    pub saturated: Vec<(usize, usize)>,
}

/// Prepare `log`: clock, statics, and the accelerometer (fitted, or `opts.accel` when
/// given).
pub fn prepare_log(log: &ImuLog, opts: &PipelineOptions) -> Result<PreparedLog> {
    prepare_log_owned(log.clone(), opts)
}

/// [`prepare_log`] of a log it may keep: prepared in place, no copy of the samples.
pub fn prepare_log_owned(mut log: ImuLog, opts: &PipelineOptions) -> Result<PreparedLog> {
    // single-sample spikes would enter a pose's mean (a bias) or a turn
    let (_, spikes) = crate::objective::faults::repair_spikes(&mut log);
    if let Some(found) = super::units::check_gyro_unit(&log) {
        return Err(Error::bad_input(found.message(&log.name())));
    }
    let mut popts = opts.prepare.clone();
    if opts.accel.is_some() {
        popts.no_accel_fit = true;
    }
    let name = log.name();
    let mut prepared = prepare_owned(log, &popts)?;
    let accel = match &opts.accel {
        Some(m) => {
            m.apply_in_place(&mut prepared.log);
            Some(m.clone())
        }
        None => prepared.accel.as_ref().map(|f| f.model.clone()),
    };
    let detected = static_spans(&prepared);
    let (poses, turns) = match &opts.prepare.sections {
        Some(sections) => merge_sections(sections, &detected),
        None => (detected, Vec::new()),
    };
    let faults = crate::objective::faults::detect(&prepared.log);
    prepared
        .warnings
        .extend(spikes.map(|w| format!("faults: {w}")));
    prepared.warnings.extend(
        faults
            .warnings
            .iter()
            .filter(|w| w.starts_with("the gyro saturates") || w.contains("stuck"))
            .map(|w| format!("faults: {w}")),
    );
    let bad: Vec<(usize, usize)> = faults
        .saturated
        .iter()
        .chain(&faults.stuck)
        .copied()
        .collect();
    // a pose that holds a stuck or clipped sample reads neither its rate nor gravity
    let poses = poses
        .into_iter()
        .filter(|p| !bad.iter().any(|&(a, b)| a < p.end && p.start < b))
        .collect();
    Ok(PreparedLog {
        accel,
        poses,
        turns,
        name,
        saturated: bad,
        prepared,
    })
}

/// The poses and turns of given sections. The user's static sections are the poses
/// (as imucal takes them: what the user vouches for is at rest, the detector's extra
/// intervals between them are often a hand holding the tool before a turn); only when
/// the file names no static section are the detected intervals the poses.
fn merge_sections(sections: &[Section], detected: &[PoseSpan]) -> (Vec<PoseSpan>, Vec<KnownTurn>) {
    let mut poses: Vec<PoseSpan> = sections
        .iter()
        .filter(|s| s.kind() == SectionKind::Static)
        .map(|s| PoseSpan {
            start: s.start,
            end: s.end,
        })
        .collect();
    let turns: Vec<KnownTurn> = sections
        .iter()
        .filter(|s| s.kind() == SectionKind::Rotation)
        .filter_map(|s| {
            Some(KnownTurn {
                start: s.start,
                end: s.end,
                axis: s.axis()?.index(),
                angle_rad: s.known_angle_deg()?.to_radians(),
            })
        })
        .collect();
    if poses.is_empty() {
        let overlaps = |a: &PoseSpan| sections.iter().any(|s| a.start < s.end && s.start < a.end);
        poses.extend(detected.iter().filter(|d| !overlaps(d)).copied());
    }
    poses.sort_by_key(|p| p.start);
    (poses, turns)
}

impl PreparedLog {
    /// The pose-to-pose objective of this log (gaps from its clock).
    pub fn pose_objective(&self, opts: &PoseOptions) -> Result<Objective> {
        // no transition is carried across dropped samples or a saturated gyro run
        let mut gaps: Vec<usize> = self
            .prepared
            .clock
            .gaps
            .iter()
            .map(|g| g.after_sample)
            .collect();
        gaps.extend(self.saturated.iter().flat_map(|&(a, b)| a..b));
        gaps.sort_unstable();
        gaps.dedup();
        let o = PoseOptions {
            gaps,
            reference_sigma_rad: self.reference_sigma_rad(),
            ..opts.clone()
        };
        Ok(Objective::from_poses(
            &self.prepared.log,
            &self.poses,
            &self.turns,
            &o,
        )?)
    }
}

impl PreparedLog {
    /// How far the accelerometer's gravity directions may be off, rad, from what its
    /// calibration knows of itself: a fitted model's standard errors (bias over g, the
    /// misalignments), what it leaves of the poses' `|a| - g` (√2 of it across
    /// gravity), and a MEMS accelerometer's typical error for every parameter it could
    /// not fit (a fit that fell back to 6 or 3 parameters knows nothing of the
    /// cross-axis terms, [`TYPICAL_ACCEL_CROSS_AXIS`], which turn the directions by as
    /// much, nor of the scales, [`TYPICAL_ACCEL_SCALE`], which turn them by up to half),
    /// never more than the raw part's own relative error of `|a|` (a factory-calibrated
    /// accelerometer is calibrated in its misalignments too);
    /// without
    /// a fit, `|a| - g` of the raw poses stands for the unknown errors (√2 · RMS / g: a
    /// bias of that size turns the directions by about as much); a model the user gave
    /// is taken as exact.
    pub fn reference_sigma_rad(&self) -> f64 {
        let g = crate::imu::G0;
        match (&self.prepared.accel, &self.accel) {
            (Some(fit), _) => {
                let se = &fit.std_errors;
                let worst =
                    |v: &[Option<f64>; 3]| v.iter().flatten().fold(0.0f64, |m, x| m.max(*x));
                let bias = worst(&se.bias_m_s2) / g;
                let mis = worst(&se.misalignment_rad);
                let left = std::f64::consts::SQRT_2 * fit.norm_after.rms_m_s2 / g;
                // the raw accelerometer's own quality bounds what it could not show: a part
                // whose raw |a| is within 0.4 mg of g is calibrated, its misalignments too
                let quality = fit.norm_before.rms_m_s2 / g;
                let unfit_mis = if se.misalignment_rad.iter().all(Option::is_none) {
                    TYPICAL_ACCEL_CROSS_AXIS.min(quality)
                } else {
                    0.0
                };
                let unfit_scale = if se.scale.iter().all(Option::is_none) {
                    0.5 * TYPICAL_ACCEL_SCALE.min(quality)
                } else {
                    0.0
                };
                (bias * bias
                    + mis * mis
                    + left * left
                    + unfit_mis * unfit_mis
                    + unfit_scale * unfit_scale)
                    .sqrt()
            }
            (None, Some(_)) => 0.0,
            (None, None) => {
                let log = &self.prepared.log;
                let norms: Vec<f64> = self
                    .poses
                    .iter()
                    .filter(|p| p.end > p.start && p.end <= log.len())
                    .map(|p| {
                        let n = (p.end - p.start) as f64;
                        let m: [f64; 3] = core::array::from_fn(|c| {
                            log.accel[p.start..p.end].iter().map(|a| a[c]).sum::<f64>() / n
                        });
                        (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt() - g
                    })
                    .collect();
                if norms.is_empty() {
                    return 0.0;
                }
                let rms = (norms.iter().map(|v| v * v).sum::<f64>() / norms.len() as f64).sqrt();
                std::f64::consts::SQRT_2 * rms / g
            }
        }
    }
}

/// Which objective the logs get, and why, in words.
pub fn choose_objective(
    logs: &[PreparedLog],
    opts: &PipelineOptions,
) -> Result<(ObjectiveKind, String)> {
    let counts: Vec<(usize, usize)> = logs
        .iter()
        .map(|l| {
            let t = l
                .pose_objective(&opts.poses)
                .ok()
                .and_then(|o| o.poses().map(|p| p.transitions.len() + p.turns.len()))
                .unwrap_or(0);
            (l.poses.len(), t)
        })
        .collect();
    let enough = counts.iter().all(|&(_, t)| t >= MIN_TRANSITIONS);
    let describe = counts
        .iter()
        .map(|(p, t)| format!("{p} static poses, {t} pose-to-pose transitions or known turns"))
        .collect::<Vec<_>>()
        .join("; ");
    match (opts.objective, enough) {
        (ObjectiveChoice::Poses, false) => Err(Error::bad_input(format!(
            "{} needs at least {MIN_TRANSITIONS} pose-to-pose transitions or \
             known turns in every log; found {describe}",
            opt("objective").is("poses")
        ))),
        (ObjectiveChoice::Poses, true) => Ok((
            ObjectiveKind::Poses,
            format!("pose-to-pose, as asked ({describe})"),
        )),
        (ObjectiveChoice::Gravity, _) if logs.len() > 1 => Err(Error::bad_input(
            "several logs are calibrated together only on the pose-to-pose objective \
             (each needs static poses)",
        )),
        (ObjectiveChoice::Gravity, _) => Ok((
            ObjectiveKind::Gravity,
            format!("the paper's eq. 5, as asked ({describe})"),
        )),
        (ObjectiveChoice::Auto, true) => Ok((
            ObjectiveKind::Poses,
            format!(
                "pose-to-pose: the log rests in static poses ({describe}), so gravity is \
                 carried from pose to pose and the static rates pin the bias"
            ),
        )),
        (ObjectiveChoice::Auto, false) if logs.len() > 1 => Err(Error::bad_input(format!(
            "several logs are calibrated together on the pose-to-pose objective, which \
             needs at least {MIN_TRANSITIONS} transitions per log; found {describe}"
        ))),
        (ObjectiveChoice::Auto, false) => Ok((
            ObjectiveKind::Gravity,
            format!(
                "the paper's eq. 5 (gravity carried over the whole log): the log has too few \
                 static poses for the pose-to-pose objective ({describe}; it needs \
                 {MIN_TRANSITIONS})"
            ),
        )),
    }
}

/// A static pose as reported: times, mean accelerometer, mean rate, noise.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StaticSummary {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// Start time, s.
    pub t_start_s: f64,
    /// End time, s.
    pub t_end_s: f64,
    /// Mean raw specific force, m/s^2.
    pub mean_accel_m_s2: [f64; 3],
    /// Mean raw rate, deg/s.
    pub mean_rate_deg_s: [f64; 3],
    /// Accelerometer scatter per axis, m/s^2.
    pub accel_std_m_s2: [f64; 3],
    /// Gyro scatter per axis, deg/s.
    pub gyro_std_deg_s: [f64; 3],
}

impl PreparedLog {
    /// The detected static intervals as reported.
    pub fn static_summaries(&self) -> Vec<StaticSummary> {
        self.prepared
            .statics
            .as_ref()
            .map(|r| {
                r.intervals
                    .iter()
                    .map(|iv| StaticSummary {
                        start: iv.start,
                        end: iv.end,
                        t_start_s: iv.t_start,
                        t_end_s: iv.t_end,
                        mean_accel_m_s2: iv.mean_accel,
                        mean_rate_deg_s: iv.mean_gyro.map(f64::to_degrees),
                        accel_std_m_s2: iv.accel_std,
                        gyro_std_deg_s: iv.gyro_std.map(f64::to_degrees),
                    })
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// The static intervals the preparation found, as sample spans (none when it found none).
pub(super) fn static_spans(prepared: &Prepared) -> Vec<PoseSpan> {
    prepared
        .statics
        .as_ref()
        .map(|r| {
            r.intervals
                .iter()
                .map(|iv| PoseSpan {
                    start: iv.start,
                    end: iv.end,
                })
                .collect()
        })
        .unwrap_or_default()
}
