//! What `gyrocomp calibrate` is asked to do: the objective, the preparation of each log,
//! the method.

use crate::calibrate::CalibOptions;
use crate::objective::{ObjectiveOptions, PoseOptions};
use crate::optim::Termination;
use crate::session::{AccelModel, PrepareOptions, Section};
use serde::Serialize;

/// Which objective to calibrate on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectiveChoice {
    /// The pose-to-pose objective when every log has enough static poses, else eq. 5.
    #[default]
    Auto,
    /// The paper's eq. 5 (gravity carried over the whole log).
    Gravity,
    /// The pose-to-pose objective.
    Poses,
}

crate::choice::choices!(ObjectiveChoice {
    Auto => "auto", "pose to pose when every log rests in enough static poses, else eq. 5";
    Gravity => "eq5", "the paper's eq. 5: gravity carried from the start of the log";
    Poses => "poses", "pose to pose: gravity carried from each static pose to the next";
});

/// When the global search runs (the method of `--method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GlobalSearch {
    /// LM from the start first; the global search only when that leaves the log far
    /// above the noise floor its own data predict (eq. 5: the accelerometer's scatter;
    /// pose to pose: the static poses').
    #[default]
    Auto,
    /// The method runs as asked (no LM from the start first).
    Always,
}

crate::choice::choices!(GlobalSearch {
    Auto => "auto", "only when LM from the start leaves the log far above its noise floor";
    Always => "always", "the method as asked, without LM from the start first";
});

/// What a calibration takes the gyro's timing to be ([`crate::imu::GyroLag`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TimingChoice {
    /// The sample's interval convention (`--gyro-timing`).
    pub convention: crate::imu::GyroTiming,
    /// The gyro's delay behind the accelerometer, s (`--gyro-delay-ms`): `None` fits it on
    /// eq. 5 where the log moves ([`super::timing`]), kept only when the held-out part of
    /// the log shows it helps.
    pub delay_s: Option<f64>,
}

/// The objective a calibration ran on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectiveKind {
    /// The paper's eq. 5.
    Gravity,
    /// Pose to pose.
    Poses,
}

/// Iterations of the pose-to-pose global stage when the user names none: the stage only
/// has to land in LM's basin, which IMOA (population 50) reaches on a 31 % scale error
/// in well under 100 iterations (measured on simulated hand-held sessions); the paper's
/// 500 stay the eq. 5 default.
pub const POSE_GLOBAL_ITERS: u64 = 100;

/// What `gyrocomp calibrate` does with its logs.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PipelineOptions {
    /// Clock, statics, sections and the accelerometer fit (the sections of one log).
    pub prepare: PrepareOptions,
    /// Each log's sections when several logs are calibrated (index = log; overrides
    /// `prepare.sections` when not empty).
    pub sections: Vec<Option<Vec<Section>>>,
    /// The budget of the pose-to-pose global stage (`None`: `calib.budget` with
    /// [`POSE_GLOBAL_ITERS`] iterations).
    pub global_budget: Option<Termination>,
    /// An accelerometer calibration to apply instead of fitting one.
    pub accel: Option<AccelModel>,
    /// Which objective.
    pub objective: ObjectiveChoice,
    /// The paper's objective's options.
    pub gravity: ObjectiveOptions,
    /// The pose-to-pose objective's options.
    pub poses: PoseOptions,
    /// The method, its budget and seed, the box.
    pub calib: CalibOptions,
    /// When the global search runs.
    pub search: GlobalSearch,
    /// The gyro's timing.
    pub timing: TimingChoice,
}

impl PipelineOptions {
    /// The options that prepare log `i`.
    pub fn for_log(&self, i: usize) -> PipelineOptions {
        let mut o = self.clone();
        if !self.sections.is_empty() {
            o.prepare.sections = self.sections.get(i).cloned().flatten();
        }
        o
    }

    /// The budget of the pose-to-pose global stage.
    pub fn global_budget(&self) -> Termination {
        self.global_budget.unwrap_or(Termination {
            max_iters: POSE_GLOBAL_ITERS,
            ..self.calib.budget
        })
    }
}
