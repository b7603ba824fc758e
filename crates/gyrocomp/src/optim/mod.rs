//! Box-bounded optimisers behind one interface (docs/algorithms.md).
//!
//! - [`core`]: the framework ([`Counted`], [`State`], [`Solver`], [`Termination`], [`run`]);
//! - [`pso`], [`moa`], [`imoa`]: the three metaheuristics;
//! - [`lm`]: Levenberg-Marquardt for least-squares problems with an exact Jacobian;
//! - [`testfns`]: test functions with known optima.
//!
//! Which method a calibration runs, with which parameters, is
//! [`crate::calibrate::Method`]; this module knows nothing of gyros.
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
    run, Counted, HistoryPoint, Observer, OptimResult, ParamError, Solver, State, StopReason,
    Termination,
};
pub use imoa::{Eq6Form, Imoa, ImoaParams, ValidImoaParams};
pub use moa::{Moa, MoaParams, ValidMoaParams};
pub use problem::Problem;
pub use pso::{Pso, PsoParams, ValidPsoParams};
pub use testfns::{TestFnKind, TestFunction};
