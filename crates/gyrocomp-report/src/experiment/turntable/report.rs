//! The turntable experiment's report: the results table (markdown and CSV), Figures 1
//! and 2, `report.md` and `summary.json`.

use super::{Baseline, MethodRow, Outcome};
use crate::experiment::common::{self, label, summary_json, Meta};
use crate::figure::{colors, Panel, Series, Style};
use crate::{self as report, Figure, Table};
use gyrocomp::calibrate::MethodKind;
use gyrocomp::error::Result;
use gyrocomp::sim::turntable;
use std::fmt::Write;
use std::path::Path;

fn fmt3(v: &[f64; 3]) -> String {
    format!("{:.3}, {:.3}, {:.3}", v[0], v[1], v[2])
}

const HEADERS: [&str; 10] = [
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
];

const CSV_HEADERS: [&str; 14] = [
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
];

/// The results table as shown (markdown/text) and as data (CSV).
pub fn tables(o: &Outcome) -> (Table, Table) {
    let mut table = Table::new(&HEADERS);
    let mut csv = Table::new(&CSV_HEADERS);
    push_raw(
        &mut table,
        &mut csv,
        &o.raw,
        [o.truth_split.identifiable, o.truth_split.unidentifiable],
    );
    for r in &o.rows {
        push_method(&mut table, &mut csv, r);
    }
    // the true model's parameter error is 0 by definition
    table.push([
        "true model (floor)".to_string(),
        String::new(),
        format!("{:.4}", o.truth.objective_deg),
        String::new(),
        String::new(),
        String::new(),
        fmt3(&o.truth.rate_rms_deg_s),
        "0".into(),
        "0".into(),
        String::new(),
    ]);
    csv.push([
        "truth".to_string(),
        "0".into(),
        format!("{}", o.truth.objective_deg),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        format!("{}", o.truth.rate_rms_deg_s[0]),
        format!("{}", o.truth.rate_rms_deg_s[1]),
        format!("{}", o.truth.rate_rms_deg_s[2]),
        "0".into(),
        "0".into(),
        String::new(),
    ]);
    (table, csv)
}

/// The raw gyro's row: its parameter error is the truth's offset from the nominal model.
fn push_raw(table: &mut Table, csv: &mut Table, b: &Baseline, split: [f64; 2]) {
    table.push([
        "raw gyro".to_string(),
        String::new(),
        format!("{:.4}", b.objective_deg),
        String::new(),
        String::new(),
        String::new(),
        fmt3(&b.rate_rms_deg_s),
        format!("{:.3}", split[0]),
        format!("{:.3}", split[1]),
        String::new(),
    ]);
    csv.push([
        "raw".to_string(),
        "0".into(),
        format!("{}", b.objective_deg),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        format!("{}", b.rate_rms_deg_s[0]),
        format!("{}", b.rate_rms_deg_s[1]),
        format!("{}", b.rate_rms_deg_s[2]),
        format!("{}", split[0]),
        format!("{}", split[1]),
        String::new(),
    ]);
}

fn push_method(table: &mut Table, csv: &mut Table, r: &MethodRow) {
    let rr = &r.rate_rms_deg_s;
    table.push([
        label(r.method).to_string(),
        r.runs.to_string(),
        common::stat_cell(&r.objective_deg, 4),
        common::range_cell(&r.objective_deg, 4),
        format!("{:.0}", r.evaluations.mean),
        format!("{:.2}", r.elapsed_s.mean),
        format!("{:.3}, {:.3}, {:.3}", rr[0], rr[1], rr[2]),
        common::stat_cell(&r.param_error_identifiable, 3),
        common::stat_cell(&r.param_error_unidentifiable, 3),
        match (r.method, r.p_vs_imoa) {
            (MethodKind::Imoa, _) => "—".into(),
            (_, Some(p)) => report::fmt_p(p.p),
            (_, None) => "n/a (1 run)".into(),
        },
    ]);
    let j = &r.objective_deg;
    csv.push([
        r.method.name().to_string(),
        r.runs.to_string(),
        format!("{}", j.mean),
        format!("{}", j.std),
        format!("{}", j.best),
        format!("{}", j.worst),
        format!("{}", r.evaluations.mean),
        format!("{}", r.elapsed_s.mean),
        format!("{}", rr[0]),
        format!("{}", rr[1]),
        format!("{}", rr[2]),
        format!("{}", r.param_error_identifiable.mean),
        format!("{}", r.param_error_unidentifiable.mean),
        r.p_vs_imoa.map(|p| format!("{}", p.p)).unwrap_or_default(),
    ]);
}

/// Write the report of `o` into `dir` (created if missing); returns the results table.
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

/// The report's figures with their file stems: Figure 1 (convergence), Figure 2 (axes).
pub fn figures(o: &Outcome) -> Vec<(&'static str, Figure)> {
    let fig1 = common::convergence_figure(
        &format!(
            "Figure 1: turntable, convergence of the objective ({} deg/s about vertical z)",
            o.config.params.table_rate_deg_s
        ),
        &o.methods,
    );
    vec![
        ("fig1_convergence", fig1),
        ("fig2_gyro_axes", axes_figure(o)),
    ]
}

/// `summary.json`: the configuration, the baselines and every run.
fn summary(o: &Outcome, meta: &Meta) -> serde_json::Value {
    let methods: Vec<serde_json::Value> = o
        .rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "method": r.method.name(),
                "objective_deg": summary_json(&r.objective_deg),
                "evaluations": summary_json(&r.evaluations),
                "elapsed_s": summary_json(&r.elapsed_s),
                "rate_rms_deg_s_mean": r.rate_rms_deg_s,
                "param_error_identifiable": summary_json(&r.param_error_identifiable),
                "param_error_unidentifiable": summary_json(&r.param_error_unidentifiable),
                "rank_sum_imoa_vs_objective": r.p_vs_imoa,
                "runs": r.metrics,
            })
        })
        .collect();
    let cfg = &o.config;
    serde_json::json!({
        "experiment": "turntable",
        "meta": meta.to_json(),
        "scenario": serde_json::to_value(&cfg.params).unwrap_or_default(),
        "motion_seed": cfg.motion_seed,
        "settings": cfg.settings.to_json(),
        "epochs": o.epochs,
        "identifiable_directions": o.identifiable,
        "identifiability_lm": common::identifiability_of(&o.methods, MethodKind::Lm),
        "truth_subspace_rank": o.subspace.rank,
        "truth_singular_values": o.subspace.singular_values,
        "truth_q": o.q_true,
        "raw": {"objective_deg": o.raw.objective_deg, "rate_rms_deg_s": o.raw.rate_rms_deg_s},
        "true_model": {"objective_deg": o.truth.objective_deg, "rate_rms_deg_s": o.truth.rate_rms_deg_s},
        "methods": methods,
        "elapsed_s": o.elapsed_s,
    })
}

/// One clause for the demo's opening: what the turntable calibration achieved.
pub fn headline(o: &Outcome) -> String {
    let Some(best) = common::best_by(&o.rows, |r| r.objective_deg.mean) else {
        return "on a simulated turntable no method ran".to_string();
    };
    let (r, b) = (o.raw.rate_rms_deg_s, best.rate_rms_deg_s);
    format!(
        "on a simulated turntable, {} corrects the x and y rates (RMS error from {:.3} and \
         {:.3} to {:.3} and {:.3} deg/s), but nothing measures its z axis: the log {}",
        label(best.method),
        r[0],
        r[1],
        b[0],
        b[1],
        common::determined_in_words(&o.methods)
    )
}

/// The report's opening, in words: what was calibrated, how well, what to trust.
pub fn in_short(o: &Outcome) -> String {
    let p = &o.config.params;
    let (raw, tru) = (o.raw.rate_rms_deg_s, o.truth.rate_rms_deg_s);
    let mut s = format!(
        "**In short.** The gyro of a simulated MWD tool was calibrated on a level turntable \
         turning {} deg/s about the vertical z axis ({} samples at {} Hz, {:.0} s) with {}",
        p.table_rate_deg_s,
        o.samples,
        p.rate_hz,
        o.duration_s,
        common::method_list(o.rows.iter().map(|r| r.method)),
    );
    let runs = o.config.settings.runs;
    if runs > 1 {
        let _ = write!(s, " ({runs} runs of each stochastic method)");
    }
    s.push_str(". ");
    let Some(best) = common::best_by(&o.rows, |r| r.objective_deg.mean) else {
        s.push_str("No method ran.");
        return s;
    };
    let b = best.rate_rms_deg_s;
    let _ = write!(
        s,
        "The best fit, {} (objective J {:.4} deg, raw {:.4} deg), brings the x and y rate \
         errors (RMS) from {:.3} and {:.3} deg/s (raw gyro) to {:.3} and {:.3} deg/s; the true \
         model leaves {:.3} and {:.3} deg/s, the sensor noise. This log {}: gravity does not \
         see a rotation about itself, so nothing here measures the z axis, whose rate error \
         is {:.3} deg/s after the fit against {:.3} deg/s raw{}. ",
        label(best.method),
        best.objective_deg.mean,
        o.raw.objective_deg,
        raw[0],
        raw[1],
        b[0],
        b[1],
        tru[0],
        tru[1],
        common::determined_in_words(&o.methods),
        b[2],
        raw[2],
        if b[2] > raw[2] {
            " (worse: the fit moves z parameters the log cannot check)"
        } else {
            ""
        },
    );
    let _ = write!(
        s,
        "What to trust: the compensated x and y rates of this tool at this table rate; not \
         the z scale factor or bias, and {} (a bias and a cross-coupling times the table \
         rate look the same here).",
        common::untrusted_parameters(&o.methods)
    );
    s
}

/// `report.md`.
fn markdown(o: &Outcome, table: &Table, meta: &Meta) -> String {
    let mut md = report::header(
        "Experiment 1: turntable (paper section 3.1)",
        &in_short(o),
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    write_setup(&mut md, o);
    write_identifiability(&mut md, o);
    write_results(&mut md, o, table);
    write_figures(&mut md, o);
    md
}

/// The report's setup section.
fn write_setup(md: &mut String, o: &Outcome) {
    let cfg = &o.config;
    let p = &cfg.params;
    let _ = write!(
        md,
        "## Setup\n\n\
         - Simulated turntable: {} samples at {} Hz ({:.1} s), {} deg/s about the tool z axis \
         (vertical, down), tilt {} deg; tool seed {}, motion/noise seed {}\n\
         - Objective (docs/design.md §5): mean angle between the 1 s low-pass accelerometer gravity \
         and the matched-filtered gyro-propagated gravity, epochs at 10 Hz ({} epochs)\n{}\n",
        o.samples,
        p.rate_hz,
        o.duration_s,
        p.table_rate_deg_s,
        p.tilt_deg,
        p.tool.tool_seed,
        cfg.motion_seed,
        o.epochs,
        cfg.settings.describe(),
    );
}

/// The report's identifiability section.
fn write_identifiability(md: &mut String, o: &Outcome) {
    let (identifiable, ident_text) = common::identifiability_text(&o.methods);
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
        o.subspace.rank,
        o.subspace.strong,
        o.subspace
            .directions
            .iter()
            .map(|d| format!("- {d}\n"))
            .collect::<String>(),
    );
}

/// The report's results section with the table.
fn write_results(md: &mut String, o: &Outcome, table: &Table) {
    let cfg = &o.config;
    let p = &cfg.params;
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
        common::rank_sum_method(cfg.settings.runs),
        o.threads,
    );
}

/// The report's figures section.
fn write_figures(md: &mut String, o: &Outcome) {
    let cfg = &o.config;
    md.push_str("## Figures\n\n");
    md.push_str(&common::embed("Figure 1: convergence", "fig1_convergence"));
    md.push_str(&common::embed(
        "Figure 2: gyro axes, raw vs compensated vs true",
        "fig2_gyro_axes",
    ));
    let z_errors: Vec<String> = o
        .rows
        .iter()
        .map(|r| format!("{} {:.3}", label(r.method), r.rate_rms_deg_s[2]))
        .collect();
    let _ = write!(
        md,
        "Figure 2 shows the first {:.0} s. x and y: the compensation removes the bias and \
         cross-coupling seen by gravity. z: the rate about the vertical is invisible to \
         gravity, so no method can correct the z scale factor or bias from this log. The z \
         rate error over the whole log (RMS, deg/s): {} against {:.3} raw. None of these is \
         an estimate of the z axis: a metaheuristic leaves z where its search ended, LM \
         where its steps in the weakly determined directions took it, and the log checks \
         neither.\n\n\
         Outputs: `table.csv`, `summary.json`, figures as SVG and PNG.\n",
        cfg.window_s,
        z_errors.join(", "),
        o.raw.rate_rms_deg_s[2],
    );
}

/// Figure 2: each gyro axis over the first seconds: raw, compensated by IMOA's best run
/// and by LM, and the true rate (LM's wide line under IMOA's: they nearly coincide).
fn axes_figure(o: &Outcome) -> Figure {
    let tr = &o.axes;
    let axes = ["x", "y", "z"];
    let pts =
        |v: &[f64]| -> Vec<(f64, f64)> { tr.t.iter().copied().zip(v.iter().copied()).collect() };
    // the wide (underlay) lines first, the thin ones on top
    let mut shown: Vec<_> = tr.compensated.iter().collect();
    shown.sort_by_key(|c| c.method != MethodKind::Lm);
    let panels = (0..3)
        .map(|a| {
            let mut p = Panel {
                title: format!("{} axis", axes[a]),
                x_label: "time (s)".into(),
                y_label: format!("rate about {} (deg/s)", axes[a]),
                ..Default::default()
            };
            p.series
                .push(Series::line("raw gyro", colors::RAW, pts(&tr.raw[a])).with_width(1));
            for c in &shown {
                p.series.push(
                    common::method_series(
                        c.method,
                        &format!("compensated, {}", c.label),
                        pts(&c.rates[a]),
                        Style::Line,
                    )
                    .with_width(if c.method == MethodKind::Lm { 4 } else { 1 }),
                );
            }
            p.series.push(
                Series::line("true rate", colors::TRUTH, pts(&tr.truth[a]))
                    .with_style(Style::Dashed),
            );
            p
        })
        .collect();
    let mut fig = Figure::new(
        &format!(
            "Figure 2: turntable gyro axes, first {:.0} s: raw, compensated, true",
            o.config.window_s
        ),
        panels,
    )
    .with_shared_legend();
    fig.row_height = 310;
    fig
}
