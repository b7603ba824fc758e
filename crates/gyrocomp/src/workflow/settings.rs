//! What a user asks `gyrocomp calibrate` for, as plain structs whose `Default` is the
//! command line's defaults: the command line fills them from its arguments, the Python
//! package from its keywords, and both turn them into the workflow's options here, so
//! that the same request gives the same options and the same params.json bit for bit.
//!
//! [`ReadSettings`] (how a log file is read), [`GravitySettings`] (eq. 5's options),
//! [`OptimSettings`] (the optimisers'), [`CalibrateSettings`] (all of `calibrate`'s).
//! Messages name an option in the library's spelling ([`crate::spelling::opt`]:
//! option `max_time_s`), which is its Python keyword; the command line respells it as its
//! flag (`--max-time-s`). A field whose name carries a unit the option leaves out
//! (`accel_window_s` for `accel_window`) says so in its doc.

use super::apply::accel_block;
use super::limits::{self, within};
use super::options::{GlobalSearch, ObjectiveChoice, PipelineOptions, TimingChoice};
use super::source::Source;
use crate::attitude::AlignOptions;
use crate::calibrate::{
    Bounds, CalibOptions, ImoaReference, LmMode, MethodKind, MethodSet, IDENT_SE_LIMIT,
};
use crate::error::{Error, Result};
use crate::imu::{AccelUnit, GyroTiming, GyroUnit, ImuLog, Plausibility, ReadOptions, G0};
use crate::objective::{Aggregate, ObjectiveOptions, PoseOptions, DEFAULT_RESIDUAL_FLOOR_DEG};
use crate::optim::{Eq6Form, Termination};
use crate::session::{normal_gravity, AccelModel, ClockMode, ClockOptions, PrepareOptions};
use crate::spelling::opt;
use std::path::{Path, PathBuf};

/// How to read a log file (`--gyro-unit`, `--rate-hz`, ... of every command that reads
/// one).
#[derive(Clone, Debug, PartialEq)]
pub struct ReadSettings {
    /// Unit of the gyro columns.
    pub gyro_unit: GyroUnit,
    /// Unit of the accelerometer columns.
    pub accel_unit: AccelUnit,
    /// Sample rate, Hz, for logs without a time column in seconds.
    pub rate_hz: Option<f64>,
    /// Largest |accelerometer component| accepted, g.
    pub max_accel_g: f64,
    /// Shortest time step accepted, s.
    pub min_step_s: f64,
    /// Longest time step accepted, s.
    pub max_step_s: f64,
    /// Raw counts: gyro unit per count.
    pub gyro_scale: Option<f64>,
    /// Raw counts: accelerometer unit per count.
    pub accel_scale: Option<f64>,
    /// Raw counts: the zero offset.
    pub zero_offset: f64,
    /// imu_tk's pair of files: the accelerometer's (the log is the gyro's).
    pub accel_file: Option<PathBuf>,
}

impl Default for ReadSettings {
    fn default() -> Self {
        let p = Plausibility::default();
        Self {
            gyro_unit: GyroUnit::default(),
            accel_unit: AccelUnit::default(),
            rate_hz: None,
            max_accel_g: p.max_accel_m_s2 / G0,
            min_step_s: p.min_step_s,
            max_step_s: p.max_step_s,
            gyro_scale: None,
            accel_scale: None,
            zero_offset: 0.0,
            accel_file: None,
        }
    }
}

impl ReadSettings {
    /// The reader's options.
    pub fn options(&self) -> ReadOptions {
        ReadOptions {
            gyro_unit: self.gyro_unit,
            accel_unit: self.accel_unit,
            rate_hz: self.rate_hz,
            limits: Plausibility {
                max_accel_m_s2: self.max_accel_g * G0,
                min_step_s: self.min_step_s,
                max_step_s: self.max_step_s,
            },
            gyro_scale: self.gyro_scale,
            accel_scale: self.accel_scale,
            zero_offset: self.zero_offset,
        }
    }

    /// Reject options out of their [`limits`].
    pub fn check(&self) -> Result<()> {
        if let Some(v) = self.rate_hz {
            within(opt("rate_hz"), v, limits::RATE_HZ, " Hz")?;
        }
        within(
            opt("max_accel_g"),
            self.max_accel_g,
            limits::MAX_ACCEL_G,
            " g",
        )?;
        within(opt("min_step_s"), self.min_step_s, limits::STEP_S, " s")?;
        within(opt("max_step_s"), self.max_step_s, limits::STEP_S, " s")?;
        if let Some(v) = self.gyro_scale {
            within(
                format_args!("{} (in magnitude)", opt("gyro_scale")),
                v.abs(),
                limits::COUNT_SCALE,
                "",
            )?;
        }
        if let Some(v) = self.accel_scale {
            within(
                format_args!("{} (in magnitude)", opt("accel_scale")),
                v.abs(),
                limits::COUNT_SCALE,
                "",
            )?;
        }
        within(
            format_args!("{} (in magnitude)", opt("zero_offset")),
            self.zero_offset.abs(),
            limits::ZERO_OFFSET,
            "",
        )?;
        Ok(())
    }

    /// Read a log (imu_tk's pair when `accel_file` is set), its options checked first.
    pub fn read(&self, path: &Path) -> Result<ImuLog> {
        self.check()?;
        Ok(match &self.accel_file {
            Some(a) => crate::imu::read_imu_tk_pair(path, a, &self.options())?,
            None => crate::imu::read_csv(path, &self.options())?,
        })
    }
}

/// The paper's objective's options (`--epoch-every`, `--accel-window`, ...).
#[derive(Clone, Debug, PartialEq)]
pub struct GravitySettings {
    /// A reference epoch every N samples (`None`: 10 Hz).
    pub epoch_every: Option<usize>,
    /// Moving-average window of the accelerometer, s; 0 = off (option `accel_window`).
    pub accel_window_s: f64,
    /// Only quasi-static epochs.
    pub static_only: bool,
    /// Mean or RMS of the epoch angles.
    pub aggregate: Aggregate,
    /// Initial alignment window, s (option `align_window`).
    pub align_window_s: f64,
    /// Ignore the magnetometer for the initial heading.
    pub no_mag: bool,
    /// Latitude for the Earth rate, deg (`None`: off; option `latitude`).
    pub latitude_deg: Option<f64>,
    /// LM's residual floor, deg; 0 = equal weights (option `residual_floor`).
    pub residual_floor_deg: f64,
}

impl Default for GravitySettings {
    fn default() -> Self {
        let o = ObjectiveOptions::default();
        Self {
            epoch_every: o.epoch_every,
            accel_window_s: o.accel_window_s,
            static_only: o.static_only,
            aggregate: o.aggregate,
            align_window_s: o.align.window_s,
            no_mag: !o.align.use_mag,
            latitude_deg: o.latitude_deg,
            residual_floor_deg: DEFAULT_RESIDUAL_FLOOR_DEG,
        }
    }
}

impl GravitySettings {
    /// The objective's options.
    pub fn options(&self) -> ObjectiveOptions {
        ObjectiveOptions {
            epoch_every: self.epoch_every,
            accel_window_s: self.accel_window_s,
            static_only: self.static_only,
            aggregate: self.aggregate,
            align: AlignOptions {
                window_s: self.align_window_s,
                use_mag: !self.no_mag,
            },
            latitude_deg: self.latitude_deg,
            residual_floor_rad: (self.residual_floor_deg > 0.0)
                .then(|| self.residual_floor_deg.to_radians()),
        }
    }

    /// Reject options out of their [`limits`].
    pub fn check(&self) -> Result<()> {
        if let Some(v) = self.epoch_every {
            within(
                opt("epoch_every"),
                v as f64,
                limits::EPOCH_EVERY,
                " samples",
            )?;
        }
        within(
            opt("accel_window"),
            self.accel_window_s,
            limits::WINDOW_S,
            " s",
        )?;
        within(
            opt("align_window"),
            self.align_window_s,
            limits::ALIGN_WINDOW_S,
            " s",
        )?;
        if let Some(v) = self.latitude_deg {
            within(opt("latitude"), v, (-90.0, 90.0), " deg")?;
        }
        within(
            opt("residual_floor"),
            self.residual_floor_deg,
            limits::RESIDUAL_FLOOR_DEG,
            " deg",
        )?;
        Ok(())
    }

    /// The options as params.json records them (`objective_options`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "epoch_every": self.epoch_every,
            "accel_window_s": self.accel_window_s,
            "static_only": self.static_only,
            "aggregate": self.aggregate,
            "align_window_s": self.align_window_s,
            "latitude_deg": self.latitude_deg,
        })
    }
}

/// The time limit of a global search when `--max-time-s` is not given, s
/// ([`crate::optim::core::DEFAULT_MAX_TIME`]).
pub const DEFAULT_MAX_TIME_S: f64 = crate::optim::core::DEFAULT_MAX_TIME.as_secs() as f64;

/// The optimisers' options (`--pop`, `--iters`, the box, LM's and IMOA's choices).
#[derive(Clone, Debug, PartialEq)]
pub struct OptimSettings {
    /// Population of PSO, MOA and IMOA.
    pub pop: usize,
    /// Iterations of the metaheuristics (`None`: 500; 100 in the pose-to-pose global
    /// stage).
    pub iters: Option<u64>,
    /// Stop after this many evaluations.
    pub max_evals: Option<u64>,
    /// Stop at or below this objective, deg.
    pub target_deg: Option<f64>,
    /// Stop after this many seconds.
    pub max_time_s: Option<f64>,
    /// Worker threads (`None`: one per core); results do not depend on it.
    pub threads: Option<usize>,
    /// Half-width of the box on each P entry.
    pub p_half_width: f64,
    /// Half-width of the box on each bias, deg/s (option `bias_half_width`).
    pub bias_half_width_deg_s: f64,
    /// How LM avoids unidentifiable directions.
    pub lm_mode: LmMode,
    /// LM keeps the initial roll and pitch fixed.
    pub lm_fixed_attitude: bool,
    /// LM estimates the accelerometer reference's offset too.
    pub lm_reference_offset: bool,
    /// IMOA's reference estimate.
    pub imoa_reference: ImoaReference,
    /// IMOA's eq. 6.
    pub eq6: Eq6Form,
    /// The identifiability's standard-error limit (a fraction of the box half-width;
    /// option `ident_se`).
    pub ident_threshold: f64,
    /// Hand batches to rayon instead of a team of threads.
    pub no_team: bool,
}

impl Default for OptimSettings {
    fn default() -> Self {
        let m = MethodSet::default();
        let b = Bounds::default();
        Self {
            pop: m.pop(),
            iters: None,
            max_evals: None,
            target_deg: None,
            max_time_s: None,
            threads: None,
            p_half_width: b.p_half,
            bias_half_width_deg_s: 2.0,
            lm_mode: m.lm.mode,
            lm_fixed_attitude: !m.lm.attitude,
            lm_reference_offset: m.lm.reference_offset,
            imoa_reference: m.imoa.reference,
            eq6: m.imoa.params.eq6,
            ident_threshold: IDENT_SE_LIMIT,
            no_team: false,
        }
    }
}

impl OptimSettings {
    /// Every method's parameters.
    pub fn method_set(&self) -> MethodSet {
        let mut m = MethodSet::default().with_pop(self.pop);
        m.imoa.params.eq6 = self.eq6;
        m.imoa.reference = self.imoa_reference;
        m.lm.mode = self.lm_mode;
        m.lm.attitude = !self.lm_fixed_attitude;
        m.lm.reference_offset = self.lm_reference_offset;
        m.imoa.lm = m.lm;
        m
    }

    /// The metaheuristics' budget.
    pub fn budget(&self) -> Termination {
        Termination {
            max_iters: self.iters.unwrap_or(500),
            max_evals: self.max_evals,
            target: self.target_deg.map(f64::to_radians),
            max_time: Some(std::time::Duration::from_secs_f64(self.time_limit_s())),
            stall: None,
        }
    }

    /// The time limit of every iterating stage, s: `--max-time-s`, else
    /// [`DEFAULT_MAX_TIME_S`] (a run never goes on for hours unasked); out of
    /// [`limits::TIME_S`] (refused by [`OptimSettings::check`]) the default too.
    pub fn time_limit_s(&self) -> f64 {
        self.max_time_s
            .filter(|s| within("", *s, limits::TIME_S, "").is_ok())
            .unwrap_or(DEFAULT_MAX_TIME_S)
    }

    /// The box.
    pub fn bounds(&self) -> Bounds {
        Bounds {
            p_half: self.p_half_width,
            bias_half_rad_s: self.bias_half_width_deg_s.to_radians(),
            ..Bounds::default()
        }
    }

    /// The calibration options for `method` and `seed`.
    pub fn calib_options(&self, method: MethodKind, seed: u64) -> CalibOptions {
        CalibOptions {
            method: self.method_set().method(method),
            budget: self.budget(),
            seed,
            bounds: self.bounds(),
            ident_threshold: self.ident_threshold,
            team: !self.no_team,
            start: None,
        }
    }

    /// Reject options the calibration cannot start with (before any log is read): each
    /// within its [`limits`].
    pub fn check(&self) -> Result<()> {
        within(opt("pop"), self.pop as f64, limits::POP, "")?;
        if let Some(v) = self.iters {
            within(opt("iters"), v as f64, limits::ITERS, "")?;
        }
        if let Some(v) = self.max_evals {
            within(opt("max_evals"), v as f64, limits::EVALS, "")?;
        }
        if let Some(v) = self.target_deg {
            within(opt("target_deg"), v, limits::TARGET_DEG, " deg")?;
        }
        if let Some(v) = self.max_time_s {
            within(opt("max_time_s"), v, limits::TIME_S, " s")?;
        }
        if let Some(v) = self.threads {
            within(opt("threads"), v as f64, limits::THREADS, "")?;
        }
        within(opt("p_half_width"), self.p_half_width, limits::P_HALF, "")?;
        within(
            opt("bias_half_width"),
            self.bias_half_width_deg_s,
            limits::BIAS_HALF_DEG_S,
            " deg/s",
        )?;
        within(opt("ident_se"), self.ident_threshold, limits::IDENT, "")?;
        Ok(())
    }
}

/// Everything `gyrocomp calibrate` is asked (besides the logs and how to read them).
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrateSettings {
    /// Which objective (auto, eq. 5, pose to pose).
    pub objective: ObjectiveChoice,
    /// Eq. 5's options (the latitude is also the pose objective's and the gravity's).
    pub gravity_objective: GravitySettings,
    /// One sections file per log (or none).
    pub sections: Vec<Source>,
    /// An accelerometer calibration to apply instead of fitting one.
    pub accel_params: Option<Source>,
    /// Do not fit the accelerometer.
    pub no_accel_fit: bool,
    /// What to do with the time stamps.
    pub clock: ClockMode,
    /// Local gravity, m/s^2 (`None`: from the latitude, else 9.80665).
    pub gravity_m_s2: Option<f64>,
    /// The method.
    pub method: MethodKind,
    /// The metaheuristics' seed.
    pub seed: u64,
    /// The optimisers' options.
    pub optim: OptimSettings,
    /// When the global search runs.
    pub search: GlobalSearch,
    /// The gyro sample's interval convention (`--gyro-timing`).
    pub gyro_timing: GyroTiming,
    /// The gyro's delay behind the accelerometer, ms (`--gyro-delay-ms`; `None`: fitted
    /// on eq. 5 where the log moves and the held-out part shows it helps).
    pub gyro_delay_ms: Option<f64>,
}

impl Default for CalibrateSettings {
    fn default() -> Self {
        Self {
            objective: ObjectiveChoice::Auto,
            gravity_objective: GravitySettings::default(),
            sections: Vec::new(),
            accel_params: None,
            no_accel_fit: false,
            clock: ClockMode::Auto,
            gravity_m_s2: None,
            method: MethodKind::Imoa,
            seed: 1,
            optim: OptimSettings::default(),
            search: GlobalSearch::default(),
            gyro_timing: GyroTiming::default(),
            gyro_delay_ms: None,
        }
    }
}

/// Local gravity from `gravity`, else from `latitude` (normal gravity), else 9.80665.
pub fn local_gravity(gravity: Option<f64>, latitude: Option<f64>) -> Result<f64> {
    match (gravity, latitude) {
        (Some(g), _) => {
            within(opt("gravity"), g, limits::GRAVITY_M_S2, " m/s^2")?;
            Ok(g)
        }
        (None, Some(lat)) => Ok(normal_gravity(lat)?),
        (None, None) => Ok(G0),
    }
}

impl CalibrateSettings {
    /// These settings, checked: the form a calibration takes ([`CheckedSettings`];
    /// linfa's `Params -> ValidParams`). Every value within its range, before any log is
    /// read; the error names the first option out of range.
    pub fn check(self) -> Result<CheckedSettings> {
        self.check_ref()?;
        Ok(CheckedSettings(self))
    }

    /// [`CalibrateSettings::check`] without taking the settings.
    pub fn check_ref(&self) -> Result<()> {
        self.optim.check()?;
        self.gravity_objective.check()?;
        if let Some(g) = self.gravity_m_s2 {
            within(opt("gravity"), g, limits::GRAVITY_M_S2, " m/s^2")?;
        }
        if let Some(d) = self.gyro_delay_ms {
            within(
                format_args!("{} (in magnitude)", opt("gyro_delay_ms")),
                d.abs(),
                limits::DELAY_MS,
                " ms",
            )?;
        }
        Ok(())
    }

    /// The pipeline's options for `logs` (reads the sections and accelerometer inputs).
    pub fn pipeline_options(&self, logs: &[ImuLog]) -> Result<PipelineOptions> {
        let latitude = self.gravity_objective.latitude_deg;
        let mut prepare = PrepareOptions {
            clock: ClockOptions {
                mode: self.clock,
                ..ClockOptions::default()
            },
            no_accel_fit: self.no_accel_fit,
            ..PrepareOptions::default()
        };
        prepare.accel.gravity_m_s2 = local_gravity(self.gravity_m_s2, latitude)?;
        if !self.sections.is_empty() && self.sections.len() != logs.len() {
            return Err(Error::bad_input(format!(
                "{} gives {} files for {} logs: give one per log, in the logs' order",
                opt("sections"),
                self.sections.len(),
                logs.len()
            )));
        }
        let sections = self
            .sections
            .iter()
            .zip(logs)
            .map(|(s, l)| Ok(Some(s.sections(l.len())?)))
            .collect::<Result<Vec<_>>>()?;
        let accel = self.accel_params.as_ref().map(accel_params).transpose()?;
        let mut calib = self.optim.calib_options(self.method, self.seed);
        if self.method == MethodKind::Lm {
            calib.budget.max_iters = 0;
        }
        Ok(PipelineOptions {
            prepare,
            sections,
            global_budget: self.optim.iters.map(|_| self.optim.budget()),
            accel,
            objective: self.objective,
            gravity: self.gravity_objective.options(),
            poses: PoseOptions {
                latitude_deg: latitude,
                ..Default::default()
            },
            calib,
            search: self.search,
            timing: TimingChoice {
                convention: self.gyro_timing,
                delay_s: self.gyro_delay_ms.map(|d| d * 1e-3),
            },
        })
    }

    /// The iterations a progress bar counts (0 for LM, which has none to count).
    pub fn progress_iters(&self) -> u64 {
        if self.method == MethodKind::Lm {
            0
        } else {
            self.optim.budget().max_iters
        }
    }
}

/// [`CalibrateSettings`] whose every value has been checked: what
/// [`super::calibrate_with_settings`] takes, so it checks nothing twice.
///
/// Invariant: only [`CalibrateSettings::check`] builds one, and the settings cannot be
/// changed after (read them through `Deref`; to change one, change a
/// [`CalibrateSettings`] and check it again).
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedSettings(CalibrateSettings);

impl std::ops::Deref for CheckedSettings {
    type Target = CalibrateSettings;
    fn deref(&self) -> &CalibrateSettings {
        &self.0
    }
}

/// The accelerometer model of an `--accel-params` input (an error when it has none).
fn accel_params(s: &Source) -> Result<AccelModel> {
    let m = match s {
        Source::File(p) => super::apply::load_accel(p)?,
        Source::Text { name, text } => {
            let doc: serde_json::Value = serde_json::from_str(text)
                .map_err(|e| Error::bad_input(format!("{name}: not JSON: {e}")))?;
            accel_block(&doc, name)?
        }
    };
    m.ok_or_else(|| {
        Error::bad_input(format!(
            "{}: has no accelerometer model (no `accel` block)",
            s.name()
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_the_librarys() {
        let s = CalibrateSettings::default();
        assert_eq!(
            s.optim.calib_options(s.method, s.seed),
            CalibOptions::default()
        );
        assert_eq!(s.gravity_objective.options(), ObjectiveOptions::default());
        assert_eq!(ReadSettings::default().options(), ReadOptions::default());
        assert!(s.check().is_ok());
        let bad = OptimSettings {
            max_time_s: Some(-1.0),
            ..OptimSettings::default()
        };
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("option `max_time_s`"));
    }
}
