//! Faults of real logs, injected into a simulated one: a library for the fault-injection
//! suite (`tests/injected.rs`), which holds `calibrate` to one property over them: the
//! result is never worse than raw or bias-only without a warning that names the fault.
//!
//! Each [`Fault`] acts on a log in place, given the sample ranges of its static poses
//! (where a fault inside a pose does most harm), and names the word a warning about it
//! must contain ([`Fault::keyword`]).

use crate::imu::ImuLog;

/// A fault of a real log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// A signed 16-bit gyro of full scale `range_deg_s`: quantised to its counts and held
    /// at -32768 and +32767 counts (both rails).
    Int16 {
        /// Full scale, deg/s.
        range_deg_s: f64,
    },
    /// A gyro clipped symmetrically at a low range, deg/s (a range set too small).
    Clip {
        /// The limit, deg/s.
        limit_deg_s: f64,
    },
    /// A channel ([`ImuLog::channel`]'s numbers: 0-2 gyro, 3-5 accelerometer) holding its value from
    /// `from_fraction` of the log to its end.
    Stuck {
        /// The channel.
        channel: usize,
        /// Where it sticks, as a fraction of the log.
        from_fraction: f64,
    },
    /// A single-sample spike of `rad_s` on gyro `channel` in the middle of the second
    /// static pose.
    Spike {
        /// The gyro channel.
        channel: usize,
        /// The spike's value, rad/s.
        rad_s: f64,
    },
    /// One sample dropped in the middle of the move after the first pose.
    Dropped,
    /// The gyro in deg/s read as rad/s (every rate 57.3 times too large).
    DegAsRad,
    /// Time stamps of a host that counts in ticks of `tick_ms` (each stamp rounded down).
    HostTicks {
        /// The tick, ms.
        tick_ms: f64,
    },
}

impl Fault {
    /// The faults of the suite, each at a severity real logs show.
    pub const SUITE: [Fault; 9] = [
        Fault::Int16 { range_deg_s: 250.0 },
        Fault::Clip { limit_deg_s: 40.0 },
        Fault::Stuck {
            channel: 1,
            from_fraction: 0.3,
        },
        Fault::Stuck {
            channel: 5,
            from_fraction: 0.3,
        },
        Fault::Spike {
            channel: 0,
            rad_s: 20.0,
        },
        Fault::Dropped,
        Fault::DegAsRad,
        Fault::HostTicks { tick_ms: 10.0 },
        Fault::HostTicks { tick_ms: 1.0 },
    ];

    /// A word every warning (or refusal) about this fault contains.
    pub fn keyword(&self) -> &'static str {
        match self {
            Fault::Int16 { .. } | Fault::Clip { .. } => "saturates",
            Fault::Stuck { .. } => "stuck",
            Fault::Spike { .. } => "spike",
            Fault::Dropped => "missing",
            Fault::DegAsRad => "unit",
            Fault::HostTicks { .. } => "clock",
        }
    }

    /// Apply the fault to `log`, whose static poses are `poses` (sample ranges).
    pub fn apply(&self, log: &mut ImuLog, poses: &[(usize, usize)]) {
        let n = log.len();
        match *self {
            Fault::Int16 { range_deg_s } => {
                let lsb = range_deg_s.to_radians() / 32768.0;
                for w in &mut log.gyro {
                    for x in w.iter_mut() {
                        *x = (*x / lsb).round().clamp(-32768.0, 32767.0) * lsb;
                    }
                }
            }
            Fault::Clip { limit_deg_s } => {
                let l = limit_deg_s.to_radians();
                log.gyro
                    .iter_mut()
                    .for_each(|w| w.iter_mut().for_each(|x| *x = x.clamp(-l, l)));
            }
            Fault::Stuck {
                channel,
                from_fraction,
            } => {
                let from = ((from_fraction * n as f64) as usize).min(n.saturating_sub(1));
                let v = log.channel(channel, from);
                for k in from..n {
                    *log.channel_mut(channel, k) = v;
                }
            }
            Fault::Spike { channel, rad_s } => {
                if let Some(&(a, b)) = poses.get(1).or(poses.first()) {
                    log.gyro[(a + b) / 2][channel] = rad_s;
                }
            }
            Fault::Dropped => {
                let k = match poses.get(..2) {
                    Some([p, q]) => (p.1 + q.0) / 2,
                    _ => n / 2,
                };
                if k > 0 && k + 1 < n {
                    log.t.remove(k);
                    log.gyro.remove(k);
                    log.accel.remove(k);
                    for v in log.mag.iter_mut() {
                        v.remove(k);
                    }
                    for v in log.temp_c.iter_mut().chain(log.md.iter_mut()) {
                        v.remove(k);
                    }
                }
            }
            Fault::DegAsRad => {
                let f = 1f64.to_degrees();
                log.gyro
                    .iter_mut()
                    .for_each(|w| w.iter_mut().for_each(|x| *x *= f));
            }
            Fault::HostTicks { tick_ms } => {
                let tick = tick_ms * 1e-3;
                log.t
                    .iter_mut()
                    .for_each(|t| *t = (*t / tick).floor() * tick);
            }
        }
    }

    /// A short name for reports.
    pub fn name(&self) -> String {
        match self {
            Fault::Int16 { range_deg_s } => format!("int16 gyro at ±{range_deg_s} deg/s"),
            Fault::Clip { limit_deg_s } => format!("gyro clipped at {limit_deg_s} deg/s"),
            Fault::Stuck {
                channel,
                from_fraction,
            } => format!(
                "channel {channel} stuck from {:.0} % of the log",
                100.0 * from_fraction
            ),
            Fault::Spike { channel, rad_s } => {
                format!("a {rad_s} rad/s spike on gyro {channel} inside a pose")
            }
            Fault::Dropped => "one sample dropped".into(),
            Fault::DegAsRad => "deg/s read as rad/s".into(),
            Fault::HostTicks { tick_ms } => format!("host stamps in {tick_ms} ms ticks"),
        }
    }
}
