//! Each log made ready: the session step (clock, statics, accelerometer), then the
//! objective it can support.

use super::options::{ObjectiveChoice, ObjectiveKind, PipelineOptions};
use crate::error::{Error, Result};
use crate::imu::ImuLog;
use crate::objective::{KnownTurn, Objective, PoseOptions, PoseSpan};
use crate::session::{prepare_owned, AccelModel, Prepared, Section, SectionKind};
use serde::Serialize;

/// The fewest pose-to-pose transitions for the pose objective (with fewer, a log is left
/// to the paper's gravity objective).
pub const MIN_TRANSITIONS: usize = 3;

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
    /// Saturated gyro runs `[start, end)` ([`crate::objective::faults`]): no transition
    /// is carried through one.
    pub saturated: Vec<(usize, usize)>,
}

/// Prepare `log`: clock, statics, and the accelerometer (fitted, or `opts.accel` when
/// given).
pub fn prepare_log(log: &ImuLog, opts: &PipelineOptions) -> Result<PreparedLog> {
    prepare_log_owned(log.clone(), opts)
}

/// [`prepare_log`] of a log it may keep: prepared in place, no copy of the samples.
pub fn prepare_log_owned(log: ImuLog, opts: &PipelineOptions) -> Result<PreparedLog> {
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
    let detected: Vec<PoseSpan> = prepared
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
        .unwrap_or_default();
    let (poses, turns) = match &opts.prepare.sections {
        Some(sections) => merge_sections(sections, &detected),
        None => (detected, Vec::new()),
    };
    let faults = crate::objective::faults::detect(&prepared.log);
    prepared.warnings.extend(
        faults
            .warnings
            .iter()
            .filter(|w| w.starts_with("the gyro saturates"))
            .map(|w| format!("gyro: {w}")),
    );
    Ok(PreparedLog {
        accel,
        poses,
        turns,
        name,
        saturated: faults.saturated,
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
            "--objective poses needs at least {MIN_TRANSITIONS} pose-to-pose transitions or \
             known turns in every log; found {describe}"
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
