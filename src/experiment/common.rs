//! What the experiments share: labels and colours of the methods, the convergence
//! figure, statistics rows, and the metadata every report records.

use super::runs::MethodRuns;
use crate::calibrate::{Identifiability, MethodKind};
use crate::report::figure::{colors, LegendPos, Panel, Series, Style};
use crate::report::{self, Figure, Machine};
use crate::stats::{rank_sum, summary, RankSum, Summary};

/// Where and when a report was made.
#[derive(Clone, Debug)]
pub struct Meta {
    /// The machine.
    pub machine: Machine,
    /// Date and time (UTC).
    pub date: String,
    /// The command line that produced it.
    pub command: String,
}

impl Meta {
    /// This machine, now, and the command line of this process.
    pub fn now() -> Self {
        let args: Vec<String> = std::env::args().collect();
        let mut command = args.join(" ");
        if let Some(first) = args.first() {
            if let Some(name) = std::path::Path::new(first).file_name() {
                command = std::iter::once(name.to_string_lossy().to_string())
                    .chain(args[1..].iter().cloned())
                    .collect::<Vec<_>>()
                    .join(" ");
            }
        }
        Self {
            machine: report::machine(),
            date: report::now_utc(),
            command,
        }
    }

    /// JSON of the metadata.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "date": self.date,
            "command": self.command,
            "machine": self.machine,
            "gyrocomp_version": env!("CARGO_PKG_VERSION"),
        })
    }
}

/// The method's name in tables and legends.
pub fn label(m: MethodKind) -> &'static str {
    m.label()
}

/// The method's colour in figures.
pub fn color(m: MethodKind) -> (u8, u8, u8) {
    match m {
        MethodKind::Pso => colors::PSO,
        MethodKind::Moa => colors::MOA,
        MethodKind::Imoa => colors::IMOA,
        MethodKind::Lm => colors::LM,
        MethodKind::ImoaLm => colors::IMOA_LM,
    }
}

/// Summary of `f(run)` over a method's runs.
pub fn over_runs(mr: &MethodRuns, f: impl Fn(usize) -> f64) -> Summary {
    let v: Vec<f64> = (0..mr.runs.len()).map(f).collect();
    summary(&v)
}

/// Rank-sum of IMOA's values against another method's (None for one-run methods).
pub fn vs_imoa(imoa: &[f64], other: &[f64]) -> Option<RankSum> {
    if imoa.len() < 2 || other.len() < 2 {
        return None;
    }
    rank_sum(imoa, other)
}

/// `mean ± std`, with best and worst in brackets when there are several runs.
pub fn stat_cell(s: &Summary, prec: usize) -> String {
    report::pm(s.mean, s.std, s.n, prec)
}

/// `best / worst` cell (empty for one run).
pub fn range_cell(s: &Summary, prec: usize) -> String {
    if s.n <= 1 {
        String::new()
    } else {
        format!("{:.prec$} / {:.prec$}", s.best, s.worst)
    }
}

/// JSON of a summary.
pub fn summary_json(s: &Summary) -> serde_json::Value {
    serde_json::to_value(s).unwrap_or(serde_json::Value::Null)
}

/// Convergence: best objective (deg, log axis) vs iteration and vs evaluations; the
/// median over runs with the min-max band for the metaheuristics, the final value of the
/// LM methods as dashed lines.
pub fn convergence_figure(title: &str, all: &[MethodRuns]) -> Figure {
    let mut by_iter = Panel {
        title: "vs iteration".into(),
        x_label: "iteration".into(),
        y_label: "best objective J (deg)".into(),
        log_y: true,
        ..Default::default()
    };
    let mut by_eval = Panel {
        title: "vs objective evaluations".into(),
        x_label: "objective evaluations".into(),
        y_label: "best objective J (deg)".into(),
        log_y: true,
        ..Default::default()
    };
    let mut max_iter: f64 = 1.0;
    let mut max_eval: f64 = 1.0;
    let mut finals = Vec::new();
    for mr in all {
        let m = mr.method;
        match m {
            MethodKind::Pso | MethodKind::Moa | MethodKind::Imoa => {
                let len = mr.runs.iter().map(|c| c.history.len()).min().unwrap_or(0);
                if len == 0 {
                    continue;
                }
                let mut med_i = Vec::with_capacity(len);
                let mut band_i = Vec::with_capacity(len);
                let mut med_e = Vec::with_capacity(len);
                let mut band_e = Vec::with_capacity(len);
                for k in 0..len {
                    let f: Vec<f64> = mr
                        .runs
                        .iter()
                        .map(|c| c.history[k].best_f.to_degrees())
                        .collect();
                    let e: Vec<f64> = mr.runs.iter().map(|c| c.history[k].evals as f64).collect();
                    let s = summary(&f);
                    let it = mr.runs[0].history[k].iter as f64;
                    let ev = summary(&e).median;
                    med_i.push((it, s.median));
                    band_i.push((it, s.best, s.worst));
                    med_e.push((ev, s.median));
                    band_e.push((ev, s.best, s.worst));
                    max_iter = max_iter.max(it);
                    max_eval = max_eval.max(ev);
                }
                let name = if mr.runs.len() > 1 {
                    format!(
                        "{} (median, band: min-max of {} runs)",
                        label(m),
                        mr.runs.len()
                    )
                } else {
                    label(m).to_string()
                };
                let mut si = Series::line(&name, color(m), med_i);
                let mut se = Series::line(&name, color(m), med_e);
                if mr.runs.len() > 1 {
                    si = si.with_band(band_i);
                    se = se.with_band(band_e);
                }
                by_iter.series.push(si);
                by_eval.series.push(se);
            }
            MethodKind::Lm | MethodKind::ImoaLm => {
                let f: Vec<f64> = mr.runs.iter().map(|c| c.objective.to_degrees()).collect();
                let e: Vec<f64> = mr.runs.iter().map(|c| c.evaluations as f64).collect();
                if !f.is_empty() {
                    finals.push((m, summary(&f).median, summary(&e).median));
                }
            }
        }
    }
    for (m, f, e) in finals {
        let name = if m == MethodKind::Lm {
            format!("LM final ({e:.0} residual evaluations)")
        } else {
            "IMOA+LM final (median)".to_string()
        };
        let w = if m == MethodKind::Lm { 4 } else { 2 };
        by_iter.series.push(
            Series::line(&name, color(m), vec![(0.0, f), (max_iter, f)])
                .with_style(Style::Dashed)
                .with_width(w),
        );
        by_eval.series.push(
            Series::line(&name, color(m), vec![(0.0, f), (max_eval.max(e), f)])
                .with_style(Style::Dashed)
                .with_width(w),
        );
    }
    by_iter.legend = LegendPos::UpperRight;
    by_eval.legend = LegendPos::UpperRight;
    let mut fig = Figure::new(title, vec![by_iter, by_eval]);
    fig.row_height = 420;
    fig
}

/// A markdown image line with the PNG, linking the SVG.
pub fn embed(alt: &str, stem: &str) -> String {
    format!("![{alt}]({stem}.svg)\n\n(PNG: [{stem}.png]({stem}.png))\n\n")
}

/// The identifiability reported by the first run of method `m`, if it ran.
pub fn identifiability_of(all: &[MethodRuns], m: MethodKind) -> Option<Identifiability> {
    all.iter()
        .find(|x| x.method == m)
        .and_then(|x| x.runs.first())
        .map(|c| c.identifiability.clone())
}

/// Singular values as a short comma-separated list.
pub fn sv_list(sv: &[f64]) -> String {
    sv.iter()
        .map(|s| format!("{s:.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The headline identifiability and its explanation, as markdown: LM's calibration when
/// LM ran (Q with the nuisance unknowns projected out: what the log determines about the
/// gyro alone), and the view of the metaheuristics (Q alone, at IMOA's estimate).
/// Returns (headline count, text).
pub fn identifiability_text(all: &[MethodRuns]) -> (usize, String) {
    let lm = identifiability_of(all, MethodKind::Lm);
    let meta = identifiability_of(all, MethodKind::Imoa)
        .or_else(|| identifiability_of(all, MethodKind::Pso));
    let poorly = |i: &Identifiability| {
        if i.poorly_determined.is_empty() {
            "none singly".to_string()
        } else {
            i.poorly_determined.join(", ")
        }
    };
    let mut s = String::new();
    let head = lm.clone().or_else(|| meta.clone());
    let n = head.as_ref().map(|i| i.identifiable).unwrap_or(0);
    if let Some(l) = &lm {
        s.push_str(&format!(
            "**This log determines {} of the 12 parameter directions** (LM's calibration: \
             singular values of the scaled residual Jacobian at its estimate{}; a direction \
             counts when its standard error from the log's residual noise is at most {} of \
             the box half-width: {}; not determined: {}).",
            l.identifiable,
            if l.with_nuisance {
                ", with its nuisance unknowns (the initial roll and pitch; with \
                 `--lm-reference-offset` also a body-frame offset of the reference, i.e. an \
                 accelerometer bias) projected out"
            } else {
                ""
            },
            l.se_limit,
            sv_list(&l.singular_values),
            poorly(l),
        ));
    }
    if let Some(i) = &meta {
        s.push_str(&format!(
            " {} (Q alone, as the metaheuristics see it, at IMOA's estimate): {} of 12 \
             (singular values {}; poorly determined: {}).",
            if lm.is_some() {
                "Without the nuisance unknowns"
            } else {
                "**Identifiable directions**"
            },
            i.identifiable,
            sv_list(&i.singular_values),
            poorly(i),
        ));
        if let Some(l) = lm.as_ref().filter(|l| l.with_nuisance) {
            let (a, b) = (
                i.singular_values.first().copied().unwrap_or(0.0),
                l.singular_values.first().copied().unwrap_or(0.0),
            );
            if b < 0.1 * a {
                s.push_str(&format!(
                    " With the nuisance unknowns free, the largest singular value drops from \
                     {a:.2e} to {b:.2e}: the strongest gyro directions of this log look \
                     exactly like an attitude or accelerometer error and cannot be credited to \
                     the gyro (the count is relative to the largest remaining value, so weak \
                     directions then pass the threshold)."
                ));
            } else {
                s.push_str(&format!(
                    " The strongest directions survive the nuisance unknowns (largest singular \
                     value {a:.2e} without, {b:.2e} with them)."
                ));
            }
        }
    }
    (n, s)
}

/// How the rank-sum p-values of `runs` runs per method are computed, in words.
pub fn rank_sum_method(runs: usize) -> &'static str {
    if runs < 8 {
        "exact permutation distribution, fewer than 8 runs"
    } else {
        "normal approximation with tie correction"
    }
}
