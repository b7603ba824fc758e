//! gyrocomp: calibrate the MEMS gyroscope of an MWD tool against the accelerometer's
//! gravity, and report the well inclination.
//!
//! The pipeline (DESIGN.md §1): an IMU log ([`imu::read_csv`], SI units after
//! validation) gives reference epochs, the low-pass accelerometer gravity; the
//! objective J(Q) ([`objective::Objective`], paper eq. 5) compensates the gyro with a
//! candidate error model Q ([`model::ErrorModel`], eqs. 1-4), propagates the attitude
//! and measures the angle to the reference; an optimiser (PSO, MOA, IMOA, LM or IMOA+LM,
//! [`calibrate::calibrate`]) finds Q and reports which of its directions the log can
//! identify; [`survey::survey`] turns a model into inclination, toolface and azimuth
//! every 30 s. [`sim`] makes logs whose truth is known.
//!
//! ```
//! use gyrocomp::calibrate::{calibrate, CalibMethod, CalibOptions};
//! use gyrocomp::objective::{Objective, ObjectiveOptions};
//! use gyrocomp::sim::multiaxis::{simulate, MultiaxisParams};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // a multi-axis log: rotations about x, y and z, so all 12 parameters are identifiable
//! let sim = simulate(&MultiaxisParams::default(), 1)?;
//! let obj = Objective::new(&sim.log, &ObjectiveOptions::default())?;
//! let opts = CalibOptions { method: CalibMethod::Lm, ..Default::default() };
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
pub mod cli;
pub mod dual;
pub mod experiment;
pub mod imu;
pub mod kernel;
pub mod model;
pub mod objective;
pub mod optim;
pub mod report;
pub mod session;
pub mod sim;
pub mod simd;
pub mod survey;
pub mod team;
