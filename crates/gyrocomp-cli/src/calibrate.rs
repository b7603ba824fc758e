//! `gyrocomp calibrate` and `gyrocomp calibrate-accel`: real logs through the pipeline,
//! a summary on stderr that says what was done and what can be trusted (its words:
//! `gyrocomp_report::summary`).

use super::args::{CalibrateAccelCmd, CalibrateCmd};
use super::common::{check_out, spelled, warn, with_threads};
use super::progress::Progress;
use gyrocomp::error::{Error, Result};
use gyrocomp::fsio::write_atomic;
use gyrocomp::imu::ImuLog;
use gyrocomp::session::{read_sections, PrepareOptions};
use gyrocomp::workflow::prep::prepare_log;
use gyrocomp::workflow::{
    calibrate_with_settings_owned, params_text, ParamsFile, PipelineOptions, RealCalibration,
};
use std::path::Path;

/// `gyrocomp calibrate`: the library's [`gyrocomp::workflow::CalibrateSettings`] from the
/// arguments, run by [`calibrate_with_settings`] (as the Python package runs them).
pub fn calibrate_cmd(a: CalibrateCmd) -> Result<()> {
    let settings = a.settings().check()?;
    check_out(&a.out)?;
    let logs: Vec<ImuLog> = a
        .logs
        .iter()
        .map(|p| a.read.read(p))
        .collect::<Result<_>>()?;
    let first_name = logs[0].name();
    // the norms to draw, thinned, before the logs are handed over
    let traces: Vec<NormTrace> = match &a.plot {
        Some(_) => logs.iter().map(NormTrace::of).collect(),
        None => Vec::new(),
    };
    let iters = settings.progress_iters();
    let (r, doc): (RealCalibration, ParamsFile) = with_threads(settings.optim.threads, || {
        let mut bar = Progress::new(iters.max(1), a.method.name());
        let mut obs = |s: &gyrocomp::optim::State| bar.set(s.iter);
        // the logs are handed over: each is prepared in place and its samples are
        // released once its objective holds what it needs
        let r = calibrate_with_settings_owned(logs, &settings, Some(&mut obs));
        bar.finish();
        r
    })??;
    let text = params_text(&doc)?;
    write_atomic(&a.out, &text).map_err(|e| Error::io(&a.out, "cannot write", e))?;
    if a.json {
        println!("{}", String::from_utf8_lossy(&text));
    }
    for line in gyrocomp_report::summary::real_lines(&r, &first_name) {
        eprintln!("{}", spelled(line));
    }
    eprintln!("wrote {}", a.out.display());
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::io(dir, "cannot create the figure folder", e))?;
        for (i, (trace, report)) in traces.iter().zip(&r.logs).enumerate() {
            let stem = if i == 0 {
                "poses".to_string()
            } else {
                format!("poses-{}", i + 1)
            };
            let (svg, _) = gyrocomp_report::figure::save(&trace.figure(report), dir, &stem)?;
            eprintln!("wrote {} (and .png)", svg.display());
        }
    }
    Ok(())
}

/// A log's gyro and accelerometer norms, thinned for a figure: the largest gyro norm and
/// the mean accelerometer norm of each of at most [`NormTrace::POINTS`] runs of samples
/// (a peak stays visible, a rest stays flat), with the times of the runs' first samples.
struct NormTrace {
    name: String,
    t: Vec<f64>,
    sample_times: Vec<f64>,
    gyro_deg_s: Vec<f64>,
    accel_m_s2: Vec<f64>,
}

impl NormTrace {
    /// Points per series at most.
    const POINTS: usize = 4000;

    fn of(log: &ImuLog) -> Self {
        let n = log.len();
        let per = n.div_ceil(Self::POINTS).max(1);
        let t0 = log.t.first().copied().unwrap_or(0.0);
        let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let mut out = NormTrace {
            name: log.name(),
            t: Vec::new(),
            sample_times: log.t.iter().map(|t| t - t0).collect(),
            gyro_deg_s: Vec::new(),
            accel_m_s2: Vec::new(),
        };
        for a in (0..n).step_by(per) {
            let b = (a + per).min(n);
            out.t.push(log.t[a] - t0);
            let g = log.gyro[a..b].iter().map(norm).fold(0.0, f64::max);
            out.gyro_deg_s.push(g.to_degrees());
            let m = log.accel[a..b].iter().map(norm).sum::<f64>() / (b - a) as f64;
            out.accel_m_s2.push(m);
        }
        out
    }

    /// The figure: both norms over time with the static poses shaded.
    fn figure(&self, report: &gyrocomp::workflow::LogReport) -> gyrocomp_report::figure::Figure {
        use gyrocomp_report::figure::{Figure, Panel, Series};
        let at = |k: usize| self.sample_times.get(k).copied().unwrap_or(f64::NAN);
        let spans: Vec<(f64, f64, String)> = report
            .statics
            .iter()
            .map(|s| (at(s.start), at(s.end.saturating_sub(1)), String::new()))
            .filter(|(a, b, _)| a.is_finite() && b.is_finite())
            .collect();
        let series = |name: &str, color, y: &[f64]| {
            Series::line(
                name,
                color,
                self.t.iter().copied().zip(y.iter().copied()).collect(),
            )
            .with_width(1)
        };
        let panel = |title: &str, y_label: &str, s: Series| Panel {
            title: title.into(),
            x_label: "time (s)".into(),
            y_label: y_label.into(),
            spans: spans.clone(),
            series: vec![s],
            ..Panel::default()
        };
        Figure::new(
            &format!(
                "{}: {} static poses found (shaded)",
                self.name,
                report.statics.len()
            ),
            vec![
                panel(
                    "gyro: largest |rate| per plotted point",
                    "|ω| (deg/s)",
                    series("gyro norm", (31, 119, 180), &self.gyro_deg_s),
                ),
                panel(
                    "accelerometer: mean |a| per plotted point (before its calibration)",
                    "|a| (m/s²)",
                    series("accelerometer norm", (214, 39, 40), &self.accel_m_s2),
                ),
            ],
        )
    }
}

/// `gyrocomp calibrate-accel`.
pub fn calibrate_accel_cmd(a: CalibrateAccelCmd) -> Result<()> {
    check_out(&a.out)?;
    let log = a.log.read.read(&a.log.log)?;
    let mut prepare = PrepareOptions {
        clock: a.clock.options(),
        ..PrepareOptions::default()
    };
    prepare.accel.gravity_m_s2 = a.gravity.gravity(a.latitude)?;
    if let Some(p) = &a.sections {
        prepare.sections = Some(read_sections(p, log.len())?);
    }
    let opts = PipelineOptions {
        prepare,
        ..PipelineOptions::default()
    };
    let pl = prepare_log(&log, &opts)?;
    let Some(fit) = &pl.prepared.accel else {
        let why = pl
            .prepared
            .warnings
            .iter()
            .find(|w| w.starts_with("accel:"))
            .cloned()
            .unwrap_or_else(|| "accel: no static pose to fit".into());
        return Err(Error::bad_input(format!("{}: {why}", log.name())));
    };
    let doc = serde_json::json!({
        "log": log.name(),
        "accel": fit.model,
        "fit": fit,
        "gravity_m_s2": opts.prepare.accel.gravity_m_s2,
        "statics": pl.static_summaries(),
        "warnings": pl.prepared.warnings,
    });
    let text =
        serde_json::to_vec_pretty(&doc).map_err(|e| Error::Internal(format!("accel.json: {e}")))?;
    write_atomic(&a.out, &text).map_err(|e| Error::io(&a.out, "cannot write", e))?;
    if a.json {
        println!("{}", String::from_utf8_lossy(&text));
    }
    summarise_accel(
        &log,
        fit,
        pl.static_summaries().len(),
        &pl.prepared.warnings,
        &a.out,
    );
    Ok(())
}

fn summarise_accel(
    log: &ImuLog,
    fit: &gyrocomp::session::AccelFit,
    statics: usize,
    warnings: &[String],
    out: &Path,
) {
    let m = &fit.model;
    eprintln!(
        "{}: {} static intervals, {} poses, {}-parameter accelerometer fit{}",
        log.name(),
        statics,
        fit.poses,
        fit.parameters,
        if fit.uses_directions {
            " (known directions)"
        } else {
            ""
        }
    );
    eprintln!(
        "  bias [{:+.4} {:+.4} {:+.4}] m/s^2, scale [{:.5} {:.5} {:.5}], misalignment [{:+.5} {:+.5} {:+.5}] rad",
        m.bias()[0],
        m.bias()[1],
        m.bias()[2],
        m.scale()[0],
        m.scale()[1],
        m.scale()[2],
        m.misalignment()[0],
        m.misalignment()[1],
        m.misalignment()[2]
    );
    eprintln!(
        "  | |a| - g | over the poses: RMS {:.4} m/s^2 before, {:.4} after (max {:.4})",
        fit.norm_before.rms_m_s2, fit.norm_after.rms_m_s2, fit.norm_after.max_m_s2
    );
    for w in warnings {
        warn(w);
    }
    eprintln!("wrote {}", out.display());
}
