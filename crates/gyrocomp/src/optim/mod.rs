//! Optimisers behind one interface: box-bounded metaheuristics and least squares (docs/algorithms.md).
//!
//! - [`problem`]: what is minimised ([`Problem`], a box-bounded objective;
//!   [`LeastSquares`], residuals with an exact Jacobian);
//! - [`core`]: the framework ([`Counted`], [`State`], [`Solver`], [`Termination`], [`run`]);
//! - [`pso`], [`moa`], [`imoa`]: the three metaheuristics, solvers of any [`Problem`];
//! - [`lm`]: Levenberg-Marquardt, a solver of any [`LeastSquares`] problem under the same
//!   driver;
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
    run, Counted, HistoryPoint, Observer, OptimResult, ParamError, Solver, Stall, State,
    StopReason, Termination,
};
pub use imoa::{Eq6Form, Imoa, ImoaParams, ValidImoaParams};
pub use lm::Lm;
pub use moa::{Moa, MoaParams, ValidMoaParams};
pub use problem::{LeastSquares, Problem};
pub use pso::{Pso, PsoParams, ValidPsoParams};
pub use testfns::{TestFnKind, TestFunction};
