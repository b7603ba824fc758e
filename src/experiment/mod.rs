//! The paper's experiments (section 3), statistics, tables, and the `demo`.
//!
//! - [`turntable`]: paper 3.1, convergence and the gyro axes, identifiability 2 of 12;
//! - [`drilling`]: paper 3.2, Table 1, held-out log, parameter error against the truth;
//! - [`real`]: the real hand-held log, turn integrals and static rates;
//! - [`demo`]: all three with fewer runs; [`stats`]: summaries and the rank-sum test;
//! - [`runs`]: every method over independent seeds, in parallel; [`ident`]: the
//!   identifiable subspace and the parameter-error split.
pub mod bench;
pub mod cli;
pub mod common;
pub mod demo;
pub mod drilling;
pub mod ident;
pub mod real;
pub mod runs;
pub mod stats;
pub mod turntable;

#[cfg(test)]
mod smoke;
