//! The log as the objective sees it ([`Track`]): per-sample rotation increments, the
//! reference epochs with their windows, and the initial attitude.
//!
//! For each reference epoch m (a sample index e_m with a window `[lo_m, hi_m]`):
//! `G_m` = unit direction of the negated mean specific force over the window (low-pass
//! accelerometer gravity) and its standard error from the accelerometer's scatter
//! (vibration, shocks). Both evaluation paths ([`super::kernel`], [`super::exact`]) read
//! only this.

use super::options::{Aggregate, ObjectiveError, ObjectiveOptions};
use crate::attitude::{earth_rate_ned, initial_alignment};
use crate::imu::ImuLog;
use crate::spelling::opt;
use nalgebra::{UnitQuaternion, Vector3};

/// One reference epoch: window `[lo, hi]` (inclusive sample indices) around `sample`,
/// and the unit reference gravity `g_ref` (tool frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Epoch {
    /// Centre sample.
    pub sample: usize,
    /// First sample of the window.
    pub lo: usize,
    /// Last sample of the window.
    pub hi: usize,
    /// Unit reference gravity direction from the accelerometer, tool frame.
    pub g_ref: [f64; 3],
    /// Standard error of `g_ref` (rad) from the accelerometer's scatter around the
    /// epoch (vibration, shocks), assuming independent samples.
    pub std_err: f64,
}

/// Everything an evaluation of J needs, precomputed from one log.
///
/// Invariant: `epochs` is non-empty and sorted by `sample`, with `lo` and `hi` both
/// non-decreasing; `rot[k] = ω_raw,k dt_k` and `dt[k] = dt_k` (one entry per sample
/// each); `events[k]` counts the windows opening and closing at sample k; `weights` has
/// one entry per epoch, RMS 1.
#[derive(Clone, Debug)]
pub struct Track {
    /// Per sample: the raw rate times the step, rad.
    pub rot: Steps<[f64; 3]>,
    /// Per sample: the step to the next sample, s (the last sample repeats the one before).
    pub dt: Steps<f64>,
    /// The reference epochs.
    pub epochs: Vec<Epoch>,
    /// Per-sample navigation-frame "down" seen from the Earth-fixed start frame
    /// (`None` without Earth rate: always (0, 0, 1)).
    pub down_n: Option<Vec<[f64; 3]>>,
    /// True when epochs average windows (matched filtering), false for point epochs.
    pub filtered: bool,
    /// Mean or RMS.
    pub aggregate: Aggregate,
    /// Initial attitude q_nb(t_0).
    pub q0: UnitQuaternion<f64>,
    /// Per-epoch weights of the residual form (RMS 1).
    pub weights: Vec<f64>,
    /// Per sample: the number of windows starting and ending there.
    pub events: Vec<[u32; 2]>,
    /// The most windows open at once (ring capacity of the fast path).
    pub max_open: usize,
    /// Samples at which the propagated gravity restarts from a given unit direction
    /// (the pose-to-pose objective: each transition starts from its pose's measured
    /// gravity; eq. 5 after a fault, [`super::faults`]), sorted by sample; only without
    /// Earth rate, and never inside an epoch's window.
    pub resets: Vec<Reset>,
    /// The log's faults in words, one line each ([`super::faults`]).
    pub warnings: Vec<String>,
}

/// A track's per-sample values: a run of a buffer that the parts of a split share with
/// the whole track (no copy of a sample), read as a slice.
///
/// Invariant: `lo <= hi <= all.len()`.
#[derive(Clone, Debug, Default)]
pub struct Steps<T> {
    all: std::sync::Arc<Vec<T>>,
    lo: usize,
    hi: usize,
}

impl<T> Steps<T> {
    /// The values `range` of these (indices into this run), sharing the buffer.
    pub fn part(&self, range: std::ops::Range<usize>) -> Self {
        assert!(range.start <= range.end && self.lo + range.end <= self.hi);
        Steps {
            all: self.all.clone(),
            lo: self.lo + range.start,
            hi: self.lo + range.end,
        }
    }
}

impl<T> From<Vec<T>> for Steps<T> {
    fn from(v: Vec<T>) -> Self {
        let hi = v.len();
        Steps {
            all: std::sync::Arc::new(v),
            lo: 0,
            hi,
        }
    }
}

impl<T> std::ops::Deref for Steps<T> {
    type Target = [T];
    #[inline(always)]
    fn deref(&self) -> &[T] {
        &self.all[self.lo..self.hi]
    }
}

impl<'a, T> IntoIterator for &'a Steps<T> {
    type Item = &'a T;
    type IntoIter = std::slice::Iter<'a, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// A restart of the propagated gravity: at `sample`, before its epoch and its step, the
/// gravity direction becomes `g` (unit, tool frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reset {
    /// The sample.
    pub sample: usize,
    /// The new gravity direction.
    pub g: [f64; 3],
}

impl Track {
    /// Build the track of a log: epochs, reference gravity, initial attitude.
    pub fn build(log: &ImuLog, opts: &ObjectiveOptions) -> Result<Self, ObjectiveError> {
        let mut track = Self::without_steps(log, opts)?;
        let (events, max_open) = window_events(&track.epochs, log.len());
        debug_assert_eq!(max_open, track.max_open);
        track.events = events;
        let dt: Vec<f64> = (0..log.len()).map(|k| log.dt(k)).collect();
        let rot: Vec<[f64; 3]> = log
            .gyro
            .iter()
            .zip(&dt)
            .map(|(w, dt)| [w[0] * dt, w[1] * dt, w[2] * dt])
            .collect();
        track.rot = rot.into();
        track.dt = dt.into();
        Ok(track)
    }

    /// [`Track::build`] of a log it may keep: the same track, bit for bit, with the steps
    /// made in place of the log's times and rates once everything else is taken from it
    /// (the accelerometer is released first), so the log and its track are never both
    /// held: 32 bytes a sample at most beside the log, instead of 40.
    pub fn build_owned(mut log: ImuLog, opts: &ObjectiveOptions) -> Result<Self, ObjectiveError> {
        let mut track = Self::without_steps(&log, opts)?;
        let mut dt = std::mem::take(&mut log.t);
        let mut rot = std::mem::take(&mut log.gyro);
        // the accelerometer and every other column go before anything is allocated
        drop(log);
        let n = dt.len();
        track.events = window_events(&track.epochs, n).0;
        // ImuLog::dt: t[k+1] - t[k], the last sample repeating the one before
        let last = dt[n - 1] - dt[n - 2];
        for k in 0..n - 1 {
            dt[k] = dt[k + 1] - dt[k];
        }
        dt[n - 1] = last;
        for (w, d) in rot.iter_mut().zip(&dt) {
            *w = [w[0] * d, w[1] * d, w[2] * d];
        }
        track.rot = rot.into();
        track.dt = dt.into();
        Ok(track)
    }

    /// Everything of the track but the steps (`rot`, `dt` empty).
    fn without_steps(log: &ImuLog, opts: &ObjectiveOptions) -> Result<Self, ObjectiveError> {
        opts.check()?;
        let n = log.len();
        if n < 2 {
            return Err(ObjectiveError::NoEpochs(
                log.name(),
                "fewer than 2 samples".into(),
            ));
        }
        let faults = super::faults::detect(log);
        let mut epochs = reference_epochs(log, opts)?;
        let regions = through_to_rest(log, faults.regions());
        let first = faults.quiet_start.unwrap_or(0);
        let before = epochs.len();
        epochs.retain(|e| e.lo >= first && !regions.iter().any(|&(a, b)| a <= e.hi && e.lo < b));
        if epochs.is_empty() {
            return Err(ObjectiveError::NoEpochs(
                log.name(),
                format!(
                    "every one of the {before} epochs touches a fault: {}",
                    faults.warnings.join("; ")
                ),
            ));
        }
        let mut warnings = faults.warnings.clone();
        let restarts: Vec<usize> = faults
            .quiet_start
            .into_iter()
            .chain(regions.iter().map(|&(_, b)| b))
            .filter(|&b| b < n)
            .collect();
        let resets = if opts.latitude_deg.is_none() {
            // the accelerometer's gravity right at the restart (20 ms centred on it: the
            // tool may be turning, and a longer mean would blur the direction, a window
            // after it lead it)
            let w = ((log.rate_hz() * 0.01).round() as usize).max(1);
            restarts
                .iter()
                .filter_map(|&b| {
                    let mut f = Vector3::zeros();
                    for a in &log.accel[b.saturating_sub(w)..(b + w).min(n)] {
                        f += Vector3::from(*a);
                    }
                    let g = -f;
                    (g.norm() > 0.0).then(|| {
                        let u = g / g.norm();
                        Reset {
                            sample: b,
                            g: [u.x, u.y, u.z],
                        }
                    })
                })
                .collect()
        } else {
            if !restarts.is_empty() {
                warnings.push(format!(
                    "with {} the propagated gravity is not restarted after a fault: the epochs \
                     after it still carry it",
                    opt("latitude")
                ));
            }
            Vec::new()
        };
        let max_open = most_open(&epochs);
        Ok(Self {
            weights: residual_weights(&epochs, opts.residual_floor_rad),
            rot: Steps::default(),
            dt: Steps::default(),
            filtered: half_window(log, opts) > 0,
            epochs,
            down_n: opts.latitude_deg.map(|lat| earth_down(log, lat)),
            aggregate: opts.aggregate,
            q0: initial_alignment(log, &heading_free(opts)),
            events: Vec::new(),
            max_open,
            resets,
            warnings,
        })
    }
}

impl Track {
    /// The tracks of samples `[0, cut)` and `[cut, n)` alone (the parts of the log a check
    /// fits and holds out), sharing this track's steps (no copy of a sample's step is
    /// made, and this track stays whole): each part has the epochs whose windows lie
    /// inside it and the restarts inside it. The first part keeps the initial attitude;
    /// the second starts at its first epoch's centre with the attitude of that epoch's
    /// reference gravity (as a restart does: the heading is free without the Earth rate).
    /// `None` with the Earth rate, where the second part's heading would matter, or when a
    /// part holds no epoch.
    pub fn parts(&self, cut: usize) -> Option<(Track, Track)> {
        let (first_tail, q1) = self.tail_start(cut)?;
        let n = self.dt.len();
        let head = self.part_with(
            self.rot.part(0..first_tail),
            self.dt.part(0..first_tail),
            0,
            cut,
            self.q0,
        );
        let tail = self.part_with(
            self.rot.part(first_tail..n),
            self.dt.part(first_tail..n),
            first_tail,
            n,
            q1,
        );
        Some((head, tail))
    }

    /// Where the second part of a split at `cut` starts (its first epoch's centre) and its
    /// initial attitude (see [`Track::parts`]); `None` where there is no split.
    fn tail_start(&self, cut: usize) -> Option<(usize, UnitQuaternion<f64>)> {
        let n = self.dt.len();
        if self.down_n.is_some() || cut == 0 || cut >= n {
            return None;
        }
        let inside = |e: &Epoch, a: usize, b: usize| e.lo >= a && e.hi < b;
        let first = self.epochs.iter().find(|e| inside(e, cut, n))?;
        if !self.epochs.iter().any(|e| inside(e, 0, cut)) {
            return None;
        }
        Some((
            first.sample,
            crate::attitude::gravity_attitude(&first.g_ref),
        ))
    }

    /// A part of samples `[a, b)` holding steps `rot`, `dt` (from sample `a` on; the head
    /// part's may run past `b`), starting at attitude `q0`.
    fn part_with(
        &self,
        rot: Steps<[f64; 3]>,
        dt: Steps<f64>,
        a: usize,
        b: usize,
        q0: UnitQuaternion<f64>,
    ) -> Track {
        let keep: Vec<usize> = (0..self.epochs.len())
            .filter(|&i| self.epochs[i].lo >= a && self.epochs[i].hi < b)
            .collect();
        let epochs: Vec<Epoch> = keep
            .iter()
            .map(|&i| {
                let e = &self.epochs[i];
                Epoch {
                    sample: e.sample - a,
                    lo: e.lo - a,
                    hi: e.hi - a,
                    ..*e
                }
            })
            .collect();
        let weights: Vec<f64> = keep.iter().map(|&i| self.weights[i]).collect();
        let rms = (weights.iter().map(|w| w * w).sum::<f64>() / weights.len().max(1) as f64)
            .sqrt()
            .max(1e-300);
        let (events, max_open) = window_events(&epochs, rot.len());
        Track {
            rot,
            dt,
            weights: weights.iter().map(|w| w / rms).collect(),
            epochs,
            down_n: None,
            filtered: self.filtered,
            aggregate: self.aggregate,
            q0,
            events,
            max_open,
            resets: self
                .resets
                .iter()
                .filter(|r| r.sample > a && r.sample < b)
                .map(|r| Reset {
                    sample: r.sample - a,
                    g: r.g,
                })
                .collect(),
            warnings: Vec::new(),
        }
    }
}

/// The alignment's options: without the Earth rate nothing in the objective sees the
/// initial heading (gravity is along the navigation frame's down, which a heading turns
/// about), so the magnetometer is left out there, and a log gives the same objective
/// with its magnetometer column or without it (a calibration drops the column).
fn heading_free(opts: &ObjectiveOptions) -> crate::attitude::AlignOptions {
    let mut a = opts.align;
    if opts.latitude_deg.is_none() {
        a.use_mag = false;
    }
    a
}

/// The fault regions extended through the rest of the motion they interrupt: each ends
/// at the start of the log's next static interval ([`crate::session::detect_statics`])
/// when the region ends in motion, so that the propagated gravity restarts where the
/// accelerometer measures gravity alone, and a transition through a gap or a saturated
/// run leaves the fit whole (restarting mid-motion from the accelerometer's gravity
/// there biases the fit: on a multi-axis log clipped at 60 % of its peak rate, the
/// scale came out 8 % low). Regions of a log without static intervals stay as they are.
fn through_to_rest(log: &ImuLog, regions: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    if regions.is_empty() {
        return regions;
    }
    let Ok(statics) = crate::session::detect_statics(log, &Default::default()) else {
        return regions;
    };
    let n = log.len();
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(regions.len());
    for (a, b) in regions {
        let at_rest = |iv: &&crate::session::StaticInterval| iv.start <= b && b < iv.end;
        let end = if statics.intervals.iter().any(|iv| at_rest(&iv)) {
            b
        } else {
            statics
                .intervals
                .iter()
                .find(|iv| iv.start >= b)
                .map_or(n, |iv| iv.start)
        };
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(end),
            _ => out.push((a, end)),
        }
    }
    out
}

/// Half the accelerometer window, samples (0 = unfiltered).
fn half_window(log: &ImuLog, opts: &ObjectiveOptions) -> usize {
    (opts.accel_window_s * log.rate_hz() / 2.0).round() as usize
}

/// The reference epochs: every `epoch_every` samples (default 10 Hz), the window's mean
/// gravity direction; with `static_only`, only epochs whose accelerometer norm is within
/// 2 % of local gravity with a scatter under 1 % of it.
fn reference_epochs(log: &ImuLog, opts: &ObjectiveOptions) -> Result<Vec<Epoch>, ObjectiveError> {
    let n = log.len();
    let rate = log.rate_hz();
    let every = opts
        .epoch_every
        .unwrap_or_else(|| ((rate / 10.0).round() as usize).max(1));
    let half = half_window(log, opts);
    // static detection window: the filter window, or +-0.5 s when unfiltered
    let shalf = if half > 0 {
        half
    } else {
        ((rate / 2.0).round() as usize).max(1)
    };
    let centres = (0..n).step_by(every);
    // with `static_only`, each window's norm statistics, the norms of one window at a
    // time (no copy of the log's accelerometer)
    let stats: Vec<(f64, f64)> = if opts.static_only {
        let mut norms: Vec<f64> = Vec::with_capacity(2 * shalf + 1);
        centres
            .clone()
            .map(|e| {
                let (lo, hi) = (e.saturating_sub(shalf), (e + shalf).min(n - 1));
                norms.clear();
                norms.extend(log.accel[lo..=hi].iter().map(|a| Vector3::from(*a).norm()));
                window_stats(&norms)
            })
            .collect()
    } else {
        Vec::new()
    };
    let g_local = if opts.static_only {
        local_gravity(&stats)
    } else {
        f64::NAN
    };
    let mut epochs = Vec::with_capacity(centres.len());
    for (i, e) in centres.enumerate() {
        let lo = e.saturating_sub(half);
        let hi = (e + half).min(n - 1);
        let keep = !opts.static_only || {
            let (m, sd) = stats[i];
            (m - g_local).abs() < 0.02 * g_local && sd < 0.01 * g_local
        };
        if !keep {
            continue;
        }
        let mut f = Vector3::zeros();
        for a in &log.accel[lo..=hi] {
            f += Vector3::from(*a);
        }
        let g = -f;
        let gn = g.norm();
        if gn > 0.0 {
            let u = g / gn;
            epochs.push(Epoch {
                sample: e,
                lo,
                hi,
                g_ref: [u.x, u.y, u.z],
                std_err: direction_standard_error(&log.accel, e, shalf, hi + 1 - lo),
            });
        }
    }
    if epochs.is_empty() {
        let why = if opts.static_only {
            format!(
                "no quasi-static epoch found (accelerometer norm near g with low variance); \
                 drop {}",
                opt("static_only")
            )
        } else {
            "the accelerometer is zero throughout".into()
        };
        return Err(ObjectiveError::NoEpochs(log.name(), why));
    }
    Ok(epochs)
}

/// Windows opening and closing at each sample, and the most open at once.
/// The most windows open at once, from the epochs alone (`lo` and `hi` non-decreasing):
/// at each distinct `lo`, the windows opened up to it less those closed before it.
fn most_open(epochs: &[Epoch]) -> usize {
    let (mut closed, mut best, mut i) = (0usize, 0usize, 0usize);
    while i < epochs.len() {
        let k = epochs[i].lo;
        let mut j = i;
        while j < epochs.len() && epochs[j].lo == k {
            j += 1;
        }
        while closed < j && epochs[closed].hi < k {
            closed += 1;
        }
        best = best.max(j - closed);
        i = j;
    }
    best
}

fn window_events(epochs: &[Epoch], n: usize) -> (Vec<[u32; 2]>, usize) {
    let mut events = vec![[0u32; 2]; n];
    for ep in epochs {
        events[ep.lo][0] += 1;
        events[ep.hi][1] += 1;
    }
    let mut open = 0usize;
    let mut max_open = 0usize;
    for &[starting, ending] in &events {
        open += starting as usize;
        max_open = max_open.max(open);
        open -= ending as usize;
    }
    (events, max_open)
}

/// Navigation-frame down seen from the Earth-fixed start frame at every sample:
/// `q_nb(t) = E(t) ⊗ q_b(t)` with `E(t) = exp(-ω_ie t)` (exact: left and right rates
/// commute), so `C_n^b e3 = R_bᵀ (E(t)ᵀ e3)`.
fn earth_down(log: &ImuLog, latitude_deg: f64) -> Vec<[f64; 3]> {
    let we = earth_rate_ned(latitude_deg);
    log.t
        .iter()
        .map(|&t| {
            let e = UnitQuaternion::from_scaled_axis(we * (t - log.t[0]));
            let v = e * Vector3::z();
            [v.x, v.y, v.z]
        })
        .collect()
}

/// Weights `1 / max(σ_m, floor)` normalised to RMS 1, or all 1 without a floor.
fn residual_weights(epochs: &[Epoch], floor: Option<f64>) -> Vec<f64> {
    match floor {
        None => vec![1.0; epochs.len()],
        Some(f) => {
            let w: Vec<f64> = epochs.iter().map(|e| 1.0 / e.std_err.max(f)).collect();
            let rms = (w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64).sqrt();
            w.iter().map(|x| x / rms).collect()
        }
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    s[s.len() / 2]
}

/// Mean and standard deviation of the window `w`.
fn window_stats(w: &[f64]) -> (f64, f64) {
    let m = w.iter().sum::<f64>() / w.len() as f64;
    let var = w.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / w.len() as f64;
    (m, var.sqrt())
}

/// Local gravity: the median window-mean accelerometer norm among the quietest fifth of
/// the windows (the log's plain median is inflated by vibration).
fn local_gravity(stats: &[(f64, f64)]) -> f64 {
    let mut sds: Vec<f64> = stats.iter().map(|s| s.1).collect();
    sds.sort_by(|a, b| a.total_cmp(b));
    let cut = sds[(sds.len() - 1) / 5];
    let quiet: Vec<f64> = stats.iter().filter(|s| s.1 <= cut).map(|s| s.0).collect();
    median(&quiet)
}

/// Standard error (rad) of the mean accelerometer direction over `count` samples, from
/// the scatter of the components over `[e-h, e+h]`: `sqrt(Σ var_c / count) / |mean|`.
fn direction_standard_error(accel: &[[f64; 3]], e: usize, h: usize, count: usize) -> f64 {
    let lo = e.saturating_sub(h);
    let hi = (e + h).min(accel.len() - 1);
    let w = &accel[lo..=hi];
    let k = w.len() as f64;
    let mut mean = [0.0; 3];
    for a in w {
        for c in 0..3 {
            mean[c] += a[c] / k;
        }
    }
    let mut var = 0.0;
    for a in w {
        for c in 0..3 {
            var += (a[c] - mean[c]).powi(2) / k;
        }
    }
    let norm = (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]).sqrt();
    (var / count as f64).sqrt() / norm.max(1e-12)
}

#[cfg(test)]
mod tests {
    use super::super::tests_support::wobble_log;
    use super::*;

    /// A split's parts share the whole track's steps (the same memory, no copy), hold the
    /// epochs whose windows lie inside them (the tail's shifted to its own start, with the
    /// whole's references), and leave the whole track as it was: its residuals, bit for
    /// bit.
    #[test]
    fn parts_share_the_steps_and_leave_the_track_whole() {
        let log = wobble_log(3000, 100.0);
        let t = Track::build(&log, &ObjectiveOptions::default()).expect("track");
        let q = crate::model::ErrorModel::nominal().to_q();
        let before = t.residuals(&q, &[0.0; 5]);
        let cut = 2000;
        let (head, tail) = t.parts(cut).expect("a split");
        let start = t.dt.len() - tail.dt.len();
        assert_eq!(head.rot.len(), start);
        assert!(std::ptr::eq(head.rot.as_ptr(), t.rot.as_ptr()));
        assert!(std::ptr::eq(tail.rot.as_ptr(), t.rot[start..].as_ptr()));
        assert!(std::ptr::eq(tail.dt.as_ptr(), t.dt[start..].as_ptr()));
        assert!(head.epochs.iter().all(|e| e.hi < cut));
        // (the tail starts at its first epoch's centre: windows opening before it are out)
        let inside = |e: &Epoch| e.lo >= start && e.hi < t.dt.len();
        let whole_tail: Vec<&Epoch> = t.epochs.iter().filter(|e| inside(e)).collect();
        assert_eq!(tail.epochs.len(), whole_tail.len());
        for (a, b) in tail.epochs.iter().zip(whole_tail) {
            assert_eq!((a.lo + start, a.hi + start, a.g_ref), (b.lo, b.hi, b.g_ref));
        }
        assert!(!head.epochs.is_empty() && !tail.epochs.is_empty());
        drop((head, tail));
        let after = t.residuals(&q, &[0.0; 5]);
        assert!(before
            .iter()
            .zip(&after)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
