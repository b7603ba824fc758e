//! Experiment 3: the real hand-held log (`imucal_ferraris/session.csv`, 102.4 Hz, gyro in
//! deg/s): calibrate the gyro against gravity, then check what is known of the truth
//! ([`checks`](mod@checks)).
//!
//! [`compute`] loads, calibrates and checks, into an [`Outcome`] (plain data);
//! [`report::report`] turns an outcome into tables, figures and markdown.

pub mod checks;
pub mod report;

pub use checks::{
    checks, integrals, mean_accel, mean_rate, turn_geometry, AccelCorrection, Checks, Section,
    TurnGeometry, STATIC_TOL_DEG_S, TURN_TOL,
};

use super::runs::{self, MethodRuns, Tracker};
use super::settings::Settings;
use crate::calibrate::{Calibration, MethodKind};
use crate::error::{Error, Result, ResultExt};
use crate::imu::{read_csv, AccelUnit, GyroUnit, ImuLog, ReadOptions};
use crate::model::ErrorModel;
use crate::objective::{Objective, ObjectiveOptions};
use crate::stats::{summary, Summary};
use nalgebra::Vector3;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Sample rate of the real log, Hz.
pub const RATE_HZ: f64 = 102.4;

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

    /// Work units for the progress bar (four objective variants).
    pub fn cost(&self) -> u64 {
        4 * runs::cost(&self.settings, 10_376)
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
        let built = Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_DATA);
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

/// Parse sections.json (`{"name": {"start": i, "end": j}, ...}`) against a log of `n`
/// samples; sections come back sorted by start.
pub fn parse_sections(text: &str, n: usize, file: &str) -> Result<Vec<Section>> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| Error::bad_input(format!("{file}: {e}")))?;
    let obj = v
        .as_object()
        .ok_or_else(|| Error::bad_input(format!("{file}: expected an object of sections")))?;
    let mut out = Vec::new();
    for (name, r) in obj {
        let get = |k: &str| {
            r.get(k).and_then(|x| x.as_u64()).ok_or_else(|| {
                Error::bad_input(format!(
                    "{file}: section {name}: `{k}` must be a sample index"
                ))
            })
        };
        let (s, e) = (get("start")? as usize, get("end")? as usize);
        if s >= e || e > n {
            return Err(Error::bad_input(format!(
                "{file}: section {name}: [{s}, {e}) is empty or beyond the log's {n} samples"
            )));
        }
        out.push(Section {
            name: name.clone(),
            start: s,
            end: e,
        });
    }
    out.sort_by_key(|s| s.start);
    Ok(out)
}

/// Read the log and its sections from `dir`.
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
    let sp = dir.join("sections.json");
    let text = std::fs::read_to_string(&sp).map_err(|e| Error::io(&sp, "cannot read", e))?;
    let sections = parse_sections(&text, log.len(), &sp.display().to_string())?;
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
    /// True when the accelerometer was corrected from the poses first.
    pub corrected: bool,
}

/// One model of the report (the raw gyro, or a method's best run on a variant).
#[derive(Clone, Debug, Serialize)]
pub struct ModelRow {
    /// Its name in tables and legends.
    pub name: String,
    /// The variant it was calibrated on and the method (`None`: the raw gyro).
    pub source: Option<(usize, MethodKind)>,
    /// The calibration (the best of the method's runs).
    pub calibration: Option<Calibration>,
    /// The checks against the known truth.
    pub checks: Checks,
    /// For a method with several runs: the spread of the worst turn error (%) and of
    /// the worst static rate over its runs.
    pub spread: Option<(Summary, Summary)>,
    /// Calibrated on the corrected accelerometer.
    pub corrected: bool,
}

/// A static pose's accelerometer: raw and corrected.
#[derive(Clone, Debug, Serialize)]
pub struct PoseAccel {
    /// The pose's name.
    pub name: String,
    /// Mean specific force, m/s^2.
    pub mean: [f64; 3],
    /// |f| after the per-axis correction, m/s^2.
    pub corrected_norm: Option<f64>,
    /// Angle between the raw and the corrected gravity direction, deg.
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
    /// The per-axis accelerometer correction from the six poses, if they are there.
    pub accel: Option<AccelCorrection>,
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
    /// The compensated model with the smallest worst turn error + worst static rate.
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

/// Load the real log, calibrate on four objectives (all epochs and static-only, raw and
/// corrected accelerometer), and check every model against the known turns and poses.
pub fn compute(cfg: &Config, tracker: &Tracker) -> Result<Outcome> {
    let start = std::time::Instant::now();
    tracker.message("real log");
    let (log, sections) = load(&cfg.data)?;
    let acc = AccelCorrection::from_poses(&log, &sections);
    let log_corr = acc.map(|a| a.corrected(&log));
    let static_opts = ObjectiveOptions {
        static_only: true,
        ..Default::default()
    };
    let mut plans = vec![
        ("all epochs", ObjectiveOptions::default(), false),
        ("static-only", static_opts, false),
    ];
    if acc.is_some() {
        plans.push((
            "all epochs, accel. corrected",
            ObjectiveOptions::default(),
            true,
        ));
        plans.push(("static-only, accel. corrected", static_opts, true));
    }
    let raw = ErrorModel::nominal();
    let mut rows = vec![ModelRow {
        name: "raw gyro".into(),
        source: None,
        calibration: None,
        checks: checks(&log, &sections, &raw),
        spread: None,
        corrected: false,
    }];
    let mut variants = Vec::new();
    let mut all_runs = Vec::new();
    for (vi, (name, opts, corrected)) in plans.into_iter().enumerate() {
        let src = match (&log_corr, corrected) {
            (Some(l), true) => l,
            _ => &log,
        };
        let obj = Objective::new(src, &opts).with_context(|| format!("objective ({name})"))?;
        let all = runs::run_all(&obj, &cfg.settings, tracker)?;
        variants.push(Variant {
            name: name.into(),
            epochs: obj.epochs().len(),
            objective_raw_deg: obj.eval(&raw.to_q()).to_degrees(),
            corrected,
        });
        for mr in all.iter().filter(|mr| !mr.runs.is_empty()) {
            rows.push(model_row(&log, &sections, vi, name, corrected, mr));
        }
        all_runs.push(all);
    }
    let geometry = sections
        .iter()
        .filter(|s| s.is_turn())
        .map(|s| (s.name.clone(), turn_geometry(&log, s)))
        .collect();
    Ok(Outcome {
        config: cfg.clone(),
        samples: log.len(),
        duration_s: log.duration(),
        poses: pose_accels(&log, &sections, acc.as_ref()),
        log: log_traces(&log, &sections),
        accel: acc,
        variants,
        runs: all_runs,
        rows,
        geometry,
        sections,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// The row of a method's best run on variant `vi`.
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
        source: Some((vi, mr.method)),
        calibration: Some(c.clone()),
        checks: checks(log, sections, &c.model),
        spread,
        corrected,
    }
}

/// Each static pose's mean specific force, raw and corrected.
fn pose_accels(
    log: &ImuLog,
    sections: &[Section],
    acc: Option<&AccelCorrection>,
) -> Vec<PoseAccel> {
    sections
        .iter()
        .filter(|s| !s.is_turn())
        .map(|s| {
            let f = mean_accel(log, s);
            let fv = Vector3::from(f);
            let (corrected_norm, dir) = match acc {
                Some(a) => {
                    let c = Vector3::from(a.apply(&f));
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
    fn sections_parse_and_check() {
        let s = parse_sections(
            r#"{"z_rot":{"start":50,"end":60},"x_p":{"start":0,"end":10}}"#,
            100,
            "s.json",
        )
        .unwrap();
        assert_eq!(s[0].name, "x_p");
        assert!(s[1].is_turn() && s[1].axis() == Some(2));
        assert!(parse_sections(r#"{"a":{"start":5,"end":500}}"#, 100, "s.json").is_err());
        assert!(parse_sections(r#"[1]"#, 100, "s.json").is_err());
    }

    #[test]
    fn a_missing_data_folder_is_bad_input() {
        let dir = tempfile::tempdir().unwrap();
        let e = check_data(dir.path()).unwrap_err();
        assert_eq!(e.kind(), crate::error::Kind::BadInput);
    }
}
