//! What an experiment runs: which methods with which parameters, over which seeds, with
//! which budget and box. Plain data with `Default` (the command line's defaults) and one
//! check.

use gyrocomp::calibrate::{Bounds, CalibOptions, MethodKind, MethodSet, IDENT_SE_LIMIT};
use gyrocomp::error::{Error, Result};
use gyrocomp::optim::Termination;

/// Methods, seeds and optimiser options of an experiment.
///
/// Invariant (after [`Settings::check`]): `1 <= runs <= 1000`, every method's parameters
/// valid, the budget at least one iteration.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Parameters of every method.
    pub methods: MethodSet,
    /// The methods to run, in report order.
    pub kinds: Vec<MethodKind>,
    /// Runs per stochastic method (LM runs once).
    pub runs: usize,
    /// Seed of the first run; run r uses `first_seed + r`.
    pub first_seed: u64,
    /// When the metaheuristics stop.
    pub budget: Termination,
    /// The box.
    pub bounds: Bounds,
    /// The identifiability rule: a parameter or direction is determined when its standard
    /// error (from the log's residual noise) is at most this fraction of its box half-width.
    pub ident_threshold: f64,
    /// The worker threads the user asked for (recorded in the summary; `None` = all).
    pub threads: Option<usize>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            methods: MethodSet::default(),
            kinds: MethodKind::ALL.to_vec(),
            runs: 30,
            first_seed: 1,
            budget: Termination::iters(500),
            bounds: Bounds::default(),
            ident_threshold: IDENT_SE_LIMIT,
            threads: None,
        }
    }
}

impl Settings {
    /// Reject settings out of range (the message names the option).
    pub fn check(&self) -> Result<()> {
        if self.runs == 0 {
            return Err(Error::bad_input("--runs must be at least 1"));
        }
        if self.runs > 1000 {
            return Err(Error::bad_input(format!(
                "--runs must be at most 1000, got {}",
                self.runs
            )));
        }
        self.bounds.check().map_err(Error::BadInput)?;
        if self.methods.pop() < 2 {
            return Err(Error::bad_input(format!(
                "--pop must be at least 2, got {}",
                self.methods.pop()
            )));
        }
        if self.budget.max_iters == 0 {
            return Err(Error::bad_input("--iters must be at least 1"));
        }
        for k in &self.kinds {
            self.options(*k, self.first_seed).check()?;
        }
        Ok(())
    }

    /// The calibration options of method `kind` with `seed`.
    pub fn options(&self, kind: MethodKind, seed: u64) -> CalibOptions {
        CalibOptions {
            method: self.methods.method(kind),
            budget: self.budget,
            seed,
            bounds: self.bounds,
            ident_threshold: self.ident_threshold,
            team: true,
            start: None,
        }
    }

    /// The seeds of method `kind`: `runs` seeds, or one for the deterministic LM.
    pub fn seeds(&self, kind: MethodKind) -> Vec<u64> {
        let n = if kind.is_stochastic() { self.runs } else { 1 };
        (0..n as u64).map(|r| self.first_seed + r).collect()
    }

    /// True when IMOA+LM runs are derived from IMOA's (both listed).
    pub fn derives_imoa_lm(&self) -> bool {
        self.kinds.contains(&MethodKind::Imoa) && self.kinds.contains(&MethodKind::ImoaLm)
    }

    /// The iteration count of the metaheuristics.
    pub fn iters(&self) -> u64 {
        self.budget.max_iters
    }

    /// JSON of the settings (for summary.json).
    pub fn to_json(&self) -> serde_json::Value {
        let m = &self.methods;
        serde_json::json!({
            "methods": self.kinds.iter().map(|k| k.name()).collect::<Vec<_>>(),
            "runs_per_stochastic_method": self.runs,
            "seeds": format!("{}..{}", self.first_seed, self.first_seed + self.runs.max(1) as u64 - 1),
            "pop": m.pop(),
            "iters": self.iters(),
            "max_evals": self.budget.max_evals,
            "threads": self.threads,
            "p_half_width": self.bounds.p_half,
            "bias_half_width_deg_s": self.bounds.bias_half_rad_s.to_degrees(),
            "lm_mode": format!("{:?}", m.lm.mode).to_lowercase(),
            "lm_attitude": m.lm.attitude,
            "imoa_reference": format!("{:?}", m.imoa.reference).to_lowercase(),
            "eq6": format!("{:?}", m.imoa.params.eq6).to_lowercase(),
            "ident_threshold": self.ident_threshold,
        })
    }

    /// The settings as markdown bullet points.
    pub fn describe(&self) -> String {
        let m = &self.methods;
        format!(
            "- Methods: {}; {} run(s) per stochastic method (seeds {}..{}), LM once (deterministic)\n\
             - Population {}, {} iterations{}; box: ±{} on each P entry, ±{} deg/s on each bias \
             (scaled coordinates x = (Q - Q_nominal)/half-width)\n\
             - LM: {} mode, initial roll/pitch {}; IMOA Q_ref (eq. 8): {}; eq. 6: {} reading\n\
             - Identifiability: a parameter or direction counts as determined when its standard \
             error, from the log's residual noise, is at most {} of its box half-width \
             (`--ident-se`)\n",
            self.kinds
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", "),
            self.runs,
            self.first_seed,
            self.first_seed + self.runs.max(1) as u64 - 1,
            m.pop(),
            self.iters(),
            self.budget
                .max_evals
                .map(|e| format!(" (at most {e} evaluations)"))
                .unwrap_or_default(),
            self.bounds.p_half,
            self.bounds.bias_half_rad_s.to_degrees(),
            format!("{:?}", m.lm.mode).to_lowercase(),
            match (m.lm.attitude, m.lm.reference_offset) {
                (true, true) => "estimated jointly, with a body-frame reference offset",
                (true, false) => "estimated jointly",
                (false, true) => "fixed; a body-frame reference offset estimated",
                (false, false) => "fixed",
            },
            format!("{:?}", m.imoa.reference).to_lowercase(),
            format!("{:?}", m.imoa.params.eq6).to_lowercase(),
            self.ident_threshold,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_seeds_and_checks() {
        let s = Settings {
            runs: 3,
            first_seed: 7,
            ..Default::default()
        };
        assert!(s.check().is_ok());
        assert_eq!(s.methods.pop(), 50);
        assert_eq!(s.seeds(MethodKind::Imoa), vec![7, 8, 9]);
        assert_eq!(s.seeds(MethodKind::Lm), vec![7]);
        assert!(s.describe().contains("seeds 7..9"));
        assert_eq!(s.to_json()["pop"], 50);
        assert_eq!(s.to_json()["bias_half_width_deg_s"], 2.0);
        assert!(Settings {
            runs: 0,
            ..s.clone()
        }
        .check()
        .is_err());
        let small = Settings {
            methods: MethodSet::default().with_pop(1),
            ..s.clone()
        };
        assert!(small.check().is_err());
        let o = s.options(MethodKind::Moa, 9);
        assert_eq!((o.method.kind(), o.seed), (MethodKind::Moa, 9));
    }
}
