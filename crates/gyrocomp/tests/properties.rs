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

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    /// A station the survey calls quasi-static has an accelerometer inclination within
    /// 0.1 deg of the truth (the accelerometer noise over a 1 s window and the simulated
    /// accelerometer errors are a few hundredths): the marking is what makes the
    /// accelerometer a fair reference there. The start and the connection are at rest,
    /// so some station is quasi-static; 30 s stations every 10 s over 150 s of drilling
    /// leave some moving ones too.
    #[test]
    fn quasi_static_stations_have_a_fair_accelerometer(seed in 1u64..1000) {
        let sim = simulate(&short_drilling(1), seed).unwrap();
        let true_inc: Vec<f64> = sim.truth_angles().iter().map(|r| r.1).collect();
        let opts = SurveyOptions { every_s: 10.0, ..SurveyOptions::default() };
        let st = survey(&sim.log, &ErrorModel::nominal(), &opts);
        let rest: Vec<_> = st.iter().filter(|s| s.quasi_static).collect();
        prop_assert!(!rest.is_empty() && rest.len() < st.len(), "{} of {}", rest.len(), st.len());
        for s in rest {
            let e = s.inc_accel_deg - true_inc[s.sample];
            prop_assert!(e.abs() < 0.1, "accelerometer off by {e} deg at {} s", s.t_s);
        }
    }
}
