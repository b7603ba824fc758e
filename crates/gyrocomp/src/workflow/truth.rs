//! A survey held against a known inclination: the true series of a simulation
//! (`truth_inclination.csv`: `t_s`, `inc_true_deg`) or any CSV with those two columns,
//! read with its errors placed (file, line, column), interpolated at the stations' times,
//! and the RMS of the gyro's and the accelerometer's inclination against it. What
//! `gyrocomp survey --truth` prints and writes, callable by every front end.

use crate::error::{Error, Result};
use crate::survey::Station;
use serde::Serialize;
use std::path::Path;

/// A true inclination series. Invariant: at least one point, times strictly increasing,
/// every value finite.
#[derive(Clone, Debug, PartialEq)]
pub struct TrueInclination {
    /// Its name in messages (the file's path).
    pub name: String,
    /// (t s, inclination deg).
    pub points: Vec<(f64, f64)>,
}

/// The stations against the truth: how many fell in its span, and the RMS errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TruthComparison {
    /// Stations inside the truth's span.
    pub stations: usize,
    /// RMS of the gyro's inclination minus the truth, deg.
    pub gyro_rms_deg: f64,
    /// RMS of the accelerometer's inclination minus the truth, deg.
    pub accel_rms_deg: f64,
}

impl TrueInclination {
    /// Read a truth file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parse a truth CSV named `name` in messages.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(str::trim)
            .collect();
        let col = |col: &str| {
            header.iter().position(|h| *h == col).ok_or_else(|| {
                Error::bad_input(format!(
                    "{name}: line 1: expected a `{col}` column (header: {})",
                    header.join(",")
                ))
            })
        };
        let (ct, ci) = (col("t_s")?, col("inc_true_deg")?);
        let mut points: Vec<(f64, f64)> = Vec::new();
        for (i, l) in lines.enumerate() {
            if l.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = l.split(',').collect();
            let num = |c: usize| -> Result<f64> {
                f.get(c)
                    .and_then(|v| v.trim().parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        Error::bad_input(format!(
                            "{name}: line {}, column {}: expected a finite number",
                            i + 2,
                            c + 1
                        ))
                    })
            };
            let (t, v) = (num(ct)?, num(ci)?);
            if points.last().is_some_and(|&(t0, _)| t <= t0) {
                return Err(Error::bad_input(format!(
                    "{name}: line {}: time does not increase",
                    i + 2
                )));
            }
            points.push((t, v));
        }
        if points.is_empty() {
            return Err(Error::bad_input(format!("{name}: no rows")));
        }
        Ok(Self {
            name: name.to_string(),
            points,
        })
    }

    /// The truth at `t` by linear interpolation (`None` outside its span).
    pub fn at(&self, t: f64) -> Option<f64> {
        let s = &self.points;
        let k = s.partition_point(|&(ti, _)| ti <= t);
        if k == 0 {
            return (s[0].0 == t).then_some(s[0].1);
        }
        if k == s.len() {
            return (s[k - 1].0 >= t - 1e-9).then_some(s[k - 1].1);
        }
        let ((t0, v0), (t1, v1)) = (s[k - 1], s[k]);
        Some(v0 + (v1 - v0) * (t - t0) / (t1 - t0))
    }

    /// `stations` (their `t_s` counted from the log's first time `t0`) against the truth;
    /// an error when none falls in its span.
    pub fn compare(&self, stations: &[Station], t0: f64) -> Result<TruthComparison> {
        let (mut sg, mut sa, mut n) = (0.0, 0.0, 0usize);
        for s in stations {
            if let Some(v) = self.at(s.t_s + t0) {
                sg += (s.inc_gyro_deg - v).powi(2);
                sa += (s.inc_accel_deg - v).powi(2);
                n += 1;
            }
        }
        if n == 0 {
            return Err(Error::bad_input(format!(
                "{}: its times do not overlap the log's",
                self.name
            )));
        }
        Ok(TruthComparison {
            stations: n,
            gyro_rms_deg: (sg / n as f64).sqrt(),
            accel_rms_deg: (sa / n as f64).sqrt(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truth_interpolates_and_refuses_what_is_not_a_series() {
        let t = TrueInclination::parse("t_s,inc_true_deg\n0,1\n2,3\n", "t.csv").unwrap();
        assert_eq!(t.at(1.0), Some(2.0));
        assert_eq!(t.at(2.0), Some(3.0));
        assert_eq!(t.at(2.5), None);
        let e = TrueInclination::parse("t_s,inc\n0,1\n", "t.csv").unwrap_err();
        assert!(
            e.to_string()
                .contains("t.csv: line 1: expected a `inc_true_deg`"),
            "{e}"
        );
        let e = TrueInclination::parse("t_s,inc_true_deg\n0,1\n0,x\n", "t.csv").unwrap_err();
        assert!(e.to_string().contains("line 3, column 2"), "{e}");
        let e = TrueInclination::parse("t_s,inc_true_deg\n1,1\n0,1\n", "t.csv").unwrap_err();
        assert!(
            e.to_string().contains("line 3: time does not increase"),
            "{e}"
        );
    }
}
