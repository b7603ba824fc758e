//! What each command does.

use super::args::*;
use super::common::{check_out, load_log, load_model, spelled, warn, with_threads};
use super::progress::Bar;
use gyrocomp::error::{Error, Result};
use gyrocomp::fsio::write_atomic;
use gyrocomp::imu::ImuLog;
use gyrocomp::model::ErrorModel;
use gyrocomp::sim::{Scenario, Sensor};
use gyrocomp::survey::SurveyOptions;
use gyrocomp::workflow::apply::{load_accel, ApplyOptions};
use gyrocomp::workflow::evaluate::{evaluate_objective, log_span, ObjectiveSettings};
use gyrocomp::workflow::files::{compensate_file, survey_file, Compensated, FileRequest};
use gyrocomp::workflow::truth::TrueInclination;
use gyrocomp::workflow::{Params, ParamsFile, Source};
use gyrocomp_report::experiment::common::Meta;
use gyrocomp_report::experiment::runs::Tracker;
use gyrocomp_report::experiment::{bench, demo, drilling, real, turntable};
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
        Command::Allan(a) => allan_cmd(a),
        Command::Export(a) => export_cmd(a),
        Command::Import(a) => import_cmd(a),
        Command::Experiment(a) => experiment(a),
        Command::Demo(a) => demo_cmd(a),
        Command::Bench(a) => bench_cmd(a),
    }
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

fn objective(a: ObjectiveCmd) -> Result<()> {
    let raw = load_log(&a.log)?;
    let params = a
        .params
        .clone()
        .map(|p| Params::read(&Source::File(p)))
        .transpose()?;
    let s = ObjectiveSettings {
        objective: a.objective_kind,
        gravity: a.objective.settings(),
        sections: a.sections.clone().map(Source::File),
    };
    let v = evaluate_objective(&raw, params.as_ref(), &s, &mut |w| warn(w))?;
    if a.json {
        println!("{}", v.to_json());
    }
    eprintln!(
        "{}: J = {:.6} deg ({}) over {} {} ({} samples)",
        v.log, v.objective_deg, v.kind, v.items, v.what, v.samples
    );
    Ok(())
}

/// How to apply a params file, from the arguments.
fn apply_options(apply: &ApplyArgs, latitude: Option<f64>) -> ApplyOptions {
    ApplyOptions {
        clock: apply.clock.options(),
        rebias: apply.rebias,
        no_accel: apply.no_accel,
        latitude_deg: latitude,
        ..ApplyOptions::default()
    }
}

fn print_lines(notes: &[String], warnings: &[String]) {
    for n in notes {
        eprintln!("{}", spelled(n));
    }
    for w in warnings {
        warn(w);
    }
}

fn compensate(a: CompensateCmd) -> Result<()> {
    check_out(&a.out)?;
    let params = Source::File(a.params.clone());
    let apply = apply_options(&a.apply, a.latitude);
    let req = FileRequest {
        log: &a.log.log,
        read: &a.log.read.settings(),
        params: Some(&params),
        apply: &apply,
    };
    let Compensated {
        samples,
        model,
        notes,
        warnings,
    } = compensate_file(&req, &a.out)?;
    print_lines(&notes, &warnings);
    eprintln!("compensated {samples} samples -> {}", a.out.display());
    if a.json {
        let doc = serde_json::json!({
            "samples": samples,
            "out": a.out.display().to_string(),
            "model": model.to_json(),
            "notes": notes,
            "warnings": warnings,
        });
        println!("{doc}");
    }
    Ok(())
}

fn survey_cmd(a: SurveyCmd) -> Result<()> {
    let opts = gyrocomp::workflow::stations::survey_options(
        a.every,
        a.accel_window,
        a.align_window,
        a.latitude,
    )?;
    check_out(&a.out)?;
    let truth = a.truth.as_deref().map(TrueInclination::read).transpose()?;
    let params = a.params.clone().map(Source::File);
    let apply = apply_options(&a.apply, a.latitude);
    let req = FileRequest {
        log: &a.log.log,
        read: &a.log.read.settings(),
        params: params.as_ref(),
        apply: &apply,
    };
    if let Some(m) = a.every_m {
        let ap = req.applied()?;
        print_lines(&ap.notes, &ap.warnings);
        return depth_survey(&a, &ap.log, &ap.model, &opts, m);
    }
    let r = survey_file(&req, &opts)?;
    print_lines(&r.notes, &r.warnings);
    let (st, t0) = (r.stations, r.t0);
    write_atomic(&a.out, gyrocomp::survey::to_csv(&st).as_bytes())
        .map_err(|e| Error::io(&a.out, "cannot write", e))?;
    let cmp = gyrocomp::survey::compare_at_rest(&st);
    let mut doc = serde_json::json!({ "stations": st.len(), "every_s": a.every,
        "gyro_vs_accel_at_rest": cmp });
    eprintln!(
        "{} stations every {} s -> {}",
        st.len(),
        a.every,
        a.out.display()
    );
    match (cmp.rms_deg, cmp.max_deg) {
        (Some(rms), Some(max)) => eprintln!(
            "gyro vs accelerometer inclination at the {} quasi-static stations of {} (the \
             accelerometer is a fair reference only at rest): RMS {rms:.3} deg, max {max:.3} deg",
            cmp.stations, cmp.of
        ),
        _ => eprintln!(
            "no station is quasi-static (the tool moves at each one, or the log has no rest \
             to measure its noise from): the accelerometer is no fair reference for the gyro \
             here, so they are not compared{}",
            if truth.is_none() {
                "; give --truth to compare with a known inclination"
            } else {
                ""
            }
        ),
    }
    if let Some(tr) = &truth {
        let c = tr.compare(&st, t0)?;
        eprintln!(
            "against the truth at {} stations: gyro inclination RMS {:.3} deg, accelerometer \
             {:.3} deg",
            c.stations, c.gyro_rms_deg, c.accel_rms_deg
        );
        doc["truth"] = serde_json::to_value(&c).unwrap_or_default();
    }
    if a.json {
        println!("{doc}");
    }
    Ok(())
}

/// `survey --every-m`: stations by measured depth, positions raw and compensated.
fn depth_survey(
    a: &SurveyCmd,
    log: &ImuLog,
    model: &ErrorModel,
    opts: &SurveyOptions,
    every_m: f64,
) -> Result<()> {
    let st = gyrocomp::workflow::stations::depth_survey(log, model, opts, every_m)?;
    write_atomic(&a.out, gyrocomp::survey::depth_csv(&st).as_bytes())
        .map_err(|e| Error::io(&a.out, "cannot write", e))?;
    let (f, l) = (&st[0], &st[st.len() - 1]);
    let d = |p: &gyrocomp::wellpath::Position, q: &gyrocomp::wellpath::Position| {
        ((p.tvd_m - q.tvd_m).powi(2)
            + (p.north_m - q.north_m).powi(2)
            + (p.east_m - q.east_m).powi(2))
        .sqrt()
    };
    let shift = d(&l.raw_pos, &l.cal_pos);
    eprintln!(
        "{} stations every {every_m} m from {:.1} to {:.1} m MD -> {}",
        st.len(),
        f.md_m,
        l.md_m,
        a.out.display()
    );
    eprintln!(
        "at the last station: compensated TVD {:.3} m, N {:.3} m, E {:.3} m; the raw gyro \
         puts it {shift:.3} m away (TVD {:+.3} m, N {:+.3} m, E {:+.3} m)",
        l.cal_pos.tvd_m,
        l.cal_pos.north_m,
        l.cal_pos.east_m,
        l.raw_pos.tvd_m - l.cal_pos.tvd_m,
        l.raw_pos.north_m - l.cal_pos.north_m,
        l.raw_pos.east_m - l.cal_pos.east_m
    );
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "stations": st.len(), "every_m": every_m,
                "last": { "md_m": l.md_m, "raw": l.raw_pos, "compensated": l.cal_pos,
                          "raw_minus_compensated_m": shift } })
        );
    }
    Ok(())
}

/// `gyrocomp export`.
fn export_cmd(a: ExportCmd) -> Result<()> {
    use gyrocomp::interop::{export_imu_tk, export_imucal, export_kalibr, Bundle};
    let write = |p: &Path, text: &str| -> Result<()> {
        write_atomic(p, text.as_bytes()).map_err(|e| Error::io(p, "cannot write", e))?;
        eprintln!("wrote {}", p.display());
        Ok(())
    };
    if a.format == InteropFormat::Kalibr {
        check_out(&a.out)?;
        let log = a.read.read(&a.input)?;
        let r = gyrocomp::noise::analyse(&log);
        return write(&a.out, &export_kalibr(&r, &a.topic)?);
    }
    let bundle = Bundle {
        gyro: load_model(Some(&a.input))?,
        accel: load_accel(&a.input)?,
    };
    match a.format {
        InteropFormat::Imucal => {
            check_out(&a.out)?;
            write(&a.out, &export_imucal(&bundle)?)
        }
        _ => {
            let name = a
                .out
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let gyro_path = a.out.with_file_name(format!("{name}_gyro.calib"));
            let acc_path = a.out.with_file_name(format!("{name}_acc.calib"));
            check_out(&gyro_path)?;
            let (g, acc, warnings) = export_imu_tk(&bundle)?;
            for w in warnings {
                warn(w);
            }
            write(&gyro_path, &g)?;
            if let Some(t) = acc {
                write(&acc_path, &t)?;
            }
            eprintln!("imu_tk applies X = T K (X_raw - B) to each sensor");
            Ok(())
        }
    }
}

/// `gyrocomp import`.
fn import_cmd(a: ImportCmd) -> Result<()> {
    use gyrocomp::interop::{import_imu_tk, import_imucal};
    check_out(&a.out)?;
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| Error::io(p, "cannot read", e));
    let name = a.input.display().to_string();
    let (bundle, warnings) = match a.format {
        InteropFormat::ImuTk => {
            let g = read(&a.input)?;
            let acc = a.accel.as_deref().map(read).transpose()?;
            let acc_name = a
                .accel
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            (
                import_imu_tk((&g, &name), acc.as_deref().map(|t| (t, acc_name.as_str())))?,
                Vec::new(),
            )
        }
        InteropFormat::Imucal => import_imucal(&read(&a.input)?, &name)?,
        InteropFormat::Kalibr => {
            return Err(Error::bad_input(
                "Kalibr's imu.yaml holds noise densities, not a calibration: nothing to import",
            ))
        }
    };
    for w in &warnings {
        warn(w);
    }
    let m = &bundle.gyro;
    m.check_plausible().map_err(|e| {
        Error::bad_input(format!(
            "{name}: the imported calibration is not plausible: {e}"
        ))
    })?;
    let doc = ParamsFile {
        accel: bundle.accel.clone(),
        imported_from: Some(
            serde_json::json!({ "file": name, "format": format!("{:?}", a.format).to_lowercase() }),
        ),
        warnings,
        ..ParamsFile::of_model(m)
    };
    write_atomic(&a.out, &doc.to_text()?).map_err(|e| Error::io(&a.out, "cannot write", e))?;
    eprintln!("wrote {} (w = P (w_raw - b - G f))", a.out.display());
    Ok(())
}

/// `gyrocomp allan`.
fn allan_cmd(a: AllanCmd) -> Result<()> {
    if let Some(d) = &a.out {
        create_dir(d)?;
        check_out(&d.join("allan.json"))?;
    }
    let log = log_span(load_log(&a.log)?, a.start_s, a.end_s)?;
    let start = std::time::Instant::now();
    let r = with_threads(a.threads, || gyrocomp::noise::analyse(&log))?;
    let elapsed = start.elapsed().as_secs_f64();
    for w in &r.warnings {
        warn(w);
    }
    eprint!("{}", r.to_text());
    eprintln!("{elapsed:.3} s (Allan deviation of 6 axes)");
    let doc = serde_json::to_value(&r).map_err(|e| Error::Internal(e.to_string()))?;
    if let Some(d) = &a.out {
        // every file rendered first, then written as one set (a failure or a signal while
        // writing leaves the folder as it was)
        let fig = gyrocomp_report::noise::allan_figure(&r);
        let svg = gyrocomp_report::figure::render_svg(&fig)?;
        let png = gyrocomp_report::figure::svg_to_png(&svg)?;
        let mut json =
            serde_json::to_vec_pretty(&doc).map_err(|e| Error::Internal(e.to_string()))?;
        json.push(b'\n');
        let set = [
            (d.join("allan.csv"), r.to_csv().into_bytes()),
            (d.join("allan.json"), json),
            (d.join("allan.svg"), svg.into_bytes()),
            (d.join("allan.png"), png),
        ];
        gyrocomp::fsio::write_set_atomic(&set).map_err(|e| Error::io(d, "cannot write", e))?;
        eprintln!(
            "wrote allan.csv, allan.json, allan.svg, allan.png -> {}",
            d.display()
        );
    }
    if a.json {
        println!("{doc}");
    }
    Ok(())
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the output folder", e))
}

/// `gyrocomp experiment`: compute the outcome, then write its report.
fn experiment(a: ExperimentCmd) -> Result<()> {
    a.optim.optim_settings().check()?;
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
    use gyrocomp::workflow::limits::{self, within};
    within("--pop", a.pop as f64, limits::POP, "")?;
    within("--iters", a.iters as f64, limits::ITERS, "")?;
    if let Some(t) = a.threads {
        within("--threads", t as f64, limits::THREADS, "")?;
    }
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
