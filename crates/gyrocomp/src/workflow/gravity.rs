//! The paper's objective (eq. 5) on a prepared log, held to the same promise as the
//! pose-to-pose path: what is written is never worse on data the fit did not see than a
//! bias-only correction (or the raw gyro).
//!
//! **The check.** The log is split in time: the method runs on its first two thirds, and
//! the last third scores the result against the bias its static poses read (bias only;
//! the raw gyro where the log has no static pose), by eq. 5's epoch angles there (the propagation restarts at the
//! third's own alignment). The calibration is written when its mean squared held-out
//! angle is below the better baseline's by more than one standard error of the paired
//! difference (the larger of the epochs' and of [`BLOCKS`] contiguous blocks' of them:
//! neighbouring epochs share their errors); else the better baseline is written, with the
//! reason in one line. A log too short to split (under [`MIN_CHECK_S`] for each part)
//! cannot show that a calibration helps: where it has static poses their bias is
//! written, else the calibration with a warning.
//!
//! The method then runs on the whole log, which is what a written calibration holds; where
//! it runs LM first, that LM starts from the head's fit (a warm start: over a long log
//! the propagation's drift puts the whole log's minimum far nearer the head's than the
//! box's centre), so the two fits run one after the other; a global search as asked runs
//! beside the check. A
//! P that scales rotations by less than half or more than twice is no gyro's (the fit
//! found a degenerate minimum): the baseline is written instead.

use super::options::{GlobalSearch, PipelineOptions};
use super::prep::PreparedLog;
use super::timing::{fit_lag, LagFit, TimingReport};
use crate::calibrate::{
    calibrate, lm_refine, Bounds, CalibOptions, Calibration, LmSettings, LmStop, Method, WarmStart,
};
use crate::error::Result;
use crate::imu::{median_step, retime_gyro, GyroLag, ImuLog};
use crate::model::{ErrorModel, NQ};
use crate::objective::Objective;
use crate::optim::Observer;
use crate::spelling::opt;
use serde::Serialize;

/// The gains P may give a rotation (its singular values) in a calibration that is
/// trusted: a MEMS gyro's scale error is tens of per cent at worst; beyond a factor of 2
/// the fit has found a degenerate minimum (P shrinking to hide a bias), not a gyro.
pub const PLAUSIBLE_P_GAIN: (f64, f64) = (0.5, 2.0);

/// LM from the start reaches the floor when its J is at most this many times the noise
/// floor the accelerometer's scatter predicts: the global search is left out.
pub const NEAR_FLOOR: f64 = 2.0;

/// Contiguous blocks of held-out epochs for the paired standard error.
pub const BLOCKS: usize = 8;

/// The shortest part of a split log, s: a third shorter than this holds too few epochs to
/// judge a calibration by.
pub const MIN_CHECK_S: f64 = 10.0;

/// What the eq. 5 path wrote (in params.json: `calibration`, `bias only`, `nominal`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Written {
    /// The fitted calibration.
    #[serde(rename = "calibration")]
    Calibration,
    /// The bias the static poses read.
    #[serde(rename = "bias only")]
    BiasOnly,
    /// The nominal model (the raw gyro).
    #[serde(rename = "nominal")]
    Nominal,
}

impl Written {
    /// The baseline a calibration must beat: the rests' bias when the log has a static
    /// pose, else the raw gyro.
    pub fn baseline(has_bias: bool) -> Self {
        if has_bias {
            Written::BiasOnly
        } else {
            Written::Nominal
        }
    }
}

impl std::fmt::Display for Written {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Written::Calibration => "calibration",
            Written::BiasOnly => "bias only",
            Written::Nominal => "nominal",
        })
    }
}

/// What the held-out check of the eq. 5 path found and wrote.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GravityCheck {
    /// The fit saw the log up to this time, s (`None`: the log was too short to split).
    pub split_s: Option<f64>,
    /// The held-out third's RMS epoch angle under the fit of the first two thirds, deg.
    pub calibrated_deg: Option<f64>,
    /// Under a bias-only correction from the static poses, deg (`None`: no static pose).
    pub bias_only_deg: Option<f64>,
    /// Under the raw gyro, deg.
    pub nominal_deg: Option<f64>,
    /// What was written.
    pub written: Written,
    /// Why, in one line.
    pub reason: String,
}

impl GravityCheck {
    /// A check of a log that held no part out: `written`, and why.
    fn unsplit(written: Written, reason: String) -> Self {
        GravityCheck {
            split_s: None,
            calibrated_deg: None,
            bias_only_deg: None,
            nominal_deg: None,
            written,
            reason,
        }
    }
}

/// The bias the static intervals of `log` read: their mean raw rate, weighted by their
/// samples (`None` without one).
fn static_bias(log: &PreparedLog) -> Option<[f64; 3]> {
    let ivs = &log.prepared.statics.as_ref()?.intervals;
    let n: usize = ivs.iter().map(|iv| iv.samples).sum();
    if n == 0 {
        return None;
    }
    Some(core::array::from_fn(|c| {
        ivs.iter()
            .map(|iv| iv.mean_gyro[c] * iv.samples as f64)
            .sum::<f64>()
            / n as f64
    }))
}

/// The model of a bias alone.
fn bias_model(b: [f64; 3]) -> ErrorModel {
    ErrorModel {
        bias: nalgebra::Vector3::from(b),
        ..ErrorModel::nominal()
    }
}

/// Mean of the squared angles, and the paired standard error of `a - b` (module docs).
fn paired(a: &[f64], b: &[f64]) -> (f64, f64, f64) {
    let n = a.len().min(b.len());
    let sq = |v: &[f64]| v.iter().take(n).map(|x| x * x).collect::<Vec<f64>>();
    let (la, lb) = (sq(a), sq(b));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n.max(1) as f64;
    let d: Vec<f64> = la.iter().zip(&lb).map(|(x, y)| x - y).collect();
    let md = mean(&d);
    let se_items = if n > 1 {
        (d.iter().map(|v| (v - md).powi(2)).sum::<f64>() / ((n - 1) * n) as f64).sqrt()
    } else {
        f64::INFINITY
    };
    let k = BLOCKS.min(n);
    let se_blocks = if k >= 2 {
        let sums: Vec<f64> = (0..k)
            .map(|i| d[i * n / k..(i + 1) * n / k].iter().sum())
            .collect();
        let m = sums.iter().sum::<f64>() / k as f64;
        let v = sums.iter().map(|s| (s - m).powi(2)).sum::<f64>() / (k - 1) as f64;
        (v * k as f64).sqrt() / n as f64
    } else {
        f64::INFINITY
    };
    (mean(&la), mean(&lb), se_items.max(se_blocks))
}

/// The J a correct model leaves on `obj` from its reference's own scatter: an epoch's
/// angle has two components of its standard error `σ_m`, so RMS `σ √2`, mean `σ √(π/2)`.
pub fn noise_floor(obj: &Objective) -> f64 {
    let e = obj.epochs();
    let n = e.len().max(1) as f64;
    match obj.aggregate() {
        crate::objective::Aggregate::Rms => {
            (2.0 * e.iter().map(|x| x.std_err * x.std_err).sum::<f64>() / n).sqrt()
        }
        crate::objective::Aggregate::Mean => {
            e.iter().map(|x| x.std_err).sum::<f64>() / n * (std::f64::consts::PI / 2.0).sqrt()
        }
    }
}

/// A log that turns less than this in all (deg, the integrated |rate - bias|) has no
/// rotation to calibrate P by: it determines the bias and nothing else.
pub const NO_ROTATION_DEG: f64 = 10.0;

/// How far `log` turns in all, deg: `Σ |ω_k - b| dt_k` over the samples whose rate leaves
/// the bias `b` the static poses read by more than five times the rest's noise `noise`
/// (rad/s; the noise itself would integrate to degrees over a long rest). `INFINITY`
/// without a rest to measure `b` by.
fn rotation_deg(log: &crate::imu::ImuLog, bias: Option<[f64; 3]>, noise: f64) -> f64 {
    let Some(b) = bias else {
        return f64::INFINITY;
    };
    (0..log.len())
        .map(|k| {
            let w = log.gyro[k];
            let d = [w[0] - b[0], w[1] - b[1], w[2] - b[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if r > 5.0 * noise {
                r * log.dt(k)
            } else {
                0.0
            }
        })
        .sum::<f64>()
        .to_degrees()
}

/// What a log without rotation writes: the bias its rest reads (the raw gyro's where no
/// static pose was found), in words.
fn still(turned: f64, bias: Option<[f64; 3]>, t: (f64, f64)) -> (Option<ErrorModel>, GravityCheck) {
    let check = GravityCheck::unsplit(
        Written::baseline(bias.is_some()),
        format!(
            "the log turns {turned:.1} deg in all over {:.0} s: without rotation it determines \
             the bias and nothing of P, so {} is written",
            t.1 - t.0,
            if bias.is_some() {
                "the bias its rest reads"
            } else {
                "the raw gyro (no static pose to read a bias from)"
            }
        ),
    );
    (
        Some(bias.map_or_else(ErrorModel::nominal, bias_model)),
        check,
    )
}

/// LM's settings of a method (its own, or the defaults for a metaheuristic alone).
fn lm_of(m: &Method) -> LmSettings {
    match m {
        Method::Lm(l) | Method::ImoaLm(_, l) => *l,
        Method::Imoa(s) => s.lm,
        Method::Pso(_) | Method::Moa(_) => LmSettings::default(),
    }
}

/// The eq. 5 fit of `obj` in the box around `bias` (the bias the static poses read, or
/// none), LM starting at the box's centre or at `warm` (a fit of the log's head): with
/// [`GlobalSearch::Auto`], LM first and the method's global search only when LM stays
/// above [`NEAR_FLOOR`] times the noise floor (the better of the two kept); with
/// [`GlobalSearch::Always`], the method as asked. Every LM run stops at `stop`.
fn fit(
    obj: &Objective,
    opts: &PipelineOptions,
    bias: Option<[f64; 3]>,
    (warm, stop): (Option<WarmStart>, LmStop),
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<Calibration> {
    let centre = bias.map_or_else(ErrorModel::nominal, bias_model).to_q();
    let calib = CalibOptions {
        bounds: opts.calib.bounds.around(centre),
        start: warm,
        method: opts.calib.method.with_lm_stop(stop),
        ..opts.calib.clone()
    };
    // LM's settings with the stop (a metaheuristic's defaults carry none of their own)
    let lm_settings = LmSettings {
        stop,
        ..lm_of(&calib.method)
    };
    if opts.search == GlobalSearch::Always || matches!(calib.method, Method::Lm(_)) {
        return Ok(calibrate(obj, &calib, observer)?);
    }
    let lm = calibrate(
        obj,
        &CalibOptions {
            method: Method::Lm(lm_settings),
            ..calib.clone()
        },
        None,
    )?;
    if lm.objective.is_finite() && lm.objective <= NEAR_FLOOR * noise_floor(obj) {
        return Ok(lm);
    }
    // far above the floor: a minimum LM missed, or residuals eq. 5 cannot explain (motion
    // the accelerometer reads as tilt). LM from other starts spread over the box tells
    // which, at a few LM runs' cost: the search runs only where one of them ends lower
    let probe = probe_starts(obj, &calib, &lm_settings, lm.objective);
    let mut lm = match probe.best {
        Some(start) if probe.best_f < lm.objective || !lm.objective.is_finite() => calibrate(
            obj,
            &CalibOptions {
                method: Method::Lm(lm_settings),
                start: Some(start),
                ..calib.clone()
            },
            None,
        )?,
        _ => lm,
    };
    lm.evaluations += probe.evaluations;
    if !probe.lower {
        return Ok(lm);
    }
    // the search ends where its best stops falling by a part of the noise floor: less
    // than the data can tell apart, and LM finishes from its best anyway
    let calib = CalibOptions {
        budget: calib
            .budget
            .with_stall(STALL_ITERS, STALL_FRACTION * noise_floor(obj)),
        ..calib
    };
    let g = calibrate(obj, &calib, observer)?;
    Ok(
        if g.objective <= lm.objective || !lm.objective.is_finite() {
            g
        } else {
            lm
        },
    )
}

/// The global search's stall window, iterations ([`crate::optim::Stall`]).
pub const STALL_ITERS: u64 = 50;

/// The fall of the global search's best over [`STALL_ITERS`] iterations that is too
/// little to go on, as a fraction of the noise floor ([`noise_floor`]).
pub const STALL_FRACTION: f64 = 0.01;

/// Starts of the probe LM runs: [`PROBES`] points of the box, `±PROBE_SPREAD` of its
/// half-widths at most.
pub const PROBES: usize = 4;

/// How far into the box the probe starts reach, in half-widths.
pub const PROBE_SPREAD: f64 = 0.6;

/// A probe LM that ends below LM from the centre by more than this fraction of its J has
/// found another minimum (1 % of an RMS angle: far beyond LM's own convergence).
pub const PROBE_LOWER: f64 = 0.01;

/// What LM from the probe starts found.
struct Probe {
    /// The lowest end, as a start for LM (its estimate and nuisance values).
    best: Option<WarmStart>,
    /// Its J, rad.
    best_f: f64,
    /// Whether it is below LM from the centre by more than [`PROBE_LOWER`].
    lower: bool,
    /// Residual evaluations of all the probes.
    evaluations: u64,
}

/// The k-th coordinate of point `i` of the Halton sequence in base `b` (in [0, 1)).
fn halton(mut i: usize, b: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// LM from [`PROBES`] starts of a Halton sequence over the box (`±PROBE_SPREAD` of the
/// half-widths around the centre; the same points on every run), all at once on the
/// pool, against `centre_f`, the J of LM from the centre (rad).
fn probe_starts(obj: &Objective, calib: &CalibOptions, lm: &LmSettings, centre_f: f64) -> Probe {
    use rayon::prelude::*;
    const PRIMES: [usize; NQ] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    let ends: Vec<(f64, WarmStart, u64)> = (1..=PROBES)
        .into_par_iter()
        .map(|i| {
            let x: Vec<f64> = PRIMES
                .iter()
                .map(|&b| PROBE_SPREAD * (2.0 * halton(i, b) - 1.0))
                .collect();
            let r = lm_refine(obj, &calib.bounds.q_of(&x), &calib.bounds, lm);
            let f = obj.eval_with_nuisance(&r.q, &r.att);
            let start = WarmStart {
                q: r.q,
                nuisance: r.att,
            };
            (
                if f.is_finite() { f } else { f64::INFINITY },
                start,
                r.evaluations,
            )
        })
        .collect();
    let evaluations = ends.iter().map(|e| e.2).sum();
    let best = ends
        .iter()
        .filter(|e| e.0.is_finite() && plausible(&ErrorModel::from_q(&e.1.q)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    Probe {
        best: best.map(|e| e.1),
        best_f: best.map_or(f64::INFINITY, |e| e.0),
        // (a centre that ended non-finite counts as beaten)
        lower: best.is_some_and(|e| !centre_f.is_finite() || e.0 < centre_f * (1.0 - PROBE_LOWER)),
        evaluations,
    }
}

/// Whether a fit's model is finite and its P scales rotations within
/// [`PLAUSIBLE_P_GAIN`] (a gyro's; outside, the fit found a degenerate minimum).
fn plausible(m: &ErrorModel) -> bool {
    let finite = m.to_q().iter().all(|v| v.is_finite());
    let sv = m.p.singular_values();
    finite && sv.min() >= PLAUSIBLE_P_GAIN.0 && sv.max() <= PLAUSIBLE_P_GAIN.1
}

/// Whether [`fit`] runs LM first (and so gains from a warm start).
fn lm_first(opts: &PipelineOptions) -> bool {
    opts.search != GlobalSearch::Always || matches!(opts.calib.method, Method::Lm(_))
}

/// The RMS of angles, deg.
fn rms_deg(a: &[f64]) -> f64 {
    (a.iter().map(|x| x * x).sum::<f64>() / a.len().max(1) as f64)
        .sqrt()
        .to_degrees()
}

/// What the held-out check found: what to write in place of the whole log's calibration
/// (`None`: the calibration), the check, and the fit of the log's head (where one ran
/// and is plausible), from which the whole log's LM starts.
type HeldOut = (Option<ErrorModel>, GravityCheck, Option<WarmStart>);

/// The held-out check: the method on the first two thirds of the log of `obj` (its times
/// `t`), scored on the last third against the baselines.
fn held_out(
    obj: &Objective,
    t: (f64, f64),
    cut: usize,
    bias: Option<[f64; 3]>,
    opts: &PipelineOptions,
) -> Result<HeldOut> {
    let (t0, t1) = t;
    let cut_t = t0 + (t1 - t0) * 2.0 / 3.0;
    let baseline = || bias.map_or_else(ErrorModel::nominal, bias_model);
    let baseline_name = Written::baseline(bias.is_some());
    // the fit on the head and the three models' epoch angles on the tail
    let scored = if t1 - cut_t >= MIN_CHECK_S {
        obj.parts(cut)
            .map(|(head, tail)| -> Result<_> {
                // scored on the tail, not reported: LM stops within a standard error
                let fit = fit(&head, opts, bias, (None, LmStop::Scored), None)?;
                let angles = |m: &ErrorModel| tail.angles(&m.to_q());
                Ok((
                    plausible(&fit.model).then_some(WarmStart {
                        q: fit.model.to_q(),
                        nuisance: fit.nuisance,
                    }),
                    angles(&fit.model),
                    angles(&ErrorModel::nominal()),
                    bias.map(|b| angles(&bias_model(b))),
                ))
            })
            .transpose()?
    } else {
        None
    };
    let Some((head, a_cal, a_nom, a_bias)) = scored else {
        let check = GravityCheck::unsplit(
            if bias.is_some() {
                Written::BiasOnly
            } else {
                Written::Calibration
            },
            if bias.is_some() {
                format!(
                    "the log cannot hold a part out ({:.1} s; {:.0} s without the Earth rate \
                     is needed), so nothing shows that a calibration beats the bias its \
                     static poses read: that bias is written",
                    t1 - t0,
                    3.0 * MIN_CHECK_S
                )
            } else {
                format!(
                    "the log cannot hold a part out ({:.1} s; {:.0} s without the Earth rate \
                     is needed) and has no static pose: the calibration is written unchecked",
                    t1 - t0,
                    3.0 * MIN_CHECK_S
                )
            },
        );
        return Ok((bias.map(bias_model), check, None));
    };
    // the baseline: the bias the static poses read (a direct measure, which eq. 5's
    // angles judge poorly: they never see a bias about gravity), else the raw gyro
    let (base, a_base) = match &a_bias {
        Some(ab) => (baseline(), ab),
        None => (ErrorModel::nominal(), &a_nom),
    };
    let base_name = if base.bias.norm() == 0.0 {
        Written::Nominal
    } else {
        baseline_name
    };
    let (m_cal, m_base, se) = paired(&a_cal, a_base);
    let mut check = GravityCheck {
        split_s: Some(cut_t - t0),
        calibrated_deg: Some(rms_deg(&a_cal)),
        bias_only_deg: a_bias.as_deref().map(rms_deg),
        nominal_deg: Some(rms_deg(&a_nom)),
        written: Written::Calibration,
        reason: String::new(),
    };
    let (cal, base_rms) = (m_cal.sqrt().to_degrees(), m_base.sqrt().to_degrees());
    if m_cal + se < m_base {
        check.reason = format!(
            "fitted on the first {:.0} s, the calibration carries gravity over the last third \
             at {cal:.3} deg RMS against {base_rms:.3} deg for {base_name}, better by more than \
             the comparison's noise",
            cut_t - t0
        );
        Ok((None, check, head))
    } else {
        check.written = base_name;
        check.reason = format!(
            "fitted on the first {:.0} s, the calibration carries gravity over the last third \
             at {cal:.3} deg RMS against {base_rms:.3} deg for {base_name}: not better by more \
             than the comparison's noise ({:.3} deg), so {base_name} is written",
            cut_t - t0,
            (m_base + se).sqrt().to_degrees() - base_rms
        );
        Ok((Some(base), check, head))
    }
}

/// The longest log whose gyro lag is fitted, samples: the profile refits eq. 5 on two
/// thirds of the log some fifteen times ([`super::timing`]).
pub const LAG_FIT_MAX_SAMPLES: usize = 400_000;

/// The declared timing of `opts` on a clock of step `period`, as applied.
pub fn declared_timing(opts: &PipelineOptions, period: f64, reason: String) -> TimingReport {
    let applied = GyroLag {
        convention: opts.timing.convention,
        delay_s: opts.timing.delay_s.unwrap_or(0.0),
    };
    TimingReport {
        applied,
        lag_s: applied.lag_s(period),
        period_s: period,
        fit: None,
        reason,
    }
}

/// Why the lag is not fitted on `log` (`None`: it is): the delay was given, the log does
/// not turn, is too long, or too short to hold a part out after `cut`.
fn lag_not_fitted(log: &ImuLog, cut: usize, turned: f64, opts: &PipelineOptions) -> Option<String> {
    if opts.timing.delay_s.is_some() {
        return Some(format!(
            "as given ({}, {})",
            opt("gyro_timing"),
            opt("gyro_delay_ms")
        ));
    }
    if turned < NO_ROTATION_DEG {
        return Some("the log does not turn: a lag changes nothing it can see".into());
    }
    if log.len() > LAG_FIT_MAX_SAMPLES {
        return Some(format!(
            "the lag is not fitted on a log of {} samples (at most {LAG_FIT_MAX_SAMPLES}): \
             give {}",
            log.len(),
            opt("gyro_delay_ms")
        ));
    }
    let t1 = log.t[log.len() - 1];
    if cut < 2 || log.len() - cut < 2 || t1 - log.t[cut] < MIN_CHECK_S {
        return Some(
            "the log is too short to hold a part out for the lag: the declared timing is kept"
                .into(),
        );
    }
    None
}

/// What the lag's fit and its held-out score share: the log and its cut, the declared
/// timing's period, the fits' box and LM's settings.
struct LagCheck<'a> {
    log: &'a ImuLog,
    cut: usize,
    opts: &'a PipelineOptions,
    period: f64,
    bounds: Bounds,
    lm: LmSettings,
}

impl LagCheck<'_> {
    /// The declared timing, for `reason`.
    fn declared(&self, reason: String) -> TimingReport {
        declared_timing(self.opts, self.period, reason)
    }

    /// Eq. 5 on `l` with its gyro retimed by `lag` (`None`: it cannot be built).
    fn retimed(&self, l: &ImuLog, lag: f64) -> Option<Objective> {
        let mut l = l.clone();
        retime_gyro(&mut l, lag);
        Objective::new_owned(l, &self.opts.gravity).ok()
    }

    /// The fit of the timing `lag` on the first part from `start`, scored on the rest:
    /// the rest's epoch angles (its propagation restarts at its first epoch's reference).
    fn score(&self, lag: f64, start: &[f64; NQ]) -> Option<Vec<f64>> {
        let (head, tail) = self.retimed(self.log, lag)?.parts(self.cut)?;
        Some(tail.angles(&lm_refine(&head, start, &self.bounds, &self.lm).q))
    }

    /// The timing the paired test `(m1, m0, se)` of the fitted lag `fit` (mean squared
    /// held-out angles) against the declared one chooses, with its reason.
    fn verdict(&self, fit: &LagFit, (m1, m0, se): (f64, f64, f64)) -> TimingReport {
        let (opts, period) = (self.opts, self.period);
        let split = self.log.t[self.cut] - self.log.t[0];
        let (rms1, rms0) = (m1.sqrt().to_degrees(), m0.sqrt().to_degrees());
        if m1 + se < m0 {
            let applied = GyroLag {
                convention: opts.timing.convention,
                delay_s: fit.lag_s - opts.timing.convention.lag_steps() * period,
            };
            TimingReport {
                applied,
                lag_s: fit.lag_s,
                period_s: period,
                fit: Some(fit.summary()),
                reason: format!(
                    "{}; fitted on the first {split:.0} s, it carries gravity over the rest at \
                     {rms1:.3} deg RMS against {rms0:.3} deg at the declared timing: applied",
                    fit.reading()
                ),
            }
        } else {
            with_fit(
                self.declared(format!(
                    "{}; fitted on the first {split:.0} s, it carries gravity over the rest at \
                     {rms1:.3} deg RMS against {rms0:.3} deg at the declared timing, not better \
                     by more than the comparison's noise: the declared timing is kept",
                    fit.reading()
                )),
                fit,
            )
        }
    }
}

/// `r` with the lag's fit `fit` reported.
fn with_fit(mut r: TimingReport, fit: &LagFit) -> TimingReport {
    r.fit = Some(fit.summary());
    r
}

/// The gyro's timing for eq. 5 on `log` (raw rates, the prepared clock): the declared
/// one, or (`--gyro-delay-ms` not given, the log turning) the lag fitted on its first
/// part `..cut` ([`fit_lag`]) when that differs from the declared by more than three
/// standard errors and carries gravity over the rest of the log better than the
/// declared timing by more than the comparison's noise (the same paired test as the
/// calibration's, module docs).
fn choose_lag(
    log: &ImuLog,
    cut: usize,
    turned: f64,
    bias: Option<[f64; 3]>,
    opts: &PipelineOptions,
) -> TimingReport {
    let period = median_step(&log.t);
    if let Some(reason) = lag_not_fitted(log, cut, turned, opts) {
        return declared_timing(opts, period, reason);
    }
    let base = declared_timing(opts, period, String::new()).lag_s;
    let centre = bias.map_or_else(ErrorModel::nominal, bias_model).to_q();
    let ck = LagCheck {
        log,
        cut,
        opts,
        period,
        bounds: opts.calib.bounds.around(centre),
        lm: lm_of(&opts.calib.method),
    };
    let head = log.slice(0..cut);
    let Some(obj0) = ck.retimed(&head, base) else {
        return ck.declared("eq. 5 cannot be built on the log's first part".into());
    };
    let f0 = lm_refine(&obj0, &centre, &ck.bounds, &ck.lm);
    let Some(fit) = fit_lag(&head, &f0.q, &f0.att, &opts.gravity, &ck.bounds, &ck.lm) else {
        return ck.declared("the lag's profile has no minimum: the declared timing is kept".into());
    };
    if (fit.lag_s - base).abs() < 3.0 * fit.se_s {
        return with_fit(
            ck.declared(format!(
                "{}: within 3 standard errors of the declared {:.2} ms, which is kept",
                fit.reading(),
                base * 1e3
            )),
            &fit,
        );
    }
    // each timing's fit on the first part, scored on the rest (as the calibration's
    // check)
    let scored = (|| {
        Some(paired(
            &ck.score(fit.lag_s, &f0.q)?,
            &ck.score(base, &centre)?,
        ))
    })();
    let Some(scored) = scored else {
        return with_fit(
            ck.declared("eq. 5 cannot be built on the log's last part".into()),
            &fit,
        );
    };
    ck.verdict(&fit, scored)
}

/// The paper's objective on the prepared log, with the held-out check (module docs):
/// the calibration, the check, the warnings it leaves, and the gyro timing applied
/// (`choose_lag`).
pub fn gravity_calibration(
    log: &mut PreparedLog,
    opts: &PipelineOptions,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<(Calibration, GravityCheck, Vec<String>, TimingReport)> {
    let bias = static_bias(log);
    let mut owned = std::mem::take(&mut log.prepared.log);
    let t = (owned.t[0], owned.t[owned.len() - 1]);
    let cut = owned
        .t
        .partition_point(|&x| x < t.0 + (t.1 - t.0) * 2.0 / 3.0);
    let noise = log.prepared.statics.as_ref().map_or(0.0, |r| {
        let g = r.floor.gyro_std_deg_s;
        (g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
            .sqrt()
            .to_radians()
    });
    let turned = rotation_deg(&owned, bias, noise);
    let timing = choose_lag(&owned, cut, turned, bias, opts);
    retime_gyro(&mut owned, timing.lag_s);
    // the track is built from the prepared log's samples, which it takes over; the
    // check's parts are cut from the track
    let obj = Objective::new_owned(owned, &opts.gravity)?;
    let check = || {
        if turned < NO_ROTATION_DEG {
            let (m, c) = still(turned, bias, t);
            Ok((m, c, None))
        } else {
            held_out(&obj, t, cut, bias, opts)
        }
    };
    let (checked, whole) = if lm_first(opts) {
        // continuation: the whole log's LM from the fit of its head, which the drift of
        // a long log's propagation leaves far closer to the whole log's minimum than the
        // box's centre is (fewer iterations, and a lower minimum where they differ)
        let checked = check()?;
        let whole = fit(&obj, opts, bias, (checked.2, LmStop::Estimate), observer);
        (checked, whole?)
    } else {
        // a global search as asked: the two fits are independent, both at once
        let (checked, whole) = rayon::join(check, || {
            fit(&obj, opts, bias, (None, LmStop::Estimate), observer)
        });
        (checked?, whole?)
    };
    let ((replace, mut check, _), mut calibration) = (checked, whole);
    let mut warnings: Vec<String> = obj
        .warnings()
        .iter()
        .map(|w| format!("objective: {w}"))
        .collect();
    let write = match replace {
        Some(m) => Some(m),
        None if !plausible(&calibration.model) => {
            let sv = calibration.model.p.singular_values();
            warnings.push(format!(
                "the fit's P scales rotations by {:.3} to {:.3}, outside any gyro's [{}, {}]: \
                 the log does not constrain it (saturated or missing rotations?); the \
                 calibration is not trusted",
                sv.min(),
                sv.max(),
                PLAUSIBLE_P_GAIN.0,
                PLAUSIBLE_P_GAIN.1
            ));
            check.written = Written::baseline(bias.is_some());
            check.reason = format!("{}; the fit's P is implausible", check.reason);
            Some(bias.map_or_else(ErrorModel::nominal, bias_model))
        }
        None => None,
    };
    if let Some(m) = write {
        calibration.objective = obj.eval(&m.to_q());
        calibration.model = m;
    }
    if check.split_s.is_none() {
        warnings.push(check.reason.clone());
    }
    Ok((calibration, check, warnings, timing))
}

#[cfg(test)]
mod tests {
    use super::halton;

    #[test]
    fn the_halton_points_are_the_radical_inverses() {
        // base 2: 1/2, 1/4, 3/4, 1/8; base 3: 1/3, 2/3, 1/9
        let two: Vec<f64> = (1..=4).map(|i| halton(i, 2)).collect();
        assert_eq!(two, [0.5, 0.25, 0.75, 0.125]);
        for (i, want) in [(1, 1.0 / 3.0), (2, 2.0 / 3.0), (3, 1.0 / 9.0)] {
            assert!((halton(i, 3) - want).abs() < 1e-15);
        }
    }
}
