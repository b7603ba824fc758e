//! A clipped gyro must not be fitted into nonsense: the rotations through a saturated run
//! leave the fit whole (the propagated gravity restarts at the next rest), so what the
//! clipped axis alone measured is reported as not determined, and what the other axes
//! measured is still estimated to the truth.

use gyrocomp::calibrate::{calibrate, CalibOptions, MethodKind, MethodSet};
use gyrocomp::imu::ImuLog;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::multiaxis::{simulate, MultiaxisParams};

/// Clip gyro axes `axes` at `fraction` of their peak |rate|.
fn clip(log: &mut ImuLog, axes: &[usize], fraction: f64) {
    for &c in axes {
        let peak = log.gyro.iter().map(|w| w[c].abs()).fold(0.0, f64::max);
        let lim = fraction * peak;
        for w in &mut log.gyro {
            w[c] = w[c].clamp(-lim, lim);
        }
    }
}

fn lm(log: &ImuLog) -> gyrocomp::calibrate::Calibration {
    let obj = Objective::new(log, &ObjectiveOptions::default()).expect("objective");
    assert!(
        obj.warnings().iter().any(|w| w.contains("saturates")),
        "{:?}",
        obj.warnings()
    );
    let opts = CalibOptions {
        method: MethodSet::default().method(MethodKind::Lm),
        ..Default::default()
    };
    calibrate(&obj, &opts, None).expect("calibrate")
}

#[test]
fn a_clipped_axis_is_not_determined_and_the_others_are_still_right() {
    for seed in [1, 2, 3] {
        let mut sim = simulate(&MultiaxisParams::default(), seed).expect("simulate");
        clip(&mut sim.log, &[0], 0.6);
        let cal = lm(&sim.log);
        let (est, truth) = (cal.model.to_q(), sim.truth.model().to_q());
        let det = &cal.identifiability.determined;
        // P11, P21, P31 (the response to x rotations) are what only the x rotations,
        // all of them clipped, measured
        for k in [0, 3, 6] {
            assert!(!det[k], "seed {seed}: q[{k}] reported determined: {det:?}");
        }
        for k in (0..12).filter(|k| ![0, 3, 6].contains(k)) {
            assert!(det[k], "seed {seed}: q[{k}] not determined: {det:?}");
            // 2e-3 (a fifth of a per cent of scale) is the unclipped log's own accuracy
            // with margin (lib.rs doc test)
            assert!(
                (est[k] - truth[k]).abs() < 2e-3,
                "seed {seed}: q[{k}] = {} against {}",
                est[k],
                truth[k]
            );
        }
    }
}

#[test]
fn a_log_clipped_on_every_axis_determines_only_the_bias() {
    let mut sim = simulate(&MultiaxisParams::default(), 2).expect("simulate");
    clip(&mut sim.log, &[0, 1, 2], 0.6);
    let cal = lm(&sim.log);
    assert!(
        cal.identifiability.identifiable <= 3,
        "{} directions reported determined",
        cal.identifiability.identifiable
    );
    // and P, not determined, stays at the nominal model instead of a clipped scale
    let q = cal.model.to_q();
    for k in [0, 4, 8] {
        assert!((q[k] - 1.0).abs() < 1e-3, "P diagonal {k}: {}", q[k]);
    }
}
