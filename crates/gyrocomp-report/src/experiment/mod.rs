//! The paper's experiments (section 3), statistics, tables, and the `demo`.
//!
//! Each experiment is `compute(&Config) -> Outcome` (plain, serialisable data: every run,
//! every row of every table, the data of every figure) and `report::report(&Outcome)`
//! (tables, figures, markdown, `summary.json`), so that what an experiment finds is
//! tested apart from how it is shown.
//!
//! - [`turntable`]: paper 3.1, convergence and the gyro axes, identifiability 2 of 12;
//! - [`drilling`]: paper 3.2, Table 1, held-out log, parameter error against the truth;
//! - [`real`]: the real hand-held log, turn integrals and static rates;
//! - [`demo`]: all three with fewer runs; [`bench`](mod@bench): this machine's speed,
//!   against the limit [`machine`] states (CPU, vector width as executed, clock);
//! - [`settings`]: what runs; [`runs`]: every method over independent seeds, in
//!   parallel, with progress (statistics: [`gyrocomp::stats`]);
//!   [`ident`]: the identifiable subspace and the parameter-error split;
//!   [`common`]: labels, colours and the figures the experiments share.
pub mod bench;
pub mod common;
pub mod demo;
pub mod drilling;
pub mod harm;
pub mod ident;
pub mod machine;
pub mod real;
pub mod runs;
pub mod settings;
pub mod turntable;

#[cfg(test)]
mod smoke;
