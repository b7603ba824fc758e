//! What several commands share: reading a log or a model as the user asked, the worker
//! pool, the check that an output can be written, the library's messages in the command
//! line's spelling.

use super::args::LogArgs;
use gyrocomp::error::{Error, Result};
use gyrocomp::imu::ImuLog;
use gyrocomp::model::ErrorModel;
use std::path::Path;

/// Read a log with the user's reading options.
pub fn load_log(a: &LogArgs) -> Result<ImuLog> {
    a.read.read(&a.log)
}

/// Read a model file, or the nominal model.
pub fn load_model(p: Option<&Path>) -> Result<ErrorModel> {
    match p {
        None => Ok(ErrorModel::nominal()),
        Some(p) => Ok(ErrorModel::load(p)?),
    }
}

/// Run `f` on a worker of a rayon pool of `threads` workers (default: one per core); see
/// [`gyrocomp::workflow::threads::with_threads`].
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    gyrocomp::workflow::threads::with_threads(threads, f)
}

/// Fail now, before any work, if `out` cannot be written.
pub fn check_out(out: &Path) -> Result<()> {
    gyrocomp::fsio::check_writable(out).map_err(|e| Error::io(out, "cannot write", e))
}

/// A library message as the command line says it: every option the library names
/// (``option `ident_se` ``, ``option `gyro_unit=deg/s` ``) as its flag (`--ident-se`,
/// `--gyro-unit deg/s`); see [`gyrocomp::spelling`].
pub fn spelled(msg: impl AsRef<str>) -> String {
    gyrocomp::spelling::respell(msg.as_ref(), gyrocomp::spelling::flag)
}

/// Print a library warning on stderr, in the command line's spelling.
pub fn warn(w: impl AsRef<str>) {
    eprintln!("warning: {}", spelled(w));
}
