//! The library's one error type, [`Error`], and its [`Kind`].
//!
//! Every core module reports failures in its own `thiserror` enum, precise enough to test
//! against ([`crate::imu::ImuError`] names the file, line and column of a bad cell). This
//! module sits on top of the core and gathers them: `Error` wraps each module's error
//! (`?` converts), adds the few errors of the layers above (bad options, output files),
//! and classifies every one into a [`Kind`]. The command line maps the kind to its exit
//! code ([`Kind::exit_code`]); nothing matches on message text.

use crate::calibrate::CalibError;
use crate::imu::ImuError;
use crate::model::ModelError;
use crate::objective::ObjectiveError;
use crate::optim::ParamError;
use crate::session::SessionError;
use crate::sim::SimError;
use std::path::{Path, PathBuf};

/// What kind of failure an error is, which decides who can fix it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The user's input (a file's content, an option) is wrong: they can fix it.
    BadInput,
    /// A file could not be read or written (missing, no permission, disk full).
    Io,
    /// A bug or an impossible state inside gyrocomp.
    Internal,
}

impl Kind {
    /// The command line's exit code: 2 for bad input and for files the user named that
    /// cannot be read or written, 1 for internal failures.
    pub fn exit_code(self) -> i32 {
        match self {
            Kind::BadInput | Kind::Io => 2,
            Kind::Internal => 1,
        }
    }
}

/// Any failure of the library (see the module docs).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a log.
    #[error(transparent)]
    Imu(#[from] ImuError),
    /// Reading an error-model file.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Building an objective.
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    /// An optimiser parameter.
    #[error(transparent)]
    Optim(#[from] ParamError),
    /// A calibration.
    #[error(transparent)]
    Calib(#[from] CalibError),
    /// A simulation.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Preparing a real log (clock, statics, accelerometer, sections).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// Reading or writing another tool's calibration file.
    #[error(transparent)]
    Interop(#[from] crate::interop::InteropError),
    /// An option or input the user can fix, in words.
    #[error("{0}")]
    BadInput(String),
    /// A file that cannot be read or written.
    #[error("{}: {msg}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What failed, e.g. `cannot write: Permission denied (os error 13)`.
        msg: String,
    },
    /// A failure inside gyrocomp, in words.
    #[error("{0}")]
    Internal(String),
    /// Another error, with what was being done.
    #[error("{context}: {source}")]
    Context {
        /// What was being done, e.g. `objective (static-only)`.
        context: String,
        /// The error.
        source: Box<Error>,
    },
}

/// A result with the library's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Bad input described in words.
    pub fn bad_input(msg: impl Into<String>) -> Self {
        Error::BadInput(msg.into())
    }

    /// A file operation on `path` that failed with `e`; `what` is e.g. `cannot write`.
    pub fn io(path: &Path, what: &str, e: impl std::fmt::Display) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            msg: format!("{what}: {e}"),
        }
    }

    /// This error with what was being done in front of it.
    pub fn context(self, context: impl Into<String>) -> Self {
        Error::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }

    /// The kind of this error.
    pub fn kind(&self) -> Kind {
        match self {
            Error::Imu(e) => imu_kind(e),
            Error::Model(ModelError::Io { .. }) => Kind::Io,
            Error::Model(_) => Kind::BadInput,
            Error::Objective(_) | Error::Optim(_) | Error::BadInput(_) => Kind::BadInput,
            Error::Calib(e) => calib_kind(e),
            Error::Sim(SimError::Io { .. }) => Kind::Io,
            Error::Sim(SimError::Imu(e)) => imu_kind(e),
            Error::Sim(_) => Kind::BadInput,
            Error::Session(SessionError::Io { .. }) => Kind::Io,
            Error::Session(e) if !e.is_bad_input() => Kind::Internal,
            Error::Session(_) => Kind::BadInput,
            Error::Interop(_) => Kind::BadInput,
            Error::Io { .. } => Kind::Io,
            Error::Internal(_) => Kind::Internal,
            Error::Context { source, .. } => source.kind(),
        }
    }
}

/// The kind of a log error: unreadable or unwritable files are [`Kind::Io`], a log the
/// library itself built wrong is [`Kind::Internal`], every content error is bad input.
fn imu_kind(e: &ImuError) -> Kind {
    match e {
        ImuError::Io { .. } => Kind::Io,
        ImuError::InvalidLog { .. } => Kind::Internal,
        _ => Kind::BadInput,
    }
}

/// The kind of a calibration error.
fn calib_kind(e: &CalibError) -> Kind {
    match e {
        CalibError::Objective(_) | CalibError::Optim(_) | CalibError::Option(_) => Kind::BadInput,
    }
}

/// Adds what was being done to a failure (`result.context("reading the sections")?`).
pub trait ResultExt<T> {
    /// Wrap the error with `context`.
    fn context(self, context: impl Into<String>) -> Result<T>;
    /// Wrap the error with a lazily built context.
    fn with_context<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Error>> ResultExt<T> for std::result::Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| e.into().context(context))
    }
    fn with_context<S: Into<String>>(self, f: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| e.into().context(f()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_and_exit_codes() {
        let io = Error::io(Path::new("/x/out.json"), "cannot write", "denied");
        assert_eq!(io.kind(), Kind::Io);
        assert_eq!(io.kind().exit_code(), 2);
        assert_eq!(io.to_string(), "/x/out.json: cannot write: denied");
        let bad = Error::bad_input("--pop must be at least 2");
        assert_eq!(bad.kind(), Kind::BadInput);
        let ctx = bad.context("calibrate");
        assert_eq!(ctx.kind(), Kind::BadInput);
        assert_eq!(ctx.to_string(), "calibrate: --pop must be at least 2");
        assert_eq!(Error::Internal("x".into()).kind().exit_code(), 1);
        let e: Error = ImuError::Empty {
            file: "a.csv".into(),
        }
        .into();
        assert_eq!(e.kind(), Kind::BadInput);
        let e: Error = ImuError::Io {
            path: "a.csv".into(),
            msg: "cannot read: gone".into(),
        }
        .into();
        assert_eq!(e.kind(), Kind::Io);
        let e: Error = ImuError::InvalidLog {
            file: "a.csv".into(),
            reason: "lengths".into(),
        }
        .into();
        assert_eq!(e.kind(), Kind::Internal);
    }
}
