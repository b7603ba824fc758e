//! Report files, each written whole or not at all ([`gyrocomp::fsio::write_atomic`]).

use gyrocomp::error::{Error, Result};
use std::path::Path;

/// Write `bytes` to `path` atomically (temporary file, then rename).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    gyrocomp::fsio::write_atomic(path, bytes).map_err(|e| Error::io(path, "cannot write", e))
}

/// Write a JSON document (pretty-printed) to `path` atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let mut text = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::Internal(format!("{}: serialising: {e}", path.display())))?;
    text.push(b'\n');
    write_file(path, &text)
}
