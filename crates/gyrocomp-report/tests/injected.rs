//! The fault-injection suite: every fault of `sim::inject::Fault::SUITE` (int16 and
//! low-range clipping, stuck gyro and accelerometer channels, a 20 rad/s spike inside a
//! pose, a dropped sample, deg/s read as rad/s, host stamps in ticks) injected into the
//! calibrated part of sessions of the class (`sim::classes`), calibrated from the
//! defaults and scored on the later poses against the truth (`experiment::harm`).
//!
//! The property: the written calibration is never worse than the better of raw and a
//! bias-only correction (beyond the harness' tolerance and noise) unless a warning names
//! the fault; a refusal names it too; and nothing panics.

use gyrocomp::sim::classes::draw;
use gyrocomp::sim::inject::Fault;
use gyrocomp::workflow::CalibrateSettings;
use gyrocomp_report::experiment::harm::{evaluate_injected, Injected};

/// Sessions per fault (seeds 201..: not the harm test's 1..=100).
const SESSIONS: u64 = 6;

#[test]
fn no_fault_harms_silently() {
    let settings = CalibrateSettings::default()
        .check()
        .expect("the defaults are valid");
    let mut silent = Vec::new();
    let mut refused = 0;
    let mut named = 0;
    for fault in Fault::SUITE {
        for seed in 201..201 + SESSIONS {
            let d = draw(seed);
            let what = format!("{} on seed {seed} ({})", fault.name(), d.label());
            match evaluate_injected(&d, &settings, fault).unwrap_or_else(|e| panic!("{what}: {e}"))
            {
                Injected::Refused(m) => {
                    refused += 1;
                    // a refusal of the wrong unit must say so; other refusals are the
                    // log's own (no poses left, ...) and are honest too
                    if fault == Fault::DegAsRad && !m.contains(fault.keyword()) {
                        silent.push(format!("{what}: refused without naming it: {m}"));
                    }
                }
                Injected::Calibrated(row, warnings) => {
                    let says = warnings.iter().any(|w| w.contains(fault.keyword()));
                    named += usize::from(says);
                    if row.harmed && !says {
                        silent.push(format!(
                            "{what}: written {:.3} deg against raw {:.3}, bias only {:.3} \
                             ({}), no warning on it: {warnings:?}",
                            row.written_deg, row.raw_deg, row.bias_deg, row.family
                        ));
                    }
                    if fault == Fault::DegAsRad {
                        silent.push(format!("{what}: a wrong unit was calibrated"));
                    }
                }
            }
        }
    }
    eprintln!(
        "{} runs: {refused} refused, {named} with a warning naming the fault",
        Fault::SUITE.len() as u64 * SESSIONS
    );
    assert!(silent.is_empty(), "silent harm:\n{}", silent.join("\n"));
}
