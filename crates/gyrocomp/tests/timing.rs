//! When a gyro sample was taken (docs/design.md §2): logs simulated in each convention
//! (leading, centred, trailing) with a group delay are calibrated on the paper's
//! objective with the lag fitted, and the fit must find the simulated lag and do as well
//! as a calibration told the true timing.
//!
//! Tolerances: the lag within three of its standard errors (the simulators' rates are
//! exact per-step means, their delays linear between samples, so the lag is exact up to
//! the noise), and within 0.5 ms for a 5 ms delay at 100 and 200 Hz (the bar;
//! at 50 Hz the standard error alone is near 0.8 ms); Q no worse than the calibration told the truth by
//! more than half of that calibration's own error and 5e-5 (the lag's own scatter moves
//! Q a little); the lag is applied only where it is not 0.

use gyrocomp::calibrate::MethodKind;
use gyrocomp::imu::GyroTiming;
use gyrocomp::sim::multiaxis::{simulate, MultiaxisParams};
use gyrocomp::sim::output::SimOutput;
use gyrocomp::workflow::{
    calibrate_with_settings_owned, CalibrateSettings, ObjectiveChoice, RealCalibration,
};

fn eq5_lm() -> CalibrateSettings {
    CalibrateSettings {
        objective: ObjectiveChoice::Gravity,
        method: MethodKind::Lm,
        ..CalibrateSettings::default()
    }
}

fn session(seed: u64, rate_hz: f64, timing: GyroTiming, delay_ms: f64) -> SimOutput {
    let mut p = MultiaxisParams {
        rate_hz,
        rot_rate_deg_s: 70.0,
        ..MultiaxisParams::default()
    };
    p.tool.gyro_timing = timing;
    p.tool.gyro_delay_ms = delay_ms;
    p.tool.arw_deg_rt_h = Some(0.6);
    simulate(&p, seed).expect("the session simulates")
}

fn max_dq(r: &RealCalibration, sim: &SimOutput) -> f64 {
    let q = r.calibration.model.to_q();
    q.iter()
        .zip(&sim.truth.q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_lag_of_every_convention_and_delay_is_found_and_applied() {
    let cases = [
        (31, 100.0, GyroTiming::Leading, 0.0),
        (32, 100.0, GyroTiming::Trailing, 0.0),
        (33, 50.0, GyroTiming::Centred, 0.0),
        (34, 100.0, GyroTiming::Leading, 5.0),
        (35, 200.0, GyroTiming::Trailing, 5.0),
        (36, 50.0, GyroTiming::Centred, 2.5),
    ];
    for (seed, rate, timing, delay_ms) in cases {
        let sim = session(seed, rate, timing, delay_ms);
        let truth = timing.lag_steps() / rate + delay_ms * 1e-3;
        let (fitted, _) =
            calibrate_with_settings_owned(vec![sim.log.clone()], &eq5_lm().check().unwrap(), None)
                .unwrap();
        let t = fitted.timing.as_ref().expect("eq. 5 reports its timing");
        let fit = t.fit.as_ref().expect("a moving log's lag is fitted");
        let err = (fit.lag_s - truth).abs();
        assert!(
            err <= 3.0 * fit.se_s.max(1e-5) && (delay_ms != 5.0 || err <= 5e-4),
            "seed {seed}: lag {:.3} ± {:.3} ms, truth {:.3} ms",
            fit.lag_s * 1e3,
            fit.se_s * 1e3,
            truth * 1e3
        );
        if truth == 0.0 {
            assert_eq!(t.lag_s, 0.0, "seed {seed}: {}", t.reason);
        } else {
            assert_eq!(t.lag_s, fit.lag_s, "seed {seed}: {}", t.reason);
            // a delay of half a step is the centred convention to any log: only the lag
            // is seen, so the convention is checked where there is no delay
            if delay_ms == 0.0 {
                assert_eq!(fit.nearest, timing, "seed {seed}: {}", fit.reading);
            }
        }
        // the calibration told the true timing
        let told = CalibrateSettings {
            gyro_timing: timing,
            gyro_delay_ms: Some(delay_ms),
            ..eq5_lm()
        };
        let (known, _) =
            calibrate_with_settings_owned(vec![sim.log.clone()], &told.check().unwrap(), None)
                .unwrap();
        let (a, b) = (max_dq(&fitted, &sim), max_dq(&known, &sim));
        eprintln!(
            "seed {seed} ({rate} Hz, {}, {delay_ms} ms): lag {:.3} ± {:.3} ms (truth {:.3}); \
             max|dq| {a:.2e} fitted, {b:.2e} told; J {:.4} deg",
            timing.name(),
            fit.lag_s * 1e3,
            fit.se_s * 1e3,
            truth * 1e3,
            fitted.calibration.objective.to_degrees()
        );
        assert!(
            a <= 1.5 * b + 5e-5,
            "seed {seed}: fitted lag max|dq| {a:.2e}, told the truth {b:.2e}"
        );
        // and the floor a wrong timing leaves: gyrocomp's convention taken as given
        if truth > 0.0 {
            let wrong = CalibrateSettings {
                gyro_delay_ms: Some(0.0),
                ..eq5_lm()
            };
            let (w, _) =
                calibrate_with_settings_owned(vec![sim.log.clone()], &wrong.check().unwrap(), None)
                    .unwrap();
            assert!(
                w.calibration.objective > 3.0 * fitted.calibration.objective,
                "seed {seed}: J {:.4} deg with the wrong timing, {:.4} fitted",
                w.calibration.objective.to_degrees(),
                fitted.calibration.objective.to_degrees()
            );
        }
    }
}

#[test]
fn the_pose_objective_keeps_the_declared_timing_and_says_why() {
    let sim = session(37, 100.0, GyroTiming::Trailing, 0.0);
    let (r, doc) = calibrate_with_settings_owned(
        vec![sim.log],
        &CalibrateSettings::default().check().unwrap(),
        None,
    )
    .unwrap();
    let t = r.timing.as_ref().unwrap();
    assert!(t.fit.is_none() && t.lag_s == 0.0);
    assert!(t.reason.contains("cannot fit one"), "{}", t.reason);
    assert_eq!(doc.to_value()["gyro_timing"]["convention"], "leading");
}

/// Eq. 5's standard errors must cover the true error on logs of every convention (the
/// lag fitted): white gyro noise only (the bias of a log with bias instability is the
/// log's own mean bias, which its truth's constant does not hold), six logs, 72
/// parameters. Tolerance: at least 95 % within three standard errors (a normal error
/// leaves 0.3 % beyond) and none beyond five. Measured: 70 of 72 within three, the worst
/// 4.3; before the jackknife (identifiability's `jackknife_blocks`) the same six logs had
/// 48 of 72 within three and the worst at 14.9.
#[test]
fn eq5_standard_errors_cover_the_truth_on_every_convention() {
    let timings = [
        GyroTiming::Centred,
        GyroTiming::Trailing,
        GyroTiming::Leading,
    ];
    let (mut within, mut all, mut worst) = (0, 0, 0.0f64);
    for seed in 41..=46u64 {
        let mut p = MultiaxisParams {
            rot_rate_deg_s: 70.0,
            ..MultiaxisParams::default()
        };
        p.tool.gyro_timing = timings[(seed % 3) as usize];
        p.tool.arw_deg_rt_h = Some(0.6);
        p.tool.bias_instability_deg_h = Some(0.0);
        let sim = simulate(&p, seed).unwrap();
        let (r, _) =
            calibrate_with_settings_owned(vec![sim.log], &eq5_lm().check().unwrap(), None).unwrap();
        let id = &r.calibration.identifiability;
        assert_eq!(id.jackknife_blocks, 16);
        let q = r.calibration.model.to_q();
        for (k, (qk, tk)) in q.iter().zip(&sim.truth.q).enumerate() {
            let se =
                id.standard_errors[k].unwrap_or_else(|| panic!("seed {seed}: Q{k} undetermined"));
            let z = (qk - tk).abs() / se;
            worst = worst.max(z);
            all += 1;
            within += usize::from(z < 3.0);
        }
    }
    eprintln!("{within} of {all} within 3 standard errors, worst {worst:.2}");
    assert!(within as f64 >= 0.95 * all as f64, "{within} of {all}");
    assert!(worst < 5.0, "worst {worst}");
}

/// The defaults keep what eq. 5 determines (issue 22's bar): on multi-axis logs in the
/// integrating (trailing) and centred conventions, the pose-to-pose defaults, which keep
/// gyrocomp's convention, end within twice eq. 5 LM's max |q - q_true| (its lag fitted),
/// with every parameter of P and b determined. Measured: defaults 1.1e-4 .. 2.6e-4, eq. 5
/// 3.7e-4 .. 5.6e-4 over the four logs (printed with --nocapture): the rests pin the bias
/// and the pose-to-pose integrals do not depend on when within a step a sample was taken.
#[test]
fn the_defaults_do_as_well_as_eq5_on_integrating_multiaxis_logs() {
    for (seed, timing) in [
        (51, GyroTiming::Trailing),
        (52, GyroTiming::Trailing),
        (53, GyroTiming::Centred),
        (54, GyroTiming::Trailing),
    ] {
        let sim = session(seed, 100.0, timing, 0.0);
        let (d, _) = calibrate_with_settings_owned(
            vec![sim.log.clone()],
            &CalibrateSettings::default().check().unwrap(),
            None,
        )
        .unwrap();
        let (e, _) =
            calibrate_with_settings_owned(vec![sim.log.clone()], &eq5_lm().check().unwrap(), None)
                .unwrap();
        let (a, b) = (max_dq(&d, &sim), max_dq(&e, &sim));
        eprintln!(
            "seed {seed} ({}): max|dq| defaults {a:.2e} ({:?}), eq. 5 LM {b:.2e}",
            timing.name(),
            d.objective
        );
        assert!(a <= 2.0 * b, "seed {seed}: defaults {a:.2e}, eq. 5 {b:.2e}");
        let poses = d.poses.as_ref().expect("the defaults take the poses here");
        assert!(
            !poses.family_reason.contains("poorly determined"),
            "{}",
            poses.family_reason
        );
        assert_eq!(
            d.calibration.identifiability.identifiable, 12,
            "seed {seed}: the defaults determine all 12"
        );
    }
}
