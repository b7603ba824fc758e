//! Experiment 2 (paper 3.2): the vertical drilling section, 6 min at 100 Hz, a survey
//! every 30 s, inclination error against the true inclination; Table 1, Figures 3 and 4.
//!
//! Beyond the paper: (a) a held-out log of the same tool (same `tool_seed`, other motion
//! and noise seed) on which each method's parameters from the first log are applied, and
//! (b) each method's parameter error against the truth, split into the directions the
//! log identifies and those it does not ([`super::ident`]).
//!
//! The gyro inclination of a station is what the tool would report: [`gyrocomp::survey`]
//! aligns roll and pitch from the first second of the accelerometer, propagates the
//! compensated gyro, and reads the inclination of the propagated gravity. Its error is
//! that minus the true inclination of the simulator's attitude at the station sample.
//! Stations at 30, 60, ... s (the t = 0 station is the alignment itself and is left out).
//!
//! [`compute`] simulates, calibrates and measures, into an [`Outcome`] (plain data);
//! [`report::report`] turns an outcome into Table 1, figures and markdown.

pub mod report;

use super::ident::{self, Split};
use super::runs::{self, median_index, MethodRuns, Tracker};
use super::settings::Settings;
use super::turntable::SubspaceSummary;
use gyrocomp::calibrate::{Calibration, MethodKind};
use gyrocomp::error::Result;
use gyrocomp::model::{ErrorModel, NQ};
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::{drilling, gravity_body, inclination_deg, DrillingParams, SimOutput};
use gyrocomp::stats::{rank_sum, summary, RankSum, Summary};
use gyrocomp::survey::{survey, SurveyOptions};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// The paper's Table 1: inclination RMSE (deg) of raw, PSO, MOA, IMOA.
pub const PAPER_RMSE: [(&str, f64); 4] = [("raw", 5.3), ("pso", 4.6), ("moa", 3.3), ("imoa", 1.2)];
/// The paper's Table 1: running time (s) of PSO, MOA, IMOA.
pub const PAPER_TIME: [(&str, f64); 3] = [("pso", 12.31), ("moa", 7.65), ("imoa", 6.67)];

/// Offset of the held-out log's motion seed from the first log's.
pub const HELD_OUT_SEED_OFFSET: u64 = 1000;

/// Configuration of the drilling experiment.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    /// Methods, seeds and optimiser options.
    pub settings: Settings,
    /// The scenario (paper defaults).
    pub params: DrillingParams,
    /// Motion and noise seed of the calibration log.
    pub seed: u64,
    /// Motion and noise seed of the held-out log (same tool).
    pub held_out_seed: u64,
    /// Survey interval, s (30, as in the paper).
    pub every_s: f64,
}

impl Config {
    /// The paper's scenario, calibration log `seed`, held-out log `seed + 1000`.
    pub fn new(settings: Settings, seed: u64) -> Self {
        Self {
            settings,
            params: DrillingParams::default(),
            seed,
            held_out_seed: seed.wrapping_add(HELD_OUT_SEED_OFFSET),
            every_s: 30.0,
        }
    }

    /// Samples of the simulated log.
    pub fn samples(&self) -> usize {
        (self.params.rate_hz * self.params.duration_s).round() as usize + 1
    }

    /// Work units for the progress bar.
    pub fn cost(&self) -> u64 {
        runs::cost(&self.settings, self.samples())
    }
}

/// Inclination error (gyro minus true, deg) at stations every `every_s` (t > 0) of a
/// simulated log with `model` applied: pairs (t s, error deg).
pub fn station_errors(sim: &SimOutput, model: &ErrorModel, every_s: f64) -> Vec<(f64, f64)> {
    let st = survey(
        &sim.log,
        model,
        &SurveyOptions {
            every_s,
            ..Default::default()
        },
    );
    st.iter()
        .filter(|s| s.t_s > 1e-9)
        .map(|s| {
            let truth = inclination_deg(&gravity_body(&sim.true_attitude[s.sample]));
            (s.t_s, s.inc_gyro_deg - truth)
        })
        .collect()
}

/// RMSE and max |error| of station errors, deg.
pub fn rmse_max(e: &[(f64, f64)]) -> (f64, f64) {
    let (peak, rmse) = gyrocomp::sim::peak_and_rmse(e);
    (rmse, peak)
}

/// Per-run numbers.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RunMetrics {
    /// The run's seed.
    pub seed: u64,
    /// Station inclination RMSE on the calibration log, deg.
    pub rmse_deg: f64,
    /// Largest station |error| on the calibration log, deg.
    pub max_abs_deg: f64,
    /// Station RMSE on the held-out log, deg.
    pub held_out_rmse_deg: f64,
    /// Largest station |error| on the held-out log, deg.
    pub held_out_max_abs_deg: f64,
    /// Final J, deg.
    pub objective_deg: f64,
    /// Evaluations.
    pub evaluations: u64,
    /// Iterations.
    pub iterations: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// Parameter error against the truth, split by the truth's identifiable subspace.
    pub param_error: Split,
    /// Identifiable directions the run reported.
    pub identifiable: usize,
}

/// One method's row of Table 1 (and of the parameter table).
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    /// The method.
    pub method: MethodKind,
    /// Number of runs.
    pub runs: usize,
    /// Station RMSE over the runs, deg.
    pub rmse_deg: Summary,
    /// Largest station |error| over the runs, deg.
    pub max_abs_deg: Summary,
    /// Held-out station RMSE over the runs, deg.
    pub held_out_rmse_deg: Summary,
    /// Wall time over the runs, s.
    pub elapsed_s: Summary,
    /// Evaluations over the runs.
    pub evaluations: Summary,
    /// Final J over the runs, deg.
    pub objective_deg: Summary,
    /// Identifiable part of the parameter error.
    pub param_error_identifiable: Summary,
    /// Unidentifiable part of the parameter error.
    pub param_error_unidentifiable: Summary,
    /// Identifiable directions reported, over the runs.
    pub identifiable: Summary,
    /// Rank-sum of IMOA's RMSE against this method's.
    pub p_rmse: Option<RankSum>,
    /// Rank-sum of IMOA's final J against this method's.
    pub p_objective: Option<RankSum>,
    /// Every run.
    pub metrics: Vec<RunMetrics>,
}

/// The raw gyro or the true model on both logs.
#[derive(Clone, Debug, Serialize)]
pub struct Baseline {
    /// Station RMSE, deg.
    pub rmse_deg: f64,
    /// Largest station |error|, deg.
    pub max_abs_deg: f64,
    /// Held-out station RMSE, deg.
    pub held_out_rmse_deg: f64,
    /// Held-out largest station |error|, deg.
    pub held_out_max_abs_deg: f64,
    /// J, deg.
    pub objective_deg: f64,
    /// Station errors on the calibration log: (t s, error deg).
    pub stations: Vec<(f64, f64)>,
}

/// Whose errors a Figure 4 curve shows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Curve {
    /// The raw gyro.
    Raw,
    /// A method's median run.
    Method(MethodKind),
    /// The simulator's true model.
    Truth,
}

/// One model's inclination errors on both logs (Figure 4).
#[derive(Clone, Debug, Serialize)]
pub struct ErrorCurves {
    /// Legend label.
    pub label: String,
    /// Whose model.
    pub curve: Curve,
    /// Station errors on the calibration and the held-out log.
    pub stations: [Vec<(f64, f64)>; 2],
    /// Errors every second on both logs (the raw gyro only).
    pub dense: Option<[Vec<(f64, f64)>; 2]>,
}

/// Figure 3's data: string rotation and accelerometer vibration over time.
#[derive(Clone, Debug, Serialize)]
pub struct LogTraces {
    /// (t s, rpm), raw gyro z averaged over 0.1 s.
    pub rpm: Vec<(f64, f64)>,
    /// (t s, peak |f| in g) per 0.5 s.
    pub peak_g: Vec<(f64, f64)>,
    /// (t s, RMS of |f| about its mean in g) per 0.5 s.
    pub vibration_g: Vec<(f64, f64)>,
    /// Connection pause start and end, s (relative to the first sample).
    pub connection: Option<(f64, f64)>,
}

/// Everything the drilling experiment found (plain data; [`report::report`] draws it).
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// The configuration.
    pub config: Config,
    /// Samples of the calibration log.
    pub samples: usize,
    /// Shocks in the calibration log.
    pub shocks: usize,
    /// Reference epochs of the objective.
    pub epochs: usize,
    /// Every run of every method.
    pub methods: Vec<MethodRuns>,
    /// Table 1's method rows.
    pub rows: Vec<MethodRow>,
    /// The raw gyro.
    pub raw: Baseline,
    /// The true model.
    pub truth: Baseline,
    /// The truth's own offset from the nominal model, split by the subspace.
    pub truth_split: Split,
    /// The identifiable subspace at the truth.
    pub subspace: SubspaceSummary,
    /// The true Q.
    pub q_true: [f64; NQ],
    /// Figure 3's data.
    pub log: LogTraces,
    /// Figure 4's data.
    pub errors: Vec<ErrorCurves>,
    /// Worker threads the runs shared.
    pub threads: usize,
    /// Wall time of the computation, s.
    pub elapsed_s: f64,
}

/// Simulate both logs, run every method on the first, survey both with every result.
pub fn compute(cfg: &Config, tracker: &Tracker) -> Result<Outcome> {
    let start = std::time::Instant::now();
    tracker.message("drilling");
    let (sim, sim2) = rayon::join(
        || drilling::simulate(&cfg.params, cfg.seed),
        || drilling::simulate(&cfg.params, cfg.held_out_seed),
    );
    let (sim, sim2) = (sim?, sim2?);
    let obj = Objective::new(&sim.log, &ObjectiveOptions::default())?;
    let all = runs::run_all(&obj, &cfg.settings, tracker)?;
    let truth = sim.truth.model();
    let q_true = truth.to_q();
    let bounds = cfg.settings.bounds;
    let sub = ident::subspace_at(&obj, &q_true, &bounds, cfg.settings.ident_threshold);
    let every = cfg.every_s;
    let metrics = |c: &Calibration| {
        let (r1, m1) = rmse_max(&station_errors(&sim, &c.model, every));
        let (r2, m2) = rmse_max(&station_errors(&sim2, &c.model, every));
        RunMetrics {
            seed: c.seed,
            rmse_deg: r1,
            max_abs_deg: m1,
            held_out_rmse_deg: r2,
            held_out_max_abs_deg: m2,
            objective_deg: c.objective.to_degrees(),
            evaluations: c.evaluations,
            iterations: c.iterations,
            elapsed_s: c.elapsed_s,
            param_error: ident::param_error(&sub, &bounds, &c.model.to_q(), &q_true),
            identifiable: c.identifiability.identifiable,
        }
    };
    let per_method: Vec<Vec<RunMetrics>> = all
        .iter()
        .map(|mr| mr.runs.par_iter().map(metrics).collect())
        .collect();
    let baseline = |m: &ErrorModel| {
        let s1 = station_errors(&sim, m, every);
        let (rmse, max) = rmse_max(&s1);
        let (rmse2, max2) = rmse_max(&station_errors(&sim2, m, every));
        Baseline {
            rmse_deg: rmse,
            max_abs_deg: max,
            held_out_rmse_deg: rmse2,
            held_out_max_abs_deg: max2,
            objective_deg: obj.eval(&m.to_q()).to_degrees(),
            stations: s1,
        }
    };
    let rows = method_rows(&all, per_method);
    Ok(Outcome {
        samples: sim.log.len(),
        shocks: sim.truth.shock_times_s.len(),
        epochs: obj.epochs().len(),
        raw: baseline(&ErrorModel::nominal()),
        truth: baseline(&truth),
        truth_split: sub.split(&bounds.x_of(&q_true)),
        subspace: SubspaceSummary {
            rank: sub.rank(),
            strong: sub.strong(),
            directions: sub.describe(),
            singular_values: sub.singular_values.clone(),
        },
        q_true,
        log: log_traces(&sim),
        errors: error_curves(cfg, [&sim, &sim2], &all, &rows, &truth),
        methods: all,
        rows,
        config: cfg.clone(),
        threads: rayon::current_num_threads(),
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// Table 1's method rows, with IMOA's rank-sums against each other method.
fn method_rows(all: &[MethodRuns], per_method: Vec<Vec<RunMetrics>>) -> Vec<MethodRow> {
    let imoa: Vec<RunMetrics> = all
        .iter()
        .zip(&per_method)
        .find(|(mr, _)| mr.method == MethodKind::Imoa)
        .map(|(_, ms)| ms.clone())
        .unwrap_or_default();
    let p = |m: MethodKind, ms: &[RunMetrics], f: fn(&RunMetrics) -> f64| {
        let (a, b): (Vec<f64>, Vec<f64>) =
            (imoa.iter().map(f).collect(), ms.iter().map(f).collect());
        (m != MethodKind::Imoa && a.len() >= 2 && b.len() >= 2)
            .then(|| rank_sum(&a, &b))
            .flatten()
    };
    all.iter()
        .zip(per_method)
        .map(|(mr, ms)| {
            let over =
                |f: &dyn Fn(&RunMetrics) -> f64| summary(&ms.iter().map(f).collect::<Vec<_>>());
            MethodRow {
                method: mr.method,
                runs: mr.runs.len(),
                rmse_deg: over(&|r| r.rmse_deg),
                max_abs_deg: over(&|r| r.max_abs_deg),
                held_out_rmse_deg: over(&|r| r.held_out_rmse_deg),
                elapsed_s: over(&|r| r.elapsed_s),
                evaluations: over(&|r| r.evaluations as f64),
                objective_deg: over(&|r| r.objective_deg),
                param_error_identifiable: over(&|r| r.param_error.identifiable),
                param_error_unidentifiable: over(&|r| r.param_error.unidentifiable),
                identifiable: over(&|r| r.identifiable as f64),
                p_rmse: p(mr.method, &ms, |r| r.rmse_deg),
                p_objective: p(mr.method, &ms, |r| r.objective_deg),
                metrics: ms,
            }
        })
        .collect()
}

/// Figure 3's data: string rotation (rpm) and accelerometer vibration/shocks vs time.
fn log_traces(sim: &SimOutput) -> LogTraces {
    let log = &sim.log;
    let t0 = log.t[0];
    let rate = log.rate_hz();
    let bin = ((0.5 * rate).round() as usize).max(1);
    let avg = ((0.1 * rate).round() as usize).max(1);
    let mut rpm = Vec::new();
    let mut k = 0;
    while k + avg <= log.len() {
        let m: f64 = log.gyro[k..k + avg].iter().map(|g| g[2]).sum::<f64>() / avg as f64;
        rpm.push((log.t[k + avg / 2] - t0, m * 60.0 / std::f64::consts::TAU));
        k += avg;
    }
    let g0 = gyrocomp::imu::G0;
    let mut peak_g = Vec::new();
    let mut vibration_g = Vec::new();
    let mut k = 0;
    while k + bin <= log.len() {
        let norms: Vec<f64> = log.accel[k..k + bin]
            .iter()
            .map(|a| Vector3::from(*a).norm() / g0)
            .collect();
        let tc = log.t[k + bin / 2] - t0;
        let mean = norms.iter().sum::<f64>() / bin as f64;
        let rms = (norms.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / bin as f64).sqrt();
        peak_g.push((tc, norms.iter().copied().fold(0.0, f64::max)));
        vibration_g.push((tc, rms));
        k += bin;
    }
    let connection = sim
        .truth
        .phases
        .iter()
        .find(|ph| ph.kind == "connection")
        .map(|ph| (ph.t0_s - t0, ph.t1_s - t0));
    LogTraces {
        rpm,
        peak_g,
        vibration_g,
        connection,
    }
}

/// Figure 4's data: inclination errors of the raw gyro, each method's median run (by
/// RMSE on the calibration log) and the true model, on both logs.
fn error_curves(
    cfg: &Config,
    sims: [&SimOutput; 2],
    all: &[MethodRuns],
    rows: &[MethodRow],
    truth: &ErrorModel,
) -> Vec<ErrorCurves> {
    let mut models: Vec<(String, Curve, ErrorModel)> =
        vec![("raw gyro".into(), Curve::Raw, ErrorModel::nominal())];
    for (mr, row) in all.iter().zip(rows) {
        if mr.runs.is_empty() {
            continue;
        }
        let rm: Vec<f64> = row.metrics.iter().map(|r| r.rmse_deg).collect();
        let i = median_index(&rm);
        let name = if mr.runs.len() > 1 {
            format!("{} (median run)", mr.method.label())
        } else {
            mr.method.label().to_string()
        };
        models.push((name, Curve::Method(mr.method), mr.runs[i].model));
    }
    models.push(("true model".into(), Curve::Truth, *truth));
    models
        .into_iter()
        .map(|(label, curve, m)| {
            let both = |every: f64| sims.map(|s| station_errors(s, &m, every));
            ErrorCurves {
                stations: both(cfg.every_s),
                dense: (curve == Curve::Raw).then(|| both(1.0)),
                label,
                curve,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocomp::calibrate::MethodSet;
    use gyrocomp::optim::Termination;

    #[test]
    fn a_short_drilling_outcome_has_every_row_and_lm_beats_raw() {
        let mut cfg = Config::new(
            Settings {
                methods: MethodSet::default().with_pop(6),
                runs: 2,
                budget: Termination::iters(3),
                ..Default::default()
            },
            1,
        );
        cfg.params = DrillingParams {
            rate_hz: 50.0,
            duration_s: 40.0,
            static_start_s: 5.0,
            connection_at_s: 20.0,
            connection_s: 5.0,
            ..Default::default()
        };
        cfg.every_s = 10.0;
        let o = compute(&cfg, &Tracker::silent()).unwrap();
        assert_eq!(o.rows.len(), 5);
        assert_eq!(o.raw.stations.len(), 4);
        let lm = o.rows.iter().find(|r| r.method == MethodKind::Lm).unwrap();
        assert!(
            lm.rmse_deg.mean < o.raw.rmse_deg,
            "{} vs {}",
            lm.rmse_deg.mean,
            o.raw.rmse_deg
        );
        assert_eq!(o.errors.len(), 7);
        assert!(serde_json::to_value(&o).is_ok());
    }
}
