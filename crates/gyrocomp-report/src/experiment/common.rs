//! What the experiments share: labels and colours of the methods, the convergence
//! figure, statistics rows, and the metadata every report records.

use super::runs::MethodRuns;
use crate::figure::{colors, Marker, Panel, Series, Style};
use crate::{self as report, Figure, Machine};
use gyrocomp::calibrate::{Identifiability, MethodKind};
use gyrocomp::stats::{rank_sum, summary, RankSum, Summary};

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

/// A method's markers: (shape, radius px, open). LM's is a large open diamond and
/// IMOA+LM's a small dot, so that where IMOA+LM ends at LM's estimate (it often does)
/// both stay visible, the dot inside the diamond.
pub fn marker(m: MethodKind) -> (Marker, u32, bool) {
    match m {
        MethodKind::Pso => (Marker::Circle, 4, false),
        MethodKind::Moa => (Marker::Square, 4, false),
        MethodKind::Imoa => (Marker::Triangle, 5, false),
        MethodKind::Lm => (Marker::Diamond, 7, true),
        MethodKind::ImoaLm => (Marker::Circle, 3, false),
    }
}

/// A method's series in its colour and markers, drawn with `style` (markers only where
/// the style has them). LM's line is wide and translucent and IMOA+LM's dashed: when
/// IMOA+LM lands on LM's estimate, the dashed line shows on top of the wide one.
pub fn method_series(m: MethodKind, name: &str, points: Vec<(f64, f64)>, style: Style) -> Series {
    let (shape, size, hollow) = marker(m);
    let mut s = Series::line(name, color(m), points)
        .with_style(style)
        .with_marker(shape, size);
    if hollow {
        s = s.hollow();
    }
    match m {
        MethodKind::Lm => s.underlay(),
        MethodKind::ImoaLm if style == Style::LinePoints => s.with_style(Style::DashedPoints),
        MethodKind::ImoaLm if style == Style::Line => s.with_style(Style::Dashed),
        _ => s,
    }
}

/// Convergence: best objective (deg, log axis) vs iteration and vs evaluations (log
/// axis); the median over runs with the min-max band for the metaheuristics, the final
/// value of the LM methods as horizontal lines vs iteration, and vs evaluations as a
/// marker at the evaluations each took (LM's line from there on).
pub fn convergence_figure(title: &str, all: &[MethodRuns]) -> Figure {
    let mut by_iter = Panel {
        title: "vs iteration".into(),
        x_label: "iteration".into(),
        y_label: "best objective J (deg, log scale)".into(),
        log_y: true,
        ..Default::default()
    };
    let mut by_eval = Panel {
        title: "vs objective evaluations (log scale)".into(),
        x_label: "objective evaluations".into(),
        y_label: "best objective J (deg, log scale)".into(),
        log_x: true,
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
                let Some((si, se, it, ev)) = median_curves(mr) else {
                    continue;
                };
                max_iter = max_iter.max(it);
                max_eval = max_eval.max(ev);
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
        // the values in the names: the two lines often nearly coincide
        let name = if m == MethodKind::Lm {
            format!("LM final, J {f:.4} deg ({e:.0} residual evaluations)")
        } else {
            format!("IMOA+LM final, J {f:.4} deg (median over runs)")
        };
        by_iter.series.push(method_series(
            m,
            &name,
            vec![(0.0, f), (max_iter, f)],
            Style::Line,
        ));
        if m == MethodKind::Lm {
            by_eval.series.push(method_series(
                m,
                &name,
                vec![(e.max(1.0), f), (max_eval.max(e), f)],
                Style::Line,
            ));
        }
        // where each got there: its evaluation count (IMOA+LM's includes IMOA's search)
        by_eval.series.push(
            method_series(
                m,
                &format!("{} converged (at its evaluation count)", label(m)),
                vec![(e.max(1.0), f)],
                Style::Points,
            )
            .with_marker(marker(m).0, marker(m).1 + 2),
        );
    }
    let mut fig = Figure::new(title, vec![by_iter, by_eval]).with_shared_legend();
    fig.row_height = 400;
    fig
}

/// A metaheuristic's median best objective (with the min-max band over several runs)
/// vs iteration and vs evaluations, and the last iteration and evaluation count.
fn median_curves(mr: &MethodRuns) -> Option<(Series, Series, f64, f64)> {
    let m = mr.method;
    let len = mr.runs.iter().map(|c| c.history.len()).min().unwrap_or(0);
    if len == 0 {
        return None;
    }
    let (mut med_i, mut band_i, mut med_e, mut band_e) = (vec![], vec![], vec![], vec![]);
    let (mut max_iter, mut max_eval) = (0.0f64, 0.0f64);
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
            "{} (median; band: min-max of {} runs)",
            label(m),
            mr.runs.len()
        )
    } else {
        label(m).to_string()
    };
    let mut si = method_series(m, &name, med_i, Style::Line);
    let mut se = method_series(m, &name, med_e, Style::Line);
    if mr.runs.len() > 1 {
        si = si.with_band(band_i);
        se = se.with_band(band_e);
    }
    Some((si, se, max_iter, max_eval))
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

/// The identifiability the opening of a report speaks of: LM's calibration when LM ran,
/// else IMOA's, else PSO's.
pub fn headline_identifiability(all: &[MethodRuns]) -> Option<Identifiability> {
    identifiability_of(all, MethodKind::Lm)
        .or_else(|| identifiability_of(all, MethodKind::Imoa))
        .or_else(|| identifiability_of(all, MethodKind::Pso))
}

/// "not any single one of the 12 parameters" when the log determines none on its own,
/// else "not the parameters it does not determine on their own" (for "what to trust").
pub fn untrusted_parameters(all: &[MethodRuns]) -> &'static str {
    match headline_identifiability(all).map(|i| i.poorly_determined.len()) {
        Some(k) if k >= 12 => "not any single one of the 12 parameters",
        Some(0) => "not the parameter values beyond their standard errors",
        _ => "not the parameters it does not determine on their own",
    }
}

/// What the log determines, in words for the opening of a report: "determines 5 of
/// the 12 parameter combinations, and none of the 12 parameters on its own" (LM's
/// calibration when LM ran, else the metaheuristics').
pub fn determined_in_words(all: &[MethodRuns]) -> String {
    let Some(i) = headline_identifiability(all) else {
        return "its identifiability was not measured".to_string();
    };
    let n = i.identifiable;
    let single = match i.poorly_determined.len() {
        0 => " and each of the 12 parameters on its own".to_string(),
        k if k >= 12 => {
            ", and none of the 12 parameters on its own, only combinations of them".to_string()
        }
        _ => format!(
            ", and these parameters not on their own: {}",
            i.poorly_determined.join(", ")
        ),
    };
    format!("determines {n} of the 12 parameter combinations{single}")
}

/// The method with the lowest `key` (mean over its runs), if any ran.
pub fn best_by<R>(rows: &[R], key: impl Fn(&R) -> f64) -> Option<&R> {
    rows.iter()
        .filter(|r| key(r).is_finite())
        .min_by(|a, b| key(a).total_cmp(&key(b)))
}

/// The methods' names, "PSO, MOA, IMOA, LM and IMOA+LM".
pub fn method_list(kinds: impl Iterator<Item = MethodKind>) -> String {
    let names: Vec<&str> = kinds.map(label).collect();
    match names.len() {
        0 => String::new(),
        1 => names[0].to_string(),
        n => format!("{} and {}", names[..n - 1].join(", "), names[n - 1]),
    }
}

/// How the rank-sum p-values of `runs` runs per method are computed, in words.
pub fn rank_sum_method(runs: usize) -> &'static str {
    if runs < 8 {
        "exact permutation distribution, fewer than 8 runs"
    } else {
        "normal approximation with tie correction"
    }
}
