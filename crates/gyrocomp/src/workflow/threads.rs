//! The worker pool a calibration or an analysis runs on (`--threads`, Python's
//! `threads`).

use super::limits::{self, within};
use crate::error::{Error, Result};
use crate::spelling::opt;

/// Run `f` on a worker of a rayon pool of `threads` workers (default: one per core).
///
/// Running inside the pool, rather than handing each batch to it from outside, lets the
/// calling thread evaluate its share of every batch and wakes one worker fewer: on the
/// 2-core machine it cut PSO 50 x 500 from 0.16-0.23 s to 0.15 s.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    if let Some(t) = threads {
        within(opt("threads"), t as f64, limits::THREADS, "")?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("starting the worker threads: {e}")))?;
    Ok(pool.install(f))
}
