//! `gyrocomp calibrate` and `gyrocomp calibrate-accel`: real logs through the pipeline,
//! a summary on stderr that says what was done and what can be trusted.

use super::args::{CalibrateAccelCmd, CalibrateCmd};
use super::commands::{summarise, with_threads};
use super::progress::Progress;
use crate::calibrate::pose_fit::Family;
use crate::error::{Error, Result};
use crate::fsio::write_atomic;
use crate::imu::ImuLog;
use crate::pipeline::gravity::Written;
use crate::pipeline::prep::prepare_log;
use crate::pipeline::{
    calibrate_with_settings_owned, params_text, ObjectiveKind, PipelineOptions, RealCalibration,
};
use crate::session::{read_sections, PrepareOptions};
use std::path::Path;

/// `gyrocomp calibrate`: the library's [`crate::pipeline::CalibrateSettings`] from the
/// arguments, run by [`calibrate_with_settings`] (as the Python package runs them).
pub fn calibrate_cmd(a: CalibrateCmd) -> Result<()> {
    let settings = a.settings();
    settings.check()?;
    super::commands::check_out(&a.out)?;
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
    let (r, doc): (RealCalibration, serde_json::Value) =
        with_threads(settings.optim.threads, || {
            let mut bar = Progress::new(iters.max(1), a.method.name());
            let mut obs = |s: &crate::optim::State| bar.set(s.iter);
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
    summarise_real(&r, &first_name);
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
            let (svg, _) = crate::report::figure::save(&trace.figure(report), dir, &stem)?;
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
    fn figure(&self, report: &crate::pipeline::LogReport) -> crate::report::figure::Figure {
        use crate::report::figure::{Figure, Panel, Series};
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

/// What the calibration did and how far to trust it, in words: the first lines of the
/// summary (the statistics follow).
fn in_short(r: &RealCalibration) -> String {
    let mut s = String::from("in short: ");
    let first = r.logs.first();
    match (
        &r.poses,
        first.and_then(|l| l.raw.as_ref().zip(l.calibrated.as_ref())),
    ) {
        (Some(p), Some((raw, cal))) => {
            s.push_str(&format!(
                "the gyro was calibrated with {} from its rests and rotations; on the data it \
                 was fitted on, at rest it now reads {:.4} deg/s at most (raw {:.4})",
                p.family.name(),
                cal.max_static_deg_s,
                raw.max_static_deg_s
            ));
            if let (Some(a), Some(b)) = (raw.worst_turn_error_pct, cal.worst_turn_error_pct) {
                s.push_str(&format!(
                    ", its known turns are {b:.4} % off (raw {a:.2} %)"
                ));
            }
            s.push_str(&format!(
                " and pose to pose it carries gravity to {:.3} deg RMS (raw {:.3})",
                cal.pose_rms_deg, raw.pose_rms_deg
            ));
            // the number to judge it by: the chosen family on the blocks held out of its fit
            let held = p.check.as_ref().and_then(|c| {
                let of = |f| c.scores.iter().find(|s| s.family == f);
                of(p.family).zip(of(Family::Nominal))
            });
            if let Some((h, n)) = held {
                s.push_str(&format!(
                    "; on blocks held out of the fit, {:.3} deg RMS (raw {:.3})",
                    h.transition_rms_deg, n.transition_rms_deg
                ));
            }
        }
        _ => {
            let c = &r.calibration;
            match r.gravity_check.as_ref().map(|g| g.written) {
                // what the held-out third decided is what was written
                Some(w @ (Written::BiasOnly | Written::Nominal)) => {
                    let g = r.gravity_check.as_ref();
                    let (what, model) = if w == Written::Nominal {
                        ("the raw gyro", "the nominal model")
                    } else {
                        ("the bias the rests read", "that bias")
                    };
                    let why = g.map_or("", |g| g.reason.as_str());
                    // a log that held a part out was judged on it; one that did not says why
                    s.push_str(&if g.is_some_and(|g| g.split_s.is_some()) {
                        format!(
                            "the paper's gravity objective was fitted, but its held-out last \
                             third did not show the fit better than {what}, so {model} was \
                             written ({why})"
                        )
                    } else {
                        format!("{what} was written: {why}")
                    })
                }
                _ => s.push_str(&format!(
                    "the gyro was calibrated on the paper's gravity objective: J {:.4} -> \
                     {:.4} deg; {} of 12 parameters are determined by this log",
                    c.objective_initial.to_degrees(),
                    c.objective.to_degrees(),
                    c.identifiability.identifiable
                )),
            }
            if let Some(h) = r
                .gravity_check
                .as_ref()
                .filter(|g| g.written == Written::Calibration)
                .and_then(|g| g.calibrated_deg.zip(g.bias_only_deg.or(g.nominal_deg)))
            {
                s.push_str(&format!(
                    "; on the held-out last third {:.4} deg against {:.4} for the baseline",
                    h.0, h.1
                ));
            }
        }
    }
    if first.is_some_and(|l| l.accel.get("norm_after").is_some()) {
        s.push_str("; the accelerometer was calibrated first");
    }
    // the eq. 5 summary adds its own identifiability warning (commands::summarise)
    let identifiability =
        r.objective == ObjectiveKind::Gravity && r.calibration.identifiability.identifiable < 12;
    let n = r.warnings.len() + usize::from(identifiability);
    s.push_str(&if n == 0 {
        ". No warning.".to_string()
    } else {
        format!(". {n} warning(s) at the end say what to be careful about.")
    });
    s
}

/// The summary of a pipeline calibration on stderr.
pub fn summarise_real(r: &RealCalibration, first: &str) {
    eprintln!("{}", in_short(r));
    eprintln!("objective: {}", r.objective_reason);
    for l in &r.logs {
        let c = &l.clock;
        let n_static = l.statics.len();
        eprintln!(
            "{}: clock {} at {:.4} Hz (jitter {:.2} ms RMS, {} missing samples); {} static \
             intervals",
            l.log,
            if c["applied"] == "fit" {
                "fitted"
            } else {
                "as-is"
            },
            c["rate_hz"].as_f64().unwrap_or(f64::NAN),
            c["jitter_rms_s"].as_f64().unwrap_or(0.0) * 1e3,
            c["missing_samples"].as_u64().unwrap_or(0),
            n_static
        );
        if let Some(acc) = l.accel.get("norm_after") {
            eprintln!(
                "  accelerometer: {} parameters, | |a| - g | over the poses: RMS {:.4} m/s^2 \
                 (before {:.4})",
                l.accel["parameters"],
                acc["rms_m_s2"].as_f64().unwrap_or(f64::NAN),
                l.accel["norm_before"]["rms_m_s2"]
                    .as_f64()
                    .unwrap_or(f64::NAN)
            );
        }
        if let (Some(raw), Some(cal)) = (&l.raw, &l.calibrated) {
            let turns = |p: &crate::pipeline::PoseCheck| {
                p.worst_turn_error_pct
                    .map(|v| format!(", worst known turn {v:.3} % off"))
                    .unwrap_or_default()
            };
            eprintln!(
                "  pose to pose (in-sample): raw {:.3} deg RMS, largest static rate {:.4} deg/s{}",
                raw.pose_rms_deg,
                raw.max_static_deg_s,
                turns(raw)
            );
            eprintln!(
                "  calibrated (in-sample):   {:.3} deg RMS, largest static rate {:.4} deg/s{}",
                cal.pose_rms_deg,
                cal.max_static_deg_s,
                turns(cal)
            );
        }
    }
    if let Some(p) = &r.poses {
        eprintln!("model: {} ({})", p.family.name(), p.family_reason);
        if let Some(c) = &p.check {
            for s in &c.scores {
                eprintln!(
                    "  held out: {:<16} pose RMS {:8.3} deg, largest static {:.4} deg/s, all items {:8.3} deg{}",
                    s.family.name(),
                    s.transition_rms_deg,
                    s.max_static_deg_s,
                    s.held_out_rms_deg,
                    if s.family == c.chosen { "  <- chosen" } else { "" }
                );
            }
        }
    }
    if r.objective == ObjectiveKind::Gravity {
        summarise(&r.calibration, first);
    } else {
        let cal = &r.calibration;
        let p = cal.model.p_rows();
        let b = cal.model.bias_deg_h();
        for row in 0..3 {
            let n = row + 1;
            eprintln!(
                "  P{n}1 P{n}2 P{n}3 = [{:+.6} {:+.6} {:+.6}]   b{} = {:+.4} deg/s ({:+.1} \
                 deg/h)",
                p[row][0],
                p[row][1],
                p[row][2],
                ["x", "y", "z"][row],
                b[row] / 3600.0,
                b[row]
            );
        }
        if let Some(g) = cal.model.g_sens {
            eprintln!(
                "  G (deg/s per g) = [{:+.4} {:+.4} {:+.4}; {:+.4} {:+.4} {:+.4}; {:+.4} {:+.4} {:+.4}]",
                g[(0, 0)].to_degrees(),
                g[(0, 1)].to_degrees(),
                g[(0, 2)].to_degrees(),
                g[(1, 0)].to_degrees(),
                g[(1, 1)].to_degrees(),
                g[(1, 2)].to_degrees(),
                g[(2, 0)].to_degrees(),
                g[(2, 1)].to_degrees(),
                g[(2, 2)].to_degrees()
            );
        }
    }
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!("{:.3} s", r.elapsed_s);
}

/// `gyrocomp calibrate-accel`.
pub fn calibrate_accel_cmd(a: CalibrateAccelCmd) -> Result<()> {
    super::commands::check_out(&a.out)?;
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
    fit: &crate::session::AccelFit,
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
        eprintln!("warning: {w}");
    }
    eprintln!("wrote {}", out.display());
}
