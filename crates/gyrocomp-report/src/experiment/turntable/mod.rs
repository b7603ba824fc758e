//! Experiment 1 (paper 3.1): the turntable, 180 deg/s about the vertical z axis, 30 Hz,
//! 5000 samples; PSO, MOA, IMOA and, beyond the paper, LM and IMOA+LM.
//!
//! Gravity never sees a rotation about itself, so this log determines only the two
//! combinations that tilt the z axis (the cross-axis rates); the report says so next to
//! the numbers and splits each method's parameter error into identifiable and
//! unidentifiable parts.
//!
//! [`compute`] simulates, calibrates and measures, into an [`Outcome`] (plain data);
//! [`report::report`] turns an outcome into tables, figures and markdown.

pub mod report;

use super::common::identifiability_text;
use super::ident::{self, Split};
use super::runs::{self, MethodRuns, Tracker};
use super::settings::Settings;
use gyrocomp::calibrate::MethodKind;
use gyrocomp::error::Result;
use gyrocomp::model::{ErrorModel, NQ};
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::{turntable, SimOutput, TurntableParams};
use gyrocomp::stats::{rank_sum, summary, RankSum, Summary};
use nalgebra::Vector3;
use serde::Serialize;

/// Configuration of the turntable experiment.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    /// Methods, seeds and optimiser options.
    pub settings: Settings,
    /// The scenario (paper defaults).
    pub params: TurntableParams,
    /// Motion and noise seed of the simulated log.
    pub motion_seed: u64,
    /// Seconds of the log shown in Figure 2.
    pub window_s: f64,
}

impl Config {
    /// The paper's turntable with `settings`, motion seed `seed`, a 10 s window.
    pub fn new(settings: Settings, seed: u64) -> Self {
        Self {
            settings,
            params: TurntableParams::default(),
            motion_seed: seed,
            window_s: 10.0,
        }
    }

    /// Work units for the progress bar.
    pub fn cost(&self) -> u64 {
        runs::cost(&self.settings, self.params.samples)
    }
}

/// Per-run numbers.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RunMetrics {
    /// The run's seed.
    pub seed: u64,
    /// Final J, deg.
    pub objective_deg: f64,
    /// Evaluations.
    pub evaluations: u64,
    /// Iterations.
    pub iterations: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// RMS over the log of compensated minus true rate per axis, deg/s.
    pub rate_rms_deg_s: [f64; 3],
    /// Parameter error against the truth, split by the truth's identifiable subspace.
    pub param_error: Split,
    /// Identifiable directions the run reported.
    pub identifiable: usize,
}

/// One method's row of the results table.
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    /// The method.
    pub method: MethodKind,
    /// Number of runs.
    pub runs: usize,
    /// Final J over the runs, deg.
    pub objective_deg: Summary,
    /// Evaluations over the runs.
    pub evaluations: Summary,
    /// Wall time over the runs, s.
    pub elapsed_s: Summary,
    /// Mean over the runs of the per-axis rate error, deg/s RMS.
    pub rate_rms_deg_s: [f64; 3],
    /// Identifiable part of the parameter error over the runs (box half-widths).
    pub param_error_identifiable: Summary,
    /// Unidentifiable part of the parameter error over the runs.
    pub param_error_unidentifiable: Summary,
    /// Rank-sum of IMOA's final J against this method's (`None`: IMOA itself, or one run).
    pub p_vs_imoa: Option<RankSum>,
    /// Every run.
    pub metrics: Vec<RunMetrics>,
}

/// The raw gyro or the true model: J and the per-axis rate error.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Baseline {
    /// J, deg.
    pub objective_deg: f64,
    /// RMS rate error per axis, deg/s.
    pub rate_rms_deg_s: [f64; 3],
}

/// The truth's identifiable subspace, described.
#[derive(Clone, Debug, Serialize)]
pub struct SubspaceSummary {
    /// Directions passing the threshold.
    pub rank: usize,
    /// Directions within a factor 10 of the largest.
    pub strong: usize,
    /// Each direction in words.
    pub directions: Vec<String>,
    /// Singular values, descending.
    pub singular_values: Vec<f64>,
}

/// One compensated rate series of Figure 2.
#[derive(Clone, Debug, Serialize)]
pub struct CompensatedAxes {
    /// Legend label, e.g. `IMOA (best run)`.
    pub label: String,
    /// The method (for its colour).
    pub method: MethodKind,
    /// Rate per axis and sample, deg/s.
    pub rates: [Vec<f64>; 3],
}

/// The data of Figure 2: the first seconds of each gyro axis.
#[derive(Clone, Debug, Serialize)]
pub struct AxisTraces {
    /// Time since the first sample, s.
    pub t: Vec<f64>,
    /// Raw gyro, deg/s.
    pub raw: [Vec<f64>; 3],
    /// True rate, deg/s.
    pub truth: [Vec<f64>; 3],
    /// Compensated by each shown method.
    pub compensated: Vec<CompensatedAxes>,
}

/// Everything the turntable experiment found (plain data; [`report::report`] draws it).
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// The configuration.
    pub config: Config,
    /// Samples of the log.
    pub samples: usize,
    /// Its duration, s.
    pub duration_s: f64,
    /// Reference epochs of the objective.
    pub epochs: usize,
    /// Every run of every method.
    pub methods: Vec<MethodRuns>,
    /// The results table, one row per method.
    pub rows: Vec<MethodRow>,
    /// The raw gyro.
    pub raw: Baseline,
    /// The simulator's true model.
    pub truth: Baseline,
    /// The truth's own offset from the nominal model, split by the subspace.
    pub truth_split: Split,
    /// The identifiable subspace at the truth.
    pub subspace: SubspaceSummary,
    /// The true Q.
    pub q_true: [f64; NQ],
    /// Identifiable directions reported by the calibrations (LM's).
    pub identifiable: usize,
    /// Figure 2's data.
    pub axes: AxisTraces,
    /// Worker threads the runs shared.
    pub threads: usize,
    /// Wall time of the computation, s.
    pub elapsed_s: f64,
}

/// RMS over the log of (compensated - true) rate per axis, deg/s.
fn rate_rms(sim: &SimOutput, truth_rates: &[Vector3<f64>], m: &ErrorModel) -> [f64; 3] {
    let mut acc = [0.0; 3];
    for (g, w) in sim.log.gyro.iter().zip(truth_rates) {
        let e = m.compensate(&Vector3::from(*g)) - w;
        for a in 0..3 {
            acc[a] += e[a] * e[a];
        }
    }
    let n = sim.log.len().max(1) as f64;
    acc.map(|s| (s / n).sqrt().to_degrees())
}

/// Simulate the turntable, run every method, and measure each against the truth.
pub fn compute(cfg: &Config, tracker: &Tracker) -> Result<Outcome> {
    let start = std::time::Instant::now();
    tracker.message("turntable");
    let sim = turntable::simulate(&cfg.params, cfg.motion_seed)?;
    let obj = Objective::new(&sim.log, &ObjectiveOptions::default())?;
    let all = runs::run_all(&obj, &cfg.settings, tracker)?;
    let truth = sim.truth.model();
    let q_true = truth.to_q();
    let bounds = cfg.settings.bounds;
    let sub = ident::subspace_at(&obj, &q_true, &bounds, cfg.settings.ident_threshold);
    let true_rates = sim.true_rates();
    let metrics = |c: &gyrocomp::calibrate::Calibration| RunMetrics {
        seed: c.seed,
        objective_deg: c.objective.to_degrees(),
        evaluations: c.evaluations,
        iterations: c.iterations,
        elapsed_s: c.elapsed_s,
        rate_rms_deg_s: rate_rms(&sim, &true_rates, &c.model),
        param_error: ident::param_error(&sub, &bounds, &c.model.to_q(), &q_true),
        identifiable: c.identifiability.identifiable,
    };
    let per_method: Vec<Vec<RunMetrics>> = all
        .iter()
        .map(|mr| mr.runs.iter().map(metrics).collect())
        .collect();
    let rows = method_rows(&all, per_method);
    let nominal = ErrorModel::nominal();
    let (identifiable, _) = identifiability_text(&all);
    Ok(Outcome {
        samples: sim.log.len(),
        duration_s: sim.log.duration(),
        epochs: obj.epochs().len(),
        raw: Baseline {
            objective_deg: obj.eval(&nominal.to_q()).to_degrees(),
            rate_rms_deg_s: rate_rms(&sim, &true_rates, &nominal),
        },
        truth: Baseline {
            objective_deg: obj.eval(&q_true).to_degrees(),
            rate_rms_deg_s: rate_rms(&sim, &true_rates, &truth),
        },
        truth_split: sub.split(&bounds.x_of(&q_true)),
        subspace: SubspaceSummary {
            rank: sub.rank(),
            strong: sub.strong(),
            directions: sub.describe(),
            singular_values: sub.singular_values.clone(),
        },
        q_true,
        identifiable,
        axes: axis_traces(cfg, &sim, &true_rates, &all),
        methods: all,
        rows,
        config: cfg.clone(),
        threads: rayon::current_num_threads(),
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// The table's method rows, with IMOA's rank-sum against each other method.
fn method_rows(all: &[MethodRuns], per_method: Vec<Vec<RunMetrics>>) -> Vec<MethodRow> {
    let imoa_j: Vec<f64> = all
        .iter()
        .zip(&per_method)
        .find(|(mr, _)| mr.method == MethodKind::Imoa)
        .map(|(_, ms)| ms.iter().map(|r| r.objective_deg).collect())
        .unwrap_or_default();
    all.iter()
        .zip(per_method)
        .map(|(mr, ms)| {
            let over =
                |f: &dyn Fn(&RunMetrics) -> f64| summary(&ms.iter().map(f).collect::<Vec<_>>());
            let mine: Vec<f64> = ms.iter().map(|r| r.objective_deg).collect();
            let p_vs_imoa = (mr.method != MethodKind::Imoa && imoa_j.len() >= 2 && mine.len() >= 2)
                .then(|| rank_sum(&imoa_j, &mine))
                .flatten();
            MethodRow {
                method: mr.method,
                runs: mr.runs.len(),
                objective_deg: over(&|r| r.objective_deg),
                evaluations: over(&|r| r.evaluations as f64),
                elapsed_s: over(&|r| r.elapsed_s),
                rate_rms_deg_s: core::array::from_fn(|a| over(&|r| r.rate_rms_deg_s[a]).mean),
                param_error_identifiable: over(&|r| r.param_error.identifiable),
                param_error_unidentifiable: over(&|r| r.param_error.unidentifiable),
                p_vs_imoa,
                metrics: ms,
            }
        })
        .collect()
}

/// Figure 2's data: each gyro axis over the first seconds, raw, compensated by IMOA's
/// best run and by LM, and the true rate.
fn axis_traces(
    cfg: &Config,
    sim: &SimOutput,
    true_rates: &[Vector3<f64>],
    all: &[MethodRuns],
) -> AxisTraces {
    let t0 = sim.log.t[0];
    let n = sim
        .log
        .t
        .iter()
        .take_while(|&&t| t - t0 <= cfg.window_s)
        .count();
    let series = |f: &dyn Fn(usize, usize) -> f64| -> [Vec<f64>; 3] {
        core::array::from_fn(|a| (0..n).map(|k| f(k, a)).collect())
    };
    let pick = |m: MethodKind| {
        all.iter()
            .find(|x| x.method == m)
            .filter(|x| !x.runs.is_empty())
            .map(|x| x.runs[x.best_run()].model)
    };
    let mut compensated = Vec::new();
    for (label, kind) in [
        ("IMOA (best run)", MethodKind::Imoa),
        ("LM", MethodKind::Lm),
    ] {
        if let Some(m) = pick(kind) {
            compensated.push(CompensatedAxes {
                label: label.into(),
                method: kind,
                rates: series(&|k, a| {
                    m.compensate(&Vector3::from(sim.log.gyro[k]))[a].to_degrees()
                }),
            });
        }
    }
    AxisTraces {
        t: (0..n).map(|k| sim.log.t[k] - t0).collect(),
        raw: series(&|k, a| sim.log.gyro[k][a].to_degrees()),
        truth: series(&|k, a| true_rates[k][a].to_degrees()),
        compensated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocomp::calibrate::MethodSet;
    use gyrocomp::optim::Termination;

    #[test]
    fn turntable_outcome_sees_two_or_three_directions_and_every_method_beats_raw_j() {
        let mut cfg = Config::new(
            Settings {
                methods: MethodSet::default().with_pop(8),
                runs: 2,
                budget: Termination::iters(5),
                ..Default::default()
            },
            1,
        );
        cfg.params.samples = 900;
        let o = compute(&cfg, &Tracker::silent()).unwrap();
        assert_eq!(o.rows.len(), 5);
        // the two tilt directions, and at most the weak z-scale one (docs/design.md §5)
        assert!(
            (2..=3).contains(&o.subspace.rank),
            "{:?}",
            o.subspace.singular_values
        );
        for r in &o.rows {
            assert!(
                r.objective_deg.mean <= o.raw.objective_deg,
                "{:?}",
                r.method
            );
        }
        assert_eq!(o.axes.t.len(), o.axes.raw[0].len());
        assert!(serde_json::to_value(&o).is_ok());
    }
}
