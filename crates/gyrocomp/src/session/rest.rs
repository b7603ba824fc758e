//! The rest test of a log read in chunks ([`crate::imu::LogChunks`]): the noise floor
//! and thresholds of [`super::statics`] measured without holding the log.
//!
//! The floor comes from the statistics of non-overlapping blocks of `W` samples, counted
//! from the log's first sample across chunk boundaries, and from the quantisation step
//! of each channel (the smallest non-zero change between consecutive samples, also
//! across boundaries). A log of at most [`MAX_BLOCKS`] blocks keeps every block, so its
//! floor is the one [`super::detect_statics`] measures; a longer log keeps a uniform
//! random sample of [`MAX_BLOCKS`] blocks (reservoir sampling with a fixed seed, so the
//! same log gives the same floor), whose quantiles and medians are those of all blocks
//! to a fraction of a percent of rank.
//!
//! The report has the thresholds and no intervals: a chunked command tests its own
//! windows with [`super::StaticReport::is_static`].

use super::accel::AccelModel;
use super::error::{check_opt, SessionError};
use super::statics::{
    lower_lsb, lsb_noise, noise_floor, range_stats_by, thresholds, StaticOptions, StaticReport,
    MIN_QUIET_BLOCKS,
};
use crate::imu::ImuLog;

/// Most blocks kept for the floor (6 MB of statistics).
pub const MAX_BLOCKS: usize = 1 << 16;

/// Block statistics of a log's chunks, for the floor of [`RestTally::finish`].
#[derive(Clone, Debug)]
pub struct RestTally {
    opts: StaticOptions,
    w: usize,
    rate_hz: f64,
    carry: Vec<[f64; 6]>,
    last: Option<[f64; 6]>,
    lsb: [f64; 6],
    blocks: Vec<([f64; 6], [f64; 6])>,
    seen: u64,
    state: u64,
}

impl RestTally {
    /// Blocks of `round(opts.window_s · rate_hz)` samples (at least 5).
    pub fn new(opts: &StaticOptions, rate_hz: f64) -> Result<Self, SessionError> {
        opts.check()?;
        check_opt(
            rate_hz.is_finite() && rate_hz > 0.0,
            "the sample rate",
            rate_hz,
            "a rate > 0 Hz",
        )?;
        let w = super::statics::window_samples(opts, rate_hz);
        Ok(RestTally {
            opts: opts.clone(),
            w,
            rate_hz,
            carry: Vec::with_capacity(w),
            last: None,
            lsb: [f64::INFINITY; 6],
            blocks: Vec::new(),
            seen: 0,
            state: 0x05EE_D0FB_10C5,
        })
    }

    /// The next chunk's samples, the accelerometer through `accel` when given.
    pub fn push(&mut self, log: &ImuLog, accel: Option<&AccelModel>) {
        for (f, w) in log.accel.iter().zip(&log.gyro) {
            let f = accel.map_or(*f, |m| m.apply(*f));
            let r = [f[0], f[1], f[2], w[0], w[1], w[2]];
            if let Some(p) = self.last {
                lower_lsb(&mut self.lsb, &p, &r);
            }
            self.last = Some(r);
            self.carry.push(r);
            if self.carry.len() == self.w {
                let b = range_stats_by(self.w, |i| self.carry[i]);
                self.keep(b);
                self.carry.clear();
            }
        }
    }

    /// Reservoir sampling (algorithm R) of the block statistics.
    fn keep(&mut self, b: ([f64; 6], [f64; 6])) {
        self.seen += 1;
        if self.blocks.len() < MAX_BLOCKS {
            self.blocks.push(b);
            return;
        }
        // splitmix64
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let j = z % self.seen;
        if (j as usize) < MAX_BLOCKS {
            self.blocks[j as usize] = b;
        }
    }

    /// The rest test's report (thresholds and floor; no intervals), or why the log has
    /// no rest to measure a floor from.
    pub fn finish(self, name: &str) -> Result<StaticReport, SessionError> {
        if self.blocks.len() < MIN_QUIET_BLOCKS {
            return Err(SessionError::NoStatics {
                log: name.to_string(),
                reason: format!(
                    "{} window(s) of {} samples, fewer than {MIN_QUIET_BLOCKS}",
                    self.blocks.len(),
                    self.w
                ),
            });
        }
        let qn = lsb_noise(self.lsb);
        let (floor, _) = noise_floor(name, &self.blocks, qn, self.w, &self.opts)?;
        let dt = 1.0 / self.rate_hz;
        Ok(StaticReport {
            intervals: Vec::new(),
            thresholds: thresholds(&floor, &self.opts, self.w as f64 * dt, dt),
            floor,
            window_samples: self.w,
            min_samples: 2,
            static_fraction: 0.0,
            warnings: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::detect_statics;
    use crate::session::synth::Rng;

    /// Rest, a rotation, rest: the floor from chunks equals the whole log's.
    #[test]
    fn chunks_give_the_whole_logs_floor() {
        let mut rng = Rng::new(3);
        let n = 30_000;
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 / 100.0).collect(),
            gyro: (0..n)
                .map(|k| {
                    let spin = if (10_000..14_000).contains(&k) {
                        0.5
                    } else {
                        0.0
                    };
                    [
                        1e-3 * rng.normal(),
                        1e-3 * rng.normal(),
                        spin + 1e-3 * rng.normal(),
                    ]
                })
                .collect(),
            accel: (0..n)
                .map(|_| {
                    [
                        0.01 * rng.normal(),
                        0.01 * rng.normal(),
                        -9.81 + 0.01 * rng.normal(),
                    ]
                })
                .collect(),
            ..Default::default()
        };
        let opts = StaticOptions::default();
        let whole = detect_statics(&log, &opts).unwrap();
        let mut tally = RestTally::new(&opts, log.rate_hz()).unwrap();
        for k0 in (0..n).step_by(7_001) {
            tally.push(&log.slice(k0..(k0 + 7_001).min(n)), None);
        }
        let r = tally.finish("chunks").unwrap();
        assert_eq!(r.floor, whole.floor);
        assert_eq!(r.thresholds, whole.thresholds);
        // a still window passes, one in the rotation does not
        assert!(r.is_static(&log, 100..200).unwrap());
        assert!(!r.is_static(&log, 11_000..11_100).unwrap());
    }
}
