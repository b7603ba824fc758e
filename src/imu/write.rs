//! Writing a log: canonical columns `t,gx,gy,gz,ax,ay,az` (+ `mx,my,mz`, + `temp_c`), SI
//! units, each value in Rust's shortest round-trip form (`{:?}`, e.g. `0.01`, `-1.5e-7`),
//! so a write/read round trip is bit-exact. The file is written atomically
//! ([`crate::fsio::write_atomic`]).

use super::error::ImuError;
use super::log::ImuLog;
use crate::fsio::write_atomic;
use std::fmt::Write as _;
use std::path::Path;

/// Write a log in the canonical format, atomically.
pub fn write_csv(path: &Path, log: &ImuLog) -> Result<(), ImuError> {
    let text = format_csv(log).map_err(|reason| ImuError::InvalidLog {
        file: path.display().to_string(),
        reason,
    })?;
    write_atomic(path, text.as_bytes()).map_err(|e| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot write: {e}"),
    })
}

/// The canonical CSV text of a log, or why the log cannot be written.
fn format_csv(log: &ImuLog) -> Result<String, String> {
    let n = log.t.len();
    let check_len = |what: &str, len: usize| {
        if len == n {
            Ok(())
        } else {
            Err(format!("{what} has {len} samples but t has {n}"))
        }
    };
    check_len("gyro", log.gyro.len())?;
    check_len("accel", log.accel.len())?;
    if let Some(m) = &log.mag {
        check_len("mag", m.len())?;
    }
    if let Some(tc) = &log.temp_c {
        check_len("temp_c", tc.len())?;
    }
    let mut header = vec!["t", "gx", "gy", "gz", "ax", "ay", "az"];
    if log.mag.is_some() {
        header.extend(["mx", "my", "mz"]);
    }
    if log.temp_c.is_some() {
        header.push("temp_c");
    }
    let mut out = String::with_capacity(32 + n * 20 * header.len());
    out.push_str(&header.join(","));
    out.push('\n');
    let mut row: Vec<f64> = Vec::with_capacity(header.len());
    for k in 0..n {
        row.clear();
        row.push(log.t[k]);
        row.extend(log.gyro[k]);
        row.extend(log.accel[k]);
        if let Some(m) = &log.mag {
            row.extend(m[k]);
        }
        if let Some(tc) = &log.temp_c {
            row.push(tc[k]);
        }
        for (j, v) in row.iter().enumerate() {
            if !v.is_finite() {
                return Err(format!("sample {k}: `{}` is {v}", header[j]));
            }
            if j > 0 {
                out.push(',');
            }
            // `{:?}` is the shortest text that parses back to the same f64.
            let _ = write!(out, "{v:?}");
        }
        out.push('\n');
    }
    Ok(out)
}
