//! The command line (docs/cli.md): clap parsing, the commands, progress bars, on top of
//! the library (`gyrocomp`) and the reports (`gyrocomp-report`). The only crate that
//! names clap; every error it meets is a [`gyrocomp::Error`], whose kind gives the exit
//! code.
#![warn(missing_docs)]
// gyrocomp::Error is 128 bytes (a bad cell's file, line, column and value, as Strings)
// and clippy flags every function here that returns it, as it does not in the library
// that defines it. It travels once per failed command, never in a loop, so boxing it
// would buy nothing here and would change the library's error type for every caller.
#![allow(clippy::result_large_err)]

pub mod args;
pub mod calibrate;
pub mod commands;
pub mod common;
pub mod progress;
pub mod sim_args;
pub mod values;

pub use args::{Cli, Command};

use clap::Parser;

/// Parse the command line and run it; the exit code comes from the error's kind
/// ([`gyrocomp::error::Kind::exit_code`]): 0 success, 2 bad input or a file that cannot be
/// read or written, 1 an internal failure (clap itself exits 2 on bad usage).
pub fn main() -> i32 {
    // SIGINT / SIGTERM: remove the temporary files being written, then exit 130 (as a
    // shell reports an interrupted command); a failure to install the handler only
    // loses that cleanup
    let _ = ctrlc::set_handler(|| {
        gyrocomp::fsio::remove_pending();
        std::process::exit(130);
    });
    let cli = Cli::parse();
    match commands::run(cli.command) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {}", common::spelled(e.to_string()));
            e.kind().exit_code()
        }
    }
}
