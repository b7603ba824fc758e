//! `gyrocomp demo`: both experiments and the real log with fewer runs and iterations, on
//! built-in defaults, sized to finish in well under 3 minutes on a 2-core machine.

use super::common::Meta;
use super::runs::{ProgressSink, Tracker};
use super::settings::Settings;
use super::{drilling, real, turntable};
use crate::{self as report, Table};
use gyrocomp::calibrate::MethodSet;
use gyrocomp::error::{Error, Result};
use gyrocomp::optim::Termination;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Iterations of the metaheuristics on the turntable in the demo.
pub const TURNTABLE_ITERS: u64 = 300;
/// Iterations of the metaheuristics on the drilling log in the demo.
pub const DRILLING_ITERS: u64 = 300;
/// Iterations of IMOA on the real log in the demo.
pub const REAL_ITERS: u64 = 200;
/// At most this many IMOA seeds on the real log in the demo.
pub const REAL_MAX_RUNS: usize = 3;
/// Population of every metaheuristic in the demo (the paper's).
pub const POP: usize = 50;

/// What the demo runs.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoConfig {
    /// Output folder.
    pub out: PathBuf,
    /// Independent seeds per stochastic method (1..=100).
    pub runs: usize,
    /// The real log's folder.
    pub data: PathBuf,
}

/// What the demo found.
#[derive(Clone, Debug)]
pub struct DemoOutcome {
    /// Table 1 (drilling).
    pub table1: Table,
    /// Wall time of each part (turntable, drilling, real log) and in all, s.
    pub parts_s: [f64; 3],
    /// Wall time in all, s.
    pub elapsed_s: f64,
    /// Runs per stochastic method.
    pub runs: usize,
    /// The report.
    pub report: PathBuf,
}

/// Table 1's columns on stdout (the report has all 13): what a terminal of 100 columns shows.
const STDOUT_COLUMNS: [(&str, &str); 7] = [
    ("method", "method"),
    ("runs", "runs"),
    ("inclination RMSE (deg)", "RMSE"),
    ("held-out RMSE (deg)", "held-out RMSE"),
    ("time (s)", "time (s)"),
    ("paper RMSE (deg)", "paper RMSE"),
    ("paper time (s)", "paper time (s)"),
];

impl DemoOutcome {
    /// What the command prints on stdout: Table 1, the wall times.
    pub fn text(&self) -> String {
        let mut summary = Table::new(&["part", "wall time (s)"]);
        for (name, t) in ["turntable", "drilling", "real log"]
            .iter()
            .zip(self.parts_s)
        {
            summary.push([name.to_string(), format!("{t:.1}")]);
        }
        format!(
            "Table 1: drilling, gyro inclination error over the 30 s stations ({} runs per \
             method, {} iterations; RMSE in deg; all columns in the report)\n{}\n{}total: \
             {:.1} s\n",
            self.runs,
            DRILLING_ITERS,
            self.table1.select(&STDOUT_COLUMNS).to_text(),
            summary.to_text(),
            self.elapsed_s
        )
    }
}

fn settings(iters: u64, runs: usize) -> Settings {
    Settings {
        methods: MethodSet::default().with_pop(POP),
        runs,
        first_seed: 1,
        budget: Termination::iters(iters),
        ..Default::default()
    }
}

/// Run the demo into `a.out`; `sink` sees the progress.
pub fn run(a: &DemoConfig, sink: Option<&dyn ProgressSink>) -> Result<DemoOutcome> {
    if a.runs == 0 || a.runs > 100 {
        return Err(Error::bad_input(format!(
            "--runs must be in 1..=100, got {}",
            a.runs
        )));
    }
    let data = real::resolve_data(&a.data)?;
    let start = Instant::now();
    let meta = Meta::now();
    std::fs::create_dir_all(&a.out)
        .map_err(|e| Error::io(&a.out, "cannot create the output folder", e))?;
    let tt = turntable::Config::new(settings(TURNTABLE_ITERS, a.runs), 1);
    let dr = drilling::Config::new(settings(DRILLING_ITERS, a.runs), 1);
    let re = real::Config::new(settings(REAL_ITERS, a.runs.min(REAL_MAX_RUNS)), data);
    let tracker = Tracker::new(tt.cost() + dr.cost() + re.cost(), sink);
    let o_tt = turntable::compute(&tt, &tracker)?;
    let tab_tt = turntable::report::report(&o_tt, &a.out.join("turntable"), &meta)?;
    let o_dr = drilling::compute(&dr, &tracker)?;
    let tab_dr = drilling::report::report(&o_dr, &a.out.join("drilling"), &meta)?;
    let o_re = real::compute(&re, &tracker)?;
    let tab_re = real::report::report(&o_re, &a.out.join("real"), &meta)?;
    let elapsed = start.elapsed().as_secs_f64();
    let parts = [o_tt.elapsed_s, o_dr.elapsed_s, o_re.elapsed_s];
    let words = Words {
        headlines: [
            drilling::report::headline(&o_dr),
            turntable::report::headline(&o_tt),
            real::report::headline(&o_re),
        ],
        openings: [
            drilling::report::in_short(&o_dr),
            turntable::report::in_short(&o_tt),
            real::report::in_short(&o_re),
        ],
    };
    let md = markdown(
        a,
        &meta,
        elapsed,
        parts,
        o_tt.identifiable,
        [&tab_dr, &tab_tt, &tab_re],
        &words,
    );
    let path = a.out.join("report.md");
    report::write_file(&path, md.as_bytes())?;
    write_summary(&a.out, &meta, elapsed, parts, a.runs)?;
    Ok(DemoOutcome {
        table1: tab_dr,
        parts_s: parts,
        elapsed_s: elapsed,
        runs: a.runs,
        report: path,
    })
}

/// The experiments' results in words (drilling, turntable, real log): a clause each for
/// the demo's opening, and each report's own opening paragraph.
struct Words {
    headlines: [String; 3],
    openings: [String; 3],
}

/// The demo's opening paragraph, from the three experiments' headlines.
fn opening(w: &Words) -> String {
    let [dr, tt, re] = &w.headlines;
    format!(
        "**In short.** The demo calibrates an MWD gyro three ways: {dr}; {tt}; and {re}. \
         Each part below opens with what was calibrated, how well, and what to trust. The \
         demo runs fewer seeds and iterations than `gyrocomp experiment`, so its statistics \
         are rougher."
    )
}

/// The demo's `report.md`: what was run, Table 1, the turntable and the real log.
fn markdown(
    a: &DemoConfig,
    meta: &Meta,
    elapsed: f64,
    parts: [f64; 3],
    identifiable: usize,
    [dr, tt, re]: [&Table; 3],
    words: &Words,
) -> String {
    let mut md = report::header(
        "gyrocomp demo",
        &opening(words),
        &meta.command,
        &meta.machine,
        &meta.date,
    );
    let _ = write!(
        md,
        "The seed paper's two experiments (turntable, vertical drilling section) and the real \
         hand-held log, with fewer runs and iterations than `gyrocomp experiment` so that the \
         whole demo takes minutes. Total wall time: **{elapsed:.1} s** (turntable {:.1} s, \
         drilling {:.1} s, real log {:.1} s).\n\n\
         Settings: population {POP}; {} run(s) per stochastic method (seeds 1..{}), LM once; \
         iterations: turntable {TURNTABLE_ITERS}, drilling {DRILLING_ITERS} (the paper: 500), \
         real log {REAL_ITERS} with {} IMOA seed(s). Everything else at the command-line \
         defaults. Reproduce or extend with `gyrocomp experiment turntable|drilling|real --runs 30`.\n\n\
         ## Sub-reports\n\n\
         - [Experiment 1: turntable](turntable/report.md): convergence, gyro axes, \
         identifiability ({} of 12)\n\
         - [Experiment 2: drilling](drilling/report.md): Table 1, the drilling log, inclination \
         error, held-out log, parameters against the truth\n\
         - [Experiment 3: real log](real/report.md): turn integrals and static rates, raw vs \
         compensated\n\n",
        parts[0],
        parts[1],
        parts[2],
        a.runs,
        a.runs,
        a.runs.min(REAL_MAX_RUNS),
        identifiable,
    );
    let [o_dr, o_tt, o_re] = &words.openings;
    let _ = write!(
        md,
        "## Table 1: drilling, inclination error over the 30 s stations\n\n{o_dr}\n\n{}\n\
         (mean ± std over runs; details and p-values in [drilling/report.md](drilling/report.md))\n\n\
         ![Figure 4](drilling/fig4_inclination_error.svg)\n\n\
         ## Turntable\n\n{o_tt}\n\n{}\n\
         ![Figure 1](turntable/fig1_convergence.svg)\n\n\
         ## Real log\n\n{o_re}\n\n{}\n\
         ![Figure 6](real/fig6_real_checks.svg)\n",
        dr.to_markdown(),
        tt.to_markdown(),
        re.to_markdown(),
    );
    md
}

fn write_summary(
    out: &Path,
    meta: &Meta,
    elapsed: f64,
    parts: [f64; 3],
    runs: usize,
) -> Result<()> {
    report::write_json(
        &out.join("summary.json"),
        &serde_json::json!({
            "meta": meta.to_json(),
            "elapsed_s": elapsed,
            "parts": {"turntable": parts[0], "drilling": parts[1], "real": parts[2]},
            "runs": runs,
            "pop": POP,
            "iters": {"turntable": TURNTABLE_ITERS, "drilling": DRILLING_ITERS, "real": REAL_ITERS},
        }),
    )
}
