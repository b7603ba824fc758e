//! What each command does.

use super::args::*;
use super::progress::Bar;
use crate::calibrate::Calibration;
use crate::error::{Error, Result};
use crate::experiment::common::Meta;
use crate::experiment::runs::Tracker;
use crate::experiment::{bench, demo, drilling, real, turntable};
use crate::fsio::write_atomic;
use crate::imu::{read_csv, write_csv, ImuLog};
use crate::model::ErrorModel;
use crate::objective::Objective;
use crate::pipeline::apply::{apply_calibration, load_accel, Applied, ApplyOptions};
use crate::sim::{Scenario, Sensor};
use crate::survey::{survey, SurveyOptions};
use std::path::Path;

/// Run one command.
pub fn run(cmd: Command) -> Result<()> {
    match cmd {
        Command::Simulate(a) => simulate(a),
        Command::Objective(a) => objective(a),
        Command::Calibrate(a) => super::calibrate::calibrate_cmd(a),
        Command::CalibrateAccel(a) => super::calibrate::calibrate_accel_cmd(a),
        Command::Compensate(a) => compensate(a),
        Command::Survey(a) => survey_cmd(a),
        Command::Experiment(a) => experiment(a),
        Command::Demo(a) => demo_cmd(a),
        Command::Bench(a) => bench_cmd(a),
    }
}

/// Read a log with the user's reading options.
pub fn load_log(a: &LogArgs) -> Result<ImuLog> {
    Ok(read_csv(&a.log, &a.read_options())?)
}

/// Read a model file, or the nominal model.
pub fn load_model(p: Option<&Path>) -> Result<ErrorModel> {
    match p {
        None => Ok(ErrorModel::nominal()),
        Some(p) => Ok(ErrorModel::load(p)?),
    }
}

/// Run `f` on a worker of a rayon pool of `threads` workers (default: one per core).
///
/// Running inside the pool, rather than handing each batch to it from outside, lets the
/// calling thread evaluate its share of every batch and wakes one worker fewer: on the
/// 2-core machine it cut PSO 50 x 500 from 0.16-0.23 s to 0.15 s.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    if threads == Some(0) {
        return Err(Error::bad_input("--threads must be at least 1"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("starting the worker threads: {e}")))?;
    Ok(pool.install(f))
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let out = a
        .out
        .clone()
        .ok_or_else(|| Error::bad_input("--out DIR is required"))?;
    let mut scenario = Scenario::from(a.scenario.clone());
    if let Some(t) = &a.truth {
        let text = std::fs::read_to_string(t).map_err(|e| Error::io(t, "cannot read", e))?;
        let sensor = Sensor::from_truth_json(&text)
            .map_err(|e| Error::bad_input(format!("{}: {e}", t.display())))?;
        scenario.tool_mut().sensor = Some(sensor);
    }
    let sim = scenario.simulate(a.seed)?;
    sim.write(&out)?;
    eprintln!(
        "simulated {} ({} samples, {:.1} s at {:.1} Hz, seed {}) -> {}",
        scenario.name(),
        sim.log.len(),
        sim.log.duration(),
        sim.log.rate_hz(),
        a.seed,
        out.display()
    );
    Ok(())
}

fn build_objective(log: &ImuLog, o: &ObjectiveArgs) -> Result<Objective> {
    Ok(Objective::new(log, &o.options())?)
}

fn objective(a: ObjectiveCmd) -> Result<()> {
    let log = load_log(&a.log)?;
    let model = load_model(a.params.as_deref())?;
    let obj = build_objective(&log, &a.objective)?;
    for w in obj.warnings() {
        eprintln!("warning: {w}");
    }
    let j = obj.eval(&model.to_q()).to_degrees();
    if !j.is_finite() {
        return Err(Error::bad_input(format!(
            "{}: the objective is not a number under this model (a degenerate log or model)",
            log.name()
        )));
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "objective_deg": j, "epochs": obj.epochs().len() })
        );
    }
    eprintln!(
        "{}: J = {j:.6} deg over {} epochs ({} samples)",
        log.name(),
        obj.epochs().len(),
        log.len()
    );
    Ok(())
}

/// The objective options as JSON (recorded in params.json).
pub fn objective_options_json(o: &ObjectiveArgs) -> serde_json::Value {
    serde_json::json!({
        "epoch_every": o.epoch_every,
        "accel_window_s": o.accel_window,
        "static_only": o.static_only,
        "aggregate": o.aggregate,
        "align_window_s": o.align_window,
        "latitude_deg": o.latitude,
    })
}

/// Print a calibration's summary on stderr, with the identifiability warning.
pub fn summarise(cal: &Calibration, log: &ImuLog) {
    let id = &cal.identifiability;
    eprintln!(
        "{} on {}: J {:.4} -> {:.4} deg, {} evaluations, {} iterations, {:.3} s",
        cal.method.name(),
        log.name(),
        cal.objective_initial.to_degrees(),
        cal.objective.to_degrees(),
        cal.evaluations,
        cal.iterations,
        cal.elapsed_s
    );
    let p = cal.model.p_rows();
    let b = cal.model.bias_deg_h();
    // an entry the log does not determine is not an estimate: marked, not printed bare
    let det = |k: usize| id.determined.get(k).copied().unwrap_or(false);
    let mark = |k: usize| if det(k) { ' ' } else { '*' };
    for r in 0..3 {
        eprintln!(
            "  P[{r}] = [{:+.6}{} {:+.6}{} {:+.6}{}]   b[{r}] = {:+.3} deg/h{}",
            p[r][0],
            mark(3 * r),
            p[r][1],
            mark(3 * r + 1),
            p[r][2],
            mark(3 * r + 2),
            b[r],
            mark(9 + r)
        );
    }
    if (0..12).any(|k| !det(k)) {
        eprintln!("  * not determined by this log (not an estimate; see params.json `parameters`)");
    }
    if id.identifiable < 12 {
        eprintln!(
            "warning: this log determines only {} of the 12 parameter directions (to a \
             standard error of {} of the box half-width, from its own residual noise); not \
             determined singly: {}. Their values are not estimates: LM leaves them near the nominal \
             model, and a metaheuristic's values for them are arbitrary. A multi-axis log \
             (gyrocomp simulate multiaxis) determines all 12.",
            id.identifiable,
            id.se_limit,
            if id.poorly_determined.is_empty() {
                "none singly (only combinations)".to_string()
            } else {
                id.poorly_determined.join(", ")
            }
        );
    } else {
        eprintln!(
            "  all 12 parameter directions are determined on this log (standard errors within \
             {} of the box half-width)",
            id.se_limit
        );
    }
}

/// Fail now, before any work, if `out` cannot be written.
pub fn check_out(out: &Path) -> Result<()> {
    crate::fsio::check_writable(out).map_err(|e| Error::io(out, "cannot write", e))
}

/// The log read and the params file applied to it (clock, accel block, rebias).
fn applied(
    log: &LogArgs,
    params: Option<&Path>,
    apply: &ApplyArgs,
    latitude: Option<f64>,
) -> Result<Applied> {
    let raw = load_log(log)?;
    let model = load_model(params)?;
    let accel = match params {
        Some(p) => load_accel(p)?,
        None => None,
    };
    if apply.rebias && params.is_none() {
        return Err(Error::bad_input(
            "--rebias needs --params (it keeps P and G from them)",
        ));
    }
    let opts = ApplyOptions {
        clock: apply.clock.options(),
        rebias: apply.rebias,
        no_accel: apply.no_accel,
        latitude_deg: latitude,
        ..ApplyOptions::default()
    };
    let a = apply_calibration(&raw, &model, accel.as_ref(), &opts)?;
    for n in &a.notes {
        eprintln!("{n}");
    }
    for w in &a.warnings {
        eprintln!("warning: {w}");
    }
    Ok(a)
}

fn compensate(a: CompensateCmd) -> Result<()> {
    check_out(&a.out)?;
    let ap = applied(&a.log, Some(&a.params), &a.apply, a.latitude)?;
    let mut log = ap.log;
    let accel = log.accel.clone();
    ap.model.compensate_all(&mut log.gyro, &accel);
    write_csv(&a.out, &log)?;
    eprintln!("compensated {} samples -> {}", log.len(), a.out.display());
    Ok(())
}

fn survey_cmd(a: SurveyCmd) -> Result<()> {
    if !(a.every > 0.0 && a.every.is_finite()) {
        return Err(Error::bad_input(format!(
            "--every must be > 0 s, got {}",
            a.every
        )));
    }
    if !(a.accel_window >= 0.0 && a.accel_window.is_finite()) {
        return Err(Error::bad_input(format!(
            "--accel-window must be >= 0 s, got {}",
            a.accel_window
        )));
    }
    check_out(&a.out)?;
    let ap = applied(&a.log, a.params.as_deref(), &a.apply, a.latitude)?;
    let (log, model) = (ap.log, ap.model);
    let opts = SurveyOptions {
        every_s: a.every,
        accel_window_s: a.accel_window,
        align: crate::attitude::AlignOptions {
            window_s: a.align_window,
            use_mag: true,
        },
        latitude_deg: a.latitude,
    };
    let st = survey(&log, &model, &opts);
    write_atomic(&a.out, crate::survey::to_csv(&st).as_bytes())
        .map_err(|e| Error::io(&a.out, "cannot write", e))?;
    let inc_g: Vec<f64> = st.iter().map(|s| s.inc_gyro_deg).collect();
    let inc_a: Vec<f64> = st.iter().map(|s| s.inc_accel_deg).collect();
    eprintln!(
        "{} stations every {} s; gyro vs accelerometer inclination: RMS {:.3} deg, max {:.3} deg -> {}",
        st.len(),
        a.every,
        crate::survey::rms_diff(&inc_g, &inc_a),
        inc_g
            .iter()
            .zip(&inc_a)
            .map(|(g, a)| (g - a).abs())
            .fold(0.0, f64::max),
        a.out.display()
    );
    Ok(())
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the output folder", e))
}

/// `gyrocomp experiment`: compute the outcome, then write its report.
fn experiment(a: ExperimentCmd) -> Result<()> {
    let s = a.optim.settings(a.runs, a.seed);
    s.check()?;
    let meta = Meta::now();
    let data = if a.kind == ExperimentKind::Real {
        real::resolve_data(&a.data)?
    } else {
        a.data.clone()
    };
    create_dir(&a.out)?;
    let bar = Bar::new(a.kind.name());
    with_threads(a.optim.threads, || -> Result<()> {
        let elapsed = match a.kind {
            ExperimentKind::Turntable => {
                let cfg = turntable::Config::new(s, a.seed);
                let o = turntable::compute(&cfg, &Tracker::new(cfg.cost(), Some(&bar)))?;
                bar.finish();
                let t = turntable::report::report(&o, &a.out, &meta)?;
                eprint!("{}", t.to_text());
                eprintln!(
                    "turntable: {} of 12 directions identifiable",
                    o.identifiable
                );
                o.elapsed_s
            }
            ExperimentKind::Drilling => {
                let cfg = drilling::Config::new(s, a.seed);
                let o = drilling::compute(&cfg, &Tracker::new(cfg.cost(), Some(&bar)))?;
                bar.finish();
                let t = drilling::report::report(&o, &a.out, &meta)?;
                println!("Table 1 (drilling, {} runs per method)", cfg.settings.runs);
                print!("{}", t.to_text());
                o.elapsed_s
            }
            ExperimentKind::Real => {
                let cfg = real::Config::new(s, data.clone());
                let o = real::compute(&cfg, &Tracker::new(cfg.cost(), Some(&bar)))?;
                bar.finish();
                let t = real::report::report(&o, &a.out, &meta)?;
                eprint!("{}", t.to_text());
                o.elapsed_s
            }
        };
        eprintln!("{}: {elapsed:.1} s", a.kind.name());
        Ok(())
    })??;
    eprintln!("report: {}", a.out.join("report.md").display());
    Ok(())
}

/// `gyrocomp demo`.
fn demo_cmd(a: DemoCmd) -> Result<()> {
    let cfg = demo::DemoConfig {
        out: a.out,
        runs: a.runs,
        data: a.data,
    };
    let bar = Bar::new("demo");
    let o = with_threads(None, || demo::run(&cfg, Some(&bar)))??;
    bar.finish();
    print!("{}", o.text());
    eprintln!("report: {}", o.report.display());
    Ok(())
}

/// `gyrocomp bench`.
fn bench_cmd(a: BenchCmd) -> Result<()> {
    let cfg = bench::BenchConfig {
        pop: a.pop,
        iters: a.iters,
    };
    let o = with_threads(a.threads, || bench::run(&cfg))??;
    eprint!("{}", o.text());
    if a.json {
        let text =
            serde_json::to_string_pretty(&o).map_err(|e| Error::Internal(format!("bench: {e}")))?;
        println!("{text}");
    }
    Ok(())
}
