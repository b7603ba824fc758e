//! The drilling experiment's report: Table 1 (markdown and CSV), the parameter table,
//! Figures 3 and 4, `report.md` and `summary.json`.

use super::{Baseline, Curve, MethodRow, Outcome, PAPER_RMSE, PAPER_TIME};
use crate::experiment::common::{self, label, summary_json, Meta};
use crate::figure::{colors, LegendPos, Panel, Series, Style};
use crate::{self as report, Figure, Table};
use gyrocomp::calibrate::MethodKind;
use gyrocomp::error::Result;
use gyrocomp::stats::RankSum;
use std::fmt::Write;
use std::path::Path;

const HEADERS: [&str; 13] = [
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
];

const CSV_HEADERS: [&str; 22] = [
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
];

/// A paper value of method `m` as a cell (`—` where the paper has none).
fn paper(tab: &[(&str, f64)], m: &str) -> String {
    paper_value(tab, m).unwrap_or_else(|| "—".into())
}

fn paper_value(tab: &[(&str, f64)], m: &str) -> Option<String> {
    tab.iter()
        .find(|(k, _)| *k == m)
        .map(|(_, v)| format!("{v}"))
}

/// One CSV row of a baseline (raw or truth): named cells, the rest empty.
struct BaselineCsv<'a> {
    key: &'a str,
    b: &'a Baseline,
    param_error: [String; 2],
    paper_rmse: &'a str,
}

impl BaselineCsv<'_> {
    fn row(&self) -> Vec<String> {
        let mut row = vec![String::new(); CSV_HEADERS.len()];
        let mut set = |name: &str, v: String| {
            if let Some(i) = CSV_HEADERS.iter().position(|h| *h == name) {
                row[i] = v;
            }
        };
        set("method", self.key.into());
        set("runs", "0".into());
        set("rmse_deg_mean", format!("{}", self.b.rmse_deg));
        set("max_abs_deg_mean", format!("{}", self.b.max_abs_deg));
        set(
            "held_out_rmse_deg_mean",
            format!("{}", self.b.held_out_rmse_deg),
        );
        set("objective_deg_mean", format!("{}", self.b.objective_deg));
        set("param_err_identifiable_mean", self.param_error[0].clone());
        set("param_err_unidentifiable_mean", self.param_error[1].clone());
        set("paper_rmse_deg", self.paper_rmse.into());
        row
    }
}

/// Table 1 as shown (markdown/text) and as data (CSV).
pub fn tables(o: &Outcome) -> (Table, Table) {
    let (raw, tru) = (&o.raw, &o.truth);
    let mut table = Table::new(&HEADERS);
    let mut csv = Table::new(&CSV_HEADERS);
    table.push([
        "raw gyro".to_string(),
        String::new(),
        format!("{:.3}", raw.rmse_deg),
        "1".into(),
        String::new(),
        format!("{:.3}", raw.max_abs_deg),
        format!("{:.3}", raw.held_out_rmse_deg),
        "1".into(),
        String::new(),
        String::new(),
        format!("{:.4}", raw.objective_deg),
        paper(&PAPER_RMSE, "raw"),
        "—".into(),
    ]);
    csv.push(
        BaselineCsv {
            key: "raw",
            b: raw,
            param_error: [
                format!("{}", o.truth_split.identifiable),
                format!("{}", o.truth_split.unidentifiable),
            ],
            paper_rmse: "5.3",
        }
        .row(),
    );
    for r in &o.rows {
        push_method(&mut table, &mut csv, r, raw);
    }
    table.push([
        "true model (floor)".to_string(),
        String::new(),
        format!("{:.3}", tru.rmse_deg),
        format!("{:.3}", tru.rmse_deg / raw.rmse_deg),
        String::new(),
        format!("{:.3}", tru.max_abs_deg),
        format!("{:.3}", tru.held_out_rmse_deg),
        format!("{:.3}", tru.held_out_rmse_deg / raw.held_out_rmse_deg),
        String::new(),
        String::new(),
        format!("{:.4}", tru.objective_deg),
        "—".into(),
        "—".into(),
    ]);
    csv.push(
        BaselineCsv {
            key: "truth",
            b: tru,
            param_error: ["0".into(), "0".into()],
            paper_rmse: "",
        }
        .row(),
    );
    (table, csv)
}

fn push_method(table: &mut Table, csv: &mut Table, r: &MethodRow, raw: &Baseline) {
    let m = r.method;
    let (rm, ho, j) = (&r.rmse_deg, &r.held_out_rmse_deg, &r.objective_deg);
    table.push([
        label(m).to_string(),
        r.runs.to_string(),
        common::stat_cell(rm, 3),
        format!("{:.3}", rm.mean / raw.rmse_deg),
        common::range_cell(rm, 3),
        common::stat_cell(&r.max_abs_deg, 3),
        common::stat_cell(ho, 3),
        format!("{:.3}", ho.mean / raw.held_out_rmse_deg),
        common::stat_cell(&r.elapsed_s, 2),
        format!("{:.0}", r.evaluations.mean),
        common::stat_cell(j, 4),
        paper(&PAPER_RMSE, m.name()),
        paper(&PAPER_TIME, m.name()),
    ]);
    csv.push([
        m.name().to_string(),
        r.runs.to_string(),
        format!("{}", rm.mean),
        format!("{}", rm.std),
        format!("{}", rm.best),
        format!("{}", rm.worst),
        format!("{}", r.max_abs_deg.mean),
        format!("{}", ho.mean),
        format!("{}", ho.std),
        format!("{}", r.elapsed_s.mean),
        format!("{}", r.elapsed_s.std),
        format!("{}", r.evaluations.mean),
        format!("{}", j.mean),
        format!("{}", j.std),
        format!("{}", j.best),
        format!("{}", j.worst),
        format!("{}", r.param_error_identifiable.mean),
        format!("{}", r.param_error_unidentifiable.mean),
        r.p_rmse.map(|p| format!("{}", p.p)).unwrap_or_default(),
        r.p_objective
            .map(|p| format!("{}", p.p))
            .unwrap_or_default(),
        paper_value(&PAPER_RMSE, m.name()).unwrap_or_default(),
        paper_value(&PAPER_TIME, m.name()).unwrap_or_default(),
    ]);
}

/// The parameter table: identifiable directions, the parameter error's two parts, and
/// IMOA's rank-sums.
fn parameter_table(o: &Outcome) -> Table {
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
        format!("{} (at the truth)", o.subspace.rank),
        format!("{:.3}", o.truth_split.identifiable),
        format!("{:.3}", o.truth_split.unidentifiable),
        String::new(),
        String::new(),
    ]);
    for r in &o.rows {
        let pcell = |p: Option<RankSum>| match (r.method, p) {
            (MethodKind::Imoa, _) => "—".to_string(),
            (_, Some(p)) => report::fmt_p(p.p),
            (_, None) => "n/a (1 run)".to_string(),
        };
        let nid = &r.identifiable;
        ptab.push([
            label(r.method).to_string(),
            if nid.n > 1 && nid.best != nid.worst {
                format!("{:.0}–{:.0}", nid.best, nid.worst)
            } else {
                format!("{:.0}", nid.mean)
            },
            common::stat_cell(&r.param_error_identifiable, 3),
            common::stat_cell(&r.param_error_unidentifiable, 3),
            pcell(r.p_rmse),
            pcell(r.p_objective),
        ]);
    }
    ptab
}

/// Write the report of `o` into `dir` (created if missing); returns Table 1.
pub fn report(o: &Outcome, dir: &Path, meta: &Meta) -> Result<Table> {
    std::fs::create_dir_all(dir).map_err(|e| gyrocomp::Error::io(dir, "cannot create", e))?;
    let (table, csv) = tables(o);
    for (stem, fig) in figures(o) {
        report::figure::save(&fig, dir, stem)?;
    }
    let md = markdown(o, &table, meta);
    report::write_file(&dir.join("report.md"), md.as_bytes())?;
    report::write_file(&dir.join("table.csv"), csv.to_csv().as_bytes())?;
    report::write_json(&dir.join("summary.json"), &summary(o, meta))?;
    Ok(table)
}

/// The report's figures with their file stems: Figure 3 (the log), Figure 4 (errors).
pub fn figures(o: &Outcome) -> Vec<(&'static str, Figure)> {
    vec![
        ("fig3_drilling_log", log_figure(o)),
        ("fig4_inclination_error", error_figure(o)),
    ]
}

/// `summary.json`: the configuration, the baselines and every run.
fn summary(o: &Outcome, meta: &Meta) -> serde_json::Value {
    let cfg = &o.config;
    let methods: Vec<serde_json::Value> = o
        .rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "method": r.method.name(),
                "rmse_deg": summary_json(&r.rmse_deg),
                "max_abs_deg": summary_json(&r.max_abs_deg),
                "held_out_rmse_deg": summary_json(&r.held_out_rmse_deg),
                "elapsed_s": summary_json(&r.elapsed_s),
                "evaluations": summary_json(&r.evaluations),
                "objective_deg": summary_json(&r.objective_deg),
                "param_error_identifiable": summary_json(&r.param_error_identifiable),
                "param_error_unidentifiable": summary_json(&r.param_error_unidentifiable),
                "rank_sum_imoa_vs_rmse": r.p_rmse,
                "rank_sum_imoa_vs_objective": r.p_objective,
                "runs": r.metrics,
            })
        })
        .collect();
    let (raw, tru) = (&o.raw, &o.truth);
    serde_json::json!({
        "experiment": "drilling",
        "meta": meta.to_json(),
        "scenario": serde_json::to_value(&cfg.params).unwrap_or_default(),
        "seed": cfg.seed,
        "held_out_seed": cfg.held_out_seed,
        "survey_every_s": cfg.every_s,
        "settings": cfg.settings.to_json(),
        "epochs": o.epochs,
        "truth_q": o.q_true,
        "truth_subspace_rank": o.subspace.rank,
        "truth_singular_values": o.subspace.singular_values,
        "identifiability_lm": common::identifiability_of(&o.methods, MethodKind::Lm),
        "raw": {"rmse_deg": raw.rmse_deg, "max_abs_deg": raw.max_abs_deg,
                "held_out_rmse_deg": raw.held_out_rmse_deg,
                "held_out_max_abs_deg": raw.held_out_max_abs_deg,
                "objective_deg": raw.objective_deg, "stations": raw.stations},
        "true_model": {"rmse_deg": tru.rmse_deg, "max_abs_deg": tru.max_abs_deg,
                       "held_out_rmse_deg": tru.held_out_rmse_deg,
                       "objective_deg": tru.objective_deg},
        "paper": {"rmse_deg": {"raw": 5.3, "pso": 4.6, "moa": 3.3, "imoa": 1.2},
                  "time_s": {"pso": 12.31, "moa": 7.65, "imoa": 6.67}},
        "methods": methods,
        "elapsed_s": o.elapsed_s,
    })
}

/// The setup section.
fn setup(o: &Outcome) -> String {
    let cfg = &o.config;
    let p = &cfg.params;
    let every = cfg.every_s;
    let conn = o
        .log
        .connection
        .map(|(a, b)| format!("{a:.0}-{b:.0} s"))
        .unwrap_or_else(|| "none".into());
    format!(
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
         - Objective: docs/design.md §5 defaults (mean angle, 1 s matched low-pass, 10 Hz epochs; {} \
         epochs)\n{}\n",
        p.duration_s,
        p.rate_hz,
        o.samples,
        p.rpm,
        p.stick_slip,
        conn,
        p.inclination_deg,
        p.wobble_deg,
        p.vib_lateral_g,
        p.vib_axial_g,
        p.shocks_per_min,
        p.shock_g,
        o.shocks,
        p.tool.tool_seed,
        cfg.seed,
        cfg.held_out_seed,
        every,
        every,
        2.0 * every,
        o.raw.stations.len(),
        o.epochs,
        cfg.settings.describe(),
    )
}

/// One clause for the demo's opening: what the drilling calibration achieved, judged on
/// the held-out log (in-sample RMSE rewards fitting the calibration log's own noise).
pub fn headline(o: &Outcome) -> String {
    let Some(best) = common::best_by(&o.rows, |r| r.held_out_rmse_deg.mean) else {
        return "on a simulated drilling log no method ran".to_string();
    };
    format!(
        "on a simulated drilling log, {} does best on a second log of the same tool that the \
         fit did not see: inclination RMSE at the survey stations {:.3} deg there (raw gyro \
         {:.2} deg), {:.3} deg on the calibration log itself (raw {:.2} deg)",
        label(best.method),
        best.held_out_rmse_deg.mean,
        o.raw.held_out_rmse_deg,
        best.rmse_deg.mean,
        o.raw.rmse_deg,
    )
}

/// The report's opening, in words: what was calibrated, how well, what to trust.
pub fn in_short(o: &Outcome) -> String {
    let p = &o.config.params;
    let (raw, raw2, floor) = (o.raw.rmse_deg, o.raw.held_out_rmse_deg, o.truth.rmse_deg);
    let mut s = format!(
        "**In short.** The gyro of a simulated MWD tool was calibrated on a {:.0}-minute \
         vertical drilling log ({} Hz, {} rpm with stick-slip, a connection pause, vibration \
         and {} shocks) with {}, and judged by the inclination the tool reports at {} \
         survey stations {:.0} s apart. ",
        p.duration_s / 60.0,
        p.rate_hz,
        p.rpm,
        o.shocks,
        common::method_list(o.rows.iter().map(|r| r.method)),
        o.raw.stations.len(),
        o.config.every_s,
    );
    // judged where a user relies on it: on the log the fit did not see
    let Some(best) = common::best_by(&o.rows, |r| r.held_out_rmse_deg.mean) else {
        s.push_str("No method ran.");
        return s;
    };
    let (b, b2) = (best.rmse_deg.mean, best.held_out_rmse_deg.mean);
    let spread = if best.rmse_deg.n > 1 {
        format!(
            "; mean of {} runs, {:.3} to {:.3}",
            best.rmse_deg.n, best.rmse_deg.best, best.rmse_deg.worst
        )
    } else {
        String::new()
    };
    let _ = write!(
        s,
        "Judged on a second log of the same tool that the fit did not see, the best method \
         is {} ({:.2} s per run): inclination RMSE {b2:.3} deg there (raw gyro {raw2:.2} deg), \
         and on the calibration log itself {b:.3} deg (raw {raw:.2} deg{spread}), against a \
         floor of {floor:.3} deg that even the true model leaves (noise and alignment). ",
        label(best.method),
        best.elapsed_s.mean,
    );
    if let Some(in_best) = common::best_by(&o.rows, |r| r.rmse_deg.mean) {
        if in_best.method != best.method {
            let _ = write!(
                s,
                "On the calibration log alone {} is lowest ({:.3} deg against {b:.3}), but it \
                 does not carry over: {:.3} deg on the held-out log. ",
                label(in_best.method),
                in_best.rmse_deg.mean,
                in_best.held_out_rmse_deg.mean,
            );
        }
    }
    let others: Vec<String> = o
        .rows
        .iter()
        .filter(|r| r.method != best.method)
        .map(|r| {
            format!(
                "{} {:.3} / {:.3}",
                label(r.method),
                r.rmse_deg.mean,
                r.held_out_rmse_deg.mean
            )
        })
        .collect();
    let _ = write!(
        s,
        "The others (calibration log / held-out, deg): {}. This log {}. ",
        others.join(", "),
        common::determined_in_words(&o.methods),
    );
    let care = if b2 > 2.0 * b {
        format!(
            ", with care: on the held-out log its error is {:.1} times larger, so part of \
             the fit is this log's noise",
            b2 / b
        )
    } else {
        String::new()
    };
    let _ = write!(
        s,
        "What to trust: the compensated inclination of this tool{care}; {} (the \
         inclination needs only the combinations the log determines).",
        common::untrusted_parameters(&o.methods)
    );
    s
}

/// `report.md`.
fn markdown(o: &Outcome, table: &Table, meta: &Meta) -> String {
    let cfg = &o.config;
    let raw = &o.raw;
    let mut md = report::header(
        "Experiment 2: vertical drilling section (paper section 3.2)",
        &in_short(o),
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    md.push_str(&setup(o));
    let _ = write!(
        md,
        "## Table 1\n\n{}\n\
         RMSE and max |error|: over the {} stations of the calibration log, mean ± std over \
         runs (best / worst RMSE). Held-out: the same parameters applied to the second log \
         of the same tool (raw gyro there: RMSE {:.3} deg, max {:.3} deg). \
         Time: wall time of one run while runs share the {} worker threads (the paper's \
         times are for one run on its machine). Final J: the objective at the estimate. \
         \"True model\" applies the simulator's true P and bias: what is left is angle random \
         walk, bias instability and the alignment, the floor no calibration can beat.\n\n",
        table.to_markdown(),
        raw.stations.len(),
        raw.held_out_rmse_deg,
        raw.held_out_max_abs_deg,
        o.threads,
    );
    let (_, ident_text) = common::identifiability_text(&o.methods);
    let _ = write!(
        md,
        "## Parameters against the truth\n\n\
         Identifiability: {ident_text} At the truth, {} directions pass the same threshold \
         (Q alone):\n\n{}\n\
         The parameter error (scaled units, 1 = one box half-width) is split along that \
         subspace at the truth: only the first part can be judged, the second is invisible to \
         the objective.\n\n{}\n\
         p: two-sided Wilcoxon rank-sum of IMOA against the method, over the runs ({}).\n\n",
        o.subspace.rank,
        o.subspace
            .directions
            .iter()
            .map(|d| format!("- {d}\n"))
            .collect::<String>(),
        parameter_table(o).to_markdown(),
        common::rank_sum_method(cfg.settings.runs),
    );
    md.push_str(&reading(o));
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
    md
}

/// The "Reading" section: the numbers against the paper's, in words.
fn reading(o: &Outcome) -> String {
    let (raw, raw_max, raw2, floor) = (
        o.raw.rmse_deg,
        o.raw.max_abs_deg,
        o.raw.held_out_rmse_deg,
        o.truth.rmse_deg,
    );
    let mut s = String::from("## Reading\n\n");
    let _ = writeln!(
        s,
        "- The simulated raw gyro reaches an inclination RMSE of {raw:.2} deg (peak \
         {raw_max:.2} deg) over the stations, against the paper's 5.3 deg (peak 9.54 deg): the \
         scenario reproduces the size of the problem."
    );
    let mut order: Vec<&MethodRow> = o.rows.iter().collect();
    order.sort_by(|a, b| a.rmse_deg.mean.total_cmp(&b.rmse_deg.mean));
    let _ = writeln!(
        s,
        "- Ranking by mean RMSE: {} (true-model floor {floor:.3} deg). The paper's ranking \
         is IMOA < MOA < PSO (1.2 < 3.3 < 4.6 deg, i.e. 0.23, 0.62, 0.87 of raw).",
        order
            .iter()
            .map(|r| format!(
                "{} {:.3} deg ({:.2} of raw)",
                label(r.method),
                r.rmse_deg.mean,
                r.rmse_deg.mean / raw
            ))
            .collect::<Vec<_>>()
            .join(" < ")
    );
    let sig: Vec<String> = o
        .rows
        .iter()
        .filter_map(|r| {
            r.p_rmse
                .map(|p| format!("{} p = {}", label(r.method), report::fmt_p(p.p)))
        })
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
        o.rows
            .iter()
            .map(|r| {
                let h = r.held_out_rmse_deg.mean;
                format!("{} {h:.3} deg ({:.2} of raw)", label(r.method), h / raw2)
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "- Running time per run: {}; the paper reports 12.31 / 7.65 / 6.67 s for PSO / MOA / \
         IMOA on its own machine and log (IMOA's reward step costs it far more evaluations per \
         iteration here, see the evaluations column).\n",
        o.rows
            .iter()
            .map(|r| format!("{} {:.2} s", label(r.method), r.elapsed_s.mean))
            .collect::<Vec<_>>()
            .join(", ")
    );
    s
}

/// Figure 3: string rotation (rpm) and accelerometer vibration/shocks vs time.
fn log_figure(o: &Outcome) -> Figure {
    let l = &o.log;
    let markers: Vec<(f64, String)> = l
        .connection
        .iter()
        .flat_map(|&(a, b)| [(a, "connection".to_string()), (b, String::new())])
        .collect();
    // one series, named by the panel's title and axis: no legend
    let p1 = Panel {
        title: "string rotation (raw gyro z, 0.1 s average)".into(),
        x_label: "time (s)".into(),
        y_label: "rotation rate (rpm)".into(),
        markers: markers.clone(),
        legend: LegendPos::None,
        series: vec![Series::line("gyro z", colors::QUALITATIVE[0], l.rpm.clone()).with_width(1)],
        ..Default::default()
    };
    let p2 = Panel {
        title: "accelerometer norm per 0.5 s".into(),
        x_label: "time (s)".into(),
        y_label: "|f| (g, log scale)".into(),
        log_y: true,
        markers,
        series: vec![
            Series::line(
                "peak |f| (shocks)",
                colors::QUALITATIVE[1],
                l.peak_g.clone(),
            )
            .with_width(1),
            Series::line(
                "RMS of |f| about its mean (vibration)",
                colors::QUALITATIVE[0],
                l.vibration_g.clone(),
            )
            .with_width(1),
        ],
        ..Default::default()
    };
    let mut fig = Figure::new("Figure 3: the simulated drilling log", vec![p1, p2]);
    fig.row_height = 360;
    fig
}

/// Figure 4: inclination error vs time, raw and each method, on both logs.
fn error_figure(o: &Outcome) -> Figure {
    let panel = |log: usize, title: &str, with_raw: bool| -> Panel {
        let mut p = Panel {
            title: title.into(),
            x_label: "time (s)".into(),
            y_label: "inclination error (deg)".into(),
            ..Default::default()
        };
        for c in &o.errors {
            let st = c.stations[log].clone();
            match c.curve {
                Curve::Raw if !with_raw => {}
                Curve::Raw => {
                    // the raw gyro also every 1 s, to show how the error builds up
                    if let Some(d) = &c.dense {
                        p.series.push(
                            Series::line("raw gyro, every 1 s", colors::RAW, d[log].clone())
                                .with_width(1),
                        );
                    }
                    p.series.push(
                        Series::line("raw gyro, stations", colors::RAW, st)
                            .with_style(Style::LinePoints),
                    );
                }
                Curve::Method(m) => {
                    p.series
                        .push(common::method_series(m, &c.label, st, Style::LinePoints))
                }
                Curve::Truth => p.series.push(
                    Series::line(&c.label, colors::TRUTH, st)
                        .with_style(Style::Dashed)
                        .with_width(2),
                ),
            }
        }
        p
    };
    let panels = vec![
        panel(0, "calibration log", true),
        panel(0, "calibration log, without the raw gyro", false),
        panel(1, "held-out log (same tool, other motion)", true),
        panel(1, "held-out log, without the raw gyro", false),
    ];
    let mut fig = Figure::new(
        "Figure 4: gyro inclination error (gyro minus true), survey every 30 s",
        panels,
    )
    .with_shared_legend();
    fig.cols = 2;
    fig.width = 1500;
    fig.row_height = 400;
    fig
}
