//! Writing a log: canonical columns `t,gx,gy,gz,ax,ay,az` (+ `mx,my,mz`, + `temp_c`, + `md`), SI
//! units, each value in Rust's shortest round-trip form (`{:?}`, e.g. `0.01`, `-1.5e-7`),
//! so a write/read round trip is bit-exact. The file is written atomically
//! ([`crate::fsio::write_atomic`]).

use super::error::ImuError;
use super::log::ImuLog;
use crate::fsio::write_atomic_with;
use std::io::Write;
use std::path::Path;

/// Write a log in the canonical format, atomically, streamed row by row (the text is
/// never held whole: memory stays that of the log).
pub fn write_csv(path: &Path, log: &ImuLog) -> Result<(), ImuError> {
    let invalid = |reason| ImuError::InvalidLog {
        file: path.display().to_string(),
        reason,
    };
    let header = check(log).map_err(invalid)?;
    write_atomic_with(path, |w| write_rows(w, log, &header)).map_err(|e| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot write: {e}"),
    })
}

/// The canonical header of a log with these optional columns.
pub fn header_of(log: &ImuLog) -> Vec<&'static str> {
    let mut header = vec!["t", "gx", "gy", "gz", "ax", "ay", "az"];
    if log.mag.is_some() {
        header.extend(["mx", "my", "mz"]);
    }
    if log.temp_c.is_some() {
        header.push("temp_c");
    }
    if log.md.is_some() {
        header.push("md");
    }
    header
}

/// Write `log`'s rows (one chunk of a longer log; no header) to `w` after checking them
/// as [`write_csv`] does (equal lengths, every value finite, the columns `header` names).
pub fn write_chunk(w: &mut dyn Write, log: &ImuLog, header: &[&str]) -> Result<(), ImuError> {
    let invalid = |reason| ImuError::InvalidLog {
        file: log.name(),
        reason,
    };
    let h = check(log).map_err(invalid)?;
    if h != header {
        return Err(invalid(format!(
            "the chunk has the columns {} but the file {}",
            h.join(","),
            header.join(",")
        )));
    }
    write_body(w, log, header.len()).map_err(|e| ImuError::Io {
        path: log.source.clone().unwrap_or_default(),
        msg: format!("cannot write: {e}"),
    })
}

/// The header of a log that can be written: equal lengths, every value finite.
fn check(log: &ImuLog) -> Result<Vec<&'static str>, String> {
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
    if let Some(md) = &log.md {
        check_len("md", md.len())?;
    }
    let header = header_of(log);
    let mut row: Vec<f64> = Vec::with_capacity(header.len());
    for k in 0..n {
        fill_row(&mut row, log, k);
        if let Some((j, v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(format!("sample {k}: `{}` is {v}", header[j]));
        }
    }
    Ok(header)
}

/// The values of sample `k`, in the header's order.
fn fill_row(row: &mut Vec<f64>, log: &ImuLog, k: usize) {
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
    if let Some(md) = &log.md {
        row.push(md[k]);
    }
}

/// The header and every row (values checked by [`check`]).
fn write_rows(w: &mut dyn Write, log: &ImuLog, header: &[&str]) -> std::io::Result<()> {
    writeln!(w, "{}", header.join(","))?;
    write_body(w, log, header.len())
}

/// Every row of `log` in the canonical form.
fn write_body(w: &mut dyn Write, log: &ImuLog, width: usize) -> std::io::Result<()> {
    let mut row: Vec<f64> = Vec::with_capacity(width);
    let mut line = String::with_capacity(256);
    for k in 0..log.t.len() {
        fill_row(&mut row, log, k);
        line.clear();
        for (j, v) in row.iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            // the shortest text that parses back to the same f64, as `{:?}` writes it
            super::shortest::push_shortest(&mut line, *v);
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}
