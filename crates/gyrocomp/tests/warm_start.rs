//! The whole log's eq. 5 LM starts from the fit of the log's head (the held-out check's
//! fit, `workflow::gravity`): on simulated drilling logs (vertical section, string
//! rotation with stick-slip, a connection pause) it ends no higher than LM from the box's
//! centre does.

use gyrocomp::calibrate::{lm_refine, lm_refine_warm, Bounds, LmSettings, WarmStart};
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
