//! The command line (DESIGN §8). Library errors are `thiserror` enums; here they become
//! `anyhow` errors, and [`exit_code`] maps bad usage and bad input to 2, the rest to 1.

pub mod args;
pub mod commands;
pub mod progress;

use clap::{Parser, Subcommand};

/// gyrocomp: calibrate the MEMS gyroscope of an MWD tool against the accelerometer's
/// gravity, and see what it does to the well inclination.
#[derive(Parser, Debug)]
#[command(name = "gyrocomp", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
// The variants hold parsed arguments, built once per process: their size is irrelevant.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Simulate a log with known truth (imu.csv, truth.json, truth_inclination.csv).
    Simulate(args::SimulateArgs),
    /// Print the objective J (deg) of a log under a model (nominal by default).
    Objective(args::ObjectiveCmd),
    /// Identify the 12 gyro error parameters of a log (writes params.json).
    Calibrate(args::CalibrateCmd),
    /// Apply a model to a log's gyro (writes a canonical imu.csv).
    Compensate(args::CompensateCmd),
    /// Inclination, toolface (and azimuth) every N seconds, accelerometer vs gyro.
    Survey(args::SurveyCmd),
    /// Run one of the paper's experiments with statistics, figures and a report.
    Experiment(args::ExperimentCmd),
    /// Both experiments and the real log with fewer runs: the built-in showcase.
    Demo(args::DemoCmd),
    /// Measure this machine: ns per sample per candidate, and end-to-end times.
    Bench(args::BenchCmd),
}

/// Input the user can fix (bad file, bad option): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Exit code of an error: 2 for bad usage or bad input, 1 for internal failures.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    for cause in e.chain() {
        if cause.is::<BadInput>()
            || cause.is::<crate::imu::ImuError>()
            || cause.is::<crate::model::ModelError>()
            || cause.is::<crate::objective::ObjectiveError>()
            || cause.is::<crate::sim::SimError>()
            || cause.is::<crate::optim::ParamError>()
        {
            if let Some(crate::imu::ImuError::Io { .. }) =
                cause.downcast_ref::<crate::imu::ImuError>()
            {
                // unreadable input is the user's; a failed write is ours
                let msg = cause.to_string();
                return if msg.contains("cannot write") { 1 } else { 2 };
            }
            return 2;
        }
    }
    1
}

/// Parse the command line and run it.
pub fn main() -> i32 {
    let cli = Cli::parse();
    match commands::run(cli.command) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            exit_code(&e)
        }
    }
}
