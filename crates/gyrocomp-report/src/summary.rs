//! The prose of a calibration's summary, a line each: what the command line prints on
//! stderr after `calibrate`, and what any other front end can show. The words live here,
//! beside the reports, so that the command line only prints them.

use gyrocomp::calibrate::pose_fit::Family;
use gyrocomp::calibrate::Calibration;
use gyrocomp::workflow::gravity::Written;
use gyrocomp::workflow::pose_path::PoseRun;
use gyrocomp::workflow::{LogReport, ObjectiveKind, RealCalibration};

/// A calibration's summary, a line each, with the identifiability warning (a line that
/// begins `warning:`).
pub fn calibration_lines(cal: &Calibration, log_name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let id = &cal.identifiability;
    out.push(format!(
        "{} on {}: J {:.4} -> {:.4} deg, {} evaluations, {} iterations, {:.3} s",
        cal.method.name(),
        log_name,
        cal.objective_initial.to_degrees(),
        cal.objective.to_degrees(),
        cal.evaluations,
        cal.iterations,
        cal.elapsed_s
    ));
    let p = cal.model.p_rows();
    let b = cal.model.bias_deg_h();
    // an entry the log does not determine is not an estimate: marked, not printed bare
    let det = |k: usize| id.determined.get(k).copied().unwrap_or(false);
    let mark = |k: usize| if det(k) { ' ' } else { '*' };
    for r in 0..3 {
        // the entries named as params.json and the warnings name them (P11..P33, bx..bz)
        let n = r + 1;
        out.push(format!(
            "  P{n}1 P{n}2 P{n}3 = [{:+.6}{} {:+.6}{} {:+.6}{}]   b{} = {:+.4} deg/s ({:+.1} \
             deg/h){}",
            p[r][0],
            mark(3 * r),
            p[r][1],
            mark(3 * r + 1),
            p[r][2],
            mark(3 * r + 2),
            ["x", "y", "z"][r],
            b[r] / 3600.0,
            b[r],
            mark(9 + r)
        ));
    }
    if (0..12).any(|k| !det(k)) {
        out.push(
            "  * not determined by this log (not an estimate; see params.json `parameters`)"
                .to_string(),
        );
    }
    if id.identifiable < 12 {
        out.push(format!(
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
        ));
    } else {
        out.push(format!(
            "  all 12 parameter directions are determined on this log (standard errors within \
             {} of the box half-width)",
            id.se_limit
        ));
    }
    out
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
    // the eq. 5 summary adds its own identifiability warning (calibration_lines)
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

/// The summary of a pipeline calibration, a line each: in short, then the logs, the
/// model, the parameters, the warnings (lines that begin `warning:`) and the time.
pub fn real_lines(r: &RealCalibration, first: &str) -> Vec<String> {
    let mut out = Vec::new();
    out.push(in_short(r));
    out.push(format!("objective: {}", r.objective_reason));
    for l in &r.logs {
        log_lines(&mut out, l);
    }
    if let Some(p) = &r.poses {
        model_lines(&mut out, p);
    }
    if r.objective == ObjectiveKind::Gravity {
        out.extend(calibration_lines(&r.calibration, first));
    } else {
        parameter_lines(&mut out, &r.calibration);
    }
    for w in &r.warnings {
        out.push(format!("warning: {w}"));
    }
    out.push(format!("{:.3} s", r.elapsed_s));
    out
}

/// One log's lines of the summary: its clock and statics, the accelerometer fit, and
/// the pose-to-pose checks.
fn log_lines(out: &mut Vec<String>, l: &LogReport) {
    let c = &l.clock;
    let n_static = l.statics.len();
    out.push(format!(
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
    ));
    if let Some(acc) = l.accel.get("norm_after") {
        out.push(format!(
            "  accelerometer: {} parameters, | |a| - g | over the poses: RMS {:.4} m/s^2 \
             (before {:.4})",
            l.accel["parameters"],
            acc["rms_m_s2"].as_f64().unwrap_or(f64::NAN),
            l.accel["norm_before"]["rms_m_s2"]
                .as_f64()
                .unwrap_or(f64::NAN)
        ));
    }
    if let (Some(raw), Some(cal)) = (&l.raw, &l.calibrated) {
        let turns = |p: &gyrocomp::workflow::PoseCheck| {
            p.worst_turn_error_pct
                .map(|v| format!(", worst known turn {v:.3} % off"))
                .unwrap_or_default()
        };
        out.push(format!(
            "  pose to pose (in-sample): raw {:.3} deg RMS, largest static rate {:.4} deg/s{}",
            raw.pose_rms_deg,
            raw.max_static_deg_s,
            turns(raw)
        ));
        out.push(format!(
            "  calibrated (in-sample):   {:.3} deg RMS, largest static rate {:.4} deg/s{}",
            cal.pose_rms_deg,
            cal.max_static_deg_s,
            turns(cal)
        ));
    }
}

/// The lines of the chosen pose-fit model and its held-out scores.
fn model_lines(out: &mut Vec<String>, p: &PoseRun) {
    out.push(format!("model: {} ({})", p.family.name(), p.family_reason));
    if let Some(c) = &p.check {
        for s in &c.scores {
            out.push(format!(
                "  held out: {:<16} pose RMS {:8.3} deg, largest static {:.4} deg/s, all items {:8.3} deg{}",
                s.family.name(),
                s.transition_rms_deg,
                s.max_static_deg_s,
                s.held_out_rms_deg,
                if s.family == c.chosen { "  <- chosen" } else { "" }
            ));
        }
    }
}

/// The fitted parameters' lines of a calibration not on the gravity objective.
fn parameter_lines(out: &mut Vec<String>, cal: &Calibration) {
    let p = cal.model.p_rows();
    let b = cal.model.bias_deg_h();
    for row in 0..3 {
        let n = row + 1;
        out.push(format!(
            "  P{n}1 P{n}2 P{n}3 = [{:+.6} {:+.6} {:+.6}]   b{} = {:+.4} deg/s ({:+.1} \
             deg/h)",
            p[row][0],
            p[row][1],
            p[row][2],
            ["x", "y", "z"][row],
            b[row] / 3600.0,
            b[row]
        ));
    }
    if let Some(g) = cal.model.g_sens {
        out.push(format!(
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
        ));
    }
}
