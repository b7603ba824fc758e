//! Experiment 3: the real hand-held log (`imucal_ferraris/session.csv`, 102.4 Hz, gyro in
//! deg/s): calibrate the gyro against gravity, then check what is known of the truth
//! ([`checks`](mod@checks)).
//!
//! Everything the log needs before a gyro fit comes from the library: its sections are
//! read by [`gyrocomp::session::read_sections`], its accelerometer is calibrated from the
//! six static poses by [`gyrocomp::session::prepare`], and the headline row is what
//! `gyrocomp calibrate` does with its defaults ([`gyrocomp::workflow::calibrate_logs`]).
//! The paper's eq. 5 with LM and IMOA, on the raw and on the calibrated accelerometer,
//! is the comparison.
//!
//! [`compute`] loads, calibrates and checks, into an [`Outcome`] (plain data);
//! [`report::report`] turns an outcome into tables, figures and markdown.

pub mod checks;
pub mod report;

pub use checks::{
    checks, integrals, is_turn, mean_accel, mean_rate, turn_axis, turn_geometry, Checks,
    TurnGeometry, STATIC_TOL_DEG_S, STRICT_STATIC_TOL_DEG_S, STRICT_TURN_TOL, TURN_TOL,
};

use super::runs::{self, MethodRuns, Tracker};
use super::settings::Settings;
use gyrocomp::calibrate::{Calibration, MethodKind};
use gyrocomp::error::{Error, Result, ResultExt};
use gyrocomp::imu::{read_csv, AccelUnit, GyroUnit, ImuLog, ReadOptions};
use gyrocomp::model::ErrorModel;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::session::{prepare, read_sections, AccelFit, PrepareOptions, Prepared, Section};
use gyrocomp::stats::{summary, Summary};
use gyrocomp::workflow::{calibrate_logs, PipelineOptions, RealCalibration};
use nalgebra::Vector3;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Sample rate of the real log, Hz.
pub const RATE_HZ: f64 = 102.4;

/// Samples of the real log (for the progress bar).
const SAMPLES: usize = 10_376;

/// Work units of the pipeline run (as one LM solve).
const PIPELINE_COST: u64 = 40 * SAMPLES as u64 / 1000;

/// The default `--data` folder (relative to the working directory).
pub const DEFAULT_DATA: &str = "../shared/data/imucal_ferraris";

/// Configuration of the real-log experiment.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    /// IMOA's seeds and the optimiser options (methods are LM and IMOA).
    pub settings: Settings,
    /// The folder with `session.csv` and `sections.json`.
    pub data: PathBuf,
}

impl Config {
    /// LM and IMOA with `settings`' runs and seeds on the log in `data`.
    pub fn new(mut settings: Settings, data: PathBuf) -> Self {
        settings.kinds = vec![MethodKind::Lm, MethodKind::Imoa];
        Self { settings, data }
    }

    /// Work units for the progress bar (the pipeline, about one LM solve, and four
    /// objective variants).
    pub fn cost(&self) -> u64 {
        PIPELINE_COST + 4 * runs::cost(&self.settings, SAMPLES)
    }
}

/// The data folder to use: `dir` if it holds the two files; else, when `dir` is the
/// default relative path and the program runs from elsewhere, the same folder beside the
/// source tree the binary was built from; bad input otherwise.
pub fn resolve_data(dir: &Path) -> Result<PathBuf> {
    let has = |d: &Path| {
        ["session.csv", "sections.json"]
            .iter()
            .all(|f| d.join(f).is_file())
    };
    if !has(dir) && dir == Path::new(DEFAULT_DATA) {
        let built = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(DEFAULT_DATA);
        if has(&built) {
            return Ok(built);
        }
    }
    check_data(dir)?;
    Ok(dir.to_path_buf())
}

/// Check the data folder holds the two files (bad input otherwise).
pub fn check_data(dir: &Path) -> Result<()> {
    for f in ["session.csv", "sections.json"] {
        let p = dir.join(f);
        if !p.is_file() {
            return Err(Error::bad_input(format!(
                "{}: not found (--data must be the folder with session.csv and sections.json)",
                p.display()
            )));
        }
    }
    Ok(())
}

/// Read the log and its sections (the session module's parser) from `dir`.
pub fn load(dir: &Path) -> Result<(ImuLog, Vec<Section>)> {
    check_data(dir)?;
    let log = read_csv(
        &dir.join("session.csv"),
        &ReadOptions {
            gyro_unit: GyroUnit::DegPerS,
            accel_unit: AccelUnit::MPerS2,
            rate_hz: Some(RATE_HZ),
            ..Default::default()
        },
    )?;
    let sections = read_sections(&dir.join("sections.json"), log.len())?;
    Ok((log, sections))
}

/// One objective the gyro is calibrated on: which epochs, which accelerometer.
#[derive(Clone, Debug, Serialize)]
pub struct Variant {
    /// Its name in tables, e.g. `static-only, accel. corrected`.
    pub name: String,
    /// Reference epochs.
    pub epochs: usize,
    /// J of the nominal model, deg.
    pub objective_raw_deg: f64,
    /// True when the gyro was calibrated on the log with the accelerometer calibrated
    /// by the session module ([`gyrocomp::session::prepare`]).
    pub corrected: bool,
}

/// Where a row's model comes from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RowSource {
    /// The raw gyro (no compensation).
    Raw,
    /// `gyrocomp calibrate` with its defaults ([`gyrocomp::workflow::calibrate_logs`]).
    Pipeline,
    /// A method's best run on an eq. 5 variant.
    Variant {
        /// Index into [`Outcome::variants`].
        variant: usize,
        /// The method.
        method: MethodKind,
    },
}

/// One model of the report (the raw gyro, the pipeline, or a method's best run on a
/// variant).
#[derive(Clone, Debug, Serialize)]
pub struct ModelRow {
    /// Its name in tables and legends.
    pub name: String,
    /// Where the model comes from.
    pub source: RowSource,
    /// The calibration (the best of the method's runs).
    pub calibration: Option<Calibration>,
    /// The checks against the known truth.
    pub checks: Checks,
    /// For a method with several runs: the spread of the worst turn error (%) and of
    /// the worst static rate over its runs.
    pub spread: Option<(Summary, Summary)>,
    /// Calibrated on the calibrated accelerometer.
    pub corrected: bool,
}

/// A static pose's accelerometer: raw and calibrated.
#[derive(Clone, Debug, Serialize)]
pub struct PoseAccel {
    /// The pose's name.
    pub name: String,
    /// Mean specific force, m/s^2.
    pub mean: [f64; 3],
    /// |f| after the session module's calibration, m/s^2.
    pub corrected_norm: Option<f64>,
    /// Angle between the raw and the calibrated gravity direction, deg (NaN when the
    /// accelerometer is not calibrated).
    pub direction_error_deg: f64,
}

/// The log's traces for Figure 5 (every few samples).
#[derive(Clone, Debug, Serialize)]
pub struct LogTraces {
    /// Time since the first sample, s.
    pub t: Vec<f64>,
    /// Raw gyro per axis, deg/s.
    pub gyro_deg_s: [Vec<f64>; 3],
    /// Accelerometer per axis, m/s^2.
    pub accel: [Vec<f64>; 3],
    /// Each section's span: (start s, end s, name).
    pub spans: Vec<(f64, f64, String)>,
}

/// Everything the real-log experiment found (plain data; [`report::report`] draws it).
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// The configuration.
    pub config: Config,
    /// Samples of the log.
    pub samples: usize,
    /// Its duration, s.
    pub duration_s: f64,
    /// The sections.
    pub sections: Vec<Section>,
    /// The session module's accelerometer fit from the static sections (`None`: the
    /// poses do not determine it, see `prepare_warnings`).
    pub accel: Option<AccelFit>,
    /// The session module's warnings (clock, statics, accelerometer).
    pub prepare_warnings: Vec<String>,
    /// What `gyrocomp calibrate` did with its defaults (its model is the
    /// [`RowSource::Pipeline`] row).
    pub pipeline: RealCalibration,
    /// The objectives the gyro was calibrated on.
    pub variants: Vec<Variant>,
    /// Every run of every method, per variant.
    pub runs: Vec<Vec<MethodRuns>>,
    /// The models: the raw gyro first, then each method's best run per variant.
    pub rows: Vec<ModelRow>,
    /// Each turn's axis against gravity.
    pub geometry: Vec<(String, TurnGeometry)>,
    /// Each static pose's accelerometer.
    pub poses: Vec<PoseAccel>,
    /// Figure 5's data.
    pub log: LogTraces,
    /// Wall time of the computation, s.
    pub elapsed_s: f64,
}

impl Outcome {
    /// The pipeline's row.
    pub fn pipeline_row(&self) -> Option<&ModelRow> {
        self.rows.iter().find(|r| r.source == RowSource::Pipeline)
    }

    /// The compensated model (the pipeline's or an eq. 5 one, by the numbers alone) with
    /// the smallest worst turn error + worst static rate.
    pub fn best_row(&self) -> &ModelRow {
        self.rows
            .iter()
            .skip(1)
            .min_by(|a, b| {
                let ka = a.checks.worst_turn_rel + a.checks.worst_static_deg_s;
                let kb = b.checks.worst_turn_rel + b.checks.worst_static_deg_s;
                ka.total_cmp(&kb)
            })
            .unwrap_or(&self.rows[0])
    }
}

/// Load the real log, prepare it (sections, accelerometer) with the session module, run
/// `gyrocomp calibrate`'s pipeline on it, calibrate on the eq. 5 variants (all epochs and
/// static-only, raw and calibrated accelerometer), and check every model against the
/// known turns and poses on the calibrated log.
pub fn compute(cfg: &Config, tracker: &Tracker) -> Result<Outcome> {
    let start = std::time::Instant::now();
    tracker.message("real log");
    let (log, sections) = load(&cfg.data)?;
    let prep = prepare(
        &log,
        &PrepareOptions {
            sections: Some(sections.clone()),
            ..Default::default()
        },
    )
    .context("preparing the real log")?;
    // every model is checked on the same log: the accelerometer calibrated (it only
    // matters for a model with a g-sensitivity)
    let checked = &prep.log;
    let mut rows = vec![ModelRow {
        name: "raw gyro".into(),
        source: RowSource::Raw,
        calibration: None,
        checks: checks(checked, &sections, &ErrorModel::nominal()),
        spread: None,
        corrected: false,
    }];
    tracker.message("gyrocomp calibrate (defaults)");
    let (pipeline, row) = pipeline_row(&log, checked, &sections)?;
    tracker.add(PIPELINE_COST);
    rows.push(row);
    let (variants, all_runs) = eq5_rows(cfg, &log, &prep, &sections, tracker, &mut rows)?;
    let geometry = sections
        .iter()
        .filter(|s| is_turn(s))
        .map(|s| (s.name.clone(), turn_geometry(checked, s)))
        .collect();
    Ok(Outcome {
        config: cfg.clone(),
        samples: log.len(),
        duration_s: log.duration(),
        poses: pose_accels(&log, &sections, prep.accel.as_ref()),
        log: log_traces(&log, &sections),
        accel: prep.accel.clone(),
        prepare_warnings: prep.warnings.clone(),
        pipeline,
        variants,
        runs: all_runs,
        rows,
        geometry,
        sections,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// What `gyrocomp calibrate` does with its defaults on `log` with its `sections`, and
/// its row, checked on `checked` (the log with the accelerometer calibrated).
pub fn pipeline_row(
    log: &ImuLog,
    checked: &ImuLog,
    sections: &[Section],
) -> Result<(RealCalibration, ModelRow)> {
    let mut opts = PipelineOptions::default();
    opts.prepare.sections = Some(sections.to_vec());
    let r = calibrate_logs(std::slice::from_ref(log), &opts).context("gyrocomp calibrate")?;
    let what = match &r.poses {
        Some(p) => format!("pose to pose, {}", p.family.name()),
        None => format!("eq. 5, {}", r.calibration.method.label()),
    };
    let row = ModelRow {
        name: format!("gyrocomp calibrate (defaults: {what})"),
        source: RowSource::Pipeline,
        calibration: Some(r.calibration.clone()),
        checks: checks(checked, sections, &r.calibration.model),
        spread: None,
        corrected: r.accel.is_some(),
    };
    Ok((r, row))
}

/// The paper's eq. 5 variants: all epochs and static-only on the raw accelerometer, and
/// (when the session module calibrated it) on the calibrated one; each method's best
/// run is pushed to `rows`, checked on the calibrated log.
fn eq5_rows(
    cfg: &Config,
    log: &ImuLog,
    prep: &Prepared,
    sections: &[Section],
    tracker: &Tracker,
    rows: &mut Vec<ModelRow>,
) -> Result<(Vec<Variant>, Vec<Vec<MethodRuns>>)> {
    let static_opts = ObjectiveOptions {
        static_only: true,
        ..Default::default()
    };
    let mut plans = vec![
        ("all epochs", ObjectiveOptions::default(), false),
        ("static-only", static_opts, false),
    ];
    if prep.accel.is_some() {
        plans.push((
            "all epochs, accel. corrected",
            ObjectiveOptions::default(),
            true,
        ));
        plans.push(("static-only, accel. corrected", static_opts, true));
    }
    let raw = ErrorModel::nominal();
    let mut variants = Vec::new();
    let mut all_runs = Vec::new();
    for (vi, (name, opts, corrected)) in plans.into_iter().enumerate() {
        let src = if corrected { &prep.log } else { log };
        let obj = Objective::new(src, &opts).with_context(|| format!("objective ({name})"))?;
        let all = runs::run_all(&obj, &cfg.settings, tracker)?;
        variants.push(Variant {
            name: name.into(),
            epochs: obj.epochs().len(),
            objective_raw_deg: obj.eval(&raw.to_q()).to_degrees(),
            corrected,
        });
        for mr in all.iter().filter(|mr| !mr.runs.is_empty()) {
            rows.push(model_row(&prep.log, sections, vi, name, corrected, mr));
        }
        all_runs.push(all);
    }
    Ok((variants, all_runs))
}

/// The row of a method's best run on variant `vi`, checked on `log`.
fn model_row(
    log: &ImuLog,
    sections: &[Section],
    vi: usize,
    variant: &str,
    corrected: bool,
    mr: &MethodRuns,
) -> ModelRow {
    let c = &mr.runs[mr.best_run()];
    let spread = (mr.runs.len() > 1).then(|| {
        let ch: Vec<Checks> = mr
            .runs
            .iter()
            .map(|c| checks(log, sections, &c.model))
            .collect();
        (
            summary(
                &ch.iter()
                    .map(|c| c.worst_turn_rel * 100.0)
                    .collect::<Vec<_>>(),
            ),
            summary(&ch.iter().map(|c| c.worst_static_deg_s).collect::<Vec<_>>()),
        )
    });
    let name = if mr.runs.len() > 1 {
        format!(
            "{} ({variant}, best of {} runs)",
            mr.method.label(),
            mr.runs.len()
        )
    } else {
        format!("{} ({variant})", mr.method.label())
    };
    ModelRow {
        name,
        source: RowSource::Variant {
            variant: vi,
            method: mr.method,
        },
        calibration: Some(c.clone()),
        checks: checks(log, sections, &c.model),
        spread,
        corrected,
    }
}

/// Each static pose's mean specific force, raw and calibrated by `accel`.
fn pose_accels(log: &ImuLog, sections: &[Section], accel: Option<&AccelFit>) -> Vec<PoseAccel> {
    sections
        .iter()
        .filter(|s| !is_turn(s))
        .map(|s| {
            let f = mean_accel(log, s);
            let fv = Vector3::from(f);
            let (corrected_norm, dir) = match accel {
                Some(a) => {
                    let c = Vector3::from(a.model.apply(f));
                    (Some(c.norm()), fv.angle(&c).to_degrees())
                }
                None => (None, f64::NAN),
            };
            PoseAccel {
                name: s.name.clone(),
                mean: f,
                corrected_norm,
                direction_error_deg: dir,
            }
        })
        .collect()
}

/// Figure 5's data: the log every few samples, the sections as spans.
fn log_traces(log: &ImuLog, sections: &[Section]) -> LogTraces {
    let step = (log.len() / 3000).max(1);
    let t0 = log.t[0];
    let ks: Vec<usize> = (0..log.len()).step_by(step).collect();
    LogTraces {
        t: ks.iter().map(|&k| log.t[k] - t0).collect(),
        gyro_deg_s: core::array::from_fn(|a| {
            ks.iter().map(|&k| log.gyro[k][a].to_degrees()).collect()
        }),
        accel: core::array::from_fn(|a| ks.iter().map(|&k| log.accel[k][a]).collect()),
        spans: sections
            .iter()
            .map(|s| {
                (
                    log.t[s.start] - t0,
                    log.t[s.end.min(log.len()) - 1] - t0,
                    s.name.clone(),
                )
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_data_folder_is_bad_input() {
        let dir = tempfile::tempdir().unwrap();
        let e = check_data(dir.path()).unwrap_err();
        assert_eq!(e.kind(), gyrocomp::error::Kind::BadInput);
    }

    /// The headline row on the real log: `gyrocomp calibrate` with its defaults meets the
    /// pipeline's targets (every known turn within 0.05 % of its angle, every static
    /// section's mean rate under 0.01 deg/s on each axis), checked as the report checks
    /// it (on the log with the session module's accelerometer calibration).
    #[test]
    fn the_pipeline_row_meets_its_targets_on_the_real_log() {
        let data = resolve_data(Path::new(DEFAULT_DATA)).unwrap();
        let (log, sections) = load(&data).unwrap();
        let prep = prepare(
            &log,
            &PrepareOptions {
                sections: Some(sections.clone()),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(prep.accel.is_some(), "{:?}", prep.warnings);
        let (r, row) = pipeline_row(&log, &prep.log, &sections).unwrap();
        let c = &row.checks;
        eprintln!(
            "{}: worst turn {:.4} %, worst static {:.5} deg/s, off-axis {:.2} deg, {:.2} s\n\
             turns {:?}\nstatics {:?}\nwarnings {:#?}",
            row.name,
            100.0 * c.worst_turn_rel,
            c.worst_static_deg_s,
            c.worst_off_axis_deg,
            r.elapsed_s,
            c.turns,
            c.statics,
            r.warnings
        );
        assert_eq!(row.source, RowSource::Pipeline);
        assert!(r.poses.is_some(), "{}", r.objective_reason);
        let turns: Vec<&Section> = sections.iter().filter(|s| is_turn(s)).collect();
        assert_eq!(turns.len(), 3);
        assert_eq!(c.turns.len(), turns.len());
        for (s, (name, i)) in turns.iter().zip(&c.turns) {
            assert_eq!(&s.name, name);
            let (a, angle) = (turn_axis(s).unwrap(), s.known_angle_deg().unwrap());
            let err = (i[a].abs() - angle).abs() / angle;
            assert!(err <= STRICT_TURN_TOL, "{name}: {:.4} %", 100.0 * err);
        }
        assert_eq!(c.statics.len(), 6);
        for (name, rate) in &c.statics {
            for v in rate {
                assert!(v.abs() < STRICT_STATIC_TOL_DEG_S, "{name}: {rate:?} deg/s");
            }
        }
        assert!(c.strict_ok());
    }
}
