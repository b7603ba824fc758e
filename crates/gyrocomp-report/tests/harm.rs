//! Do no harm, as a property of `gyrocomp calibrate`'s defaults over the class of real
//! sessions: 100 sessions drawn from `sim::classes` (factory-calibrated, industrial,
//! consumer and hobby sensors and 15-35 % scale errors; poses on a fixture, held by hand
//! with tremor, or short stops; exact, millisecond, jittered and host-tick clocks;
//! leading, trailing and centred gyro samples with a group delay; dropped samples;
//! warm-up drift), each calibrated on its first 60 % and scored on its later poses
//! against the truth (`experiment::harm`).
//!
//! Tolerances: a session may end worse than the better of the raw gyro and a bias-only
//! correction from the same first part only within the noise of that comparison (its
//! mean squared later-pose angle no more than two standard errors of the paired
//! difference above the baseline's, or within 5 % / 0.03 deg of it); and the defaults
//! must also help where there is something to correct: over the sessions, the written
//! calibration's later-pose RMS is on geometric average below a third of the better
//! baseline's (measured while building this: about a tenth).

use gyrocomp::workflow::CalibrateSettings;
use gyrocomp_report::experiment::harm::{evaluate_seed, HarmRow};

#[test]
fn the_defaults_never_harm_a_session_of_the_class() {
    let settings = CalibrateSettings::default()
        .check()
        .expect("the defaults are valid");
    let rows: Vec<HarmRow> = (1..=100)
        .map(|seed| evaluate_seed(seed, &settings).unwrap_or_else(|e| panic!("seed {seed}: {e}")))
        .collect();
    let harmed: Vec<String> = rows
        .iter()
        .filter(|r| r.harmed)
        .map(|r| {
            format!(
                "seed {} ({}): written {:.3} deg against raw {:.3}, bias only {:.3} ({})",
                r.seed, r.label, r.written_deg, r.raw_deg, r.bias_deg, r.family
            )
        })
        .collect();
    assert!(harmed.is_empty(), "harmed:\n{}", harmed.join("\n"));
    let scored: Vec<&HarmRow> = rows.iter().filter(|r| r.later > 0).collect();
    assert!(scored.len() >= 95, "{} sessions scored", scored.len());
    let log_ratio: f64 = scored
        .iter()
        .map(|r| (r.written_deg.max(1e-4) / r.raw_deg.min(r.bias_deg).max(1e-4)).ln())
        .sum::<f64>()
        / scored.len() as f64;
    let ratio = log_ratio.exp();
    eprintln!(
        "{} sessions: written / better baseline {ratio:.3} (geometric mean); {} within \
         noise but beyond 5 %",
        scored.len(),
        rows.iter().filter(|r| r.beyond_tolerance).count()
    );
    assert!(ratio < 1.0 / 3.0, "the defaults do not help: ratio {ratio}");
}
