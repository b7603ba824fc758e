//! Surveys: inclination, gravity toolface and magnetic azimuth every N seconds, from the
//! accelerometer and from the (compensated) gyro-propagated attitude (docs/design.md §4).
//!
//! The accelerometer measures gravity only at rest: while the string rotates, vibrates or
//! accelerates, its inclination carries the disturbance over g (0.1 g sideways is 5.7°).
//! A station is **quasi-static** when its accelerometer window passes the static test of
//! [`crate::session::detect_statics`] on this log: every axis' std within the noise floor
//! the log measures at its own rest plus 5 spreads, and the gyro mean within 5 standard
//! errors of the rest bias. Only there is the accelerometer a fair reference for the gyro
//! ([`Comparison`]). A log with no rest of its own (a rough rest bias beyond
//! [`crate::session::PLAUSIBLE_BIAS_DEG_S`], or too few quiet blocks to measure a floor)
//! has no quasi-static station.

use crate::attitude::{
    earth_rate_ned, gravity_in_body, gravity_toolface, inclination, initial_alignment,
    magnetic_azimuth, propagate_visit, AlignOptions, Propagator,
};
use crate::imu::ImuLog;
use crate::model::ErrorModel;
use crate::session::{detect_statics, StaticOptions, StaticReport, PLAUSIBLE_BIAS_DEG_S};
use nalgebra::Vector3;

/// Options of a survey.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurveyOptions {
    /// Survey interval, s (default 30, as in the paper).
    pub every_s: f64,
    /// Moving-average window of the accelerometer (and magnetometer) at each station, s.
    pub accel_window_s: f64,
    /// Initial alignment.
    pub align: AlignOptions,
    /// Latitude for the Earth-rate correction, deg.
    pub latitude_deg: Option<f64>,
}

impl Default for SurveyOptions {
    fn default() -> Self {
        Self {
            every_s: 30.0,
            accel_window_s: 1.0,
            align: AlignOptions::default(),
            latitude_deg: None,
        }
    }
}

/// One survey station.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Station {
    /// Time since the log's start, s.
    pub t_s: f64,
    /// Sample index of the station.
    pub sample: usize,
    /// Inclination from the (filtered) accelerometer, deg.
    pub inc_accel_deg: f64,
    /// Inclination from the gyro-propagated attitude, deg.
    pub inc_gyro_deg: f64,
    /// Gravity toolface from the gyro-propagated attitude, deg.
    pub gtf_gyro_deg: f64,
    /// Magnetic azimuth from accelerometer and magnetometer, deg (when the log has one).
    pub azi_mag_deg: Option<f64>,
    /// True when the tool is at rest over the accelerometer window (module docs): only
    /// then is `inc_accel_deg` a fair reference for `inc_gyro_deg`.
    pub quasi_static: bool,
}

/// The gyro's inclination against the accelerometer's at the quasi-static stations.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Stations compared (the quasi-static ones).
    pub stations: usize,
    /// Stations in all.
    pub of: usize,
    /// RMS of gyro minus accelerometer inclination over them, deg (`None` without any).
    pub rms_deg: Option<f64>,
    /// Largest |gyro minus accelerometer inclination| over them, deg.
    pub max_deg: Option<f64>,
}

/// Compare gyro and accelerometer inclination where the accelerometer is a fair
/// reference (the quasi-static stations only).
pub fn compare_at_rest(stations: &[Station]) -> Comparison {
    let at_rest: Vec<&Station> = stations.iter().filter(|s| s.quasi_static).collect();
    let d: Vec<f64> = at_rest
        .iter()
        .map(|s| s.inc_gyro_deg - s.inc_accel_deg)
        .collect();
    let n = d.len();
    Comparison {
        stations: n,
        of: stations.len(),
        rms_deg: (n > 0).then(|| (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt()),
        max_deg: (n > 0).then(|| d.iter().fold(0.0f64, |m, x| m.max(x.abs()))),
    }
}

/// The log's own rest test, when it has rest to measure a floor from.
fn rest_test(log: &ImuLog) -> Option<StaticReport> {
    let rep = detect_statics(log, &StaticOptions::default()).ok()?;
    (plausible_rest(&rep) && !rep.intervals.is_empty()).then_some(rep)
}

/// The rough rest bias a rest test measured is one a MEMS gyro can have (else its
/// "rest" is a constant rotation).
fn plausible_rest(rep: &StaticReport) -> bool {
    rep.floor
        .gyro_bias_deg_s
        .iter()
        .all(|b| b.abs() <= PLAUSIBLE_BIAS_DEG_S)
}

/// Survey stations at `t0, t0 + every, ...` (every station whose time is in the log):
/// accelerometer inclination, gyro inclination and toolface with `model` applied.
pub fn survey(log: &ImuLog, model: &ErrorModel, opts: &SurveyOptions) -> Vec<Station> {
    let samples = station_samples(log, opts.every_s);
    let g_gyro = at_samples(log, model, opts, &samples, gravity_in_body);
    let t0 = log.t[0];
    let rest = rest_test(log);
    samples
        .iter()
        .zip(&g_gyro)
        .map(|(&k, g_gyro)| {
            let (lo, hi, f) = accel_window(log, opts, k);
            let b = log.mag.as_ref().map(|m| sum(&m[lo..=hi]));
            let quasi_static = rest
                .as_ref()
                .is_some_and(|r| hi > lo && r.is_static(log, lo..hi + 1).unwrap_or(false));
            station(log.t[k] - t0, k, &f, b.as_ref(), g_gyro, quasi_static)
        })
        .collect()
}

/// The sum of `v`'s vectors.
fn sum<'v>(v: impl IntoIterator<Item = &'v [f64; 3]>) -> Vector3<f64> {
    v.into_iter()
        .fold(Vector3::zeros(), |acc, x| acc + Vector3::from(*x))
}

/// A station at sample `k` (`t_s` after the log's start) from the sums of the specific
/// force `f` and of the magnetometer `b` over its accelerometer window and the gyro's
/// gravity `g_gyro` there.
fn station(
    t_s: f64,
    k: usize,
    f: &Vector3<f64>,
    b: Option<&Vector3<f64>>,
    g_gyro: &Vector3<f64>,
    quasi_static: bool,
) -> Station {
    let g_acc = -f;
    Station {
        t_s,
        sample: k,
        inc_accel_deg: inclination(&g_acc).to_degrees(),
        inc_gyro_deg: inclination(g_gyro).to_degrees(),
        gtf_gyro_deg: gravity_toolface(g_gyro).to_degrees(),
        azi_mag_deg: b.map(|b| magnetic_azimuth(&g_acc, b).to_degrees()),
        quasi_static,
    }
}

/// `f` of the attitude propagated with `model` (aligned and Earth-rate corrected as
/// `opts` say) at each of `samples` (non-decreasing), in one pass that keeps nothing per
/// sample.
fn at_samples<T>(
    log: &ImuLog,
    model: &ErrorModel,
    opts: &SurveyOptions,
    samples: &[usize],
    f: impl Fn(&nalgebra::UnitQuaternion<f64>) -> T,
) -> Vec<T> {
    let q0 = initial_alignment(log, &opts.align);
    let earth = opts.latitude_deg.map(earth_rate_ned);
    let mut out = Vec::with_capacity(samples.len());
    let mut next = samples.iter().peekable();
    propagate_visit(log, model, &q0, earth.as_ref(), |k, q| {
        while next.next_if(|&&s| s == k).is_some() {
            out.push(f(q));
        }
    });
    out
}

/// The accelerometer window of a station at sample `k` (`opts.accel_window_s` wide):
/// its first and last samples and the sum of the specific force over it.
fn accel_window(log: &ImuLog, opts: &SurveyOptions, k: usize) -> (usize, usize, Vector3<f64>) {
    let half = (opts.accel_window_s * log.rate_hz() / 2.0).round() as usize;
    let (lo, hi) = (k.saturating_sub(half), (k + half).min(log.len() - 1));
    (lo, hi, sum(&log.accel[lo..=hi]))
}

/// The sample nearest each station time `t0, t0 + every, ...` within the log.
fn station_samples(log: &ImuLog, every_s: f64) -> Vec<usize> {
    let t0 = log.t[0];
    let mut out = Vec::new();
    let mut k = 0usize;
    let mut station = 0usize;
    loop {
        let ts = t0 + station as f64 * every_s;
        if ts > log.t[log.len() - 1] + 1e-9 {
            break;
        }
        while k + 1 < log.len() && (log.t[k + 1] - ts).abs() <= (log.t[k] - ts).abs() {
            k += 1;
        }
        out.push(k);
        station += 1;
        if every_s <= 0.0 {
            break;
        }
    }
    out
}

/// One station of a survey by measured depth: the gyro's inclination and azimuth of the
/// tool axis (body z, down-hole) under the raw and the compensated gyro, and the
/// minimum-curvature positions of both.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DepthStation {
    /// Measured depth, m.
    pub md_m: f64,
    /// Time since the log's start, s.
    pub t_s: f64,
    /// Sample index.
    pub sample: usize,
    /// Inclination from the accelerometer, deg.
    pub inc_accel_deg: f64,
    /// Raw gyro: inclination and azimuth of the tool axis, deg.
    pub raw: (f64, f64),
    /// Compensated gyro: inclination and azimuth, deg.
    pub cal: (f64, f64),
    /// Raw gyro position.
    pub raw_pos: crate::wellpath::Position,
    /// Compensated gyro position.
    pub cal_pos: crate::wellpath::Position,
}

/// Stations every `every_m` metres of measured depth (the first sample at or past each
/// multiple of `every_m` from the log's first depth; `None` without an md column or with
/// fewer than two stations), positioned by minimum curvature from each gyro's
/// inclination and azimuth (the azimuth is the propagated heading: magnetic when the
/// log's magnetometer aligned it, else relative to the start).
pub fn survey_by_depth(
    log: &ImuLog,
    model: &ErrorModel,
    opts: &SurveyOptions,
    every_m: f64,
) -> Option<Vec<DepthStation>> {
    let md = log.md.as_ref()?;
    if !(every_m > 0.0 && every_m.is_finite()) {
        return None;
    }
    let mut samples = Vec::new();
    let mut next = (md[0] / every_m).ceil() * every_m;
    for (k, &d) in md.iter().enumerate() {
        if d >= next {
            samples.push(k);
            while next <= d {
                next += every_m;
            }
        }
    }
    if samples.len() < 2 {
        return None;
    }
    // inclination and azimuth of the tool axis (body z) in the navigation frame
    let axis = |m: &ErrorModel| {
        at_samples(log, m, opts, &samples, |q| {
            let d = q.transform_vector(&Vector3::z());
            let inc = d.z.clamp(-1.0, 1.0).acos();
            (inc, d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU))
        })
    };
    let (raw, cal) = (axis(&ErrorModel::nominal()), axis(model));
    let path = |a: &[(f64, f64)]| {
        let st: Vec<crate::wellpath::SurveyStation> = samples
            .iter()
            .zip(a)
            .map(|(&k, &(inc, azi))| crate::wellpath::SurveyStation {
                md_m: md[k],
                inc_rad: inc,
                azi_rad: azi,
            })
            .collect();
        crate::wellpath::minimum_curvature(&st)
    };
    let (rp, cp) = (path(&raw), path(&cal));
    Some(
        samples
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                let (_, _, f) = accel_window(log, opts, k);
                let deg = |(a, b): (f64, f64)| (a.to_degrees(), b.to_degrees());
                DepthStation {
                    md_m: md[k],
                    t_s: log.t[k] - log.t[0],
                    sample: k,
                    inc_accel_deg: inclination(&-f).to_degrees(),
                    raw: deg(raw[i]),
                    cal: deg(cal[i]),
                    raw_pos: rp[i],
                    cal_pos: cp[i],
                }
            })
            .collect(),
    )
}

/// The depth survey as CSV text.
pub fn depth_csv(st: &[DepthStation]) -> String {
    let mut s = String::from(
        "md_m,t_s,inc_accel_deg,inc_raw_deg,azi_raw_deg,inc_cal_deg,azi_cal_deg,\
         tvd_raw_m,north_raw_m,east_raw_m,tvd_cal_m,north_cal_m,east_cal_m,dls_cal_deg_30m\n",
    );
    for d in st {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            d.md_m,
            d.t_s,
            d.inc_accel_deg,
            d.raw.0,
            d.raw.1,
            d.cal.0,
            d.cal.1,
            d.raw_pos.tvd_m,
            d.raw_pos.north_m,
            d.raw_pos.east_m,
            d.cal_pos.tvd_m,
            d.cal_pos.north_m,
            d.cal_pos.east_m,
            d.cal_pos.dls_deg_30m
        ));
    }
    s
}

/// The survey as CSV text:
/// `t_s,inc_accel_deg,inc_gyro_deg,gtf_gyro_deg,quasi_static[,azi_mag_deg]`
/// (`quasi_static` 1 or 0).
pub fn to_csv(stations: &[Station]) -> String {
    let mag = stations.iter().any(|s| s.azi_mag_deg.is_some());
    let mut s = String::from("t_s,inc_accel_deg,inc_gyro_deg,gtf_gyro_deg,quasi_static");
    if mag {
        s.push_str(",azi_mag_deg");
    }
    s.push('\n');
    for st in stations {
        s.push_str(&format!(
            "{},{},{},{},{}",
            st.t_s,
            st.inc_accel_deg,
            st.inc_gyro_deg,
            st.gtf_gyro_deg,
            u8::from(st.quasi_static)
        ));
        if mag {
            s.push_str(&format!(",{}", st.azi_mag_deg.unwrap_or(f64::NAN)));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stations_every_30_s_and_bias_tilts_the_gyro() {
        // static level tool for 6 min at 100 Hz, gyro bias 0.01 deg/s on x: the gyro
        // inclination grows as 0.01 deg/s * t, the accelerometer stays at 0.
        let n = 36000;
        let b = 0.01f64.to_radians();
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: vec![[b, 0.0, 0.0]; n],
            accel: vec![[0.0, 0.0, -9.80665]; n],
            ..Default::default()
        };
        let st = survey(&log, &ErrorModel::nominal(), &SurveyOptions::default());
        assert_eq!(st.len(), 12); // 0, 30, ..., 330 s (the log ends at 359.99 s)
        for s in &st {
            assert!(s.inc_accel_deg.abs() < 1e-12);
            assert!((s.inc_gyro_deg - 0.01 * s.t_s).abs() < 1e-9, "{s:?}");
        }
        let mut m = ErrorModel::nominal();
        m.bias.x = b;
        let st = survey(&log, &m, &SurveyOptions::default());
        assert!(st.iter().all(|s| s.inc_gyro_deg.abs() < 1e-9));
        let csv = to_csv(&st);
        assert!(csv.starts_with("t_s,inc_accel_deg,inc_gyro_deg,gtf_gyro_deg,quasi_static\n"));
        assert_eq!(csv.lines().count(), 13);
    }
}

/// One sample as a streaming survey keeps it.
#[derive(Clone, Copy, Debug)]
struct Row {
    t: f64,
    accel: [f64; 3],
    gyro: [f64; 3],
    mag: Option<[f64; 3]>,
}

/// A station waiting for the rest of its accelerometer window.
#[derive(Clone, Debug)]
struct Open {
    k: usize,
    t: f64,
    g_gyro: Vector3<f64>,
    rows: Vec<Row>,
    need: usize,
}

/// [`survey`] of a log handed over chunk by chunk ([`StreamSurvey::push`]), keeping
/// only the attitude, the last half accelerometer window and the open stations: the same
/// stations, the same numbers, as [`survey`] on the whole log with the same rest test.
#[derive(Clone, Debug)]
pub struct StreamSurvey<'a> {
    model: &'a ErrorModel,
    opts: SurveyOptions,
    rest: Option<StaticReport>,
    half: usize,
    /// The attitude, from the first chunk on.
    prop: Option<Propagator<'a>>,
    t0: Option<f64>,
    /// The previous chunk's last sample, waiting for the next time.
    pending: Option<(usize, f64, Row)>,
    station: usize,
    history: std::collections::VecDeque<Row>,
    open: Vec<Open>,
    out: Vec<Station>,
}

impl<'a> StreamSurvey<'a> {
    /// A survey with `model` of a log of `rate_hz` (its whole-log rate), quasi-static
    /// stations judged by `rest` (the log's own rest test, `None` when it has no rest).
    pub fn new(
        model: &'a ErrorModel,
        opts: &SurveyOptions,
        rate_hz: f64,
        rest: Option<StaticReport>,
    ) -> Self {
        StreamSurvey {
            model,
            opts: *opts,
            rest: rest.filter(plausible_rest),
            half: (opts.accel_window_s * rate_hz / 2.0).round() as usize,
            prop: None,
            t0: None,
            pending: None,
            station: 0,
            history: std::collections::VecDeque::new(),
            open: Vec::new(),
            out: Vec::new(),
        }
    }

    /// The next chunk, whose first sample is sample `first` of the log (the first chunk
    /// aligns the attitude: it must hold the alignment window).
    pub fn push(&mut self, first: usize, log: &ImuLog) {
        if log.is_empty() {
            return;
        }
        if self.t0.is_none() {
            self.t0 = Some(log.t[0]);
            self.prop = Some(Propagator::new(
                self.model,
                &initial_alignment(log, &self.opts.align),
                self.opts.latitude_deg.map(earth_rate_ned),
                log.t[0],
            ));
        }
        if let Some((k, t, row)) = self.pending.take() {
            self.sample(k, t, row, Some(log.t[0]));
        }
        let n = log.len();
        for i in 0..n {
            let row = Row {
                t: log.t[i],
                accel: log.accel[i],
                gyro: log.gyro[i],
                mag: log.mag.as_ref().map(|m| m[i]),
            };
            if i + 1 < n {
                self.sample(first + i, log.t[i], row, Some(log.t[i + 1]));
            } else {
                self.pending = Some((first + i, log.t[i], row));
            }
        }
    }

    /// The stations, after the last chunk, and the log's first time (s; the stations'
    /// `t_s` count from it).
    pub fn finish(mut self) -> (Vec<Station>, f64) {
        if let Some((k, t, row)) = self.pending.take() {
            self.sample(k, t, row, None);
        }
        for o in std::mem::take(&mut self.open) {
            self.close(o);
        }
        self.out.sort_by_key(|s| s.sample);
        (self.out, self.t0.unwrap_or(0.0))
    }

    /// Sample `k` at time `t`; `next` the next sample's time (`None` for the last).
    fn sample(&mut self, k: usize, t: f64, row: Row, next: Option<f64>) {
        let (Some(t0), Some(prop)) = (self.t0, self.prop.as_ref()) else {
            return; // push sets both before the first sample
        };
        let qk = prop.attitude(t);
        // this sample completes the windows of earlier stations
        let mut still = Vec::with_capacity(self.open.len());
        for mut o in std::mem::take(&mut self.open) {
            o.rows.push(row);
            o.need -= 1;
            if o.need == 0 {
                self.close(o);
            } else {
                still.push(o);
            }
        }
        self.open = still;
        // stations whose nearest sample this is
        loop {
            let ts = t0 + self.station as f64 * self.opts.every_s;
            let here = match next {
                Some(tn) => (tn - ts).abs() > (t - ts).abs(),
                None => ts <= t + 1e-9,
            };
            if !here {
                break;
            }
            let mut rows: Vec<Row> = self.history.iter().copied().collect();
            rows.push(row);
            let o = Open {
                k,
                t: t - t0,
                g_gyro: gravity_in_body(&qk),
                rows,
                need: self.half,
            };
            if o.need == 0 {
                self.close(o);
            } else {
                self.open.push(o);
            }
            self.station += 1;
            if self.opts.every_s <= 0.0 {
                self.station = usize::MAX / 2;
                break;
            }
        }
        if self.half > 0 {
            if self.history.len() == self.half {
                self.history.pop_front();
            }
            self.history.push_back(row);
        }
        // the attitude of the next sample (the last sample's step is never seen)
        if let Some(p) = self.prop.as_mut() {
            p.step(k, row.gyro, row.accel, next.map_or(0.0, |tn| tn - t));
        }
    }

    /// A station whose window is complete (or cut by the log's end).
    fn close(&mut self, o: Open) {
        let f = sum(o.rows.iter().map(|r| &r.accel));
        let b = o.rows[0]
            .mag
            .map(|_| sum(o.rows.iter().filter_map(|r| r.mag.as_ref())));
        let quasi_static = self.rest.as_ref().is_some_and(|r| {
            let w = ImuLog {
                t: o.rows.iter().map(|r| r.t).collect(),
                gyro: o.rows.iter().map(|r| r.gyro).collect(),
                accel: o.rows.iter().map(|r| r.accel).collect(),
                ..Default::default()
            };
            o.rows.len() > 1 && r.is_static(&w, 0..w.len()).unwrap_or(false)
        });
        self.out
            .push(station(o.t, o.k, &f, b.as_ref(), &o.g_gyro, quasi_static));
    }
}
