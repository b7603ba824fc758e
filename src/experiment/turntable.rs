//! Experiment 1 (paper 3.1): the turntable, 180 deg/s about the vertical z axis, 30 Hz,
//! 5000 samples; PSO, MOA, IMOA and, beyond the paper, LM and IMOA+LM.
//!
//! Gravity never sees a rotation about itself, so this log determines only the two
//! combinations that tilt the z axis (the cross-axis rates); the report says so next to
//! the numbers and splits each method's parameter error into identifiable and
//! unidentifiable parts.

use super::common::{self, label, over_runs, Meta};
use super::ident::{self, Split};
use super::runs::{self, MethodRuns, Settings, Tracker};
use crate::calibrate::CalibMethod;
use crate::model::ErrorModel;
use crate::objective::{Objective, ObjectiveOptions};
use crate::report::figure::{colors, LegendPos, Panel, Series, Style};
use crate::report::{self, Figure, Table};
use crate::sim::{turntable, SimOutput, TurntableParams};
use anyhow::Result;
use nalgebra::Vector3;
use std::fmt::Write;
use std::path::Path;

/// Configuration of the turntable experiment.
#[derive(Clone, Debug)]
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

/// What the turntable experiment hands back (for the demo's summary).
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The main table (markdown-ready).
    pub table: Table,
    /// Identifiable directions reported by the calibrations (LM's).
    pub identifiable: usize,
    /// Wall time of the whole experiment, s.
    pub elapsed_s: f64,
}

/// Per-run numbers.
#[derive(Clone, Copy, Debug, serde::Serialize)]
struct RunMetrics {
    seed: u64,
    objective_deg: f64,
    evaluations: u64,
    iterations: u64,
    elapsed_s: f64,
    rate_rms_deg_s: [f64; 3],
    param_error: Split,
    identifiable: usize,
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

/// Run the turntable experiment and write its report into `dir`.
pub fn run(cfg: &Config, dir: &Path, tracker: &Tracker, meta: &Meta) -> Result<Outcome> {
    let start = std::time::Instant::now();
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
    tracker.message("turntable");
    let sim = turntable::simulate(&cfg.params, cfg.motion_seed)?;
    let obj_opts = ObjectiveOptions::default();
    let obj = Objective::new(&sim.log, &obj_opts)?;
    let all = runs::run_all(&obj, &cfg.settings, tracker)?;
    let truth = sim.truth.model();
    let q_true = truth.to_q();
    let bounds = cfg.settings.optim.bounds.bounds();
    let thr = cfg.settings.optim.ident_threshold;
    let sub = ident::subspace_at(&obj, &q_true, &bounds, thr);
    let true_rates = sim.true_rates();
    let metrics: Vec<Vec<RunMetrics>> = all
        .iter()
        .map(|mr| {
            mr.runs
                .iter()
                .map(|c| RunMetrics {
                    seed: c.seed,
                    objective_deg: c.objective.to_degrees(),
                    evaluations: c.evaluations,
                    iterations: c.iterations,
                    elapsed_s: c.elapsed_s,
                    rate_rms_deg_s: rate_rms(&sim, &true_rates, &c.model),
                    param_error: ident::param_error(&sub, &bounds, &c.model.to_q(), &q_true),
                    identifiable: c.identifiability.identifiable,
                })
                .collect()
        })
        .collect();
    let nominal = ErrorModel::nominal();
    let raw_j = obj.eval(&nominal.to_q()).to_degrees();
    let true_j = obj.eval(&q_true).to_degrees();
    let raw_rate = rate_rms(&sim, &true_rates, &nominal);
    let true_rate = rate_rms(&sim, &true_rates, &truth);
    let truth_split = sub.split(&bounds.x_of(&q_true));
    let (identifiable, ident_text) = common::identifiability_text(&all);
    let lm_ident = common::identifiability_of(&all, CalibMethod::Lm);

    // ---- table
    let imoa_j: Vec<f64> = method_values(&all, &metrics, CalibMethod::Imoa, |r| r.objective_deg);
    let mut table = Table::new(&[
        "method",
        "runs",
        "final J (deg)",
        "best / worst",
        "evaluations",
        "time (s)",
        "rate error x, y, z (deg/s RMS)",
        "param. error identifiable",
        "param. error unidentifiable",
        "p (IMOA vs, J)",
    ]);
    table.push([
        "raw gyro".to_string(),
        String::new(),
        format!("{raw_j:.4}"),
        String::new(),
        String::new(),
        String::new(),
        fmt3(&raw_rate),
        format!("{:.3}", truth_split.identifiable),
        format!("{:.3}", truth_split.unidentifiable),
        String::new(),
    ]);
    let mut csv = Table::new(&[
        "method",
        "runs",
        "objective_deg_mean",
        "objective_deg_std",
        "objective_deg_best",
        "objective_deg_worst",
        "evaluations_mean",
        "time_s_mean",
        "rate_rms_x_deg_s",
        "rate_rms_y_deg_s",
        "rate_rms_z_deg_s",
        "param_err_identifiable",
        "param_err_unidentifiable",
        "p_imoa_vs_objective",
    ]);
    csv.push([
        "raw".to_string(),
        "0".into(),
        format!("{raw_j}"),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        format!("{}", raw_rate[0]),
        format!("{}", raw_rate[1]),
        format!("{}", raw_rate[2]),
        format!("{}", truth_split.identifiable),
        format!("{}", truth_split.unidentifiable),
        String::new(),
    ]);
    let mut stats_json = Vec::new();
    for (mr, ms) in all.iter().zip(&metrics) {
        let j = over_runs(mr, |i| ms[i].objective_deg);
        let ev = over_runs(mr, |i| ms[i].evaluations as f64);
        let t = over_runs(mr, |i| ms[i].elapsed_s);
        let rr: Vec<f64> = (0..3)
            .map(|a| over_runs(mr, |i| ms[i].rate_rms_deg_s[a]).mean)
            .collect();
        let pid = over_runs(mr, |i| ms[i].param_error.identifiable);
        let pun = over_runs(mr, |i| ms[i].param_error.unidentifiable);
        let mine: Vec<f64> = ms.iter().map(|r| r.objective_deg).collect();
        let p = if mr.method == CalibMethod::Imoa {
            None
        } else {
            common::vs_imoa(&imoa_j, &mine)
        };
        table.push([
            label(mr.method).to_string(),
            mr.runs.len().to_string(),
            common::stat_cell(&j, 4),
            common::range_cell(&j, 4),
            format!("{:.0}", ev.mean),
            format!("{:.2}", t.mean),
            format!("{:.3}, {:.3}, {:.3}", rr[0], rr[1], rr[2]),
            common::stat_cell(&pid, 3),
            common::stat_cell(&pun, 3),
            match (mr.method, p) {
                (CalibMethod::Imoa, _) => "—".into(),
                (_, Some(p)) => report::fmt_p(p.p),
                (_, None) => "n/a (1 run)".into(),
            },
        ]);
        csv.push([
            mr.method.name().to_string(),
            mr.runs.len().to_string(),
            format!("{}", j.mean),
            format!("{}", j.std),
            format!("{}", j.best),
            format!("{}", j.worst),
            format!("{}", ev.mean),
            format!("{}", t.mean),
            format!("{}", rr[0]),
            format!("{}", rr[1]),
            format!("{}", rr[2]),
            format!("{}", pid.mean),
            format!("{}", pun.mean),
            p.map(|p| format!("{}", p.p)).unwrap_or_default(),
        ]);
        stats_json.push(serde_json::json!({
            "method": mr.method.name(),
            "objective_deg": common::summary_json(&j),
            "evaluations": common::summary_json(&ev),
            "elapsed_s": common::summary_json(&t),
            "rate_rms_deg_s_mean": rr,
            "param_error_identifiable": common::summary_json(&pid),
            "param_error_unidentifiable": common::summary_json(&pun),
            "rank_sum_imoa_vs_objective": p,
            "runs": ms,
        }));
    }
    table.push([
        "true model (floor)".to_string(),
        String::new(),
        format!("{true_j:.4}"),
        String::new(),
        String::new(),
        String::new(),
        fmt3(&true_rate),
        "0".into(),
        "0".into(),
        String::new(),
    ]);
    csv.push([
        "truth".to_string(),
        "0".into(),
        format!("{true_j}"),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        format!("{}", true_rate[0]),
        format!("{}", true_rate[1]),
        format!("{}", true_rate[2]),
        "0".into(),
        "0".into(),
        String::new(),
    ]);

    // ---- figures
    let fig1 = common::convergence_figure(
        "Figure 1: turntable, convergence of the objective (180 deg/s about vertical z)",
        &all,
    );
    report::figure::save(&fig1, dir, "fig1_convergence")?;
    let fig2 = axes_figure(cfg, &sim, &true_rates, &all);
    report::figure::save(&fig2, dir, "fig2_gyro_axes")?;

    // ---- report
    let mut md = report::header(
        "Experiment 1: turntable (paper section 3.1)",
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    let p = &cfg.params;
    let _ = write!(
        md,
        "## Setup\n\n\
         - Simulated turntable: {} samples at {} Hz ({:.1} s), {} deg/s about the tool z axis \
         (vertical, down), tilt {} deg; tool seed {}, motion/noise seed {}\n\
         - Objective (DESIGN §5): mean angle between the 1 s low-pass accelerometer gravity \
         and the matched-filtered gyro-propagated gravity, epochs at 10 Hz ({} epochs)\n{}\n",
        sim.log.len(),
        p.rate_hz,
        sim.log.duration(),
        p.table_rate_deg_s,
        p.tilt_deg,
        p.tool.tool_seed,
        cfg.motion_seed,
        obj.epochs().len(),
        cfg.settings.describe(),
    );
    let _ = write!(
        md,
        "## Identifiability: {identifiable} of 12\n\n\
         {ident_text} Gravity does not see a rotation about itself: with z vertical and \
         a constant rate about z, what changes the objective is what tilts the z axis, i.e. \
         the compensated x and y rates; the z scale factor, the z bias and most other \
         combinations leave J unchanged or nearly so, and whatever a method reports for them \
         is its starting point or its random walk, not an estimate.\n\n\
         At the truth, {} directions pass the threshold, {} of them within a factor 10 of the \
         largest (the others are second-order couplings, e.g. through the small tilt that the \
         x/y errors build up):\n\n{}\n\
         On a constant-rate turntable a bias and a cross-coupling times the table rate \
         produce the same constant body rate (compensated x rate ≈ P13 Ω - bx), so bx cannot \
         be told from P13, nor by from P23: the two strong directions are these combinations. \
         (Spinning at Ω, a constant body x/y rate error ε also settles into a constant \
         body-frame tilt ε/Ω of the propagated gravity, which resembles an accelerometer \
         bias.) \
         Directions far weaker than the largest are determined mostly by the noise (angle \
         random walk): compare the z rate error in the table.\n\n\
         The parameter error below is split along this subspace (scaled units: 1 = one box \
         half-width; the raw row gives the truth's own offset from the nominal model in each \
         part, i.e. what there is to find).\n\n",
        sub.rank(),
        sub.strong(),
        sub.describe()
            .iter()
            .map(|d| format!("- {d}\n"))
            .collect::<String>(),
    );
    let _ = write!(
        md,
        "## Results\n\n{}\n\
         J is the objective in degrees (mean ± std over runs; best / worst). Rate error: RMS \
         over the whole log of the compensated minus the true body rate (ARW alone gives \
         about {:.3} deg/s per sample). p: two-sided Wilcoxon rank-sum of IMOA's final J \
         against the method's ({}). Time: wall time of one run while the runs share the \
         {} worker threads.\n\n",
        table.to_markdown(),
        (p.tool
            .arw_deg_rt_h
            .unwrap_or(turntable::default_noise().arw_deg_rt_h)
            / 60.0)
            * p.rate_hz.sqrt(),
        if cfg.settings.runs < 8 {
            "exact permutation distribution, fewer than 8 runs"
        } else {
            "normal approximation with tie correction"
        },
        rayon::current_num_threads(),
    );
    md.push_str("## Figures\n\n");
    md.push_str(&common::embed("Figure 1: convergence", "fig1_convergence"));
    md.push_str(&common::embed(
        "Figure 2: gyro axes, raw vs compensated vs true",
        "fig2_gyro_axes",
    ));
    let _ = write!(
        md,
        "Figure 2 shows the first {:.0} s. x and y: the compensation removes the bias and \
         cross-coupling seen by gravity. z: the rate about the vertical is invisible to \
         gravity, so IMOA leaves it wherever its search ended and LM (subspace mode) leaves \
         it at the raw value: neither can correct the z scale factor or bias from this log.\n\n\
         Outputs: `table.csv`, `summary.json`, figures as SVG and PNG.\n",
        cfg.window_s
    );
    report::write_file(&dir.join("report.md"), md.as_bytes())?;
    report::write_file(&dir.join("table.csv"), csv.to_csv().as_bytes())?;
    let summary = serde_json::json!({
        "experiment": "turntable",
        "meta": meta.to_json(),
        "scenario": serde_json::to_value(&cfg.params)?,
        "motion_seed": cfg.motion_seed,
        "settings": cfg.settings.to_json(),
        "epochs": obj.epochs().len(),
        "identifiable_directions": identifiable,
        "identifiability_lm": lm_ident,
        "truth_subspace_rank": sub.rank(),
        "truth_singular_values": sub.singular_values,
        "truth_q": q_true,
        "raw": {"objective_deg": raw_j, "rate_rms_deg_s": raw_rate},
        "true_model": {"objective_deg": true_j, "rate_rms_deg_s": true_rate},
        "methods": stats_json,
        "elapsed_s": start.elapsed().as_secs_f64(),
    });
    report::write_json(&dir.join("summary.json"), &summary)?;
    Ok(Outcome {
        table,
        identifiable,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

fn fmt3(v: &[f64; 3]) -> String {
    format!("{:.3}, {:.3}, {:.3}", v[0], v[1], v[2])
}

fn method_values(
    all: &[MethodRuns],
    metrics: &[Vec<RunMetrics>],
    m: CalibMethod,
    f: impl Fn(&RunMetrics) -> f64,
) -> Vec<f64> {
    all.iter()
        .zip(metrics)
        .find(|(mr, _)| mr.method == m)
        .map(|(_, ms)| ms.iter().map(f).collect())
        .unwrap_or_default()
}

/// Figure 2: each gyro axis over the first seconds: raw, compensated by IMOA's best run
/// and by LM, and the true rate.
fn axes_figure(
    cfg: &Config,
    sim: &SimOutput,
    true_rates: &[Vector3<f64>],
    all: &[MethodRuns],
) -> Figure {
    let t0 = sim.log.t[0];
    let n = sim
        .log
        .t
        .iter()
        .take_while(|&&t| t - t0 <= cfg.window_s)
        .count();
    let pick = |m: CalibMethod| {
        all.iter()
            .find(|x| x.method == m)
            .filter(|x| !x.runs.is_empty())
            .map(|x| x.runs[x.best_run()].model)
    };
    let mut models: Vec<(String, (u8, u8, u8), ErrorModel)> = Vec::new();
    if let Some(m) = pick(CalibMethod::Imoa) {
        models.push(("IMOA (best run)".into(), colors::IMOA, m));
    }
    if let Some(m) = pick(CalibMethod::Lm) {
        models.push(("LM".into(), colors::LM, m));
    }
    let axes = ["x", "y", "z"];
    let panels = (0..3)
        .map(|a| {
            let pts = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
                (0..n).map(|k| (sim.log.t[k] - t0, f(k))).collect()
            };
            let mut p = Panel {
                title: format!("{} axis", axes[a]),
                x_label: "time (s)".into(),
                y_label: format!("rate about {} (deg/s)", axes[a]),
                legend: LegendPos::UpperRight,
                ..Default::default()
            };
            p.series.push(
                Series::line(
                    "raw gyro",
                    colors::RAW,
                    pts(&|k| sim.log.gyro[k][a].to_degrees()),
                )
                .with_width(1),
            );
            for (name, c, m) in &models {
                p.series.push(
                    Series::line(
                        &format!("compensated, {name}"),
                        *c,
                        pts(&|k| m.compensate(&Vector3::from(sim.log.gyro[k]))[a].to_degrees()),
                    )
                    .with_width(1),
                );
            }
            p.series.push(
                Series::line(
                    "true rate",
                    colors::TRUTH,
                    pts(&|k| true_rates[k][a].to_degrees()),
                )
                .with_style(Style::Dashed),
            );
            p
        })
        .collect();
    let mut fig = Figure::new(
        &format!(
            "Figure 2: turntable gyro axes, first {:.0} s: raw, compensated, true",
            cfg.window_s
        ),
        panels,
    );
    fig.row_height = 330;
    fig
}
