//! `gyrocomp calibrate` from its defaults, as a user meets it: the real Ferraris session
//! with its sections, simulated hand-held sessions with every fault of a real one
//! (uncalibrated accelerometer, 31 % scale error, g-sensitivity, jittery host clock,
//! dropped samples, a turn-on bias per session), several sessions of one sensor, and a
//! log without static poses.
//!
//! Tolerances: the Ferraris targets are the (imucal's own numbers on the same
//! log: static rates 0.002-0.004 deg/s with its g-sensitivity term, turns exact by
//! construction). The simulated ones are a few times the scatter over seeds measured
//! while building this (P within ~3e-4, biases within ~0.005 deg/s, poses to ~0.02 deg)
//! and well inside what a user needs (the inclination error of a 1e-3 scale error is
//! ~0.1 % of the rotation).

use gyrocomp::calibrate::pose_fit::Family;
use gyrocomp::imu::{read_csv, GyroUnit, ImuLog, ReadOptions};
use gyrocomp::model::ErrorModel;
use gyrocomp::objective::{Objective, PoseOptions};
use gyrocomp::session::read_sections;
use gyrocomp::sim::handheld::{simulate, HandheldParams};
use gyrocomp::sim::SimOutput;
use gyrocomp::workflow::apply::{apply_calibration, ApplyOptions};
use gyrocomp::workflow::prep::prepare_log;
use gyrocomp::workflow::{calibrate_logs, pose_check, ObjectiveKind, PipelineOptions};
use std::path::Path;

fn ferraris() -> (ImuLog, PipelineOptions) {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/imucal_ferraris");
    let log = read_csv(
        &d.join("session.csv"),
        &ReadOptions {
            gyro_unit: GyroUnit::DegPerS,
            rate_hz: Some(102.4),
            ..Default::default()
        },
    )
    .unwrap();
    let mut o = PipelineOptions::default();
    o.prepare.sections = Some(read_sections(&d.join("sections.json"), log.len()).unwrap());
    (log, o)
}

#[test]
fn ferraris_with_its_sections_meets_imucals_numbers() {
    let (log, o) = ferraris();
    let r = calibrate_logs(std::slice::from_ref(&log), &o).unwrap();
    assert_eq!(r.objective, ObjectiveKind::Poses);
    let l = &r.logs[0];
    let (raw, cal) = (l.raw.as_ref().unwrap(), l.calibrated.as_ref().unwrap());
    // every static section's mean compensated rate (each axis) and every known turn
    assert!(
        cal.max_static_deg_s < 0.005,
        "static {}",
        cal.max_static_deg_s
    );
    // a diagonal P (what the held-out check keeps on this log) leaves the turns'
    // off-axis components, which a full P would fold into the axis (imucal's 0 %)
    let turn = cal.worst_turn_error_pct.unwrap();
    assert!(turn < 0.2, "turn {turn} %");
    assert_eq!(cal.turn_integrals_deg.len(), 3);
    // and it is the calibration that got them there
    assert!(raw.max_static_deg_s > 0.5 && raw.worst_turn_error_pct.unwrap() > 3.0);
    // the accelerometer fit brings |a| to g over the poses (issue: within 0.005 m/s^2)
    let after = l.accel["norm_after"]["rms_m_s2"].as_f64().unwrap();
    assert!(after < 0.005, "accel {after}");
    // the scales from the known turns, the g-sensitivity from the poses
    let p = r.poses.as_ref().unwrap();
    assert!(
        p.family >= Family::BiasScale && p.family.fits_g(),
        "{:?}",
        p.family
    );
}

/// A hand-held session of the default consumer tool, 512 s like the issue's.
fn handheld(seed: u64, scale_error: f64) -> SimOutput {
    let mut p = HandheldParams {
        poses: 37,
        pose_s: [8.0, 13.0],
        move_s: [2.0, 3.0],
        ..Default::default()
    };
    p.tool.gyro_scale_error = scale_error;
    simulate(&p, seed).unwrap()
}

fn max_p_error(m: &ErrorModel, sim: &SimOutput) -> f64 {
    let (q, t) = (m.to_q(), sim.truth.model().to_q());
    (0..9).map(|k| (q[k] - t[k]).abs()).fold(0.0, f64::max)
}

fn max_bias_error_deg_s(b: &[f64; 3], sim: &SimOutput) -> f64 {
    let t = sim.truth.model().to_q();
    (0..3)
        .map(|k| (b[k] - t[9 + k]).abs().to_degrees())
        .fold(0.0, f64::max)
}

#[test]
fn a_31_percent_scale_error_is_reached_from_the_defaults_and_holds_on_later_poses() {
    let sim = handheld(12, 0.31);
    // calibrate on the first 300 s only
    let cut = sim
        .log
        .t
        .iter()
        .position(|t| *t - sim.log.t[0] > 300.0)
        .unwrap();
    let first = sim.log.slice(0..cut);
    let o = PipelineOptions::default();
    let r = calibrate_logs(std::slice::from_ref(&first), &o).unwrap();
    assert_eq!(r.objective, ObjectiveKind::Poses);
    let p = r.poses.as_ref().unwrap();
    // the start is far (a 31 % scale error), yet LM from it reaches the minimum: the
    // wide global search is not needed
    assert!(p.start_chi > 10.0, "start chi {}", p.start_chi);
    assert!(p.global.is_none(), "LM from the start suffices");
    let m = &r.calibration.model;
    assert!(
        max_p_error(m, &sim) < 1e-3,
        "P error {}",
        max_p_error(m, &sim)
    );
    let b = m.to_q();
    assert!(max_bias_error_deg_s(&[b[9], b[10], b[11]], &sim) < 0.02);
    // the clock: jittered host stamps, fitted; uniform steps at the true period
    assert_eq!(r.logs[0].clock["applied"], "fit");
    let period = r.logs[0].clock["period_s"].as_f64().unwrap();
    assert!((period / 0.01 - 1.0).abs() < 1e-4, "period {period}");
    // the accelerometer: |a| within 0.003 m/s^2 RMS of g over the poses
    let acc = r.logs[0].accel["norm_after"]["rms_m_s2"].as_f64().unwrap();
    assert!(acc < 0.003, "accel {acc}");
    // the later poses, which the calibration did not see: the poses after 300 s of the
    // whole log, prepared the same way
    let whole = prepare_log(&sim.log, &o).unwrap();
    let later: Vec<_> = whole
        .poses
        .iter()
        .filter(|s| sim.log.t[s.start] - sim.log.t[0] > 300.0)
        .copied()
        .collect();
    assert!(later.len() >= 10, "{} later poses", later.len());
    let gaps = whole
        .prepared
        .clock
        .gaps
        .iter()
        .map(|g| g.after_sample)
        .collect();
    let obj = Objective::from_poses(
        &whole.prepared.log,
        &later,
        &[],
        &PoseOptions {
            gaps,
            ..Default::default()
        },
    )
    .unwrap();
    let po = obj.poses().unwrap();
    let held = pose_check(po, &m.to_q(), &m.g_vec());
    let raw = pose_check(po, &ErrorModel::nominal().to_q(), &[0.0; 9]);
    assert!(
        held.pose_rms_deg < 0.3,
        "later poses {} deg",
        held.pose_rms_deg
    );
    assert!(raw.pose_rms_deg > 10.0, "raw {}", raw.pose_rms_deg);
    assert!(
        held.max_static_deg_s < 0.05,
        "later statics {}",
        held.max_static_deg_s
    );
}

#[test]
fn two_sessions_share_p_and_g_and_a_third_is_rebiased() {
    let (a, b, c) = (handheld(21, 0.1), handheld(22, 0.1), handheld(23, 0.1));
    let r = calibrate_logs(&[a.log.clone(), b.log.clone()], &PipelineOptions::default()).unwrap();
    let p = r.poses.as_ref().unwrap();
    assert!(p.check.as_ref().unwrap().split.contains("held out in turn"));
    let m = &r.calibration.model;
    assert!(max_p_error(m, &a) < 1e-3, "P {}", max_p_error(m, &a));
    // each session its own turn-on bias
    for (s, sim) in [&a, &b].iter().enumerate() {
        let e = max_bias_error_deg_s(&p.fit.model.biases[s], sim);
        assert!(e < 0.02, "session {s}: bias off by {e} deg/s");
    }
    let ta = a.truth.model().to_q();
    let tc = c.truth.model().to_q();
    let moved = (0..3)
        .map(|k| (ta[9 + k] - tc[9 + k]).abs().to_degrees())
        .fold(0.0, f64::max);
    assert!(
        moved > 0.05,
        "the sessions' biases must differ for the test to mean anything"
    );
    // the third session: P and G kept, the bias from its own static intervals
    let ap = apply_calibration(
        &c.log,
        m,
        r.accel.as_ref(),
        &ApplyOptions {
            rebias: true,
            ..Default::default()
        },
    )
    .unwrap();
    let q = ap.model.to_q();
    let e = max_bias_error_deg_s(&[q[9], q[10], q[11]], &c);
    assert!(e < 0.02, "rebiased bias off by {e} deg/s");
    assert!(ap.notes.iter().any(|n| n.starts_with("rebias:")));
}

#[test]
fn a_log_without_static_poses_gets_eq5_and_says_so() {
    let sim = gyrocomp::sim::Scenario::Turntable(gyrocomp::sim::turntable::TurntableParams {
        samples: 1500,
        ..Default::default()
    })
    .simulate(1)
    .unwrap();
    let mut o = PipelineOptions::default();
    o.calib.budget.max_iters = 20;
    let r = calibrate_logs(std::slice::from_ref(&sim.log), &o).unwrap();
    assert_eq!(r.objective, ObjectiveKind::Gravity);
    assert!(
        r.objective_reason.contains("eq. 5"),
        "{}",
        r.objective_reason
    );
    assert!(r.poses.is_none());
}

#[test]
fn eq5_on_hand_held_logs_skips_the_search_where_other_starts_find_no_other_minimum() {
    // a hand-held log's motion, which the accelerometer reads as tilt, leaves eq. 5 far
    // above its noise floor under any model: LM from the probe starts ends no lower than
    // LM from the centre, so the global search (IMOA, some 120,000 evaluations of
    // 12,000 samples) is skipped; what is written is LM's
    for seed in [1, 2] {
        let p = HandheldParams {
            poses: 12,
            ..Default::default()
        };
        let sim = simulate(&p, seed).unwrap();
        let o = PipelineOptions {
            objective: gyrocomp::workflow::ObjectiveChoice::Gravity,
            ..Default::default()
        };
        let r = calibrate_logs(std::slice::from_ref(&sim.log), &o).unwrap();
        assert_eq!(r.objective, ObjectiveKind::Gravity);
        let c = &r.calibration;
        assert_eq!(c.method, gyrocomp::calibrate::MethodKind::Lm, "seed {seed}");
        // LM from the centre and from four probes: a few hundred at most
        assert!(
            c.evaluations < 2_000,
            "seed {seed}: {} evaluations",
            c.evaluations
        );
        assert!(c.objective.is_finite());
    }
}
