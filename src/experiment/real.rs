//! Experiment 3: the real hand-held log (`imucal_ferraris/session.csv`, 102.4 Hz, gyro in
//! deg/s): calibrate the gyro against gravity, then check what is known of the truth.
//!
//! Known truth: each `*_rot` section of `sections.json` is one full turn about that body
//! axis (the integral of that axis' rate is ±360 deg, of the other two 0), and the six
//! static poses have zero rate (Earth rate aside, ~0.004 deg/s). Targets: every turn
//! within 1 % of 360 deg, every static mean rate under 0.05 deg/s.
//!
//! Where gravity cannot reach a target it says why: a rotation about the vertical does not
//! move gravity in the tool frame, so the part of a turn about the vertical is invisible
//! to the objective. For each turn the angle between the instantaneous rotation axis and
//! the accelerometer's gravity is computed (rate-weighted mean): near 0 deg the turn is
//! invisible, near 90 deg fully visible.

use super::common::{label, Meta};
use super::runs::{self, MethodRuns, Settings, Tracker};
use crate::calibrate::{CalibMethod, Calibration};
use crate::cli::BadInput;
use crate::imu::{read_csv, AccelUnit, GyroUnit, ImuLog, ReadOptions};
use crate::model::ErrorModel;
use crate::objective::{Objective, ObjectiveOptions};
use crate::report::figure::{colors, LegendPos, Panel, Series, Style};
use crate::report::{self, Figure, Table};
use anyhow::{Context, Result};
use nalgebra::Vector3;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Sample rate of the real log, Hz.
pub const RATE_HZ: f64 = 102.4;
/// Turn target: |integral| within this fraction of 360 deg.
pub const TURN_TOL: f64 = 0.01;
/// Static target: |mean rate| under this, deg/s.
pub const STATIC_TOL_DEG_S: f64 = 0.05;

/// Configuration of the real-log experiment.
#[derive(Clone, Debug)]
pub struct Config {
    /// IMOA's seeds and the optimiser options (methods are LM and IMOA).
    pub settings: Settings,
    /// The folder with `session.csv` and `sections.json`.
    pub data: PathBuf,
}

impl Config {
    /// LM and IMOA with `settings`' runs and seeds on the log in `data`.
    pub fn new(mut settings: Settings, data: PathBuf) -> Self {
        settings.methods = vec![CalibMethod::Lm, CalibMethod::Imoa];
        Self { settings, data }
    }

    /// Work units for the progress bar (four objective variants).
    pub fn cost(&self) -> u64 {
        4 * self.settings.cost(10_376)
    }
}

/// What the real-log experiment hands back (for the demo).
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The summary table.
    pub table: Table,
    /// Wall time of the whole experiment, s.
    pub elapsed_s: f64,
}

/// A named sample range `[start, end)` of the log.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Section {
    /// Name from sections.json (`x_p`, `x_rot`, ...).
    pub name: String,
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
}

impl Section {
    /// True for the turns (`*_rot`).
    pub fn is_turn(&self) -> bool {
        self.name.ends_with("_rot")
    }

    /// The body axis (0, 1, 2) a turn is about, from its name.
    pub fn axis(&self) -> Option<usize> {
        match self.name.chars().next() {
            Some('x') => Some(0),
            Some('y') => Some(1),
            Some('z') => Some(2),
            _ => None,
        }
    }
}

/// The data folder to use: `dir` if it holds the two files; else, when `dir` is the
/// default relative path and the program runs from elsewhere, the same folder beside the
/// source tree the binary was built from; bad input otherwise.
pub fn resolve_data(dir: &Path) -> Result<std::path::PathBuf> {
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

/// The default `--data` folder (relative to the working directory).
pub const DEFAULT_DATA: &str = "../shared/data/imucal_ferraris";

/// Check the data folder holds the two files (bad input otherwise).
pub fn check_data(dir: &Path) -> Result<()> {
    for f in ["session.csv", "sections.json"] {
        let p = dir.join(f);
        if !p.is_file() {
            return Err(BadInput(format!(
                "{}: not found (--data must be the folder with session.csv and sections.json)",
                p.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// Parse sections.json (`{"name": {"start": i, "end": j}, ...}`) against a log of `n`
/// samples; sections come back sorted by start.
pub fn parse_sections(text: &str, n: usize, file: &str) -> Result<Vec<Section>> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| BadInput(format!("{file}: {e}")))?;
    let obj = v
        .as_object()
        .ok_or_else(|| BadInput(format!("{file}: expected an object of sections")))?;
    let mut out = Vec::new();
    for (name, r) in obj {
        let get = |k: &str| {
            r.get(k).and_then(|x| x.as_u64()).ok_or_else(|| {
                BadInput(format!(
                    "{file}: section {name}: `{k}` must be a sample index"
                ))
            })
        };
        let (s, e) = (get("start")? as usize, get("end")? as usize);
        if s >= e || e > n {
            return Err(BadInput(format!(
                "{file}: section {name}: [{s}, {e}) is empty or beyond the log's {n} samples"
            ))
            .into());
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
        },
    )?;
    let sp = dir.join("sections.json");
    let text = std::fs::read_to_string(&sp)
        .map_err(|e| BadInput(format!("{}: cannot read: {e}", sp.display())))?;
    let sections = parse_sections(&text, log.len(), &sp.display().to_string())?;
    Ok((log, sections))
}

/// A per-axis accelerometer correction `f' = (f - bias) / scale` from the six static
/// poses (the accelerometer step of a Ferraris calibration): for each axis, the pose with
/// that axis up reads `+g scale + bias`, the pose with it down `-g scale + bias`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AccelCorrection {
    /// Bias per axis, m/s^2.
    pub bias: [f64; 3],
    /// Scale per axis (1 = perfect).
    pub scale: [f64; 3],
}

impl AccelCorrection {
    /// From the static poses `x_p`/`x_a`, `y_p`/`y_a`, `z_p`/`z_a` (whichever of each pair
    /// reads positive along its axis is "up"); `None` when a pair is missing.
    pub fn from_poses(log: &ImuLog, sections: &[Section]) -> Option<Self> {
        let mean = |s: &Section| -> Vector3<f64> {
            let mut a = Vector3::zeros();
            for k in s.start..s.end {
                a += Vector3::from(log.accel[k]);
            }
            a / (s.end - s.start) as f64
        };
        let mut bias = [0.0; 3];
        let mut scale = [1.0; 3];
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let pair: Vec<Vector3<f64>> = sections
                .iter()
                .filter(|s| !s.is_turn() && s.name.starts_with(name))
                .map(mean)
                .collect();
            if pair.len() != 2 {
                return None;
            }
            let (u, d) = if pair[0][a] > pair[1][a] {
                (pair[0][a], pair[1][a])
            } else {
                (pair[1][a], pair[0][a])
            };
            bias[a] = (u + d) / 2.0;
            scale[a] = (u - d) / (2.0 * crate::imu::G0);
            if !(scale[a] > 0.5 && scale[a] < 1.5) {
                return None;
            }
        }
        Some(Self { bias, scale })
    }

    /// Apply to a specific force, m/s^2.
    pub fn apply(&self, f: &[f64; 3]) -> [f64; 3] {
        core::array::from_fn(|a| (f[a] - self.bias[a]) / self.scale[a])
    }

    /// A copy of `log` with the accelerometer corrected.
    pub fn corrected(&self, log: &ImuLog) -> ImuLog {
        let mut out = log.clone();
        for f in &mut out.accel {
            *f = self.apply(f);
        }
        out
    }
}

/// Mean specific force over a section, m/s^2.
pub fn mean_accel(log: &ImuLog, s: &Section) -> [f64; 3] {
    let mut a = Vector3::zeros();
    for k in s.start..s.end {
        a += Vector3::from(log.accel[k]);
    }
    let v = a / (s.end - s.start) as f64;
    [v.x, v.y, v.z]
}

/// Integral of each compensated axis over a section, deg.
pub fn integrals(log: &ImuLog, m: &ErrorModel, s: &Section) -> [f64; 3] {
    let mut acc = Vector3::zeros();
    for k in s.start..s.end {
        acc += m.compensate(&Vector3::from(log.gyro[k])) * log.dt(k);
    }
    [acc.x, acc.y, acc.z].map(f64::to_degrees)
}

/// Mean compensated rate of each axis over a section, deg/s.
pub fn mean_rate(log: &ImuLog, m: &ErrorModel, s: &Section) -> [f64; 3] {
    let mut acc = Vector3::zeros();
    for k in s.start..s.end {
        acc += m.compensate(&Vector3::from(log.gyro[k]));
    }
    let v = acc / (s.end - s.start) as f64;
    [v.x, v.y, v.z].map(f64::to_degrees)
}

/// Geometry of a turn against gravity.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TurnGeometry {
    /// Rate-weighted mean angle between the rotation axis and the gravity line, deg
    /// (0 = about the vertical, invisible to gravity; 90 = about a horizontal axis).
    pub axis_gravity_deg: f64,
    /// Fraction of the turn's angle about the vertical: rate-weighted mean |cos|.
    pub vertical_fraction: f64,
    /// Mean gravity direction in the tool frame during the turn (unit).
    pub gravity_body: [f64; 3],
}

/// The angle between the (raw) rotation axis and the accelerometer gravity during `s`.
pub fn turn_geometry(log: &ImuLog, s: &Section) -> TurnGeometry {
    let mut wsum = 0.0;
    let mut ang = 0.0;
    let mut cos = 0.0;
    let mut g = Vector3::zeros();
    for k in s.start..s.end {
        let w = Vector3::from(log.gyro[k]);
        let f = Vector3::from(log.accel[k]);
        g -= f;
        let (nw, nf) = (w.norm(), f.norm());
        if nw > 0.0 && nf > 0.0 {
            let c = (w.dot(&f) / (nw * nf)).abs().min(1.0);
            ang += nw * c.acos().to_degrees();
            cos += nw * c;
            wsum += nw;
        }
    }
    let gn = if g.norm() > 0.0 { g / g.norm() } else { g };
    TurnGeometry {
        axis_gravity_deg: if wsum > 0.0 { ang / wsum } else { f64::NAN },
        vertical_fraction: if wsum > 0.0 { cos / wsum } else { f64::NAN },
        gravity_body: [gn.x, gn.y, gn.z],
    }
}

/// Check numbers of one model on the log.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Checks {
    /// Per turn: (name, integrals x, y, z in deg).
    pub turns: Vec<(String, [f64; 3])>,
    /// Per static pose: (name, mean rate x, y, z in deg/s).
    pub statics: Vec<(String, [f64; 3])>,
    /// Worst |(|integral about the turn axis| - 360)| / 360 over the turns.
    pub worst_turn_rel: f64,
    /// Worst |integral| about an axis other than the turn's, deg.
    pub worst_off_axis_deg: f64,
    /// Worst |mean rate| over the static poses and axes, deg/s.
    pub worst_static_deg_s: f64,
}

impl Checks {
    /// True if every turn is within 1 % of 360 deg.
    pub fn turns_ok(&self) -> bool {
        self.worst_turn_rel <= TURN_TOL
    }

    /// True if every static mean rate is under 0.05 deg/s.
    pub fn statics_ok(&self) -> bool {
        self.worst_static_deg_s < STATIC_TOL_DEG_S
    }
}

/// The check numbers of `m` on the log.
pub fn checks(log: &ImuLog, sections: &[Section], m: &ErrorModel) -> Checks {
    let mut turns = Vec::new();
    let mut statics = Vec::new();
    let mut worst_turn_rel: f64 = 0.0;
    let mut worst_off: f64 = 0.0;
    let mut worst_static: f64 = 0.0;
    for s in sections {
        if s.is_turn() {
            let i = integrals(log, m, s);
            if let Some(a) = s.axis() {
                worst_turn_rel = worst_turn_rel.max((i[a].abs() - 360.0).abs() / 360.0);
                for (b, v) in i.iter().enumerate() {
                    if b != a {
                        worst_off = worst_off.max(v.abs());
                    }
                }
            }
            turns.push((s.name.clone(), i));
        } else {
            let r = mean_rate(log, m, s);
            worst_static = r.iter().fold(worst_static, |w, v| w.max(v.abs()));
            statics.push((s.name.clone(), r));
        }
    }
    Checks {
        turns,
        statics,
        worst_turn_rel,
        worst_off_axis_deg: worst_off,
        worst_static_deg_s: worst_static,
    }
}

struct Variant {
    name: &'static str,
    opts: ObjectiveOptions,
    corrected: bool,
}

/// Colours of the (variant, method) rows: LM then IMOA for each variant.
const ROW_COLORS: [(u8, u8, u8); 8] = [
    colors::LM,
    colors::IMOA,
    colors::IMOA_LM,
    colors::EXTRA[2],
    colors::EXTRA[0],
    colors::EXTRA[3],
    colors::EXTRA[1],
    colors::PSO,
];

/// One calibrated model of the report.
struct Row {
    name: String,
    color: (u8, u8, u8),
    cal: Option<Calibration>,
    checks: Checks,
    /// For IMOA: the spread over runs of the worst turn error and worst static rate.
    spread: Option<(super::stats::Summary, super::stats::Summary)>,
    /// Calibrated on the corrected accelerometer.
    corrected: bool,
}

/// Run the real-log experiment and write its report into `dir`.
pub fn run(cfg: &Config, dir: &Path, tracker: &Tracker, meta: &Meta) -> Result<Outcome> {
    let start = std::time::Instant::now();
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
    tracker.message("real log");
    let (log, sections) = load(&cfg.data)?;
    let static_opts = ObjectiveOptions {
        static_only: true,
        ..Default::default()
    };
    let acc = AccelCorrection::from_poses(&log, &sections);
    let mut variants = vec![
        Variant {
            name: "all epochs",
            opts: ObjectiveOptions::default(),
            corrected: false,
        },
        Variant {
            name: "static-only",
            opts: static_opts,
            corrected: false,
        },
    ];
    if acc.is_some() {
        variants.push(Variant {
            name: "all epochs, accel. corrected",
            opts: ObjectiveOptions::default(),
            corrected: true,
        });
        variants.push(Variant {
            name: "static-only, accel. corrected",
            opts: static_opts,
            corrected: true,
        });
    }
    let log_corr = acc.map(|a| a.corrected(&log));
    let raw = ErrorModel::nominal();
    let mut rows = vec![Row {
        name: "raw gyro".into(),
        color: colors::RAW,
        cal: None,
        checks: checks(&log, &sections, &raw),
        spread: None,
        corrected: false,
    }];
    let mut objectives = Vec::new();
    let mut runs_json = Vec::new();
    for (vi, v) in variants.iter().enumerate() {
        let src = match (&log_corr, v.corrected) {
            (Some(l), true) => l,
            _ => &log,
        };
        let obj =
            Objective::new(src, &v.opts).with_context(|| format!("objective ({})", v.name))?;
        let all: Vec<MethodRuns> = runs::run_all(&obj, &cfg.settings, tracker)?;
        objectives.push((
            v.name,
            obj.epochs().len(),
            obj.eval(&raw.to_q()).to_degrees(),
        ));
        for mr in &all {
            if mr.runs.is_empty() {
                continue;
            }
            let best = mr.best_run();
            let c = &mr.runs[best];
            let spread = (mr.runs.len() > 1).then(|| {
                let ch: Vec<Checks> = mr
                    .runs
                    .iter()
                    .map(|c| checks(&log, &sections, &c.model))
                    .collect();
                (
                    super::stats::summary(
                        &ch.iter()
                            .map(|c| c.worst_turn_rel * 100.0)
                            .collect::<Vec<_>>(),
                    ),
                    super::stats::summary(
                        &ch.iter().map(|c| c.worst_static_deg_s).collect::<Vec<_>>(),
                    ),
                )
            });
            let color =
                ROW_COLORS[(2 * vi + usize::from(mr.method != CalibMethod::Lm)) % ROW_COLORS.len()];
            let name = if mr.runs.len() > 1 {
                format!(
                    "{} ({}, best of {} runs)",
                    label(mr.method),
                    v.name,
                    mr.runs.len()
                )
            } else {
                format!("{} ({})", label(mr.method), v.name)
            };
            runs_json.push(serde_json::json!({
                "variant": v.name,
                "method": mr.method.name(),
                "best_run_seed": c.seed,
                "runs": mr.runs.iter().map(|c| serde_json::json!({
                    "seed": c.seed, "objective_deg": c.objective.to_degrees(),
                    "evaluations": c.evaluations, "elapsed_s": c.elapsed_s,
                })).collect::<Vec<_>>(),
                "params": c.to_json(),
            }));
            rows.push(Row {
                name,
                color,
                cal: Some(c.clone()),
                checks: checks(&log, &sections, &c.model),
                spread,
                corrected: v.corrected,
            });
        }
    }
    let geom: Vec<(String, TurnGeometry)> = sections
        .iter()
        .filter(|s| s.is_turn())
        .map(|s| (s.name.clone(), turn_geometry(&log, s)))
        .collect();

    // ---- tables
    let turn_names: Vec<String> = sections
        .iter()
        .filter(|s| s.is_turn())
        .map(|s| s.name.clone())
        .collect();
    let mut headers = vec!["model".to_string(), "J (deg)".into()];
    for t in &turn_names {
        headers.push(format!("{t}: ∫ about its axis (deg)"));
    }
    headers.extend([
        "worst turn error".to_string(),
        "worst off-axis ∫ (deg)".into(),
        "worst static |mean rate| (deg/s)".into(),
        "turns within 1 %".into(),
        "static < 0.05 deg/s".into(),
    ]);
    let mut table = Table::new(&headers);
    let mut csv_headers = vec!["model".to_string(), "objective_deg".into()];
    for t in &turn_names {
        for ax in ["x", "y", "z"] {
            csv_headers.push(format!("{t}_int_{ax}_deg"));
        }
    }
    csv_headers.extend([
        "worst_turn_error_pct".to_string(),
        "worst_off_axis_deg".into(),
        "worst_static_deg_s".into(),
        "turns_ok".into(),
        "statics_ok".into(),
    ]);
    let mut csv = Table::new(&csv_headers);
    let yes = |b: bool| if b { "yes" } else { "no" }.to_string();
    for r in &rows {
        let j = r
            .cal
            .as_ref()
            .map(|c| format!("{:.3}", c.objective.to_degrees()))
            .unwrap_or_else(|| {
                objectives
                    .iter()
                    .map(|(n, _, j)| format!("{j:.3} ({n})"))
                    .collect::<Vec<_>>()
                    .join(", ")
            });
        let mut cells = vec![r.name.clone(), j];
        for (name, i) in &r.checks.turns {
            let a = sections
                .iter()
                .find(|s| &s.name == name)
                .and_then(|s| s.axis())
                .unwrap_or(0);
            cells.push(format!("{:+.1}", i[a]));
        }
        let spread = r
            .spread
            .as_ref()
            .map(|(t, _)| format!(" (runs: {:.2} ± {:.2})", t.mean, t.std))
            .unwrap_or_default();
        cells.extend([
            format!("{:.2} %{spread}", 100.0 * r.checks.worst_turn_rel),
            format!("{:.1}", r.checks.worst_off_axis_deg),
            format!("{:.4}", r.checks.worst_static_deg_s),
            yes(r.checks.turns_ok()),
            yes(r.checks.statics_ok()),
        ]);
        table.push(cells);
        let mut c = vec![
            r.name.clone(),
            r.cal
                .as_ref()
                .map(|c| format!("{}", c.objective.to_degrees()))
                .unwrap_or_default(),
        ];
        for (_, i) in &r.checks.turns {
            c.extend(i.iter().map(|v| format!("{v}")));
        }
        c.extend([
            format!("{}", 100.0 * r.checks.worst_turn_rel),
            format!("{}", r.checks.worst_off_axis_deg),
            format!("{}", r.checks.worst_static_deg_s),
            format!("{}", r.checks.turns_ok()),
            format!("{}", r.checks.statics_ok()),
        ]);
        csv.push(c);
    }
    let mut turns_tab = Table::new(&[
        "turn",
        "samples (s)",
        "rotation axis vs gravity (deg)",
        "share about the vertical",
        "gravity in tool frame",
        "raw ∫ x, y, z (deg)",
        "best compensated ∫ x, y, z (deg)",
    ]);
    let best_row = rows
        .iter()
        .skip(1)
        .min_by(|a, b| {
            let ka = a.checks.worst_turn_rel + a.checks.worst_static_deg_s;
            let kb = b.checks.worst_turn_rel + b.checks.worst_static_deg_s;
            ka.total_cmp(&kb)
        })
        .unwrap_or(&rows[0]);
    for (k, (name, g)) in geom.iter().enumerate() {
        let s = sections.iter().find(|s| &s.name == name).expect("turn");
        let f3 = |v: &[f64; 3]| format!("{:+.1}, {:+.1}, {:+.1}", v[0], v[1], v[2]);
        turns_tab.push([
            name.clone(),
            format!(
                "{}–{} ({:.1} s)",
                s.start,
                s.end,
                (s.end - s.start) as f64 / RATE_HZ
            ),
            format!("{:.1}", g.axis_gravity_deg),
            format!("{:.2}", g.vertical_fraction),
            format!(
                "({:+.2}, {:+.2}, {:+.2})",
                g.gravity_body[0], g.gravity_body[1], g.gravity_body[2]
            ),
            f3(&rows[0].checks.turns[k].1),
            f3(&best_row.checks.turns[k].1),
        ]);
    }
    let mut static_tab = Table::new(&[
        "pose",
        "samples",
        "mean specific force x, y, z (m/s²)",
        "|f| raw / corrected (m/s²)",
        "gravity direction error of the raw accelerometer (deg)",
        "raw mean rate x, y, z (deg/s)",
        "best compensated x, y, z (deg/s)",
    ]);
    let mut ref_err: Vec<(String, f64)> = Vec::new();
    for (k, (name, r)) in rows[0].checks.statics.iter().enumerate() {
        let s = sections.iter().find(|s| &s.name == name).expect("pose");
        let b = best_row.checks.statics[k].1;
        let f = mean_accel(&log, s);
        let fv = Vector3::from(f);
        let (fc, dir) = match &acc {
            Some(a) => {
                let c = Vector3::from(a.apply(&f));
                (format!("{:.3}", c.norm()), fv.angle(&c).to_degrees())
            }
            None => ("—".into(), f64::NAN),
        };
        ref_err.push((name.clone(), dir));
        static_tab.push([
            name.clone(),
            format!("{}–{}", s.start, s.end),
            format!("{:+.3}, {:+.3}, {:+.3}", f[0], f[1], f[2]),
            format!("{:.3} / {fc}", fv.norm()),
            format!("{dir:.2}"),
            format!("{:+.4}, {:+.4}, {:+.4}", r[0], r[1], r[2]),
            format!("{:+.4}, {:+.4}, {:+.4}", b[0], b[1], b[2]),
        ]);
    }

    // ---- figures
    let fig5 = log_figure(&log, &sections);
    report::figure::save(&fig5, dir, "fig5_real_log")?;
    let fig6 = checks_figure(&rows, &sections);
    report::figure::save(&fig6, dir, "fig6_real_checks")?;

    // ---- report
    let mut md = report::header(
        "Experiment 3: the real hand-held log (imucal Ferraris session)",
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    let _ = write!(
        md,
        "## Setup\n\n\
         - Log: `{}` ({} samples at {RATE_HZ} Hz, {:.1} s; gyro read as deg/s), sections from \
         `sections.json`: {}\n\
         - Objective: DESIGN §5 defaults ({} epochs at 10 Hz over the whole log), and the same \
         with `--static-only` (quasi-static epochs only: {} epochs). The log is moved by hand, \
         so the 1 s low-pass accelerometer is not pure gravity while it turns.\n\
         - LM once per objective; IMOA with {} seed(s) per objective (seeds {}..{}), the run with \
         the lowest objective reported, pop {}, {} iterations\n\
         - Targets: every turn within {:.0} % of 360 deg about its axis; every static mean rate \
         under {} deg/s (Earth rate, ~0.004 deg/s, is left in)\n\n",
        cfg.data.join("session.csv").display(),
        log.len(),
        log.duration(),
        sections
            .iter()
            .map(|s| format!("{} [{}, {})", s.name, s.start, s.end))
            .collect::<Vec<_>>()
            .join(", "),
        objectives.first().map(|o| o.1).unwrap_or(0),
        objectives.get(1).map(|o| o.1).unwrap_or(0),
        cfg.settings.runs,
        cfg.settings.first_seed,
        cfg.settings.first_seed + cfg.settings.runs as u64 - 1,
        cfg.settings.optim.pop,
        cfg.settings.optim.iters,
        100.0 * TURN_TOL,
        STATIC_TOL_DEG_S,
    );
    let _ = write!(
        md,
        "## Results\n\n{}\n\
         J: each model's own objective (the raw row gives J of the nominal model under both \
         objectives). Turn error: |(|∫| - 360)| / 360 about the turn's axis{}.\n\n",
        table.to_markdown(),
        if rows.iter().any(|r| r.spread.is_some()) {
            "; for IMOA also mean ± std over its runs"
        } else {
            ""
        }
    );
    let _ = write!(
        md,
        "### The turns against gravity\n\n{}\n\
         Best compensated = `{}` (smallest worst turn error + worst static rate).\n\n",
        turns_tab.to_markdown(),
        best_row.name
    );
    let _ = write!(md, "### Static poses\n\n{}\n", static_tab.to_markdown());
    md.push_str("### What gravity can and cannot reach\n\n");
    md.push_str(&explain(&rows, &geom, acc.as_ref(), &ref_err));
    md.push_str("\n## Figures\n\n");
    md.push_str(&super::common::embed(
        "Figure 5: the real log",
        "fig5_real_log",
    ));
    md.push_str(&super::common::embed(
        "Figure 6: turn and static checks",
        "fig6_real_checks",
    ));
    md.push_str("Outputs: `table.csv`, `summary.json` (with every model's params), figures as SVG and PNG.\n");
    report::write_file(&dir.join("report.md"), md.as_bytes())?;
    report::write_file(&dir.join("table.csv"), csv.to_csv().as_bytes())?;
    let summary = serde_json::json!({
        "experiment": "real",
        "meta": meta.to_json(),
        "data": cfg.data.display().to_string(),
        "samples": log.len(),
        "rate_hz": RATE_HZ,
        "sections": sections,
        "settings": cfg.settings.to_json(),
        "objectives": objectives.iter().map(|(n, e, j)| serde_json::json!({
            "variant": n, "epochs": e, "objective_raw_deg": j})).collect::<Vec<_>>(),
        "turn_geometry": geom.iter().map(|(n, g)| serde_json::json!({"turn": n, "geometry": g})).collect::<Vec<_>>(),
        "models": rows.iter().map(|r| serde_json::json!({
            "name": r.name, "checks": r.checks,
            "turns_ok": r.checks.turns_ok(), "statics_ok": r.checks.statics_ok(),
            "objective_deg": r.cal.as_ref().map(|c| c.objective.to_degrees()),
            "identifiable": r.cal.as_ref().map(|c| c.identifiability.identifiable),
        })).collect::<Vec<_>>(),
        "calibrations": runs_json,
        "elapsed_s": start.elapsed().as_secs_f64(),
    });
    report::write_json(&dir.join("summary.json"), &summary)?;
    Ok(Outcome {
        table,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// The paragraph on which targets gravity can reach, from the numbers.
fn explain(
    rows: &[Row],
    geom: &[(String, TurnGeometry)],
    acc: Option<&AccelCorrection>,
    ref_err: &[(String, f64)],
) -> String {
    let mut s = String::new();
    if let Some(a) = acc {
        let worst = ref_err
            .iter()
            .map(|(_, e)| *e)
            .fold(0.0f64, |m, e| m.max(e));
        let _ = writeln!(
            s,
            "- The reference itself is off: this accelerometer is not calibrated. From the \
             six static poses its biases are ({:+.3}, {:+.3}, {:+.3}) m/s² and its scales \
             ({:.4}, {:.4}, {:.4}); in the static poses the raw accelerometer's gravity \
             direction is up to {worst:.2} deg off (table above). The gyro fit has to explain \
             those direction errors with gyro parameters, which corrupts them: the \
             \"accel. corrected\" rows repeat the calibration with the accelerometer \
             corrected per axis from the poses first (`f' = (f - bias) / scale`, the \
             accelerometer step of a Ferraris calibration; cross-axis terms not corrected).",
            a.bias[0], a.bias[1], a.bias[2], a.scale[0], a.scale[1], a.scale[2],
        );
    }
    let vertical: Vec<&(String, TurnGeometry)> = geom
        .iter()
        .filter(|(_, g)| g.axis_gravity_deg < 30.0)
        .collect();
    // the compensated models (not the raw row) that pass a check
    let reached_by = |pass: &dyn Fn(&Row) -> bool| -> String {
        let ok: Vec<&str> = rows
            .iter()
            .skip(1)
            .filter(|r| pass(r))
            .map(|r| r.name.as_str())
            .collect();
        if ok.is_empty() {
            "not reached by any model".to_string()
        } else {
            format!("reached by {}", ok.join("; "))
        }
    };
    let _ = writeln!(
        s,
        "- Static target ({} deg/s): {}.",
        STATIC_TOL_DEG_S,
        reached_by(&|r| r.checks.statics_ok())
    );
    let _ = writeln!(
        s,
        "- Turn target (1 % of 360 deg): {}.",
        reached_by(&|r| r.checks.turns_ok())
    );
    for (name, g) in geom {
        let _ = writeln!(
            s,
            "- {name}: the rotation axis is {:.1} deg from the gravity line on average \
             ({:.0} % of the turn's rate is about the vertical). {}",
            g.axis_gravity_deg,
            100.0 * g.vertical_fraction,
            if g.axis_gravity_deg < 30.0 {
                "This turn is about a near-vertical axis: it hardly moves gravity in the tool \
                 frame, so the objective cannot see its angle, and the scale factor of this \
                 axis is not checked by it."
            } else if g.axis_gravity_deg > 60.0 {
                "This turn is about a near-horizontal axis: gravity sweeps through the tool \
                 frame, so the objective sees the turn angle and the axis' scale factor."
            } else {
                "This turn is partly visible to gravity."
            }
        );
    }
    if !vertical.is_empty() {
        let names = vertical
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        let reached: Vec<&str> = rows
            .iter()
            .skip(1)
            .filter(|r| r.checks.turns_ok())
            .map(|r| r.name.as_str())
            .collect();
        let _ = writeln!(
            s,
            "- The turns {names} are about a near-vertical axis (that is how a Ferraris session \
             is recorded: each axis is turned while it points up), so gravity hardly sees their \
             angle: only their small off-vertical part informs the objective. Gravity can still \
             fix the scale factors through the pose changes between the static poses: those are \
             rotations of 90-180 deg about horizontal axes with a static, well-known attitude \
             before and after, which gravity does see. {}",
            if reached.is_empty() {
                "Here that is not enough to reach the 1 % target; a reference that sees heading \
                 (the known 360 deg of each turn, a magnetometer, or a turntable rate) is needed."
                    .to_string()
            } else {
                let uncorrected: Vec<&Row> = rows
                    .iter()
                    .skip(1)
                    .filter(|r| r.checks.turns_ok() && !r.corrected)
                    .collect();
                let mut t = format!(
                    "That is how {} reach the 1 % target on turns the objective hardly sees. \
                     The pose changes are measured by the accelerometer's gravity directions, \
                     so its errors go straight into the scale factors",
                    reached.join("; ")
                );
                if uncorrected.is_empty() {
                    t.push_str(": on this log only the corrected accelerometer gets there.");
                } else {
                    let note: Vec<String> = uncorrected
                        .iter()
                        .map(|r| match &r.spread {
                            Some((ts, _)) => format!(
                                "{} (its runs average {:.2} % ± {:.2} %)",
                                r.name, ts.mean, ts.std
                            ),
                            None => r.name.clone(),
                        })
                        .collect();
                    t.push_str(&format!(
                        "; on the raw accelerometer it is reached by {} only.",
                        note.join("; ")
                    ));
                }
                t
            }
        );
    }
    let raw_off = rows[0].checks.worst_off_axis_deg;
    let best_off = rows
        .iter()
        .skip(1)
        .map(|r| r.checks.worst_off_axis_deg)
        .fold(f64::INFINITY, f64::min);
    if best_off > raw_off {
        let _ = writeln!(
            s,
            "- No model improves the off-axis integrals (truth 0; raw worst {raw_off:.1} deg, \
             best compensated worst {best_off:.1} deg): the cross-couplings between an axis \
             turned about the vertical and the other two are the weakest part of this fit.",
        );
    }
    let _ = writeln!(
        s,
        "- The hand-held turns also accelerate the tool: during a turn the accelerometer \
         reads gravity plus the hand's acceleration, which biases the all-epochs objective; \
         the static-only objective avoids that but then relies on the attitude carried \
         through the turns by the gyro alone."
    );
    s
}

/// Figure 5: the real log's gyro and accelerometer with the sections marked.
fn log_figure(log: &ImuLog, sections: &[Section]) -> Figure {
    let step = (log.len() / 3000).max(1);
    let t0 = log.t[0];
    let spans: Vec<(f64, f64, String)> = sections
        .iter()
        .map(|s| {
            (
                log.t[s.start] - t0,
                log.t[s.end.min(log.len()) - 1] - t0,
                s.name.clone(),
            )
        })
        .collect();
    let axis_colors = [colors::LM, colors::IMOA, colors::PSO];
    let names = ["x", "y", "z"];
    let mut p1 = Panel {
        title: "gyro (raw); shaded: the sections of sections.json".into(),
        x_label: "time (s)".into(),
        y_label: "rate (deg/s)".into(),
        spans: spans.clone(),
        legend: LegendPos::LowerLeft,
        ..Default::default()
    };
    let mut p2 = Panel {
        title: "accelerometer".into(),
        x_label: "time (s)".into(),
        y_label: "specific force (m/s²)".into(),
        spans,
        legend: LegendPos::LowerLeft,
        ..Default::default()
    };
    for a in 0..3 {
        let g: Vec<(f64, f64)> = (0..log.len())
            .step_by(step)
            .map(|k| (log.t[k] - t0, log.gyro[k][a].to_degrees()))
            .collect();
        let f: Vec<(f64, f64)> = (0..log.len())
            .step_by(step)
            .map(|k| (log.t[k] - t0, log.accel[k][a]))
            .collect();
        p1.series
            .push(Series::line(&format!("gyro {}", names[a]), axis_colors[a], g).with_width(1));
        p2.series
            .push(Series::line(&format!("accel {}", names[a]), axis_colors[a], f).with_width(1));
    }
    let mut fig = Figure::new(
        "Figure 5: the real hand-held log (imucal Ferraris session, 102.4 Hz)",
        vec![p1, p2],
    );
    fig.width = 1200;
    fig.row_height = 360;
    fig
}

/// Figure 6: turn errors and static residual rates of each model, with the targets.
fn checks_figure(rows: &[Row], sections: &[Section]) -> Figure {
    let turns: Vec<&Section> = sections.iter().filter(|s| s.is_turn()).collect();
    let poses: Vec<&Section> = sections.iter().filter(|s| !s.is_turn()).collect();
    let n = rows.len() as f64;
    let off = |i: usize| (i as f64 - (n - 1.0) / 2.0) * 0.6 / n.max(1.0);
    let mut p1 = Panel {
        title: "each turn: |∫ rate about its axis| − 360 deg".into(),
        x_label: "turn".into(),
        y_label: "turn error (deg)".into(),
        x_range: Some((-0.5, turns.len() as f64 + 1.3)),
        x_ticks: Some(
            turns
                .iter()
                .enumerate()
                .map(|(i, s)| (i as f64, s.name.clone()))
                .collect(),
        ),
        legend: LegendPos::UpperRight,
        ..Default::default()
    };
    let tol = 360.0 * TURN_TOL;
    let xr = (-0.5, turns.len() as f64 - 0.5);
    // the legend sits in the empty room right of the last category
    p1.series.push(
        Series::line("±1 % target", colors::TRUTH, vec![(xr.0, tol), (xr.1, tol)])
            .with_style(Style::Dashed)
            .with_width(1),
    );
    p1.series.push(
        Series::line("", colors::TRUTH, vec![(xr.0, -tol), (xr.1, -tol)])
            .with_style(Style::Dashed)
            .with_width(1),
    );
    let mut p2 = Panel {
        title: "each static pose: largest |mean rate| over the axes (log scale)".into(),
        x_label: "static pose".into(),
        y_label: "|mean rate| (deg/s)".into(),
        log_y: true,
        x_range: Some((-0.5, poses.len() as f64 + 2.2)),
        x_ticks: Some(
            poses
                .iter()
                .enumerate()
                .map(|(i, s)| (i as f64, s.name.clone()))
                .collect(),
        ),
        legend: LegendPos::UpperRight,
        ..Default::default()
    };
    let xr2 = (-0.5, poses.len() as f64 - 0.5);
    p2.series.push(
        Series::line(
            "0.05 deg/s target",
            colors::TRUTH,
            vec![(xr2.0, STATIC_TOL_DEG_S), (xr2.1, STATIC_TOL_DEG_S)],
        )
        .with_style(Style::Dashed)
        .with_width(1),
    );
    for (i, r) in rows.iter().enumerate() {
        let pts: Vec<(f64, f64)> = turns
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let a = s.axis().unwrap_or(0);
                (k as f64 + off(i), r.checks.turns[k].1[a].abs() - 360.0)
            })
            .collect();
        p1.series
            .push(Series::line(&r.name, r.color, pts).with_style(Style::Points));
        let pts: Vec<(f64, f64)> = r
            .checks
            .statics
            .iter()
            .enumerate()
            .map(|(k, (_, v))| {
                (
                    k as f64 + off(i),
                    v.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-5),
                )
            })
            .collect();
        p2.series
            .push(Series::line(&r.name, r.color, pts).with_style(Style::Points));
    }
    let mut fig = Figure::new(
        "Figure 6: real log, raw vs compensated against the known truth",
        vec![p1, p2],
    );
    fig.width = 1200;
    fig.row_height = 420;
    fig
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
    fn integrals_and_geometry_of_a_synthetic_turn() {
        // 100 Hz, 1 s static, then 360 deg about x in 2 s with gravity along -z (x horizontal)
        let n = 300;
        let mut log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: vec![[0.0; 3]; n],
            accel: vec![[0.0, 0.0, -9.8]; n],
            ..Default::default()
        };
        for k in 100..300 {
            log.gyro[k] = [std::f64::consts::PI, 0.0, 0.0];
        }
        let turn = Section {
            name: "x_rot".into(),
            start: 100,
            end: 300,
        };
        let pose = Section {
            name: "x_p".into(),
            start: 0,
            end: 100,
        };
        let i = integrals(&log, &ErrorModel::nominal(), &turn);
        assert!((i[0] - 360.0).abs() < 1e-9 && i[1].abs() < 1e-12);
        let g = turn_geometry(&log, &turn);
        assert!((g.axis_gravity_deg - 90.0).abs() < 1e-9 && g.vertical_fraction < 1e-12);
        let c = checks(&log, &[pose.clone(), turn], &ErrorModel::nominal());
        assert!(c.turns_ok() && c.statics_ok());
        let mut m = ErrorModel::nominal();
        m.bias.x = 0.1f64.to_radians();
        let c = checks(&log, &[pose], &m);
        assert!(!c.statics_ok());
        assert!((c.worst_static_deg_s - 0.1).abs() < 1e-9);
    }
}
