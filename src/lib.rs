//! gyrocomp: calibrate the MEMS gyroscope of an MWD tool against the accelerometer's
//! gravity, and report the well inclination.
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
pub mod sim;
pub mod survey;
