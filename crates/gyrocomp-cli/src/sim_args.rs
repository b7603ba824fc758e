//! `gyrocomp simulate`'s options: one clap group per scenario, flattened from the
//! library's plain parameter structs (whose `Default` gives every default shown here).

use clap::{Args, Subcommand};
use gyrocomp::imu::GyroTiming;
use gyrocomp::sim::{
    multiaxis, DrillingParams, Grade, HandheldParams, MagParams, MultiaxisParams, Scenario,
    ToolParams, TurntableParams,
};

/// A scenario with its options.
#[derive(Clone, Debug, Subcommand)]
pub enum ScenarioArgs {
    /// Turntable (paper 3.1): level, constant rate about the vertical z axis.
    Turntable(TurntableArgs),
    /// Multi-position sequence: rotations about x, y, z in both senses with static
    /// pauses, so all 12 parameters are identifiable from gravity.
    Multiaxis(MultiaxisArgs),
    /// Vertical drilling section (paper 3.2): string rotation with stick-slip, a
    /// connection pause, vibration and shocks.
    Drilling(DrillingArgs),
    /// Hand-held multi-position session (imu_tk's protocol): a consumer IMU with an
    /// uncalibrated accelerometer, g-sensitivity, a turn-on bias, host time stamps with
    /// jitter and dropped samples.
    Handheld(HandheldArgs),
}

impl From<ScenarioArgs> for Scenario {
    fn from(a: ScenarioArgs) -> Self {
        match a {
            ScenarioArgs::Turntable(p) => Scenario::Turntable(p.into()),
            ScenarioArgs::Multiaxis(p) => Scenario::Multiaxis(p.into()),
            ScenarioArgs::Drilling(p) => Scenario::Drilling(p.into()),
            ScenarioArgs::Handheld(p) => Scenario::Handheld(p.into()),
        }
    }
}

/// Options of the simulated tool and environment shared by all scenarios.
///
/// Noise options left unset take the scenario's default (see each scenario), or the
/// explicit `sensor`'s noise when one is given.
#[derive(Clone, Debug, PartialEq, Args)]
pub struct ToolArgs {
    /// Seed of the tool's deterministic errors (S, bias, temperature coefficient,
    /// accelerometer bias); the same tool seed is the same tool in every scenario
    #[arg(long, default_value_t = ToolParams::default().tool_seed)]
    pub tool_seed: u64,
    /// Gyro angle random walk, deg/sqrt(h)
    /// [default: turntable, drilling 0.3; multiaxis 0.1]
    #[arg(long)]
    pub arw_deg_rt_h: Option<f64>,
    /// Gyro bias instability (Gauss-Markov 1-sigma), deg/h
    /// [default: turntable, drilling 5; multiaxis 1]
    #[arg(long)]
    pub bias_instability_deg_h: Option<f64>,
    /// Gauss-Markov bias correlation time, s [default: 100]
    #[arg(long)]
    pub bias_tau_s: Option<f64>,
    /// Gyro quantisation step, rad/s, 0 = none [default: 0]
    #[arg(long)]
    pub gyro_quant_rad_s: Option<f64>,
    /// Accelerometer white noise, 1-sigma per sample, m/s^2
    /// [default: turntable, drilling 0.005; multiaxis 0.002]
    #[arg(long)]
    pub accel_noise_m_s2: Option<f64>,
    /// Magnetometer white noise, 1-sigma per sample, field units
    /// [default: turntable, drilling 0.002; multiaxis 0.001]
    #[arg(long)]
    pub mag_noise: Option<f64>,
    /// Temperature rise over the log, deg C, starting at 25 C; 0 = constant 25 C and no
    /// temperature column
    #[arg(long, default_value_t = ToolParams::default().temp_ramp_c, allow_negative_numbers = true)]
    pub temp_ramp_c: f64,
    /// Latitude, deg: adds Earth rate C_n^b w_ie^n to the gyro [default: Earth rate off]
    #[arg(long, allow_negative_numbers = true)]
    pub latitude_deg: Option<f64>,
    /// Sensor grade of the tool drawn from --tool-seed [default: handheld consumer;
    /// the others mwd]
    #[arg(long, value_parser = crate::values::choice::<Grade>())]
    pub grade: Option<Grade>,
    /// Added to every gyro scale factor, e.g. 0.31 for a nominal scale 31 % off
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub gyro_scale_error: f64,
    /// Typical gyro g-sensitivity of a consumer-grade tool, deg/s per g; 0 = none
    /// [default: 0.05]
    #[arg(long)]
    pub g_sensitivity_deg_s_per_g: Option<f64>,
    /// 1-sigma per-axis turn-on bias drawn for each log from --seed, deg/s
    /// [default: handheld 0.3; the others 0]
    #[arg(long)]
    pub turn_on_bias_deg_s: Option<f64>,
    /// Gyro range, deg/s: raw rates clip at ± this [default: none]
    #[arg(long)]
    pub gyro_range_deg_s: Option<f64>,
    /// Host time stamps late by up to this (uniform), ms [default: handheld 8; the
    /// others 0]
    #[arg(long)]
    pub clock_jitter_ms: Option<f64>,
    /// Runs of 1-5 dropped samples [default: handheld 3; the others 0]
    #[arg(long)]
    pub dropouts: Option<usize>,
    /// Host time stamps quantised up to a host tick of this, ms [default: none]
    #[arg(long)]
    pub host_tick_ms: Option<f64>,
    /// Which interval a gyro sample's rate stands for
    #[arg(long, value_parser = crate::values::choice::<GyroTiming>(), default_value_t = ToolParams::default().gyro_timing)]
    pub gyro_timing: GyroTiming,
    /// The gyro's group delay, ms
    #[arg(long, default_value_t = ToolParams::default().gyro_delay_ms, allow_negative_numbers = true)]
    pub gyro_delay_ms: f64,
    /// The accelerometer's group delay, ms
    #[arg(long, default_value_t = ToolParams::default().accel_delay_ms, allow_negative_numbers = true)]
    pub accel_delay_ms: f64,
    /// Warm-up after power-on: the temperature rises by this, deg C (the bias drifts
    /// with its temperature coefficient)
    #[arg(long, default_value_t = ToolParams::default().temp_warmup_c, allow_negative_numbers = true)]
    pub temp_warmup_c: f64,
    /// Time constant of the warm-up, s
    #[arg(long, default_value_t = ToolParams::default().temp_warmup_tau_s)]
    pub temp_warmup_tau_s: f64,
}

impl From<ToolArgs> for ToolParams {
    fn from(a: ToolArgs) -> Self {
        Self {
            tool_seed: a.tool_seed,
            arw_deg_rt_h: a.arw_deg_rt_h,
            bias_instability_deg_h: a.bias_instability_deg_h,
            bias_tau_s: a.bias_tau_s,
            gyro_quant_rad_s: a.gyro_quant_rad_s,
            accel_noise_m_s2: a.accel_noise_m_s2,
            mag_noise: a.mag_noise,
            temp_ramp_c: a.temp_ramp_c,
            latitude_deg: a.latitude_deg,
            grade: a.grade,
            gyro_scale_error: a.gyro_scale_error,
            g_sensitivity_deg_s_per_g: a.g_sensitivity_deg_s_per_g,
            turn_on_bias_deg_s: a.turn_on_bias_deg_s,
            gyro_range_deg_s: a.gyro_range_deg_s,
            clock_jitter_ms: a.clock_jitter_ms,
            dropouts: a.dropouts,
            host_tick_ms: a.host_tick_ms,
            gyro_timing: a.gyro_timing,
            gyro_delay_ms: a.gyro_delay_ms,
            accel_delay_ms: a.accel_delay_ms,
            temp_warmup_c: a.temp_warmup_c,
            temp_warmup_tau_s: a.temp_warmup_tau_s,
            sensor: None,
        }
    }
}

/// Optional magnetometer (a fixed Earth field in the navigation frame).
#[derive(Clone, Debug, PartialEq, Args)]
pub struct MagArgs {
    /// Also simulate a magnetometer: body field = C_n^b m_n + noise
    #[arg(long)]
    pub mag: bool,
    /// Earth field m_n in NED (north,east,down), relative units
    #[arg(long, value_delimiter = ',', default_values_t = MagParams::default().mag_field,
          allow_negative_numbers = true)]
    pub mag_field: Vec<f64>,
}

impl From<MagArgs> for MagParams {
    fn from(a: MagArgs) -> Self {
        Self {
            mag: a.mag,
            mag_field: a.mag_field,
        }
    }
}

/// Parameters of the turntable scenario.
#[derive(Clone, Debug, PartialEq, Args)]
pub struct TurntableArgs {
    /// Sample rate, Hz
    #[arg(long, default_value_t = TurntableParams::default().rate_hz)]
    pub rate_hz: f64,
    /// Number of samples
    #[arg(long, default_value_t = TurntableParams::default().samples)]
    pub samples: usize,
    /// Table rate about the tool z axis (vertical, down), deg/s; positive = clockwise
    /// seen from above
    #[arg(long, default_value_t = TurntableParams::default().table_rate_deg_s, allow_negative_numbers = true)]
    pub table_rate_deg_s: f64,
    /// Tilt of the table axis from vertical, deg (towards a random azimuth)
    #[arg(long, default_value_t = TurntableParams::default().tilt_deg)]
    pub tilt_deg: f64,
    /// Magnetometer options.
    #[command(flatten)]
    pub mag: MagArgs,
    /// Tool and environment options.
    #[command(flatten)]
    pub tool: ToolArgs,
}

impl From<TurntableArgs> for TurntableParams {
    fn from(a: TurntableArgs) -> Self {
        Self {
            rate_hz: a.rate_hz,
            samples: a.samples,
            table_rate_deg_s: a.table_rate_deg_s,
            tilt_deg: a.tilt_deg,
            mag: a.mag.into(),
            tool: a.tool.into(),
        }
    }
}

/// Parameters of the multi-axis scenario.
#[derive(Clone, Debug, PartialEq, Args)]
pub struct MultiaxisArgs {
    /// Sample rate, Hz
    #[arg(long, default_value_t = MultiaxisParams::default().rate_hz)]
    pub rate_hz: f64,
    /// Initial static (level, z down) interval, s
    #[arg(long, default_value_t = MultiaxisParams::default().static_start_s)]
    pub static_start_s: f64,
    /// Static pause after each rotation, s
    #[arg(long, default_value_t = MultiaxisParams::default().pause_s)]
    pub pause_s: f64,
    /// Plateau rate of each rotation, deg/s
    #[arg(long, default_value_t = MultiaxisParams::default().rot_rate_deg_s)]
    pub rot_rate_deg_s: f64,
    /// Duration of each raised-cosine rate ramp, s
    #[arg(long, default_value_t = MultiaxisParams::default().ramp_s)]
    pub ramp_s: f64,
    /// Rotations about body axes, comma-separated AXIS SIGN DEGREES, e.g. `x+90,z-180`
    #[arg(long, default_value = multiaxis::DEFAULT_SEQUENCE)]
    pub sequence: String,
    /// Tool and environment options.
    #[command(flatten)]
    pub tool: ToolArgs,
}

impl From<MultiaxisArgs> for MultiaxisParams {
    fn from(a: MultiaxisArgs) -> Self {
        Self {
            rate_hz: a.rate_hz,
            static_start_s: a.static_start_s,
            pause_s: a.pause_s,
            rot_rate_deg_s: a.rot_rate_deg_s,
            ramp_s: a.ramp_s,
            sequence: a.sequence,
            tool: a.tool.into(),
        }
    }
}

/// Parameters of the drilling scenario.
#[derive(Clone, Debug, PartialEq, Args)]
pub struct DrillingArgs {
    /// Sample rate, Hz
    #[arg(long, default_value_t = DrillingParams::default().rate_hz)]
    pub rate_hz: f64,
    /// Log duration, s
    #[arg(long, default_value_t = DrillingParams::default().duration_s)]
    pub duration_s: f64,
    /// Initial static interval (alignment), s
    #[arg(long, default_value_t = DrillingParams::default().static_start_s)]
    pub static_start_s: f64,
    /// Mean string rotation, rpm
    #[arg(long, default_value_t = DrillingParams::default().rpm)]
    pub rpm: f64,
    /// Stick-slip severity: relative amplitude of the rate oscillation (x 0.6-1.2 over
    /// time; above 1 the string stalls); 0 = smooth rotation
    #[arg(long, default_value_t = DrillingParams::default().stick_slip)]
    pub stick_slip: f64,
    /// Stick-slip period, s
    #[arg(long, default_value_t = DrillingParams::default().stick_slip_period_s)]
    pub stick_slip_period_s: f64,
    /// Duration of each spin-up and spin-down ramp, s
    #[arg(long, default_value_t = DrillingParams::default().ramp_s)]
    pub ramp_s: f64,
    /// Nominal start of the connection pause, s (the seed shifts it by up to +-30 s)
    #[arg(long, default_value_t = DrillingParams::default().connection_at_s)]
    pub connection_at_s: f64,
    /// Nominal duration of the connection pause, s (the seed scales it by 0.9-1.2);
    /// 0 = no connection
    #[arg(long, default_value_t = DrillingParams::default().connection_s)]
    pub connection_s: f64,
    /// Mean inclination of the tool axis, deg
    #[arg(long, default_value_t = DrillingParams::default().inclination_deg)]
    pub inclination_deg: f64,
    /// Amplitude of the tilt wobble (each horizontal component), deg
    #[arg(long, default_value_t = DrillingParams::default().wobble_deg)]
    pub wobble_deg: f64,
    /// Drift of the tilt azimuth while drilling, deg/min
    #[arg(long, default_value_t = DrillingParams::default().azimuth_drift_deg_min, allow_negative_numbers = true)]
    pub azimuth_drift_deg_min: f64,
    /// Lateral vibration while rotating, RMS per cross axis, g
    #[arg(long, default_value_t = DrillingParams::default().vib_lateral_g)]
    pub vib_lateral_g: f64,
    /// Axial vibration while rotating, RMS, g
    #[arg(long, default_value_t = DrillingParams::default().vib_axial_g)]
    pub vib_axial_g: f64,
    /// Mean rate of shocks while rotating, per minute
    #[arg(long, default_value_t = DrillingParams::default().shocks_per_min)]
    pub shocks_per_min: f64,
    /// Typical shock peak, g (each drawn in 0.5-1.5 times this)
    #[arg(long, default_value_t = DrillingParams::default().shock_g)]
    pub shock_g: f64,
    /// Rate of penetration while the string rotates, m/h (the md column)
    #[arg(long, default_value_t = DrillingParams::default().rop_m_h)]
    pub rop_m_h: f64,
    /// Measured depth at the log's start, m
    #[arg(long, default_value_t = DrillingParams::default().start_md_m)]
    pub start_md_m: f64,
    /// Magnetometer options.
    #[command(flatten)]
    pub mag: MagArgs,
    /// Tool and environment options.
    #[command(flatten)]
    pub tool: ToolArgs,
}

impl From<DrillingArgs> for DrillingParams {
    fn from(a: DrillingArgs) -> Self {
        Self {
            rate_hz: a.rate_hz,
            duration_s: a.duration_s,
            static_start_s: a.static_start_s,
            rpm: a.rpm,
            stick_slip: a.stick_slip,
            stick_slip_period_s: a.stick_slip_period_s,
            ramp_s: a.ramp_s,
            connection_at_s: a.connection_at_s,
            connection_s: a.connection_s,
            inclination_deg: a.inclination_deg,
            wobble_deg: a.wobble_deg,
            azimuth_drift_deg_min: a.azimuth_drift_deg_min,
            vib_lateral_g: a.vib_lateral_g,
            vib_axial_g: a.vib_axial_g,
            shocks_per_min: a.shocks_per_min,
            shock_g: a.shock_g,
            rop_m_h: a.rop_m_h,
            start_md_m: a.start_md_m,
            mag: a.mag.into(),
            tool: a.tool.into(),
        }
    }
}

/// Parameters of the hand-held scenario.
#[derive(Clone, Debug, PartialEq, Args)]
pub struct HandheldArgs {
    /// Sample rate, Hz
    #[arg(long, default_value_t = HandheldParams::default().rate_hz)]
    pub rate_hz: f64,
    /// Initial static interval (level, z down), s
    #[arg(long, default_value_t = HandheldParams::default().static_start_s)]
    pub static_start_s: f64,
    /// Number of poses after the initial one
    #[arg(long, default_value_t = HandheldParams::default().poses)]
    pub poses: usize,
    /// Shortest time in a pose, s
    #[arg(long, default_value_t = HandheldParams::default().pose_s[0])]
    pub pose_min_s: f64,
    /// Longest time in a pose, s
    #[arg(long, default_value_t = HandheldParams::default().pose_s[1])]
    pub pose_max_s: f64,
    /// Shortest hand move between poses, s
    #[arg(long, default_value_t = HandheldParams::default().move_s[0])]
    pub move_min_s: f64,
    /// Longest hand move between poses, s
    #[arg(long, default_value_t = HandheldParams::default().move_s[1])]
    pub move_max_s: f64,
    /// Smallest rotation of a move, deg
    #[arg(long, default_value_t = HandheldParams::default().move_angle_deg[0])]
    pub move_angle_min_deg: f64,
    /// Largest rotation of a move, deg
    #[arg(long, default_value_t = HandheldParams::default().move_angle_deg[1])]
    pub move_angle_max_deg: f64,
    /// Peak linear acceleration of the hand during a move, m/s^2
    #[arg(long, default_value_t = HandheldParams::default().hand_accel_m_s2)]
    pub hand_accel_m_s2: f64,
    /// RMS angle of the hand's tremor in the poses, deg (0 = resting on a surface)
    #[arg(long, default_value_t = HandheldParams::default().tremor_deg)]
    pub tremor_deg: f64,
    /// Magnetometer options.
    #[command(flatten)]
    pub mag: MagArgs,
    /// Tool and environment options.
    #[command(flatten)]
    pub tool: ToolArgs,
}

impl From<HandheldArgs> for HandheldParams {
    fn from(a: HandheldArgs) -> Self {
        Self {
            rate_hz: a.rate_hz,
            static_start_s: a.static_start_s,
            poses: a.poses,
            pose_s: [a.pose_min_s, a.pose_max_s],
            move_s: [a.move_min_s, a.move_max_s],
            move_angle_deg: [a.move_angle_min_deg, a.move_angle_max_deg],
            hand_accel_m_s2: a.hand_accel_m_s2,
            tremor_deg: a.tremor_deg,
            mag: a.mag.into(),
            tool: a.tool.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, Parser};

    #[derive(Parser)]
    struct Cli {
        #[command(subcommand)]
        s: ScenarioArgs,
    }

    #[test]
    fn no_options_give_the_library_defaults() {
        let parse = |name: &str| Scenario::from(Cli::parse_from(["x", name]).s);
        assert_eq!(
            parse("turntable"),
            Scenario::Turntable(TurntableParams::default())
        );
        assert_eq!(
            parse("multiaxis"),
            Scenario::Multiaxis(MultiaxisParams::default())
        );
        assert_eq!(
            parse("drilling"),
            Scenario::Drilling(DrillingParams::default())
        );
    }

    #[test]
    fn options_reach_the_parameters() {
        let c = Cli::parse_from(["x", "drilling", "--rpm", "80", "--tool-seed", "4"]);
        match Scenario::from(c.s) {
            Scenario::Drilling(p) => {
                assert_eq!(p.rpm, 80.0);
                assert_eq!(p.tool.tool_seed, 4);
            }
            other => panic!("wrong scenario {other:?}"),
        }
        let c = Cli::parse_from(["x", "turntable", "--table-rate-deg-s", "-90", "--mag"]);
        assert_eq!(Scenario::from(c.s).name(), "turntable");
    }

    #[test]
    fn the_flags_are_the_librarys_option_names_with_dashes() {
        // the command line and the Python package spell the same options
        let mut cmd = Cli::command();
        for name in gyrocomp::sim::SCENARIOS {
            let sub = cmd.find_subcommand_mut(name).unwrap();
            let mut flags: Vec<String> = sub
                .get_arguments()
                .filter_map(|a| a.get_long())
                .map(|l| l.replace('-', "_"))
                .collect();
            let mut names: Vec<String> = gyrocomp::sim::scenario::options_of(name)
                .unwrap()
                .into_iter()
                .map(|(n, _)| n)
                .collect();
            flags.sort();
            names.sort();
            assert_eq!(flags, names, "{name}");
        }
    }

    #[test]
    fn help_states_units_and_defaults() {
        let mut cmd = Cli::command();
        for name in ["turntable", "multiaxis", "drilling", "handheld"] {
            let help = cmd
                .find_subcommand_mut(name)
                .unwrap()
                .render_help()
                .to_string();
            assert!(help.contains("--tool-seed"), "{help}");
            assert!(help.contains("[default: 1]"), "{help}");
            assert!(help.contains("Hz"), "{help}");
        }
    }
}
