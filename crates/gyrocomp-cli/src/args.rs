//! Command-line arguments, shared groups first (reading options are the same for every
//! command that reads a log).

use super::sim_args::ScenarioArgs;
use clap::{Args, Parser, Subcommand};
use gyrocomp::calibrate::{Bounds, CalibOptions, ImoaReference, LmMode, MethodKind, MethodSet};
use gyrocomp::imu::{AccelUnit, GyroTiming, GyroUnit, ReadOptions};
use gyrocomp::objective::{Aggregate, ObjectiveOptions};
use gyrocomp::optim::{Eq6Form, Termination};
use gyrocomp::session::{ClockMode, ClockOptions};
use gyrocomp::workflow::settings::local_gravity;
use gyrocomp::workflow::{
    CalibrateSettings, GlobalSearch, GravitySettings, ObjectiveChoice, OptimSettings, ReadSettings,
    Source,
};
use gyrocomp_report::experiment::settings::Settings;
use std::path::PathBuf;

/// gyrocomp: calibrate the MEMS gyroscope of an MWD tool against the accelerometer's
/// gravity, and see what it does to the well inclination.
#[derive(Parser, Debug)]
#[command(name = "gyrocomp", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
// The variants hold parsed arguments, built once per process: their size is irrelevant.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Simulate a log with known truth (imu.csv, truth.json, truth_inclination.csv).
    Simulate(SimulateArgs),
    /// Print the objective J (deg) of a log under a model (nominal by default).
    Objective(ObjectiveCmd),
    /// Calibrate the gyro (and the accelerometer) from one or several logs (params.json).
    Calibrate(CalibrateCmd),
    /// Calibrate the accelerometer alone from a log's static poses (accel.json).
    CalibrateAccel(CalibrateAccelCmd),
    /// Apply a model to a log's gyro (writes a canonical imu.csv).
    Compensate(CompensateCmd),
    /// Inclination, toolface (and azimuth) every N seconds, accelerometer vs gyro.
    Survey(SurveyCmd),
    /// Noise of a static log: Allan deviation per axis, random walks, bias instability.
    Allan(AllanCmd),
    /// Write a calibration in another tool's format (imu_tk, imucal; Kalibr's noise yaml).
    Export(ExportCmd),
    /// Read another tool's calibration file into a params.json.
    Import(ImportCmd),
    /// Run one of the paper's experiments with statistics, figures and a report.
    Experiment(ExperimentCmd),
    /// Both experiments and the real log with fewer runs: the built-in showcase.
    Demo(DemoCmd),
    /// Measure this machine: ns per sample per candidate, and end-to-end times.
    Bench(BenchCmd),
}

/// How to read IMU logs: units and rate.
#[derive(Args, Debug, Clone)]
pub struct ReadArgs {
    /// Unit of the gyro columns.
    #[arg(long, value_parser = crate::values::choice::<GyroUnit>(), default_value = "rad/s")]
    pub gyro_unit: GyroUnit,
    /// Unit of the accelerometer columns.
    #[arg(long, value_parser = crate::values::choice::<AccelUnit>(), default_value = "m/s2")]
    pub accel_unit: AccelUnit,
    /// Sample rate, Hz: required without a time column in seconds; with a sample-index
    /// column, t = index / rate.
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Largest |accelerometer component| accepted, g.
    #[arg(long, default_value_t = ReadSettings::default().max_accel_g)]
    pub max_accel_g: f64,
    /// Shortest time step accepted, s.
    #[arg(long, default_value_t = ReadSettings::default().min_step_s)]
    pub min_step_s: f64,
    /// Longest time step accepted, s.
    #[arg(long, default_value_t = ReadSettings::default().max_step_s)]
    pub max_step_s: f64,
    /// Raw counts: gyro unit per count (value = (count - zero offset) * scale).
    #[arg(long, allow_negative_numbers = true)]
    pub gyro_scale: Option<f64>,
    /// Raw counts: accelerometer unit per count.
    #[arg(long, allow_negative_numbers = true)]
    pub accel_scale: Option<f64>,
    /// Raw counts: the zero offset subtracted from every gyro and accelerometer count.
    #[arg(long, default_value_t = ReadSettings::default().zero_offset, allow_negative_numbers = true)]
    pub zero_offset: f64,
    /// imu_tk's pair of ASCII files: the log is the gyro file and this the
    /// accelerometer's, each line `t x y z` (no header, `#` comments).
    #[arg(long)]
    pub accel_file: Option<PathBuf>,
}

impl ReadArgs {
    /// The library's reading settings.
    pub fn settings(&self) -> ReadSettings {
        ReadSettings {
            gyro_unit: self.gyro_unit,
            accel_unit: self.accel_unit,
            rate_hz: self.rate_hz,
            max_accel_g: self.max_accel_g,
            min_step_s: self.min_step_s,
            max_step_s: self.max_step_s,
            gyro_scale: self.gyro_scale,
            accel_scale: self.accel_scale,
            zero_offset: self.zero_offset,
            accel_file: self.accel_file.clone(),
        }
    }

    /// The reader's options.
    pub fn options(&self) -> ReadOptions {
        self.settings().options()
    }

    /// Read a log with these options (imu_tk's pair when `--accel-file` is given).
    pub fn read(&self, path: &std::path::Path) -> gyrocomp::error::Result<gyrocomp::imu::ImuLog> {
        self.settings().read(path)
    }
}

/// How to read an IMU log.
#[derive(Args, Debug, Clone)]
pub struct LogArgs {
    /// The IMU log (CSV with a header; docs/design.md §7 columns or common aliases).
    pub log: PathBuf,
    /// Units and rate.
    #[command(flatten)]
    pub read: ReadArgs,
}

impl LogArgs {
    /// The reader's options.
    pub fn read_options(&self) -> ReadOptions {
        self.read.options()
    }
}

/// The clock option of every command that reads a real log.
#[derive(Args, Debug, Clone)]
pub struct ClockArgs {
    /// The time stamps: auto (fit a jittery uniform clock), as-is, fit.
    #[arg(long, value_parser = crate::values::choice::<ClockMode>(), default_value = "auto")]
    pub clock: ClockMode,
}

impl ClockArgs {
    /// The clock step's options.
    pub fn options(&self) -> ClockOptions {
        ClockOptions {
            mode: self.clock,
            ..ClockOptions::default()
        }
    }
}

/// The accelerometer fit's options.
#[derive(Args, Debug, Clone)]
pub struct GravityArgs {
    /// Local gravity, m/s^2 [default: from --latitude by the normal-gravity formula,
    /// else 9.80665].
    #[arg(long)]
    pub gravity: Option<f64>,
}

impl GravityArgs {
    /// Local gravity from `--gravity`, else from `latitude`, else 9.80665.
    pub fn gravity(&self, latitude: Option<f64>) -> Result<f64, gyrocomp::error::Error> {
        local_gravity(self.gravity, latitude)
    }
}

/// The objective's options (docs/design.md §5).
#[derive(Args, Debug, Clone)]
pub struct ObjectiveArgs {
    /// A reference epoch every N samples [default: the rate / 10, i.e. 10 Hz].
    #[arg(long)]
    pub epoch_every: Option<usize>,
    /// Moving-average window of the accelerometer (matched on the gyro side), s; 0 = off.
    #[arg(long, default_value_t = GravitySettings::default().accel_window_s)]
    pub accel_window: f64,
    /// Use only quasi-static epochs (accelerometer norm near g, low variance).
    #[arg(long)]
    pub static_only: bool,
    /// Aggregate the epoch angles by their mean or RMS.
    #[arg(long, value_parser = crate::values::choice::<Aggregate>(), default_value = "mean")]
    pub aggregate: Aggregate,
    /// Initial alignment window, s.
    #[arg(long, default_value_t = GravitySettings::default().align_window_s)]
    pub align_window: f64,
    /// Ignore the magnetometer for the initial heading.
    #[arg(long)]
    pub no_mag: bool,
    /// Latitude for the Earth-rate correction, deg [default: off, as in the paper].
    #[arg(long, allow_negative_numbers = true)]
    pub latitude: Option<f64>,
    /// Least squares (LM) weights each epoch by 1/max(reference standard error, FLOOR),
    /// FLOOR in deg; 0 = equal weights. The paper's J (PSO, MOA, IMOA) is unweighted.
    #[arg(long, default_value_t = GravitySettings::default().residual_floor_deg)]
    pub residual_floor: f64,
}

impl ObjectiveArgs {
    /// The library's settings of eq. 5.
    pub fn settings(&self) -> GravitySettings {
        GravitySettings {
            epoch_every: self.epoch_every,
            accel_window_s: self.accel_window,
            static_only: self.static_only,
            aggregate: self.aggregate,
            align_window_s: self.align_window,
            no_mag: self.no_mag,
            latitude_deg: self.latitude,
            residual_floor_deg: self.residual_floor,
        }
    }

    /// The objective's options.
    pub fn options(&self) -> ObjectiveOptions {
        self.settings().options()
    }
}

/// `gyrocomp simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// The scenario and its options.
    #[command(subcommand)]
    pub scenario: ScenarioArgs,
    /// Output folder (created if missing).
    #[arg(long, global = true)]
    pub out: Option<PathBuf>,
    /// Seed of the motion and noise (the tool's errors come from --tool-seed).
    #[arg(long, global = true, default_value_t = 1)]
    pub seed: u64,
    /// Take the tool (S, bias, noise) from a truth.json instead of --tool-seed.
    #[arg(long, global = true)]
    pub truth: Option<PathBuf>,
}

/// `gyrocomp objective`.
#[derive(Args, Debug)]
pub struct ObjectiveCmd {
    /// Reading options.
    #[command(flatten)]
    pub log: LogArgs,
    /// Objective options.
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// A model: any JSON object with `P` and `bias_rad_s`, or `q` [default: nominal].
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Which objective: eq5 (the paper's), poses (pose to pose), or auto: the one the
    /// params file records (`objective.kind`), eq5 without one.
    #[arg(long = "objective", value_parser = crate::values::choice::<ObjectiveChoice>(), default_value = "auto")]
    pub objective_kind: ObjectiveChoice,
    /// Sections file (imucal's JSON) for the pose objective; its static sections are the
    /// poses (give the one `calibrate` was given).
    #[arg(long)]
    pub sections: Option<PathBuf>,
    /// Print {"objective_deg": ...} on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The search box.
#[derive(Args, Debug, Clone)]
pub struct BoundsArgs {
    /// Half-width of the box on each P entry (around 1 on the diagonal, 0 off it).
    #[arg(long, default_value_t = OptimSettings::default().p_half_width)]
    pub p_half_width: f64,
    /// Half-width of the box on each bias, deg/s.
    #[arg(long, default_value_t = OptimSettings::default().bias_half_width_deg_s)]
    pub bias_half_width: f64,
}

/// Optimiser options shared by `calibrate` and `experiment`.
#[derive(Args, Debug, Clone)]
pub struct OptimArgs {
    /// Population size of PSO, MOA and IMOA.
    #[arg(long, default_value_t = OptimSettings::default().pop)]
    pub pop: usize,
    /// Iterations of PSO, MOA and IMOA [default: 500; 100 in the pose-to-pose global
    /// stage of `calibrate`, which only has to reach LM's basin].
    #[arg(long)]
    pub iters: Option<u64>,
    /// Stop the metaheuristics after this many objective evaluations.
    #[arg(long)]
    pub max_evals: Option<u64>,
    /// Stop the metaheuristics once the objective is at or below this, deg.
    #[arg(long)]
    pub target_deg: Option<f64>,
    /// Stop the metaheuristics after this many seconds of wall time.
    #[arg(long)]
    pub max_time_s: Option<f64>,
    /// Worker threads [default: all cores]; results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// The box.
    #[command(flatten)]
    pub bounds: BoundsArgs,
    /// How LM avoids unidentifiable directions.
    #[arg(long, value_parser = crate::values::choice::<LmMode>(), default_value = "subspace")]
    pub lm_mode: LmMode,
    /// Do not estimate the initial roll and pitch jointly in LM.
    #[arg(long)]
    pub lm_fixed_attitude: bool,
    /// LM also estimates a constant body-frame offset of the accelerometer reference
    /// (its bias); confounded with the gyro's cross-axis errors on a level turntable.
    #[arg(long)]
    pub lm_reference_offset: bool,
    /// IMOA's reference estimate Q_ref (paper eq. 8): the least-squares (LM) estimate,
    /// or the current global best.
    #[arg(long, value_parser = crate::values::choice::<ImoaReference>(), default_value = "lm")]
    pub imoa_reference: ImoaReference,
    /// IMOA's eq. 6: the working reading, or the form as printed in the paper.
    #[arg(long, value_parser = crate::values::choice::<Eq6Form>(), default_value = "working")]
    pub eq6: Eq6Form,
    /// A parameter (or direction) is determined when its standard error, from the log's
    /// own residual noise, is at most this fraction of the box half-width.
    #[arg(long = "ident-se", default_value_t = OptimSettings::default().ident_threshold)]
    pub ident_threshold: f64,
    /// Hand each batch to rayon's pool instead of a team of threads that stay awake
    /// between batches (same results; for comparing the two)
    #[arg(long)]
    pub no_team: bool,
}

impl OptimArgs {
    /// The library's optimiser settings.
    pub fn optim_settings(&self) -> OptimSettings {
        OptimSettings {
            pop: self.pop,
            iters: self.iters,
            max_evals: self.max_evals,
            target_deg: self.target_deg,
            max_time_s: self.max_time_s,
            threads: self.threads,
            p_half_width: self.bounds.p_half_width,
            bias_half_width_deg_s: self.bounds.bias_half_width,
            lm_mode: self.lm_mode,
            lm_fixed_attitude: self.lm_fixed_attitude,
            lm_reference_offset: self.lm_reference_offset,
            imoa_reference: self.imoa_reference,
            eq6: self.eq6,
            ident_threshold: self.ident_threshold,
            no_team: self.no_team,
        }
    }

    /// Every method's parameters.
    pub fn method_set(&self) -> MethodSet {
        self.optim_settings().method_set()
    }

    /// The metaheuristics' budget.
    pub fn budget(&self) -> Termination {
        self.optim_settings().budget()
    }

    /// The box.
    pub fn bounds(&self) -> Bounds {
        self.optim_settings().bounds()
    }

    /// The calibration options for `method` and `seed`.
    pub fn calib_options(&self, method: MethodKind, seed: u64) -> CalibOptions {
        self.optim_settings().calib_options(method, seed)
    }

    /// An experiment's settings: every method, `runs` seeds from `first_seed`.
    pub fn settings(&self, runs: usize, first_seed: u64) -> Settings {
        Settings {
            methods: self.method_set(),
            kinds: MethodKind::ALL.to_vec(),
            runs,
            first_seed,
            budget: self.budget(),
            bounds: self.bounds(),
            ident_threshold: self.ident_threshold,
            threads: self.threads,
        }
    }
}

/// `gyrocomp calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateCmd {
    /// The IMU logs (CSV): one, or several sessions of one sensor (one P and G for all,
    /// a bias per log).
    #[arg(required = true, num_args = 1..)]
    pub logs: Vec<PathBuf>,
    /// Units and rate of every log.
    #[command(flatten)]
    pub read: ReadArgs,
    /// The objective: auto, eq5, poses.
    #[arg(long = "objective", value_parser = crate::values::choice::<ObjectiveChoice>(), default_value = "auto")]
    pub objective_kind: ObjectiveChoice,
    /// Eq. 5's options.
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// Sections file (imucal's JSON: static poses and known turns), once per log in the
    /// logs' order; its static sections are the poses.
    #[arg(long)]
    pub sections: Vec<PathBuf>,
    /// Apply this accelerometer calibration (a params.json or calibrate-accel's output)
    /// instead of fitting one.
    #[arg(long)]
    pub accel_params: Option<PathBuf>,
    /// Do not fit the accelerometer.
    #[arg(long)]
    pub no_accel_fit: bool,
    /// The time stamps.
    #[command(flatten)]
    pub clock: ClockArgs,
    /// Local gravity.
    #[command(flatten)]
    pub gravity: GravityArgs,
    /// The method of the global search (of eq. 5, or of the pose-to-pose global stage);
    /// LM from the start runs first either way
    #[arg(long, value_parser = crate::values::choice::<MethodKind>(), default_value = "imoa")]
    pub method: MethodKind,
    /// When the global search runs: `auto` only when LM from the start leaves the log far
    /// above the noise floor its own data predict; `always` every time, as asked (eq. 5:
    /// without LM first)
    #[arg(long, value_parser = crate::values::choice::<GlobalSearch>(), default_value = "auto")]
    pub search: GlobalSearch,
    /// Which interval a gyro sample's rate stands for: `leading` (sample k over
    /// [t_k, t_k+1], gyrocomp's own), `trailing` (over (t_k-1, t_k]: an integrating gyro,
    /// delta angles, a decimation filter), `centred` (the rate at t_k: an instantaneous
    /// sample)
    #[arg(long, value_parser = crate::values::choice::<GyroTiming>(), default_value = "leading")]
    pub gyro_timing: GyroTiming,
    /// The gyro's delay behind the accelerometer beyond its convention, ms [default:
    /// fitted on the paper's objective where the log moves, applied only when the part of
    /// the log the fit did not see shows it helps; params.json's `gyro_timing` says what
    /// was found]
    #[arg(long, allow_negative_numbers = true)]
    pub gyro_delay_ms: Option<f64>,
    /// Output params.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the metaheuristics.
    #[arg(long, default_value_t = CalibrateSettings::default().seed)]
    pub seed: u64,
    /// Optimiser options.
    #[command(flatten)]
    pub optim: OptimArgs,
    /// Print the params.json document on stdout too.
    #[arg(long)]
    pub json: bool,
    /// Also draw each log's static poses over its gyro and accelerometer norms
    /// (poses.svg/.png, poses-2.svg/.png, ...) into this folder, to check them by eye.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

impl CalibrateCmd {
    /// The library's settings of this calibration (everything but the logs, how they are
    /// read, and the output).
    pub fn settings(&self) -> CalibrateSettings {
        CalibrateSettings {
            objective: self.objective_kind,
            gravity_objective: self.objective.settings(),
            sections: self.sections.iter().cloned().map(Source::File).collect(),
            accel_params: self.accel_params.clone().map(Source::File),
            no_accel_fit: self.no_accel_fit,
            clock: self.clock.clock,
            gravity_m_s2: self.gravity.gravity,
            method: self.method,
            seed: self.seed,
            optim: self.optim.optim_settings(),
            search: self.search,
            gyro_timing: self.gyro_timing,
            gyro_delay_ms: self.gyro_delay_ms,
        }
    }
}

/// `gyrocomp calibrate-accel`.
#[derive(Args, Debug)]
pub struct CalibrateAccelCmd {
    /// Reading options.
    #[command(flatten)]
    pub log: LogArgs,
    /// Sections file (imucal's JSON); its static sections are the poses.
    #[arg(long)]
    pub sections: Option<PathBuf>,
    /// The time stamps.
    #[command(flatten)]
    pub clock: ClockArgs,
    /// Local gravity.
    #[command(flatten)]
    pub gravity: GravityArgs,
    /// Latitude, deg (for the normal gravity when --gravity is not given).
    #[arg(long, allow_negative_numbers = true)]
    pub latitude: Option<f64>,
    /// Output accel.json (the model, its standard errors, the poses' residuals).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the document on stdout too.
    #[arg(long)]
    pub json: bool,
}

/// How `compensate` and `survey` apply a params file.
#[derive(Args, Debug, Clone)]
pub struct ApplyArgs {
    /// The time stamps.
    #[command(flatten)]
    pub clock: ClockArgs,
    /// Re-estimate the gyro bias from this log's own static intervals (P and G kept).
    #[arg(long)]
    pub rebias: bool,
    /// Leave the accelerometer uncalibrated even if the params file has an accel block.
    #[arg(long)]
    pub no_accel: bool,
}

/// `gyrocomp compensate`.
#[derive(Args, Debug)]
pub struct CompensateCmd {
    /// Reading options.
    #[command(flatten)]
    pub log: LogArgs,
    /// The model (params.json, truth.json, or any JSON with `P` and `bias_rad_s`, or `q`).
    #[arg(long)]
    pub params: PathBuf,
    /// How the model is applied.
    #[command(flatten)]
    pub apply: ApplyArgs,
    /// Latitude for the Earth rate in --rebias, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub latitude: Option<f64>,
    /// Output CSV (canonical columns, rad/s and m/s^2).
    #[arg(long)]
    pub out: PathBuf,
    /// Print a summary as JSON on stdout (samples, output, the model applied, notes).
    #[arg(long)]
    pub json: bool,
}

/// `gyrocomp survey`.
#[derive(Args, Debug)]
pub struct SurveyCmd {
    /// Reading options.
    #[command(flatten)]
    pub log: LogArgs,
    /// The model [default: nominal, i.e. the raw gyro].
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// How the model is applied.
    #[command(flatten)]
    pub apply: ApplyArgs,
    /// Survey interval, s.
    #[arg(long, default_value_t = 30.0)]
    pub every: f64,
    /// Accelerometer window at each station, s.
    #[arg(long, default_value_t = 1.0)]
    pub accel_window: f64,
    /// Initial alignment window, s.
    #[arg(long, default_value_t = 1.0)]
    pub align_window: f64,
    /// Latitude for the Earth-rate correction, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub latitude: Option<f64>,
    /// Stations every M metres of measured depth instead of every N seconds (the log
    /// needs an `md` column): MD, inclination and azimuth, minimum-curvature positions of
    /// the raw and the compensated gyro.
    #[arg(long)]
    pub every_m: Option<f64>,
    /// A true inclination to compare with (CSV with `t_s` and `inc_true_deg` columns, as
    /// `simulate` writes truth_inclination.csv), interpolated at each station.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Output CSV: t_s, inc_accel_deg, inc_gyro_deg, gtf_gyro_deg, quasi_static
    /// [, azi_mag_deg].
    #[arg(long)]
    pub out: PathBuf,
}

/// Which experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExperimentKind {
    /// Paper 3.1: 180 deg/s about vertical z, 30 Hz, 5000 samples.
    Turntable,
    /// Paper 3.2: vertical drilling section, 6 min, inclination every 30 s.
    Drilling,
    /// The real hand-held log in ../shared/data/imucal_ferraris.
    Real,
}

impl ExperimentKind {
    /// The experiment's name.
    pub fn name(self) -> &'static str {
        match self {
            ExperimentKind::Turntable => "turntable",
            ExperimentKind::Drilling => "drilling",
            ExperimentKind::Real => "real log",
        }
    }
}

/// `gyrocomp experiment`.
#[derive(Args, Debug)]
pub struct ExperimentCmd {
    /// The experiment.
    #[arg(value_enum)]
    pub kind: ExperimentKind,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Independent seeds per stochastic method.
    #[arg(long, default_value_t = 30)]
    pub runs: usize,
    /// First seed (runs use seed, seed+1, ...); also the simulators' motion seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Optimiser options.
    #[command(flatten)]
    pub optim: OptimArgs,
    /// The real log's folder (experiment real).
    #[arg(long, default_value = gyrocomp_report::experiment::real::DEFAULT_DATA)]
    pub data: PathBuf,
}

/// `gyrocomp demo`.
#[derive(Args, Debug)]
pub struct DemoCmd {
    /// Output folder.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Independent seeds per stochastic method.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// The real log's folder.
    #[arg(long, default_value = gyrocomp_report::experiment::real::DEFAULT_DATA)]
    pub data: PathBuf,
}

/// `gyrocomp allan`.
#[derive(Args, Debug)]
pub struct AllanCmd {
    /// Reading options.
    #[command(flatten)]
    pub log: LogArgs,
    /// Use the log from this time on, s after its first sample (a static stretch of a
    /// longer log).
    #[arg(long)]
    pub start_s: Option<f64>,
    /// Use the log up to this time, s after its first sample.
    #[arg(long)]
    pub end_s: Option<f64>,
    /// Folder for allan.csv (the curves), allan.json and allan.svg/png (the figure).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The formats of `export` and `import`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InteropFormat {
    /// imu_tk's CalibratedTriad text files: X = T K (X_raw - B).
    #[value(name = "imu_tk")]
    ImuTk,
    /// imucal's calibration JSON (Ferraris, format 2.0.0).
    Imucal,
    /// Kalibr's imu.yaml noise model (export only, from a static log).
    Kalibr,
}

/// `gyrocomp export`.
#[derive(Args, Debug)]
pub struct ExportCmd {
    /// params.json (imu_tk, imucal), or a static IMU log (kalibr: its Allan deviation).
    pub input: PathBuf,
    /// The format.
    #[arg(long, value_enum)]
    pub format: InteropFormat,
    /// Output: a file (imucal, kalibr) or a prefix (imu_tk: PREFIX_gyro.calib,
    /// PREFIX_acc.calib).
    #[arg(long)]
    pub out: PathBuf,
    /// Reading options of the static log (kalibr).
    #[command(flatten)]
    pub read: ReadArgs,
    /// The IMU topic written into Kalibr's yaml.
    #[arg(long, default_value = "/imu0")]
    pub topic: String,
}

/// `gyrocomp import`.
#[derive(Args, Debug)]
pub struct ImportCmd {
    /// The other tool's file (imu_tk: the gyro's CalibratedTriad file).
    pub input: PathBuf,
    /// The format (imu_tk or imucal).
    #[arg(long, value_enum)]
    pub format: InteropFormat,
    /// imu_tk: the accelerometer's CalibratedTriad file.
    #[arg(long)]
    pub accel: Option<PathBuf>,
    /// The params.json to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// `gyrocomp bench`.
#[derive(Args, Debug)]
pub struct BenchCmd {
    /// Population size.
    #[arg(long, default_value_t = 50)]
    pub pop: usize,
    /// Iterations of the end-to-end runs.
    #[arg(long, default_value_t = 500)]
    pub iters: u64,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the measurements as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[test]
    fn no_options_give_the_librarys_calibrate_settings() {
        let cli = Cli::parse_from(["gyrocomp", "calibrate", "a.csv", "--out", "p.json"]);
        let Command::Calibrate(c) = cli.command else {
            panic!("not calibrate")
        };
        assert_eq!(c.settings(), CalibrateSettings::default());
        assert_eq!(c.read.settings(), ReadSettings::default());
        let cli = Cli::parse_from([
            "gyrocomp",
            "calibrate",
            "a.csv",
            "b.csv",
            "--out",
            "p.json",
            "--sections",
            "s1.json",
            "--sections",
            "s2.json",
            "--method",
            "lm",
            "--objective",
            "eq5",
            "--pop",
            "7",
            "--latitude",
            "-30",
            "--clock",
            "as-is",
            "--gyro-unit",
            "deg/s",
        ]);
        let Command::Calibrate(c) = cli.command else {
            panic!("not calibrate")
        };
        let s = c.settings();
        assert_eq!(s.method, MethodKind::Lm);
        assert_eq!(s.objective, ObjectiveChoice::Gravity);
        assert_eq!(s.optim.pop, 7);
        assert_eq!(s.gravity_objective.latitude_deg, Some(-30.0));
        assert_eq!(s.clock, ClockMode::AsIs);
        assert_eq!(s.sections.len(), 2);
        assert_eq!(c.read.settings().gyro_unit, GyroUnit::DegPerS);
    }
}
