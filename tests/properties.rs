//! Properties that hold for every simulated log: the true model compensates a log down to
//! its noise floor, and the library's survey agrees with the simulator's own (independent)
//! propagation.

use gyrocomp::model::ErrorModel;
use gyrocomp::sim::drilling::{simulate, DrillingParams};
use gyrocomp::survey::{survey, SurveyOptions};
use proptest::prelude::*;

fn short_drilling(tool_seed: u64) -> DrillingParams {
    let mut p = DrillingParams {
        duration_s: 150.0,
        connection_at_s: 70.0,
        connection_s: 40.0,
        ..Default::default()
    };
    p.tool.tool_seed = tool_seed;
    p
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    /// With the true error model, the gyro inclination error (30 s stations, against the
    /// true inclination) falls to the noise floor: under 0.35 deg (ARW and bias
    /// instability over 150 s, plus the accelerometer-aligned start), and below a tenth of
    /// the raw error whenever the raw error is large.
    #[test]
    fn true_model_compensates_to_the_noise_floor(seed in 1u64..1000, tool_seed in 1u64..50) {
        let sim = simulate(&short_drilling(tool_seed), seed).unwrap();
        let truth = sim.truth.model();
        let true_inc: Vec<f64> = sim
            .truth_angles()
            .iter()
            .map(|r| r.1)
            .collect();
        let err = |m: &ErrorModel| -> f64 {
            survey(&sim.log, m, &SurveyOptions::default())
                .iter()
                .map(|s| (s.inc_gyro_deg - true_inc[s.sample]).abs())
                .fold(0.0, f64::max)
        };
        let raw = err(&ErrorModel::nominal());
        let comp = err(&truth);
        prop_assert!(comp < 0.35, "compensated peak {comp} deg (raw {raw})");
        if raw > 3.0 {
            prop_assert!(comp < 0.1 * raw, "compensated {comp} vs raw {raw}");
        }
    }

    /// The survey's gyro inclination (library propagation from the accelerometer
    /// alignment) matches the simulator's independent propagation from the true start to
    /// within the alignment error (the first second of a static start: < 0.05 deg).
    #[test]
    fn survey_matches_the_simulators_propagation(seed in 1u64..1000) {
        let sim = simulate(&short_drilling(1), seed).unwrap();
        let m = ErrorModel::nominal();
        let ours = survey(&sim.log, &m, &SurveyOptions::default());
        let theirs = sim.gyro_inclination_error(&m, 30.0);
        let true_inc: Vec<f64> = sim.truth_angles().iter().map(|r| r.1).collect();
        for (s, (_, e)) in ours.iter().skip(1).zip(theirs.iter()) {
            let ours_err = s.inc_gyro_deg - true_inc[s.sample];
            prop_assert!((ours_err - e).abs() < 0.05, "{} vs {} at {} s", ours_err, e, s.t_s);
        }
    }
}
