//! The real-log experiment's report: the models against the known turns and poses,
//! the turns against gravity, the static poses, Figures 5 and 6, `report.md` and
//! `summary.json`.

use super::{
    is_turn, turn_axis, ModelRow, Outcome, RowSource, RATE_HZ, STATIC_TOL_DEG_S,
    STRICT_STATIC_TOL_DEG_S, STRICT_TURN_TOL, TURN_TOL,
};
use crate::experiment::common::{self, Meta};
use crate::figure::{colors, Marker, Panel, Series, Style};
use crate::{self as report, Figure, Table};
use gyrocomp::calibrate::MethodKind;
use gyrocomp::error::Result;
use gyrocomp::model::ErrorModel;
use gyrocomp::workflow::check::SelfCheck;
use std::fmt::Write;
use std::path::Path;

/// A model's look in Figure 6, the same in every panel: the raw gyro a grey dot, the
/// pipeline (the headline) a black diamond, LM a filled square, IMOA an open triangle
/// (each panel holds one eq. 5 variant, so the legend names the method alone).
fn row_series(r: &ModelRow, pts: Vec<(f64, f64)>, imoa_runs: usize) -> Series {
    let s = |name: &str| Series::line(name, colors::RAW, pts.clone()).with_style(Style::Points);
    match r.source {
        RowSource::Raw => s(&r.name).with_marker(Marker::Circle, 5),
        RowSource::Pipeline => Series {
            color: colors::TRUTH,
            ..s(&r.name).with_marker(Marker::Diamond, 6)
        },
        RowSource::Variant {
            method: MethodKind::Lm,
            ..
        } => Series {
            color: colors::LM,
            ..s("LM on the panel's eq. 5 variant").with_marker(Marker::Square, 5)
        },
        RowSource::Variant { .. } => Series {
            color: colors::IMOA,
            ..s(&format!(
                "IMOA on the panel's eq. 5 variant (best of {imoa_runs} runs)"
            ))
            .with_marker(Marker::Triangle, 6)
            .hollow()
        },
    }
}

/// The names of the turns, in log order.
fn turn_names(o: &Outcome) -> Vec<String> {
    o.sections
        .iter()
        .filter(|s| is_turn(s))
        .map(|s| s.name.clone())
        .collect()
}

/// The models against the known truth, as shown (markdown/text) and as data (CSV).
pub fn tables(o: &Outcome) -> (Table, Table) {
    let turns = turn_names(o);
    let mut headers = vec!["model".to_string(), "J (deg)".into()];
    for t in &turns {
        headers.push(format!("{t}: ∫ about its axis (deg)"));
    }
    headers.extend([
        "worst turn error".to_string(),
        "worst off-axis ∫ (deg)".into(),
        "worst static |mean rate| (deg/s)".into(),
        "turns within 1 %".into(),
        "static < 0.05 deg/s".into(),
    ]);
    let mut csv_headers = vec!["model".to_string(), "objective_deg".into()];
    for t in &turns {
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
    let mut table = Table::new(&headers);
    let mut csv = Table::new(&csv_headers);
    for r in &o.rows {
        table.push(shown_row(o, r));
        csv.push(csv_row(r));
    }
    (table, csv)
}

fn shown_row(o: &Outcome, r: &ModelRow) -> Vec<String> {
    let yes = |b: bool| if b { "yes" } else { "no" }.to_string();
    let j = r
        .calibration
        .as_ref()
        .map(|c| match r.source {
            RowSource::Pipeline => format!("{:.3} (pose-to-pose)", c.objective.to_degrees()),
            _ => format!("{:.3}", c.objective.to_degrees()),
        })
        .unwrap_or_else(|| {
            o.variants
                .iter()
                .map(|v| format!("{:.3} ({})", v.objective_raw_deg, v.name))
                .collect::<Vec<_>>()
                .join(", ")
        });
    let mut cells = vec![r.name.clone(), j];
    for (name, i) in &r.checks.turns {
        let a = o
            .sections
            .iter()
            .find(|s| &s.name == name)
            .and_then(turn_axis)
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
    cells
}

fn csv_row(r: &ModelRow) -> Vec<String> {
    let mut c = vec![
        r.name.clone(),
        r.calibration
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
    c
}

/// Each turn against gravity, raw and best compensated.
fn turns_table(o: &Outcome) -> Table {
    let mut t = Table::new(&[
        "turn",
        "samples (s)",
        "rotation axis vs gravity (deg)",
        "share about the vertical",
        "gravity in tool frame",
        "raw ∫ x, y, z (deg)",
        "best compensated ∫ x, y, z (deg)",
    ]);
    let best = o.best_row();
    let f3 = |v: &[f64; 3]| format!("{:+.1}, {:+.1}, {:+.1}", v[0], v[1], v[2]);
    for (k, (name, g)) in o.geometry.iter().enumerate() {
        let Some(s) = o.sections.iter().find(|s| &s.name == name) else {
            continue;
        };
        t.push([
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
            f3(&o.rows[0].checks.turns[k].1),
            f3(&best.checks.turns[k].1),
        ]);
    }
    t
}

/// Each static pose: its accelerometer and its mean rates, raw and best compensated.
fn static_table(o: &Outcome) -> Table {
    let mut t = Table::new(&[
        "pose",
        "samples",
        "mean specific force x, y, z (m/s²)",
        "|f| raw / corrected (m/s²)",
        "gravity direction error of the raw accelerometer (deg)",
        "raw mean rate x, y, z (deg/s)",
        "best compensated x, y, z (deg/s)",
    ]);
    let best = o.best_row();
    for (k, ((name, r), pose)) in o.rows[0].checks.statics.iter().zip(&o.poses).enumerate() {
        let Some(s) = o.sections.iter().find(|s| &s.name == name) else {
            continue;
        };
        let b = best.checks.statics[k].1;
        let f = pose.mean;
        let fc = pose
            .corrected_norm
            .map(|c| format!("{c:.3}"))
            .unwrap_or_else(|| "—".into());
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        t.push([
            name.clone(),
            format!("{}–{}", s.start, s.end),
            format!("{:+.3}, {:+.3}, {:+.3}", f[0], f[1], f[2]),
            format!("{norm:.3} / {fc}"),
            format!("{:.2}", pose.direction_error_deg),
            format!("{:+.4}, {:+.4}, {:+.4}", r[0], r[1], r[2]),
            format!("{:+.4}, {:+.4}, {:+.4}", b[0], b[1], b[2]),
        ]);
    }
    t
}

/// Write the report of `o` into `dir` (created if missing); returns the main table.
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

/// The report's figures with their file stems: Figure 5 (the log), Figure 6 (checks).
pub fn figures(o: &Outcome) -> Vec<(&'static str, Figure)> {
    vec![
        ("fig5_real_log", log_figure(o)),
        ("fig6_real_checks", checks_figure(o)),
    ]
}

/// `summary.json`: sections, variants, geometry, every model's checks and every run.
fn summary(o: &Outcome, meta: &Meta) -> serde_json::Value {
    let mut calibrations = Vec::new();
    for (v, all) in o.variants.iter().zip(&o.runs) {
        for mr in all.iter().filter(|mr| !mr.runs.is_empty()) {
            let c = &mr.runs[mr.best_run()];
            calibrations.push(serde_json::json!({
                "variant": v.name,
                "method": mr.method.name(),
                "best_run_seed": c.seed,
                "runs": mr.runs.iter().map(|c| serde_json::json!({
                    "seed": c.seed, "objective_deg": c.objective.to_degrees(),
                    "evaluations": c.evaluations, "elapsed_s": c.elapsed_s,
                })).collect::<Vec<_>>(),
                "params": gyrocomp::workflow::ParamsFile::of_calibration(c).to_value(),
            }));
        }
    }
    serde_json::json!({
        "experiment": "real",
        "meta": meta.to_json(),
        "data": o.config.data.display().to_string(),
        "samples": o.samples,
        "rate_hz": RATE_HZ,
        "sections": o.sections,
        "accel_fit": o.accel,
        "prepare_warnings": o.prepare_warnings,
        "pipeline": gyrocomp::workflow::ParamsFile::of_real(&o.pipeline).to_value(),
        "settings": o.config.settings.to_json(),
        "objectives": o.variants.iter().map(|v| serde_json::json!({
            "variant": v.name, "epochs": v.epochs, "objective_raw_deg": v.objective_raw_deg})).collect::<Vec<_>>(),
        "turn_geometry": o.geometry.iter().map(|(n, g)| serde_json::json!({"turn": n, "geometry": g})).collect::<Vec<_>>(),
        "models": o.rows.iter().map(|r| serde_json::json!({
            "name": r.name, "source": r.source, "checks": r.checks,
            "turns_ok": r.checks.turns_ok(), "statics_ok": r.checks.statics_ok(),
            "objective_deg": r.calibration.as_ref().map(|c| c.objective.to_degrees()),
            "identifiable": r.calibration.as_ref().map(|c| c.identifiability.identifiable),
        })).collect::<Vec<_>>(),
        "calibrations": calibrations,
        "elapsed_s": o.elapsed_s,
    })
}

/// The self-check of the pipeline: every family on the held-out data.
fn self_check_table(c: &SelfCheck) -> Table {
    let mut t = Table::new(&[
        "family",
        "held-out transition RMS (deg)",
        "held-out worst static |mean rate| (deg/s)",
        "held-out RMS angle (deg)",
        "within 1 s.e. of the best",
        "log-likelihood (all data)",
        "verdict",
    ]);
    for f in &c.scores {
        let verdict = match (f.family == c.chosen, f.family == c.best) {
            (true, true) => "chosen; best held-out",
            (true, false) => "chosen",
            (false, true) => "best held-out",
            (false, false) => "",
        };
        t.push([
            f.family.name().to_string(),
            format!("{:.3}", f.transition_rms_deg),
            format!("{:.4}", f.max_static_deg_s),
            format!("{:.3}", f.held_out_rms_deg),
            if f.within_one_se { "yes" } else { "no" }.to_string(),
            format!("{:.1}", f.log_lik),
            verdict.to_string(),
        ]);
    }
    t
}

/// The model of a calibration in one line: scales, bias, g-sensitivity.
fn model_line(m: &ErrorModel) -> String {
    let b = m.bias.map(f64::to_degrees);
    let g = match &m.g_sens {
        Some(g) => format!(
            "G up to {:.4} deg/s per g",
            g.iter().fold(0.0f64, |a, v| a.max(v.abs())).to_degrees()
        ),
        None => "no g-sensitivity".to_string(),
    };
    format!(
        "scale factors (diagonal of P) {:.5}, {:.5}, {:.5}; largest cross-axis term {:.5}; \
         bias {:+.4}, {:+.4}, {:+.4} deg/s; {g}",
        m.p[(0, 0)],
        m.p[(1, 1)],
        m.p[(2, 2)],
        (0..3)
            .flat_map(|r| (0..3).filter(move |&c| c != r).map(move |c| (r, c)))
            .fold(0.0f64, |a, rc| a.max(m.p[rc].abs())),
        b.x,
        b.y,
        b.z,
    )
}

/// The section on `gyrocomp calibrate` with its defaults: objective, family and why, the
/// self-check, the checks against the targets, the warnings, the wall time.
fn pipeline_section(o: &Outcome) -> String {
    let r = &o.pipeline;
    let mut s = format!(
        "### `gyrocomp calibrate` with its defaults\n\n\
         What `gyrocomp calibrate --sections sections.json` does on this log with every other \
         option at its default (`workflow::calibrate_logs`, `PipelineOptions::default()` with \
         the sections): the session step (clock, statics, the accelerometer fit described \
         below), then the objective the log supports.\n\n\
         - Objective: {}.\n",
        r.objective_reason
    );
    if let Some(p) = &r.poses {
        let global = match &p.global {
            None => "not needed".to_string(),
            Some(g) if g.kept => format!("ran ({}) and was kept", g.calibration.method.label()),
            Some(g) => format!(
                "ran ({}), LM from the start was better",
                g.calibration.method.label()
            ),
        };
        let _ = writeln!(
            s,
            "- Model family: **{}**. {}.\n\
             - Stages: the start (P = I, bias from the static poses) leaves the transitions at \
             {:.1} times their noise floor; the global stage {global}; the final fit at {:.2}{}.",
            p.family.name(),
            p.family_reason.trim_end_matches('.'),
            p.start_chi,
            p.transition_chi,
            if p.far {
                " (far above the noise floor)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(s, "- Model: {}.", model_line(&r.calibration.model));
    if let Some(row) = o.pipeline_row() {
        let c = &row.checks;
        let _ = writeln!(
            s,
            "- Against the known truth: worst turn error {:.3} % (target {:.2} %), worst static \
             |mean rate| {:.4} deg/s (target {} deg/s), worst off-axis ∫ {:.1} deg: the \
             pipeline's targets are {}.",
            100.0 * c.worst_turn_rel,
            100.0 * STRICT_TURN_TOL,
            c.worst_static_deg_s,
            STRICT_STATIC_TOL_DEG_S,
            c.worst_off_axis_deg,
            if c.strict_ok() { "met" } else { "not met" }
        );
        s.push_str(
            "- These checks are in-sample for this row: the pose-to-pose objective has each \
             static section's mean rate and each known turn's 360 deg among its residuals \
             (the eq. 5 rows never see the turn angles). What the calibration is worth on \
             data it did not fit is the self-check below.\n",
        );
    }
    let _ = writeln!(s, "- Wall time: {:.2} s.", r.elapsed_s);
    if r.warnings.is_empty() {
        s.push_str("- Warnings: none.\n");
    } else {
        s.push_str("- Warnings:\n");
        for w in &r.warnings {
            let _ = writeln!(s, "  - {w}");
        }
    }
    if let Some(c) = r.poses.as_ref().and_then(|p| p.check.as_ref()) {
        let _ = write!(
            s,
            "\nThe self-check, each family fitted without the items it is scored on: {}; \
             {} held-out items.\n\n{}\n",
            c.split,
            c.held_out_items,
            self_check_table(c).to_markdown()
        );
        let _ = writeln!(s, "- Chosen: {}.", c.reason);
        for t in &c.lr_tests {
            let _ = writeln!(
                s,
                "- Likelihood-ratio test {} → {}: p = {:.3e}{}.",
                t.from.name(),
                t.to.name(),
                t.p_value,
                if t.admissible {
                    ""
                } else {
                    " (not admissible: the larger family scores worse held out, or its fit is far above its noise floor)"
                }
            );
        }
    }
    s.push('\n');
    s
}

/// The report's setup section.
fn setup(o: &Outcome) -> String {
    let cfg = &o.config;
    let s = &cfg.settings;
    let accel = match &o.accel {
        Some(a) => format!(
            "calibrated by the session module from the {} static sections ({} parameters)",
            a.poses, a.parameters
        ),
        None => "not calibrated (the static sections do not determine it)".to_string(),
    };
    format!(
        "## Setup\n\n\
         - Log: `{}` ({} samples at {RATE_HZ} Hz, {:.1} s; gyro read as deg/s), sections \
         from `sections.json` (the session module's parser): {}\n\
         - Accelerometer: {accel}\n\
         - Headline: `gyrocomp calibrate` with its defaults on the log and its sections \
         (the pipeline, section below)\n\
         - Comparison, the paper's method: eq. 5 with docs/design.md §5 defaults ({} epochs \
         at 10 Hz over the whole log), and the same with `--static-only` (quasi-static \
         epochs only: {} epochs), each on the raw and on the calibrated accelerometer. The \
         log is moved by hand, so the 1 s low-pass accelerometer is not pure gravity while \
         it turns.\n\
         - LM once per objective; IMOA with {} seed(s) per objective (seeds {}..{}), the run \
         with the lowest objective reported, pop {}, {} iterations\n\
         - Targets: every turn within {:.0} % of 360 deg about its axis; every static mean \
         rate under {} deg/s (Earth rate, ~0.004 deg/s, is left in); the pipeline's own \
         targets are {:.2} % and {} deg/s\n\n",
        cfg.data.join("session.csv").display(),
        o.samples,
        o.duration_s,
        o.sections
            .iter()
            .map(|s| format!("{} [{}, {})", s.name, s.start, s.end))
            .collect::<Vec<_>>()
            .join(", "),
        o.variants.first().map(|v| v.epochs).unwrap_or(0),
        o.variants.get(1).map(|v| v.epochs).unwrap_or(0),
        s.runs,
        s.first_seed,
        s.first_seed + s.runs as u64 - 1,
        s.methods.pop(),
        s.iters(),
        100.0 * TURN_TOL,
        STATIC_TOL_DEG_S,
        100.0 * STRICT_TURN_TOL,
        STRICT_STATIC_TOL_DEG_S,
    )
}

/// One clause for the demo's opening: what the real-log calibration achieved.
pub fn headline(o: &Outcome) -> String {
    let raw = &o.rows[0].checks;
    let held = o.pipeline.poses.as_ref().and_then(|p| {
        let c = p.check.as_ref()?;
        c.scores.iter().find(|f| f.family == c.chosen)
    });
    match (o.pipeline_row(), held) {
        (Some(row), Some(h)) => format!(
            "on the real hand-held log, `gyrocomp calibrate` leaves at most {:.4} deg/s at rest \
             (raw {:.3} deg/s) and, on items it did not fit, carries gravity from pose to pose \
             to {:.2} deg RMS",
            row.checks.worst_static_deg_s, raw.worst_static_deg_s, h.transition_rms_deg
        ),
        _ => {
            let b = o.best_row();
            format!(
                "on the real hand-held log, the best model ({}) leaves at most {:.4} deg/s at \
                 rest (raw {:.3} deg/s) and its worst turn {:.2} % off (raw {:.2} %)",
                b.name,
                b.checks.worst_static_deg_s,
                raw.worst_static_deg_s,
                100.0 * b.checks.worst_turn_rel,
                100.0 * raw.worst_turn_rel
            )
        }
    }
}

/// The report's opening, in words: what was calibrated, how well, what to trust.
pub fn in_short(o: &Outcome) -> String {
    let turns = o.sections.iter().filter(|s| is_turn(s)).count();
    let mut s = format!(
        "**In short.** The gyro of a real consumer IMU was calibrated from a {:.0} s \
         hand-held log (imucal's Ferraris session at {RATE_HZ} Hz: {} static poses and {} \
         full turns whose angles are known). ",
        o.duration_s,
        o.sections.len() - turns,
        turns,
    );
    let raw = &o.rows[0].checks;
    if let Some(row) = o.pipeline_row() {
        s.push_str(&pipeline_in_short(o, raw, &row.checks));
    }
    let eq5: Vec<&ModelRow> = eq5(&o.rows).collect();
    let both = eq5
        .iter()
        .filter(|r| r.checks.turns_ok() && r.checks.statics_ok())
        .count();
    let vertical: Vec<&str> = o
        .geometry
        .iter()
        .filter(|(_, g)| g.axis_gravity_deg < 30.0)
        .map(|(n, _)| n.as_str())
        .collect();
    let _ = write!(
        s,
        "The paper's gravity-only objective (eq. 5, with LM and IMOA on {} variants) meets \
         both targets (every turn within 1 % of 360 deg, every pose under {} deg/s) in {both} \
         of its {} models",
        o.variants.len(),
        STATIC_TOL_DEG_S,
        eq5.len(),
    );
    if !vertical.is_empty() {
        let _ = write!(
            s,
            ": the turns {} are about near-vertical axes, and gravity does not see a rotation \
             about itself, so eq. 5 learns those axes' scale factors only from the pose \
             changes, through an accelerometer that is itself off",
            vertical.join(", ")
        );
    }
    s.push_str(". ");
    let _ = write!(
        s,
        "What to trust: {}{}.",
        if o.pipeline_row().is_some() {
            "the `gyrocomp calibrate` calibration, for this sensor in this session, to about \
             its self-check's held-out numbers (its warnings, below, say what it cannot check)"
        } else {
            "the compensated rates at rest"
        },
        if vertical.is_empty() {
            ""
        } else {
            "; not eq. 5's scale factors from a log like this one"
        }
    );
    s
}

/// The opening's sentences on `gyrocomp calibrate`: its checks against the truth (in
/// sample) and its self-check (held out).
fn pipeline_in_short(o: &Outcome, raw: &super::Checks, cal: &super::Checks) -> String {
    let r = &o.pipeline;
    let family = r
        .poses
        .as_ref()
        .map(|p| format!(", fitting the model family {},", p.family.name()))
        .unwrap_or_default();
    let mut s = format!(
        "`gyrocomp calibrate` with its defaults{family} brings the largest rate at rest from \
         {:.3} deg/s (raw) to {:.4} deg/s and the worst turn from {:.2} % to {:.3} % off its \
         known angle; both are in-sample (the fit uses those poses and turns)",
        raw.worst_static_deg_s,
        cal.worst_static_deg_s,
        100.0 * raw.worst_turn_rel,
        100.0 * cal.worst_turn_rel,
    );
    let poses = r.poses.as_ref();
    let held = poses.and_then(|p| {
        let c = p.check.as_ref()?;
        c.scores.iter().find(|f| f.family == c.chosen)
    });
    if let Some(h) = held {
        let _ = write!(
            s,
            ", so judge it by its self-check on items it did not fit: gravity carried from \
             pose to pose to {:.2} deg RMS, at most {:.4} deg/s left at rest",
            h.transition_rms_deg, h.max_static_deg_s
        );
    }
    s.push_str(". ");
    if let Some(p) = poses.filter(|p| p.far) {
        let _ = write!(
            s,
            "After the fit the poses still disagree by {:.0} times their noise: the log has \
             errors this model does not describe (an accelerometer misalignment, motion at the \
             pose edges). ",
            p.transition_chi
        );
    }
    if let Some(a) = &o.accel {
        let worst = o
            .poses
            .iter()
            .map(|p| p.direction_error_deg)
            .fold(0.0f64, f64::max);
        let _ = write!(
            s,
            "The accelerometer, the reference, is itself off by up to {worst:.1} deg; it was \
             calibrated first from the {} poses ({} parameters). ",
            a.poses, a.parameters
        );
    }
    s
}

/// `report.md`.
fn markdown(o: &Outcome, table: &Table, meta: &Meta) -> String {
    let mut md = report::header(
        "Experiment 3: the real hand-held log (imucal Ferraris session)",
        &in_short(o),
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    md.push_str(&setup(o));
    let _ = write!(
        md,
        "## Results\n\n{}\n\
         J: each model's own objective (the raw row gives J of the nominal model under each \
         eq. 5 variant; the pipeline's is its pose-to-pose objective). Turn error: \
         |(|∫| - 360)| / 360 about the turn's axis{}. Every model is checked on the log with \
         the accelerometer calibrated (a g-sensitivity compensated with it).\n\n",
        table.to_markdown(),
        if o.rows.iter().any(|r| r.spread.is_some()) {
            "; for IMOA also mean ± std over its runs"
        } else {
            ""
        }
    );
    md.push_str(&pipeline_section(o));
    let _ = write!(
        md,
        "### The turns against gravity\n\n{}\n\
         Best compensated = `{}` (smallest worst turn error + worst static rate{}).\n\n",
        turns_table(o).to_markdown(),
        o.best_row().name,
        if o.best_row().source == RowSource::Pipeline {
            "; for this row the turns and statics are in-sample, see above"
        } else {
            ""
        }
    );
    let _ = write!(
        md,
        "### Static poses\n\n{}\n",
        static_table(o).to_markdown()
    );
    md.push_str("### What gravity can and cannot reach\n\n");
    md.push_str(&explain(o));
    md.push_str("\n## Figures\n\n");
    md.push_str(&common::embed("Figure 5: the real log", "fig5_real_log"));
    md.push_str(&common::embed(
        "Figure 6: turn and static checks",
        "fig6_real_checks",
    ));
    md.push_str("Outputs: `table.csv`, `summary.json` (with every model's params), figures as SVG and PNG.\n");
    md
}

/// The rows of the paper's eq. 5 variants.
fn eq5(rows: &[ModelRow]) -> impl Iterator<Item = &ModelRow> {
    rows.iter()
        .filter(|r| matches!(r.source, RowSource::Variant { .. }))
}

/// The compensated models (not the raw row) that pass a check, in words.
fn reached_by(rows: &[ModelRow], pass: &dyn Fn(&ModelRow) -> bool) -> String {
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
}

/// What the session module's accelerometer fit gave, and why the "accel. corrected"
/// rows exist.
fn accel_bullet(o: &Outcome) -> String {
    let warned: Vec<&str> = o
        .prepare_warnings
        .iter()
        .filter(|w| w.starts_with("accel:"))
        .map(|w| w.trim_start_matches("accel:").trim())
        .collect();
    let warn = if warned.is_empty() {
        String::new()
    } else {
        format!(" The fit warns: {}.", warned.join("; "))
    };
    let Some(a) = &o.accel else {
        return format!(
            "- The session module could not calibrate the accelerometer from the static \
             sections, so the \"accel. corrected\" variants are left out and every model is \
             checked on the raw accelerometer.{warn}\n"
        );
    };
    let m = &a.model;
    let (b, k, t) = (m.bias(), m.scale(), m.misalignment().map(f64::to_degrees));
    let mut values = format!("biases ({:+.3}, {:+.3}, {:+.3}) m/s²", b[0], b[1], b[2]);
    if a.parameters >= 6 {
        let _ = write!(
            values,
            ", scales K ({:.4}, {:.4}, {:.4}) (they multiply: 1 / the per-axis gain)",
            k[0], k[1], k[2]
        );
    }
    if a.parameters >= 9 {
        let _ = write!(
            values,
            ", misalignments t10, t20, t21 ({:+.3}, {:+.3}, {:+.3}) deg",
            t[0], t[1], t[2]
        );
    }
    let what = match a.parameters {
        9 => "all 9 parameters (biases, scales and the three misalignments of T)".to_string(),
        6 => "6 parameters, a fallback from 9 (biases and scales; T = I, the poses do not \
              determine the misalignments)"
            .to_string(),
        n => format!(
            "{n} parameters, a fallback from 9 (the biases only; T = K = I, the poses do not \
             determine the scales)"
        ),
    };
    let how = if a.uses_directions {
        "each pose against its known up direction, `x_p` reading +g on x and so on, and \
         against |a| = g"
    } else {
        "|a| = g in each pose"
    };
    let worst = o
        .poses
        .iter()
        .map(|p| p.direction_error_deg)
        .fold(0.0f64, f64::max);
    let ms2 = |v: f64| {
        if v < 5e-5 {
            "< 0.0001".to_string()
        } else {
            format!("{v:.4}")
        }
    };
    let vector = a
        .vector_after
        .map(|v| {
            format!(
                ", and |a_cal - g u| (the known up direction u) up to {} m/s²",
                ms2(v.max_m_s2)
            )
        })
        .unwrap_or_default();
    format!(
        "- The reference itself is off: this accelerometer is not calibrated. The session \
         module (`session::prepare` with the sections: the accelerometer step `gyrocomp \
         calibrate` runs too) fits `a_cal = T K (a_raw - b)` to the {} static sections, \
         {how}, with {what}: {values}. Over the poses ||a| - g| goes from up to {} m/s² raw \
         to {} m/s² calibrated{vector}; the raw accelerometer's gravity direction is up to \
         {worst:.2} deg off the calibrated one (table above).{warn} The gyro fit has to \
         explain those direction errors with gyro parameters, which corrupts them: the \
         \"accel. corrected\" rows repeat the eq. 5 calibration on the log with this \
         calibration applied, and every model is checked on that log (which matters only \
         for a model with a g-sensitivity).\n",
        a.poses,
        ms2(a.norm_before.max_m_s2),
        ms2(a.norm_after.max_m_s2),
    )
}

/// The paragraph on which targets gravity can reach, from the numbers.
fn explain(o: &Outcome) -> String {
    let rows = &o.rows;
    let mut s = String::new();
    s.push_str(&accel_bullet(o));
    let _ = writeln!(
        s,
        "- Static target ({} deg/s): {}.",
        STATIC_TOL_DEG_S,
        reached_by(rows, &|r| r.checks.statics_ok())
    );
    let _ = writeln!(
        s,
        "- Turn target (1 % of 360 deg): {}.",
        reached_by(rows, &|r| r.checks.turns_ok())
    );
    for (name, g) in &o.geometry {
        let _ = writeln!(
            s,
            "- {name}: the rotation axis is {:.1} deg from the gravity line on average \
             ({:.0} % of the turn's rate is about the vertical). {}",
            g.axis_gravity_deg,
            100.0 * g.vertical_fraction,
            if g.axis_gravity_deg < 30.0 {
                "This turn is about a near-vertical axis: it hardly moves gravity in the tool \
                 frame, so eq. 5 cannot see its angle, and the scale factor of this axis is \
                 not checked by it."
            } else if g.axis_gravity_deg > 60.0 {
                "This turn is about a near-horizontal axis: gravity sweeps through the tool \
                 frame, so eq. 5 sees the turn angle and the axis' scale factor."
            } else {
                "This turn is partly visible to gravity."
            }
        );
    }
    s.push_str(&vertical_turns(o));
    let raw_off = rows[0].checks.worst_off_axis_deg;
    let best_off = eq5(rows)
        .map(|r| r.checks.worst_off_axis_deg)
        .fold(f64::INFINITY, f64::min);
    if best_off > raw_off {
        let _ = writeln!(
            s,
            "- No eq. 5 model improves the off-axis integrals (truth 0; raw worst \
             {raw_off:.1} deg, best eq. 5 worst {best_off:.1} deg): the cross-couplings \
             between an axis turned about the vertical and the other two are the weakest \
             part of this fit.",
        );
    }
    let _ = writeln!(
        s,
        "- The hand-held turns also accelerate the tool: during a turn the accelerometer \
         reads gravity plus the hand's acceleration, which biases eq. 5's all-epochs \
         objective; the static-only objective avoids that but then relies on the attitude carried \
         through the turns by the gyro alone."
    );
    s
}

/// The bullet on turns about a near-vertical axis (none when there are none).
fn vertical_turns(o: &Outcome) -> String {
    let rows = &o.rows;
    let names: Vec<&str> = o
        .geometry
        .iter()
        .filter(|(_, g)| g.axis_gravity_deg < 30.0)
        .map(|(n, _)| n.as_str())
        .collect();
    if names.is_empty() {
        return String::new();
    }
    let reached: Vec<&str> = eq5(rows)
        .filter(|r| r.checks.turns_ok())
        .map(|r| r.name.as_str())
        .collect();
    let tail = if reached.is_empty() {
        "Here that is not enough for eq. 5 to reach the 1 % target; a reference that sees \
         heading (the known 360 deg of each turn, a magnetometer, or a turntable rate) is \
         needed."
            .to_string()
    } else {
        let uncorrected: Vec<&ModelRow> = eq5(rows)
            .filter(|r| r.checks.turns_ok() && !r.corrected)
            .collect();
        let mut t = format!(
            "That is how {} reach the 1 % target on turns eq. 5 hardly sees. \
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
    };
    let pipeline = if o.pipeline_row().is_some() {
        " The pipeline does not rely on gravity for them: its pose-to-pose objective has \
         each known turn's 360 deg as a residual (the reference that sees heading), so its \
         turn check is in-sample."
    } else {
        ""
    };
    format!(
        "- The turns {} are about a near-vertical axis (that is how a Ferraris session \
         is recorded: each axis is turned while it points up), so gravity hardly sees their \
         angle: only their small off-vertical part informs eq. 5. Gravity can still \
         fix the scale factors through the pose changes between the static poses: those are \
         rotations of 90-180 deg about horizontal axes with a static, well-known attitude \
         before and after, which gravity does see. {tail}{pipeline}\n",
        names.join(", ")
    )
}

/// Figure 5: the real log's gyro and accelerometer with the sections marked.
fn log_figure(o: &Outcome) -> Figure {
    let l = &o.log;
    let names = ["x", "y", "z"];
    let mut p1 = Panel {
        title: "gyro (raw); shaded: the sections of sections.json".into(),
        x_label: "time (s)".into(),
        y_label: "rate (deg/s)".into(),
        spans: l.spans.clone(),
        ..Default::default()
    };
    let mut p2 = Panel {
        title: "accelerometer (raw)".into(),
        x_label: "time (s)".into(),
        y_label: "specific force (m/s²)".into(),
        spans: l.spans.clone(),
        ..Default::default()
    };
    let pts =
        |v: &[f64]| -> Vec<(f64, f64)> { l.t.iter().copied().zip(v.iter().copied()).collect() };
    for (a, (name, c)) in names.iter().zip(colors::AXES).enumerate() {
        p1.series
            .push(Series::line(name, c, pts(&l.gyro_deg_s[a])).with_width(1));
        p2.series
            .push(Series::line(name, c, pts(&l.accel[a])).with_width(1));
    }
    let mut fig = Figure::new(
        "Figure 5: the real hand-held log (imucal Ferraris session, 102.4 Hz)",
        vec![p1, p2],
    );
    fig.width = 1200;
    fig.row_height = 360;
    fig
}

/// Figure 6: each model's turn errors and static residual rates (log scales), one row
/// of panels per eq. 5 variant (its LM and IMOA beside the raw gyro and the pipeline),
/// with the targets as dashed lines; every row on the same y ranges.
fn checks_figure(o: &Outcome) -> Figure {
    let turns: Vec<_> = o.sections.iter().filter(|s| is_turn(s)).collect();
    let poses: Vec<_> = o.sections.iter().filter(|s| !is_turn(s)).collect();
    let ticks = |v: &[&gyrocomp::session::Section]| -> Vec<(f64, String)> {
        v.iter()
            .enumerate()
            .map(|(i, s)| (i as f64, s.name.clone()))
            .collect()
    };
    let (turn_floor, rate_floor) = (1e-3, 1e-4);
    let turn_errors = |r: &ModelRow| -> Vec<f64> {
        turns
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let a = turn_axis(s).unwrap_or(0);
                let angle = s.known_angle_deg().unwrap_or(f64::NAN);
                (r.checks.turns[k].1[a].abs() - angle).abs()
            })
            .collect()
    };
    let rates = |r: &ModelRow| -> Vec<f64> {
        let worst = |v: &[f64; 3]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        r.checks.statics.iter().map(|(_, v)| worst(v)).collect()
    };
    // one y range per check over every model, so that the rows compare by eye
    let range = |vals: Vec<f64>, floor: f64| {
        let (lo, hi) = vals
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, 0.0f64), |(l, h), &v| {
                (l.min(v.max(floor)), h.max(v))
            });
        (lo.min(hi) / 1.6, hi.max(lo) * 1.6)
    };
    let turn_range = range(o.rows.iter().flat_map(turn_errors).collect(), turn_floor);
    let rate_range = range(o.rows.iter().flat_map(rates).collect(), rate_floor);
    let imoa_runs = o.config.settings.runs;
    let mut panels = Vec::new();
    for (vi, v) in o.variants.iter().enumerate() {
        let shown: Vec<&ModelRow> = o
            .rows
            .iter()
            .filter(|r| match r.source {
                RowSource::Variant { variant, .. } => variant == vi,
                _ => true,
            })
            .collect();
        let n = shown.len() as f64;
        let off = |i: usize| (i as f64 - (n - 1.0) / 2.0) * 0.5 / n.max(1.0);
        let pts = |vals: Vec<f64>, i: usize| -> Vec<(f64, f64)> {
            vals.into_iter()
                .enumerate()
                .map(|(k, y)| (k as f64 + off(i), y))
                .collect()
        };
        let turn_pts: Vec<_> = (0..shown.len())
            .map(|i| pts(turn_errors(shown[i]), i))
            .collect();
        let rate_pts: Vec<_> = (0..shown.len()).map(|i| pts(rates(shown[i]), i)).collect();
        let mut p1 = checks_panel(
            &format!("{}: each turn, |∫ rate about its axis| - 360 deg", v.name),
            ("turn", "|turn error| (deg, log)"),
            ticks(&turns),
            [360.0 * TURN_TOL, 360.0 * STRICT_TURN_TOL],
            (turn_floor, "deg"),
            &turn_pts,
        );
        let mut p2 = checks_panel(
            &format!("{}: each static pose, largest |mean rate|", v.name),
            ("static pose", "|mean rate| (deg/s, log)"),
            ticks(&poses),
            [STATIC_TOL_DEG_S, STRICT_STATIC_TOL_DEG_S],
            (rate_floor, "deg/s"),
            &rate_pts,
        );
        p1.y_range = Some(turn_range);
        p2.y_range = Some(rate_range);
        for (i, r) in shown.iter().enumerate() {
            let clamp = |v: &[(f64, f64)], f: f64| v.iter().map(|&(x, y)| (x, y.max(f))).collect();
            p1.series
                .push(row_series(r, clamp(&turn_pts[i], turn_floor), imoa_runs));
            p2.series
                .push(row_series(r, clamp(&rate_pts[i], rate_floor), imoa_runs));
        }
        panels.push(p1);
        panels.push(p2);
    }
    let mut fig = Figure::new(
        "Figure 6: real log, raw vs compensated against the known truth, one row per eq. 5 \
         variant (lower is better)",
        panels,
    )
    .with_shared_legend();
    fig.cols = 2;
    fig.width = 1200;
    fig.row_height = 290;
    fig
}

/// A panel of Figure 6 without its models: categories, log y, the two targets (the
/// experiment's and the pipeline's, named alike in both panels so that the shared
/// legend shows each once); `floor` is where values under it are drawn (said in the
/// title when some are).
fn checks_panel(
    title: &str,
    (x_label, y_label): (&str, &str),
    ticks: Vec<(f64, String)>,
    [target, strict]: [f64; 2],
    (floor, unit): (f64, &str),
    pts: &[Vec<(f64, f64)>],
) -> Panel {
    let floored = pts.iter().flatten().any(|p| p.1 < floor);
    let xr = (-0.5, ticks.len() as f64 - 0.5);
    let mut p = Panel {
        title: if floored {
            format!("{title} (values under {floor} {unit} drawn at {floor})")
        } else {
            title.to_string()
        },
        x_label: x_label.into(),
        y_label: y_label.into(),
        log_y: true,
        x_range: Some(xr),
        x_ticks: Some(ticks),
        ..Default::default()
    };
    // the names come from the constants the lines are drawn at
    let names = [
        format!(
            "target: turns within {} % of 360 deg, rest under {} deg/s",
            TURN_TOL * 100.0,
            STATIC_TOL_DEG_S
        ),
        format!(
            "the pipeline's target: {} % and {} deg/s",
            STRICT_TURN_TOL * 100.0,
            STRICT_STATIC_TOL_DEG_S
        ),
    ];
    for (name, v, c) in [
        (&names[0], target, colors::TRUTH),
        (&names[1], strict, colors::RAW),
    ] {
        p.series.push(
            Series::line(name, c, vec![(xr.0, v), (xr.1, v)])
                .with_style(Style::Dashed)
                .with_width(2),
        );
    }
    p
}
