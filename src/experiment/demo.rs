//! `gyrocomp demo`: both experiments and the real log with fewer runs and iterations, on
//! built-in defaults, sized to finish in well under 3 minutes on a 2-core machine.

use super::common::Meta;
use super::runs::{default_optim, Settings, Tracker};
use super::{drilling, real, turntable};
use crate::calibrate::CalibMethod;
use crate::cli::args::DemoCmd;
use crate::cli::BadInput;
use crate::report::{self, Table};
use anyhow::Result;
use std::fmt::Write;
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

fn settings(iters: u64, runs: usize) -> Settings {
    let mut optim = default_optim();
    optim.pop = POP;
    optim.iters = iters;
    Settings {
        optim,
        runs,
        first_seed: 1,
        methods: CalibMethod::ALL.to_vec(),
    }
}

/// Run the demo into `a.out`.
pub fn run(a: &DemoCmd) -> Result<()> {
    if a.runs == 0 || a.runs > 100 {
        return Err(BadInput(format!("--runs must be in 1..=100, got {}", a.runs)).into());
    }
    let data = real::resolve_data(&a.data)?;
    let start = Instant::now();
    let meta = Meta::now();
    std::fs::create_dir_all(&a.out).map_err(|e| {
        anyhow::anyhow!("{}: cannot create the output folder: {e}", a.out.display())
    })?;
    let tt = turntable::Config {
        settings: settings(TURNTABLE_ITERS, a.runs),
        params: Default::default(),
        motion_seed: 1,
        window_s: 10.0,
    };
    let dr = drilling::Config::new(settings(DRILLING_ITERS, a.runs), 1);
    let re = real::Config::new(
        settings(REAL_ITERS, a.runs.min(REAL_MAX_RUNS)),
        data.clone(),
    );
    let total = tt.settings.cost(tt.params.samples) + dr.cost() + re.cost();
    let tracker = Tracker::new(total, "demo");
    let t_tt = turntable::run(&tt, &a.out.join("turntable"), &tracker, &meta)?;
    let t_dr = drilling::run(&dr, &a.out.join("drilling"), &tracker, &meta)?;
    let t_re = real::run(&re, &a.out.join("real"), &tracker, &meta)?;
    tracker.finish();
    let elapsed = start.elapsed().as_secs_f64();

    let mut md = report::header("gyrocomp demo", &meta.command, &meta.machine, &meta.date);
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
        t_tt.elapsed_s,
        t_dr.elapsed_s,
        t_re.elapsed_s,
        a.runs,
        a.runs,
        a.runs.min(REAL_MAX_RUNS),
        t_tt.identifiable,
    );
    let _ = write!(
        md,
        "## Table 1: drilling, inclination error over the 30 s stations\n\n{}\n\
         (mean ± std over runs; details and p-values in [drilling/report.md](drilling/report.md))\n\n\
         ![Figure 4](drilling/fig4_inclination_error.svg)\n\n\
         ## Turntable\n\n{}\n\
         ![Figure 1](turntable/fig1_convergence.svg)\n\n\
         ## Real log\n\n{}\n\
         ![Figure 6](real/fig6_real_checks.svg)\n",
        t_dr.table.to_markdown(),
        t_tt.table.to_markdown(),
        t_re.table.to_markdown(),
    );
    let path = a.out.join("report.md");
    report::write_file(&path, md.as_bytes())?;
    let mut summary = Table::new(&["part", "wall time (s)"]);
    summary.push(["turntable".to_string(), format!("{:.1}", t_tt.elapsed_s)]);
    summary.push(["drilling".to_string(), format!("{:.1}", t_dr.elapsed_s)]);
    summary.push(["real log".to_string(), format!("{:.1}", t_re.elapsed_s)]);
    report::write_json(
        &a.out.join("summary.json"),
        &serde_json::json!({
            "meta": meta.to_json(),
            "elapsed_s": elapsed,
            "parts": {"turntable": t_tt.elapsed_s, "drilling": t_dr.elapsed_s, "real": t_re.elapsed_s},
            "runs": a.runs,
            "pop": POP,
            "iters": {"turntable": TURNTABLE_ITERS, "drilling": DRILLING_ITERS, "real": REAL_ITERS},
        }),
    )?;
    println!(
        "Table 1: drilling, gyro inclination error over the 30 s stations ({} runs per method, \
         {DRILLING_ITERS} iterations)",
        a.runs
    );
    print!("{}", t_dr.table.to_text());
    println!();
    print!("{}", summary.to_text());
    println!("total: {elapsed:.1} s");
    eprintln!("report: {}", path.display());
    Ok(())
}
