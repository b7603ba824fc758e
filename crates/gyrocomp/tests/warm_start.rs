//! The whole log's eq. 5 LM starts from the fit of the log's head (the held-out check's
//! fit, `workflow::gravity`): on simulated drilling logs (vertical section, string
//! rotation with stick-slip, a connection pause) it ends no higher than LM from the box's
//! centre does; the check's own fit, which stops within a standard error
//! (`LmStop::Scored`), stops no later and ends within about one unit of χ² of the fit
//! that is reported.

use gyrocomp::calibrate::{lm_refine, lm_refine_warm, Bounds, LmSettings, LmStop, WarmStart};
use gyrocomp::model::ErrorModel;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::drilling::{simulate, DrillingParams};

#[test]
fn the_whole_log_from_its_heads_fit_ends_no_higher_than_from_the_centre() {
    for seed in 1..=3 {
        let sim = simulate(&DrillingParams::default(), seed).expect("simulation");
        let obj = Objective::new(&sim.log, &ObjectiveOptions::default()).expect("objective");
        let cut = sim.log.len() * 2 / 3;
        let (head, _) = obj.parts(cut).expect("eq. 5 splits");
        let bounds = Bounds::default();
        let lm = LmSettings::default();
        let centre = ErrorModel::nominal().to_q();
        let h = lm_refine(&head, &centre, &bounds, &lm);
        let start = WarmStart {
            q: h.q,
            nuisance: h.att,
        };
        let warm = lm_refine_warm(&obj, &start, &bounds, &lm);
        let cold = lm_refine(&obj, &centre, &bounds, &lm);
        let (jw, jc) = (
            obj.eval_with_nuisance(&warm.q, &warm.att),
            obj.eval_with_nuisance(&cold.q, &cold.att),
        );
        // the same minimum to LM's statistical stop, or a lower one
        assert!(
            jw <= jc * (1.0 + 1e-6),
            "seed {seed}: from the head {jw:e} rad, from the centre {jc:e} rad"
        );
        assert_ne!(warm.q, h.q, "seed {seed}: LM moved from the head's fit");
    }
}

#[test]
fn the_held_out_checks_fit_stops_within_a_unit_of_chi2_of_the_reported_fit() {
    let mut saved = 0;
    for seed in 1..=3 {
        let sim = simulate(&DrillingParams::default(), seed).expect("simulation");
        let obj = Objective::new(&sim.log, &ObjectiveOptions::default()).expect("objective");
        let (head, _) = obj.parts(sim.log.len() * 2 / 3).expect("eq. 5 splits");
        let (bounds, centre) = (Bounds::default(), ErrorModel::nominal().to_q());
        let fit = |stop| {
            lm_refine(
                &head,
                &centre,
                &bounds,
                &LmSettings {
                    stop,
                    ..Default::default()
                },
            )
        };
        let (reported, scored) = (fit(LmStop::Estimate), fit(LmStop::Scored));
        // ½|r|² at the end of each, and the residuals' variance σ² = |r|²/(m − p)
        let cost = |h: &[f64]| *h.last().expect("an iteration");
        let (c_rep, c_sc) = (cost(&reported.history), cost(&scored.history));
        let m = 3 * head.epochs().len();
        let sigma2 = 2.0 * c_rep / (m - 14) as f64;
        let dchi2 = 2.0 * (c_sc - c_rep) / sigma2;
        // the scored fit's remaining gain was below 1 by the undamped (linear) model;
        // 2 allows for the model's error on a surface that is not quite quadratic
        assert!(
            (-1e-6..2.0).contains(&dchi2),
            "seed {seed}: the scored fit is {dchi2} of χ² above the reported one"
        );
        assert!(
            scored.iterations <= reported.iterations,
            "seed {seed}: {} iterations scored, {} reported",
            scored.iterations,
            reported.iterations
        );
        saved += reported.iterations - scored.iterations;
    }
    // and the rule saves something on these logs (else it is not worth having)
    assert!(
        saved > 0,
        "the scored stop saved no iteration on three logs"
    );
}
