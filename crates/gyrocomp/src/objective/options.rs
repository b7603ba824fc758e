//! The objective's settings and their errors (docs/design.md §5): where reference epochs fall,
//! how the accelerometer is filtered, how angles are aggregated, the Earth rate and the
//! weighting of the residual form. Checked once by [`ObjectiveOptions::check`].

use crate::attitude::AlignOptions;
use crate::spelling::opt;

/// How per-epoch angles are aggregated into J.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Aggregate {
    /// Mean of θ_m (docs/design.md §5 default).
    #[default]
    Mean,
    /// Root mean square of θ_m.
    Rms,
}

crate::choice::choices!(Aggregate {
    Mean => "mean", "mean of the epoch angles (docs/design.md §5 default)";
    Rms => "rms", "root mean square of the epoch angles";
});

/// Default floor of the residual weighting, deg (about the gyro noise over a minute).
pub const DEFAULT_RESIDUAL_FLOOR_DEG: f64 = 0.05;

/// Options of the objective (docs/design.md §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectiveOptions {
    /// A reference epoch every this many samples; `None` = the rate / 10 (10 Hz).
    pub epoch_every: Option<usize>,
    /// Moving-average window of the accelerometer (and, matched, of the propagated
    /// gravity), s; 0 = off.
    pub accel_window_s: f64,
    /// Keep only quasi-static epochs (accelerometer norm near g with low variance).
    pub static_only: bool,
    /// Mean or RMS of the epoch angles.
    pub aggregate: Aggregate,
    /// Initial alignment.
    pub align: AlignOptions,
    /// Latitude for the Earth-rate correction, deg; `None` = off (as in the paper).
    pub latitude_deg: Option<f64>,
    /// Weighting of the residual form (least squares only; J is the paper's plain
    /// mean): `Some(floor)` weights epoch m by `1 / max(σ_m, floor)` (σ_m the reference's
    /// standard error, floor in rad, standing for the gyro's own noise), normalised to
    /// an RMS weight of 1; `None` weights all epochs equally.
    pub residual_floor_rad: Option<f64>,
}

impl Default for ObjectiveOptions {
    fn default() -> Self {
        Self {
            epoch_every: None,
            accel_window_s: 1.0,
            static_only: false,
            aggregate: Aggregate::Mean,
            align: AlignOptions::default(),
            latitude_deg: None,
            residual_floor_rad: Some(DEFAULT_RESIDUAL_FLOOR_DEG.to_radians()),
        }
    }
}

impl ObjectiveOptions {
    /// Reject options out of range (each message names the command-line option).
    pub fn check(&self) -> Result<(), ObjectiveError> {
        if let Some(0) = self.epoch_every {
            return Err(ObjectiveError::Option(format!(
                "{} must be at least 1",
                opt("epoch_every")
            )));
        }
        if !(self.accel_window_s >= 0.0 && self.accel_window_s.is_finite()) {
            return Err(ObjectiveError::Option(format!(
                "{} must be a finite number of seconds >= 0, got {}",
                opt("accel_window"),
                self.accel_window_s
            )));
        }
        if !(self.align.window_s > 0.0 && self.align.window_s.is_finite()) {
            return Err(ObjectiveError::Option(format!(
                "{} (the alignment window) must be > 0 s, got {}",
                opt("align_window"),
                self.align.window_s
            )));
        }
        if let Some(lat) = self.latitude_deg {
            if !(-90.0..=90.0).contains(&lat) {
                return Err(ObjectiveError::Option(format!(
                    "{} must be within [-90, 90] deg, got {lat}",
                    opt("latitude")
                )));
            }
        }
        if let Some(f) = self.residual_floor_rad {
            if !(f > 0.0 && f.is_finite()) {
                return Err(ObjectiveError::Option(format!(
                    "{} must be a finite number of degrees >= 0, got {}",
                    opt("residual_floor"),
                    f.to_degrees()
                )));
            }
        }
        Ok(())
    }
}

/// Errors building an objective.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ObjectiveError {
    /// An option is out of range.
    #[error("invalid objective option: {0}")]
    Option(String),
    /// No reference epoch is left (e.g. `--static-only` on a log that never rests).
    #[error("{0}: no reference epochs: {1}")]
    NoEpochs(String, String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_documented_ones_and_pass() {
        let o = ObjectiveOptions::default();
        assert_eq!(o.epoch_every, None);
        assert_eq!(o.accel_window_s, 1.0);
        assert_eq!(o.aggregate, Aggregate::Mean);
        assert_eq!(o.latitude_deg, None);
        assert!((o.residual_floor_rad.unwrap().to_degrees() - 0.05).abs() < 1e-15);
        assert!(o.check().is_ok());
        for bad in [
            ObjectiveOptions {
                epoch_every: Some(0),
                ..o
            },
            ObjectiveOptions {
                accel_window_s: -1.0,
                ..o
            },
            ObjectiveOptions {
                latitude_deg: Some(91.0),
                ..o
            },
            ObjectiveOptions {
                residual_floor_rad: Some(f64::NAN),
                ..o
            },
        ] {
            assert!(matches!(bad.check(), Err(ObjectiveError::Option(_))));
        }
    }
}
