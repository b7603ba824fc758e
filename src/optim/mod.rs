//! Box-bounded optimisers behind one interface (ALGORITHMS.md).
//!
//! - [`core`]: the framework ([`Counted`], [`State`], [`Solver`], [`Termination`], [`run`]);
//! - [`pso`], [`moa`], [`imoa`]: the three metaheuristics;
//! - [`testfns`]: test functions with known optima;
//! - [`optimise`]: one call for the command line, by [`Method`].
//!
//! Every method is bit-for-bit reproducible from its seed, serial or parallel, counts
//! every evaluation, records its convergence curve and keeps candidates in the box.
pub mod core;
pub mod imoa;
pub mod lm;
pub mod moa;
pub mod problem;
pub mod pso;
pub mod testfns;

#[cfg(test)]
mod validation;

pub use self::core::{
    run, Counted, HistoryPoint, OptimResult, ParamError, Solver, State, StopReason, Termination,
};
pub use imoa::{Eq6Form, Imoa, ImoaParams, ValidImoaParams};
pub use moa::{Moa, MoaParams, ValidMoaParams};
pub use problem::Problem;
pub use pso::{Pso, PsoParams, ValidPsoParams};
pub use testfns::{TestFnKind, TestFunction};

use std::fmt;
use std::str::FromStr;

/// The metaheuristics [`optimise`] can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Global-best PSO with linearly falling inertia.
    Pso,
    /// The Meerkat Optimization Algorithm.
    Moa,
    /// The seed paper's improved MOA.
    Imoa,
}

impl Method {
    /// All methods, in the paper's order.
    pub const ALL: [Method; 3] = [Method::Pso, Method::Moa, Method::Imoa];

    /// Lower-case name ("pso", "moa", "imoa").
    pub fn name(&self) -> &'static str {
        match self {
            Method::Pso => "pso",
            Method::Moa => "moa",
            Method::Imoa => "imoa",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown method name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown optimiser `{0}` (expected pso, moa or imoa)")]
pub struct UnknownMethod(pub String);

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "pso" => Ok(Method::Pso),
            "moa" => Ok(Method::Moa),
            "imoa" => Ok(Method::Imoa),
            _ => Err(UnknownMethod(s.to_string())),
        }
    }
}

/// Run `method` with its default parameters and population `pop` on `problem`.
///
/// Errors only if `pop` is invalid for the method (PSO needs >= 1, MOA and IMOA >= 2).
pub fn optimise<P: Problem + ?Sized>(
    method: Method,
    problem: &P,
    pop: usize,
    termination: Termination,
    seed: u64,
    observer: Option<&mut dyn FnMut(&State)>,
) -> Result<OptimResult, ParamError> {
    Ok(match method {
        Method::Pso => {
            let solver = Pso::new(PsoParams::default().with_pop(pop).check()?);
            run(solver, problem, termination, seed, observer)
        }
        Method::Moa => {
            let solver = Moa::new(MoaParams::default().with_pop(pop).check()?);
            run(solver, problem, termination, seed, observer)
        }
        Method::Imoa => {
            let solver = Imoa::new(ImoaParams::default().with_pop(pop).check()?);
            run(solver, problem, termination, seed, observer)
        }
    })
}
