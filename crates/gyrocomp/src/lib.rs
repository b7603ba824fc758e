//! gyrocomp: calibrate the MEMS gyroscope of an MWD tool against the accelerometer's
//! gravity, and report the well inclination.
//!
//! The pipeline (docs/design.md): an IMU log ([`imu::read_csv`], SI units after
//! validation) gives reference epochs, the low-pass accelerometer gravity; the
//! objective J(Q) ([`objective::Objective`], paper eq. 5) compensates the gyro with a
//! candidate error model Q ([`model::ErrorModel`], eqs. 1-4), propagates the attitude
//! and measures the angle to the reference; an optimiser (PSO, MOA, IMOA, LM or IMOA+LM,
//! [`calibrate::calibrate`] with a [`calibrate::Method`]) finds Q and reports which of its
//! directions the log can identify; [`survey::survey`] turns a model into inclination,
//! toolface and azimuth every 30 s. [`sim`] makes logs whose truth is known.
//!
//! # Where it stands
//!
//! This crate is the library: no argument parser, no progress bars, no figures. Above
//! it, `gyrocomp-report` draws the tables and figures and runs the paper's experiments,
//! and `gyrocomp-cli` is the command line (docs/architecture.md). Its modules are
//! ordered; each imports only modules listed before it:
//! `choice`, `spelling`, `dual`, `stats`, `fsio`, `optim` (no gyro knowledge) / `imu` / `model` /
//! `attitude` / `session` / `objective` / `calibrate` / `wellpath` / `survey` /
//! `noise` / `interop` / `sim` / `error` (the one error type, on top of the core
//! because it gathers every module's error) / `workflow`.
//!
//! Inside a folder module, `mod.rs` is the top: its children import each other in the
//! order its docs list them and never import `mod.rs`. `crates/gyrocomp-cli/tests/architecture.rs` reads
//! the `crate::` and `super::` paths of every file and checks this rule, and that no
//! function outside tests is longer than 100 lines.
//!
//! ```
//! use gyrocomp::calibrate::{calibrate, CalibOptions, MethodKind, MethodSet};
//! use gyrocomp::objective::{Objective, ObjectiveOptions};
//! use gyrocomp::sim::multiaxis::{simulate, MultiaxisParams};
//!
//! # fn main() -> Result<(), gyrocomp::Error> {
//! // a multi-axis log: rotations about x, y and z, so all 12 parameters are identifiable
//! let sim = simulate(&MultiaxisParams::default(), 1)?;
//! let obj = Objective::new(&sim.log, &ObjectiveOptions::default())?;
//! let opts = CalibOptions {
//!     method: MethodSet::default().method(MethodKind::Lm),
//!     ..Default::default()
//! };
//! let cal = calibrate(&obj, &opts, None)?;
//! assert_eq!(cal.identifiability.identifiable, 12);
//! let (est, truth) = (cal.model.to_q(), sim.truth.model().to_q());
//! assert!(est.iter().zip(&truth).all(|(a, b)| (a - b).abs() < 2e-3));
//! assert!(cal.objective < cal.objective_initial);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

pub mod attitude;
pub mod calibrate;
pub mod choice;
pub mod dual;
pub mod error;
pub mod fsio;
pub mod imu;
pub mod interop;
pub mod model;
pub mod noise;
pub mod objective;
pub mod optim;
pub mod session;
pub mod sim;
pub mod spelling;
pub mod stats;
pub mod survey;
pub mod wellpath;
pub mod workflow;

pub use choice::Choice;
pub use error::{Error, Kind, Result};
