//! gyrocomp's reports, above the library (`gyrocomp`) and below the command line:
//! markdown and CSV tables, figures (SVG drawn with plotters, PNG rendered from the SVG
//! with resvg), the machine and the date, atomic report files; and the paper's
//! experiments, the demo and the bench ([`experiment`]), which compute plain outcomes
//! and report them with the above.
//!
//! Every file goes through [`write_file`], which writes to a temporary file and renames
//! it (docs/design.md §7), so a crash never leaves a half-written report.

#![warn(missing_docs)]
// gyrocomp::Error is 128 bytes (a bad cell's file, line, column and value, as Strings)
// and clippy flags every function here that returns it, as it does not in the library
// that defines it. It travels once per failed command, never in a loop, so boxing it
// would buy nothing here and would change the library's error type for every caller.
#![allow(clippy::result_large_err)]

pub mod experiment;
pub mod figure;
pub mod files;
pub mod noise;
pub mod summary;
pub mod table;

pub use figure::{Figure, Panel, Series, Style};
pub use files::{write_file, write_json};
pub use table::Table;

/// The machine a report was produced on.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Machine {
    /// Logical CPUs available to this process (`nproc`).
    pub nproc: usize,
    /// CPU model from `/proc/cpuinfo` (`unknown` when unavailable).
    pub cpu_model: String,
    /// Operating system and architecture.
    pub os: String,
}

/// The machine this process runs on.
pub fn machine() -> Machine {
    let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    Machine {
        nproc: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        cpu_model,
        os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
    }
}

impl Machine {
    /// One markdown line: `2 CPUs (nproc), Intel(R) ..., linux x86_64`.
    pub fn describe(&self) -> String {
        format!(
            "{} CPUs (nproc), {}, {}",
            self.nproc, self.cpu_model, self.os
        )
    }
}

/// The current UTC date and time, `YYYY-MM-DD HH:MM UTC`.
pub fn now_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    format_utc(secs)
}

/// `YYYY-MM-DD HH:MM UTC` of seconds since the Unix epoch (proleptic Gregorian).
pub fn format_utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // civil-from-days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

/// `mean ± std` with `prec` decimals (`mean` alone when there is one value).
pub fn pm(mean: f64, std: f64, n: usize, prec: usize) -> String {
    if n <= 1 {
        format!("{mean:.prec$}")
    } else {
        format!("{mean:.prec$} ± {std:.prec$}")
    }
}

/// A p-value for a table: `< 0.001`, else three decimals; `n/a` for NaN.
pub fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "n/a".into()
    } else if p < 0.001 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

/// The markdown header every report starts with: title, the opening paragraph (in
/// words: what was calibrated, how well, what to trust; left out when empty), then
/// date, machine and command.
pub fn header(title: &str, opening: &str, command: &str, machine: &Machine, date: &str) -> String {
    let opening = if opening.is_empty() {
        String::new()
    } else {
        format!("{}\n\n", opening.trim_end())
    };
    format!(
        "# {title}\n\n{opening}- Date: {date}\n- Machine: {}\n- gyrocomp {}\n- Command: `{command}`\n\n",
        machine.describe(),
        env!("CARGO_PKG_VERSION"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(format_utc(0), "1970-01-01 00:00 UTC");
        // 2000-02-29 12:34 UTC = 951827640
        assert_eq!(format_utc(951_827_640), "2000-02-29 12:34 UTC");
        // 2024-12-31 23:59 UTC
        assert_eq!(format_utc(1_735_689_540), "2024-12-31 23:59 UTC");
    }

    #[test]
    fn machine_and_formats() {
        let m = machine();
        assert!(m.nproc >= 1);
        assert!(m.describe().contains("nproc"));
        assert_eq!(pm(1.2345, 0.1, 5, 2), "1.23 ± 0.10");
        assert_eq!(pm(1.2345, 0.0, 1, 1), "1.2");
        assert_eq!(fmt_p(0.04567), "0.046");
        assert_eq!(fmt_p(f64::NAN), "n/a");
        assert!(fmt_p(1e-5).contains("e-5"));
        let h = header("T", "", "gyrocomp x", &m, "2000-01-01 00:00 UTC");
        assert!(h.starts_with("# T\n\n- Date") && h.contains("`gyrocomp x`"));
        let h = header("T", "**In short.** Words.", "gyrocomp x", &m, "2000-01-01");
        assert!(
            h.starts_with("# T\n\n**In short.** Words.\n\n- Date"),
            "{h}"
        );
    }

    #[test]
    fn atomic_writes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_json(&p, &serde_json::json!({"x": 1})).unwrap();
        let back: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(back["x"], 1);
        assert!(write_file(&dir.path().join("missing/b.txt"), b"x").is_err());
    }
}
