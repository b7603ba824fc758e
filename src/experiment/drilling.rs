//! Experiment 2 (paper 3.2): the vertical drilling section, 6 min at 100 Hz, a survey
//! every 30 s, inclination error against the true inclination; Table 1, Figures 3 and 4.
//!
//! Beyond the paper: (a) a held-out log of the same tool (same `tool_seed`, other motion
//! and noise seed) on which each method's parameters from the first log are applied, and
//! (b) each method's parameter error against the truth, split into the directions the
//! log identifies and those it does not ([`super::ident`]).
//!
//! The gyro inclination of a station is what the tool would report: [`crate::survey`]
//! aligns roll and pitch from the first second of the accelerometer, propagates the
//! compensated gyro, and reads the inclination of the propagated gravity. Its error is
//! that minus the true inclination of the simulator's attitude at the station sample.
//! Stations at 30, 60, ... s (the t = 0 station is the alignment itself and is left out).

use super::common::{self, label, over_runs, Meta};
use super::ident::{self, Split};
use super::runs::{self, median_index, MethodRuns, Settings, Tracker};
use crate::calibrate::CalibMethod;
use crate::model::ErrorModel;
use crate::objective::{Objective, ObjectiveOptions};
use crate::report::figure::{colors, LegendPos, Panel, Series, Style};
use crate::report::{self, Figure, Table};
use crate::sim::{drilling, gravity_body, inclination_deg, DrillingParams, SimOutput};
use crate::survey::{survey, SurveyOptions};
use anyhow::Result;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// The paper's Table 1: inclination RMSE (deg) of raw, PSO, MOA, IMOA.
pub const PAPER_RMSE: [(&str, f64); 4] = [("raw", 5.3), ("pso", 4.6), ("moa", 3.3), ("imoa", 1.2)];
/// The paper's Table 1: running time (s) of PSO, MOA, IMOA.
pub const PAPER_TIME: [(&str, f64); 3] = [("pso", 12.31), ("moa", 7.65), ("imoa", 6.67)];

/// Offset of the held-out log's motion seed from the first log's.
pub const HELD_OUT_SEED_OFFSET: u64 = 1000;

/// Configuration of the drilling experiment.
#[derive(Clone, Debug)]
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
        self.settings.cost(self.samples())
    }
}

/// What the drilling experiment hands back (for the demo).
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Table 1 (markdown-ready).
    pub table: Table,
    /// Wall time of the whole experiment, s.
    pub elapsed_s: f64,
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
    let (peak, rmse) = crate::sim::peak_and_rmse(e);
    (rmse, peak)
}

/// Per-run numbers.
#[derive(Clone, Copy, Debug, serde::Serialize)]
struct RunMetrics {
    seed: u64,
    rmse_deg: f64,
    max_abs_deg: f64,
    held_out_rmse_deg: f64,
    held_out_max_abs_deg: f64,
    objective_deg: f64,
    evaluations: u64,
    iterations: u64,
    elapsed_s: f64,
    param_error: Split,
    identifiable: usize,
}

fn paper(tab: &[(&str, f64)], m: &str) -> String {
    tab.iter()
        .find(|(k, _)| *k == m)
        .map(|(_, v)| format!("{v}"))
        .unwrap_or_else(|| "—".into())
}

/// Run the drilling experiment and write its report into `dir`.
pub fn run(cfg: &Config, dir: &Path, tracker: &Tracker, meta: &Meta) -> Result<Outcome> {
    let start = std::time::Instant::now();
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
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
    let bounds = cfg.settings.optim.bounds.bounds();
    let thr = cfg.settings.optim.ident_threshold;
    let sub = ident::subspace_at(&obj, &q_true, &bounds, thr);
    let every = cfg.every_s;
    let metrics: Vec<Vec<RunMetrics>> = all
        .iter()
        .map(|mr| {
            mr.runs
                .par_iter()
                .map(|c| {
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
                })
                .collect()
        })
        .collect();
    let nominal = ErrorModel::nominal();
    let raw1 = station_errors(&sim, &nominal, every);
    let raw2 = station_errors(&sim2, &nominal, every);
    let (raw_rmse, raw_max) = rmse_max(&raw1);
    let (raw2_rmse, raw2_max) = rmse_max(&raw2);
    let tru1 = station_errors(&sim, &truth, every);
    let tru2 = station_errors(&sim2, &truth, every);
    let (tru_rmse, tru_max) = rmse_max(&tru1);
    let (tru2_rmse, _) = rmse_max(&tru2);
    let raw_j = obj.eval(&nominal.to_q()).to_degrees();
    let true_j = obj.eval(&q_true).to_degrees();
    let truth_split = sub.split(&bounds.x_of(&q_true));

    // ---- Table 1
    let mut table = Table::new(&[
        "method",
        "runs",
        "inclination RMSE (deg)",
        "÷ raw",
        "best / worst",
        "max |error| (deg)",
        "held-out RMSE (deg)",
        "held-out ÷ raw",
        "time (s)",
        "evaluations",
        "final J (deg)",
        "paper RMSE (deg)",
        "paper time (s)",
    ]);
    let mut csv = Table::new(&[
        "method",
        "runs",
        "rmse_deg_mean",
        "rmse_deg_std",
        "rmse_deg_best",
        "rmse_deg_worst",
        "max_abs_deg_mean",
        "held_out_rmse_deg_mean",
        "held_out_rmse_deg_std",
        "time_s_mean",
        "time_s_std",
        "evaluations_mean",
        "objective_deg_mean",
        "objective_deg_std",
        "objective_deg_best",
        "objective_deg_worst",
        "param_err_identifiable_mean",
        "param_err_unidentifiable_mean",
        "p_imoa_vs_rmse",
        "p_imoa_vs_objective",
        "paper_rmse_deg",
        "paper_time_s",
    ]);
    table.push([
        "raw gyro".to_string(),
        String::new(),
        format!("{raw_rmse:.3}"),
        "1".into(),
        String::new(),
        format!("{raw_max:.3}"),
        format!("{raw2_rmse:.3}"),
        "1".into(),
        String::new(),
        String::new(),
        format!("{raw_j:.4}"),
        paper(&PAPER_RMSE, "raw"),
        "—".into(),
    ]);
    let mut row = vec![String::new(); csv.headers.len()];
    row[0] = "raw".into();
    row[1] = "0".into();
    row[2] = format!("{raw_rmse}");
    row[6] = format!("{raw_max}");
    row[7] = format!("{raw2_rmse}");
    row[12] = format!("{raw_j}");
    row[16] = format!("{}", truth_split.identifiable);
    row[17] = format!("{}", truth_split.unidentifiable);
    row[20] = "5.3".into();
    csv.push(row);
    let vals = |m: CalibMethod, f: &dyn Fn(&RunMetrics) -> f64| -> Vec<f64> {
        all.iter()
            .zip(&metrics)
            .find(|(mr, _)| mr.method == m)
            .map(|(_, ms)| ms.iter().map(f).collect())
            .unwrap_or_default()
    };
    let imoa_rmse = vals(CalibMethod::Imoa, &|r| r.rmse_deg);
    let imoa_j = vals(CalibMethod::Imoa, &|r| r.objective_deg);
    let mut ptab = Table::new(&[
        "method",
        "identifiable directions (at the estimate)",
        "param. error identifiable",
        "param. error unidentifiable",
        "p (IMOA vs, RMSE)",
        "p (IMOA vs, J)",
    ]);
    ptab.push([
        "truth − nominal (what there is to find)".to_string(),
        format!("{} (at the truth)", sub.rank()),
        format!("{:.3}", truth_split.identifiable),
        format!("{:.3}", truth_split.unidentifiable),
        String::new(),
        String::new(),
    ]);
    let mut stats_json = Vec::new();
    let mut means: Vec<(CalibMethod, f64, f64, f64, Option<f64>)> = Vec::new();
    for (mr, ms) in all.iter().zip(&metrics) {
        let m = mr.method;
        let rm = over_runs(mr, |i| ms[i].rmse_deg);
        let mx = over_runs(mr, |i| ms[i].max_abs_deg);
        let ho = over_runs(mr, |i| ms[i].held_out_rmse_deg);
        let t = over_runs(mr, |i| ms[i].elapsed_s);
        let ev = over_runs(mr, |i| ms[i].evaluations as f64);
        let j = over_runs(mr, |i| ms[i].objective_deg);
        let pid = over_runs(mr, |i| ms[i].param_error.identifiable);
        let pun = over_runs(mr, |i| ms[i].param_error.unidentifiable);
        let nid = over_runs(mr, |i| ms[i].identifiable as f64);
        let (p_r, p_j) = if m == CalibMethod::Imoa {
            (None, None)
        } else {
            (
                common::vs_imoa(&imoa_rmse, &vals(m, &|r| r.rmse_deg)),
                common::vs_imoa(&imoa_j, &vals(m, &|r| r.objective_deg)),
            )
        };
        let pcell = |p: Option<super::stats::RankSum>| match (m, p) {
            (CalibMethod::Imoa, _) => "—".to_string(),
            (_, Some(p)) => report::fmt_p(p.p),
            (_, None) => "n/a (1 run)".to_string(),
        };
        table.push([
            label(m).to_string(),
            mr.runs.len().to_string(),
            common::stat_cell(&rm, 3),
            format!("{:.3}", rm.mean / raw_rmse),
            common::range_cell(&rm, 3),
            common::stat_cell(&mx, 3),
            common::stat_cell(&ho, 3),
            format!("{:.3}", ho.mean / raw2_rmse),
            common::stat_cell(&t, 2),
            format!("{:.0}", ev.mean),
            common::stat_cell(&j, 4),
            paper(&PAPER_RMSE, m.name()),
            paper(&PAPER_TIME, m.name()),
        ]);
        csv.push([
            m.name().to_string(),
            mr.runs.len().to_string(),
            format!("{}", rm.mean),
            format!("{}", rm.std),
            format!("{}", rm.best),
            format!("{}", rm.worst),
            format!("{}", mx.mean),
            format!("{}", ho.mean),
            format!("{}", ho.std),
            format!("{}", t.mean),
            format!("{}", t.std),
            format!("{}", ev.mean),
            format!("{}", j.mean),
            format!("{}", j.std),
            format!("{}", j.best),
            format!("{}", j.worst),
            format!("{}", pid.mean),
            format!("{}", pun.mean),
            p_r.map(|p| format!("{}", p.p)).unwrap_or_default(),
            p_j.map(|p| format!("{}", p.p)).unwrap_or_default(),
            PAPER_RMSE
                .iter()
                .find(|(k, _)| *k == m.name())
                .map(|(_, v)| format!("{v}"))
                .unwrap_or_default(),
            PAPER_TIME
                .iter()
                .find(|(k, _)| *k == m.name())
                .map(|(_, v)| format!("{v}"))
                .unwrap_or_default(),
        ]);
        ptab.push([
            label(m).to_string(),
            if nid.n > 1 && nid.best != nid.worst {
                format!("{:.0}–{:.0}", nid.best, nid.worst)
            } else {
                format!("{:.0}", nid.mean)
            },
            common::stat_cell(&pid, 3),
            common::stat_cell(&pun, 3),
            pcell(p_r),
            pcell(p_j),
        ]);
        means.push((m, rm.mean, ho.mean, t.mean, p_r.map(|p| p.p)));
        stats_json.push(serde_json::json!({
            "method": m.name(),
            "rmse_deg": common::summary_json(&rm),
            "max_abs_deg": common::summary_json(&mx),
            "held_out_rmse_deg": common::summary_json(&ho),
            "elapsed_s": common::summary_json(&t),
            "evaluations": common::summary_json(&ev),
            "objective_deg": common::summary_json(&j),
            "param_error_identifiable": common::summary_json(&pid),
            "param_error_unidentifiable": common::summary_json(&pun),
            "rank_sum_imoa_vs_rmse": p_r,
            "rank_sum_imoa_vs_objective": p_j,
            "runs": ms,
        }));
    }
    table.push([
        "true model (floor)".to_string(),
        String::new(),
        format!("{tru_rmse:.3}"),
        format!("{:.3}", tru_rmse / raw_rmse),
        String::new(),
        format!("{tru_max:.3}"),
        format!("{tru2_rmse:.3}"),
        format!("{:.3}", tru2_rmse / raw2_rmse),
        String::new(),
        String::new(),
        format!("{true_j:.4}"),
        "—".into(),
        "—".into(),
    ]);
    let mut row = vec![String::new(); csv.headers.len()];
    row[0] = "truth".into();
    row[1] = "0".into();
    row[2] = format!("{tru_rmse}");
    row[6] = format!("{tru_max}");
    row[7] = format!("{tru2_rmse}");
    row[12] = format!("{true_j}");
    row[16] = "0".into();
    row[17] = "0".into();
    csv.push(row);

    // ---- figures
    let fig3 = log_figure(&sim);
    report::figure::save(&fig3, dir, "fig3_drilling_log")?;
    let fig4 = error_figure(cfg, &sim, &sim2, &all, &metrics, &truth);
    report::figure::save(&fig4, dir, "fig4_inclination_error")?;

    // ---- report
    let mut md = report::header(
        "Experiment 2: vertical drilling section (paper section 3.2)",
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    let p = &cfg.params;
    let conn = sim
        .truth
        .phases
        .iter()
        .find(|ph| ph.kind == "connection")
        .map(|ph| format!("{:.0}-{:.0} s", ph.t0_s, ph.t1_s))
        .unwrap_or_else(|| "none".into());
    let _ = write!(
        md,
        "## Setup\n\n\
         - Simulated vertical section: {:.0} s at {} Hz ({} samples), {} rpm with stick-slip \
         {}, connection pause {}, inclination {} deg with {} deg wobble, vibration {} g lateral / \
         {} g axial RMS, {} shocks/min of ~{} g ({} shocks in this log)\n\
         - The tool: tool seed {} (true P and bias in `summary.json`); calibration log motion \
         seed {}, held-out log motion seed {} (same tool, other motion and noise)\n\
         - Survey every {:.0} s (stations at {:.0}, {:.0}, ... s; {} stations). Gyro \
         inclination = the tool's survey (`gyrocomp survey`: roll/pitch aligned from the first 1 s of \
         the accelerometer, then the compensated gyro propagated); error = that minus the \
         true inclination from the simulator's attitude at the station sample\n\
         - Objective: DESIGN §5 defaults (mean angle, 1 s matched low-pass, 10 Hz epochs; {} \
         epochs)\n{}\n",
        p.duration_s,
        p.rate_hz,
        sim.log.len(),
        p.rpm,
        p.stick_slip,
        conn,
        p.inclination_deg,
        p.wobble_deg,
        p.vib_lateral_g,
        p.vib_axial_g,
        p.shocks_per_min,
        p.shock_g,
        sim.truth.shock_times_s.len(),
        p.tool.tool_seed,
        cfg.seed,
        cfg.held_out_seed,
        every,
        every,
        2.0 * every,
        raw1.len(),
        obj.epochs().len(),
        cfg.settings.describe(),
    );
    let _ = write!(
        md,
        "## Table 1\n\n{}\n\
         RMSE and max |error|: over the {} stations of the calibration log, mean ± std over \
         runs (best / worst RMSE). Held-out: the same parameters applied to the second log \
         of the same tool (raw gyro there: RMSE {raw2_rmse:.3} deg, max {raw2_max:.3} deg). \
         Time: wall time of one run while runs share the {} worker threads (the paper's \
         times are for one run on its machine). Final J: the objective at the estimate. \
         \"True model\" applies the simulator's true P and bias: what is left is angle random \
         walk, bias instability and the alignment, the floor no calibration can beat.\n\n",
        table.to_markdown(),
        raw1.len(),
        rayon::current_num_threads(),
    );
    let (_, ident_text) = common::identifiability_text(&all);
    let ident_lm = common::identifiability_of(&all, CalibMethod::Lm);
    let _ = write!(
        md,
        "## Parameters against the truth\n\n\
         Identifiability: {ident_text} At the truth, {} directions pass the same threshold \
         (Q alone):\n\n{}\n\
         The parameter error (scaled units, 1 = one box half-width) is split along that \
         subspace at the truth: only the first part can be judged, the second is invisible to \
         the objective.\n\n{}\n\
         p: two-sided Wilcoxon rank-sum of IMOA against the method, over the runs ({}).\n\n",
        sub.rank(),
        sub.describe()
            .iter()
            .map(|d| format!("- {d}\n"))
            .collect::<String>(),
        ptab.to_markdown(),
        if cfg.settings.runs < 8 {
            "exact permutation distribution, fewer than 8 runs"
        } else {
            "normal approximation with tie correction"
        },
    );
    md.push_str(&reading(&means, raw_rmse, raw_max, raw2_rmse, tru_rmse));
    md.push_str("## Figures\n\n");
    md.push_str(&common::embed(
        "Figure 3: the drilling log",
        "fig3_drilling_log",
    ));
    md.push_str(&common::embed(
        "Figure 4: inclination error",
        "fig4_inclination_error",
    ));
    md.push_str(
        "Figure 4: the error at the 30 s survey stations (the raw gyro also every 1 s, \
         thin); for each stochastic method the run with the median RMSE on the calibration \
         log. Right: the same without the raw gyro, zoomed. Between stations the gyro \
         inclination also oscillates with the string rotation (a tilt error fixed in the tool \
         frame adds to or subtracts from the true 0.3 deg tilt as the tool turns), which is \
         why single stations scatter.\n\n\
         Outputs: `table.csv` (Table 1 with all statistics), `summary.json` (every run), \
         figures as SVG and PNG.\n",
    );
    report::write_file(&dir.join("report.md"), md.as_bytes())?;
    report::write_file(&dir.join("table.csv"), csv.to_csv().as_bytes())?;
    let summary = serde_json::json!({
        "experiment": "drilling",
        "meta": meta.to_json(),
        "scenario": serde_json::to_value(&cfg.params)?,
        "seed": cfg.seed,
        "held_out_seed": cfg.held_out_seed,
        "survey_every_s": every,
        "settings": cfg.settings.to_json(),
        "epochs": obj.epochs().len(),
        "truth_q": q_true,
        "truth_subspace_rank": sub.rank(),
        "truth_singular_values": sub.singular_values,
        "identifiability_lm": ident_lm,
        "raw": {"rmse_deg": raw_rmse, "max_abs_deg": raw_max, "held_out_rmse_deg": raw2_rmse,
                "held_out_max_abs_deg": raw2_max, "objective_deg": raw_j, "stations": raw1},
        "true_model": {"rmse_deg": tru_rmse, "max_abs_deg": tru_max, "held_out_rmse_deg": tru2_rmse,
                       "objective_deg": true_j},
        "paper": {"rmse_deg": {"raw": 5.3, "pso": 4.6, "moa": 3.3, "imoa": 1.2},
                  "time_s": {"pso": 12.31, "moa": 7.65, "imoa": 6.67}},
        "methods": stats_json,
        "elapsed_s": start.elapsed().as_secs_f64(),
    });
    report::write_json(&dir.join("summary.json"), &summary)?;
    Ok(Outcome {
        table,
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// The "Reading" section: the numbers against the paper's, in words.
fn reading(
    means: &[(CalibMethod, f64, f64, f64, Option<f64>)],
    raw: f64,
    raw_max: f64,
    raw2: f64,
    floor: f64,
) -> String {
    let mut s = String::from("## Reading\n\n");
    let _ = writeln!(
        s,
        "- The simulated raw gyro reaches an inclination RMSE of {raw:.2} deg (peak \
         {raw_max:.2} deg) over the stations, against the paper's 5.3 deg (peak 9.54 deg): the \
         scenario reproduces the size of the problem."
    );
    let mut order: Vec<&(CalibMethod, f64, f64, f64, Option<f64>)> = means.iter().collect();
    order.sort_by(|a, b| a.1.total_cmp(&b.1));
    let _ = writeln!(
        s,
        "- Ranking by mean RMSE: {} (true-model floor {floor:.3} deg). The paper's ranking \
         is IMOA < MOA < PSO (1.2 < 3.3 < 4.6 deg, i.e. 0.23, 0.62, 0.87 of raw).",
        order
            .iter()
            .map(|(m, r, _, _, _)| format!("{} {r:.3} deg ({:.2} of raw)", label(*m), r / raw))
            .collect::<Vec<_>>()
            .join(" < ")
    );
    let sig: Vec<String> = means
        .iter()
        .filter_map(|(m, _, _, _, p)| p.map(|p| format!("{} p = {}", label(*m), report::fmt_p(p))))
        .collect();
    if !sig.is_empty() {
        let _ = writeln!(
            s,
            "- IMOA against the others on the RMSE (rank-sum): {}; p < 0.05 marks a difference \
             the runs support.",
            sig.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "- Held-out log (raw {raw2:.2} deg): {}. Parameters that only fit the first log's \
         noise do not carry over; those that found the identifiable part of the truth do.",
        means
            .iter()
            .map(|(m, _, h, _, _)| format!("{} {h:.3} deg ({:.2} of raw)", label(*m), h / raw2))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "- Running time per run: {}; the paper reports 12.31 / 7.65 / 6.67 s for PSO / MOA / \
         IMOA on its own machine and log (IMOA's reward step costs it far more evaluations per \
         iteration here, see the evaluations column).\n",
        means
            .iter()
            .map(|(m, _, _, t, _)| format!("{} {t:.2} s", label(*m)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    s
}

/// Figure 3: string rotation (rpm) and accelerometer vibration/shocks vs time.
fn log_figure(sim: &SimOutput) -> Figure {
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
    let g0 = crate::imu::G0;
    let mut peak = Vec::new();
    let mut vib = Vec::new();
    let mut k = 0;
    while k + bin <= log.len() {
        let norms: Vec<f64> = log.accel[k..k + bin]
            .iter()
            .map(|a| Vector3::from(*a).norm() / g0)
            .collect();
        let tc = log.t[k + bin / 2] - t0;
        let mean = norms.iter().sum::<f64>() / bin as f64;
        let rms = (norms.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / bin as f64).sqrt();
        peak.push((tc, norms.iter().copied().fold(0.0, f64::max)));
        vib.push((tc, rms));
        k += bin;
    }
    let markers: Vec<(f64, String)> = sim
        .truth
        .phases
        .iter()
        .filter(|ph| ph.kind == "connection")
        .flat_map(|ph| {
            [
                (ph.t0_s - t0, "connection".to_string()),
                (ph.t1_s - t0, String::new()),
            ]
        })
        .collect();
    let p1 = Panel {
        title: "string rotation (raw gyro z, 0.1 s average)".into(),
        x_label: "time (s)".into(),
        y_label: "rotation rate (rpm)".into(),
        markers: markers.clone(),
        legend: LegendPos::UpperRight,
        series: vec![Series::line("gyro z", colors::PSO, rpm).with_width(1)],
        ..Default::default()
    };
    let p2 = Panel {
        title: "accelerometer norm per 0.5 s (log scale)".into(),
        x_label: "time (s)".into(),
        y_label: "|f| (g)".into(),
        log_y: true,
        markers,
        legend: LegendPos::UpperRight,
        series: vec![
            Series::line("peak |f| (shocks)", colors::LM, peak).with_width(1),
            Series::line("RMS of |f| about its mean (vibration)", colors::IMOA, vib).with_width(1),
        ],
        ..Default::default()
    };
    let mut fig = Figure::new("Figure 3: the simulated drilling log", vec![p1, p2]);
    fig.row_height = 360;
    fig
}

/// Figure 4: inclination error vs time, raw and each method, on both logs.
fn error_figure(
    cfg: &Config,
    sim: &SimOutput,
    sim2: &SimOutput,
    all: &[MethodRuns],
    metrics: &[Vec<RunMetrics>],
    truth: &ErrorModel,
) -> Figure {
    let mut models: Vec<(String, (u8, u8, u8), ErrorModel)> = Vec::new();
    models.push(("raw gyro".into(), colors::RAW, ErrorModel::nominal()));
    for (mr, ms) in all.iter().zip(metrics) {
        if mr.runs.is_empty() {
            continue;
        }
        let rm: Vec<f64> = ms.iter().map(|r| r.rmse_deg).collect();
        let i = median_index(&rm);
        let name = if mr.runs.len() > 1 {
            format!("{} (median run)", label(mr.method))
        } else {
            label(mr.method).to_string()
        };
        models.push((name, common::color(mr.method), mr.runs[i].model));
    }
    models.push(("true model".into(), colors::TRUTH, *truth));
    let panel = |s: &SimOutput, title: &str, with_raw: bool| -> Panel {
        let mut p = Panel {
            title: title.into(),
            x_label: "time (s)".into(),
            y_label: "inclination error (deg)".into(),
            legend: LegendPos::UpperLeft,
            ..Default::default()
        };
        for (name, c, m) in &models {
            let raw = name == "raw gyro";
            if !with_raw && raw {
                continue;
            }
            let st = station_errors(s, m, cfg.every_s);
            if raw {
                // the raw gyro also every 1 s, to show how the error builds up
                let dense = station_errors(s, m, 1.0);
                p.series
                    .push(Series::line("raw gyro, every 1 s", *c, dense).with_width(1));
                p.series
                    .push(Series::line("raw gyro, stations", *c, st).with_style(Style::LinePoints));
            } else {
                let style = if name == "true model" {
                    Style::Dashed
                } else {
                    Style::LinePoints
                };
                p.series
                    .push(Series::line(name, *c, st).with_style(style).with_width(2));
            }
        }
        p
    };
    let panels = vec![
        panel(sim, "calibration log", true),
        panel(sim, "calibration log, without the raw gyro", false),
        panel(sim2, "held-out log (same tool, other motion)", true),
        panel(sim2, "held-out log, without the raw gyro", false),
    ];
    let mut fig = Figure::new(
        "Figure 4: gyro inclination error (gyro minus true), survey every 30 s",
        panels,
    );
    fig.cols = 2;
    fig.width = 1500;
    fig.row_height = 430;
    fig
}
