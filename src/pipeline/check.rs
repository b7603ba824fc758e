//! The self-check: which model family the logs support, judged on data the fit did not
//! see.
//!
//! With one log, a cross-validation over its residual items (transitions, poses, known
//! turns): [`FOLDS`] interleaved folds, each fitted without its items and scored on them,
//! so that every item is held out once and every fold holds a mix of them from the whole
//! log. With several logs, each is held out in turn: the family is fitted to the others
//! and applied to it with its bias re-estimated from its own static poses (`--rebias`),
//! which is what shows whether P carries over from one session to the next.
//!
//! Every family's held-out items are scored by their normalised sum of squares, with the
//! same σ's for all (the inflation the 12-parameter fit of all the data ends with). One
//! family beats another when it scores lower on most held-out items (Wilcoxon's
//! signed-rank test, z > 2, robust to the heavy tails of real logs) without scoring
//! significantly higher in sum (a paired t-test, t > 2). The candidates are the
//! calibrated families that no other beats and that are not significantly worse in sum
//! than bias only: a calibration is never worse on its own check than a bias-only
//! correction by more than the check's noise. The chosen one is the simplest candidate,
//! or a larger candidate when a likelihood-ratio test on the fits to all the data (each
//! group's variance at least the noise floor the log's statics measure) finds its extra
//! parameters significant at [`LR_LEVEL`]: the held-out check cannot judge a parameter
//! that only the held-out item measures (the g-sensitivity along an axis seen by one
//! pose, the cross-axis scale that only one known turn sees), the likelihood can.

use crate::calibrate::pose_fit::{
    fit_family, fit_with, leverages, Family, FamilyFit, FitControl, Fold, SessionModels,
};
use crate::calibrate::{Bounds, LmMode};
use crate::objective::{rebias, Inflation, PoseObjective, NG};
use crate::stats::signed_rank_z;
use serde::Serialize;

/// Folds of the single-log cross-validation.
pub const FOLDS: usize = 4;

/// The fewest held-out items for a verdict.
pub const MIN_HELD_OUT: usize = 6;

/// One family on the held-out data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FamilyScore {
    /// The family.
    pub family: Family,
    /// Pose-to-pose RMS angle of the held-out transitions, deg.
    pub transition_rms_deg: f64,
    /// Largest |mean compensated rate| of the held-out poses, deg/s.
    pub max_static_deg_s: f64,
    /// RMS of the held-out items' normalised residuals (with the common σ's).
    pub chi: f64,
    /// True when another family beats it (lower on most held-out items, not higher in
    /// sum).
    pub worse_than_best: bool,
    /// The profile log-likelihood of its fit to all the data.
    pub log_lik: f64,
}

/// One in-sample likelihood-ratio test of a larger family against the one chosen so far.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LrTest {
    /// The family chosen so far.
    pub from: Family,
    /// The larger family.
    pub to: Family,
    /// `P(χ² > Λ)`: below [`LR_LEVEL`] the larger family is taken.
    pub p_value: f64,
}

/// What the self-check found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelfCheck {
    /// How the data were split, in words.
    pub split: String,
    /// Held-out items (transitions, poses, turns).
    pub held_out_items: usize,
    /// Every family, simplest first.
    pub scores: Vec<FamilyScore>,
    /// The family no other beats with the lowest held-out sum.
    pub best: Family,
    /// The simplest family no other beats (and not worse in sum than bias only), or a
    /// larger such family whose extra parameters a likelihood-ratio test finds
    /// significant.
    pub chosen: Family,
    /// The likelihood-ratio tests made, in order.
    pub lr_tests: Vec<LrTest>,
}

/// What one family did on the held-out items.
#[derive(Default)]
struct Held {
    items: Vec<f64>,
    angles: Vec<f64>,
    max_static: f64,
}

impl Held {
    /// Add the held-out items of `po` (those `keep` selects) under model `q`, `g`.
    fn add(
        &mut self,
        po: &PoseObjective,
        q: &[f64; 12],
        g: &[f64; NG],
        s: &Inflation,
        keep: &dyn Fn(usize) -> bool,
    ) {
        let scores = po.item_scores(q, g, s);
        let angles = po.transition_angles(q, g);
        let rates = po.static_rates(q, g);
        let nt = po.transitions.len();
        for (i, sc) in scores.iter().enumerate() {
            if !keep(i) {
                continue;
            }
            self.items.push(*sc);
            if i < nt {
                self.angles.push(angles[i]);
            } else if i < nt + po.poses.len() {
                let r = rates[i - nt];
                self.max_static = r.iter().fold(self.max_static, |m, v| m.max(v.abs()));
            }
        }
    }
}

/// Cross-validation of `family` over the items of one log.
fn folds(
    po: &PoseObjective,
    family: Family,
    start: &SessionModels,
    bounds: &Bounds,
    s: Inflation,
) -> Held {
    let mut held = Held::default();
    for f in 0..FOLDS {
        let fold = Fold { k: FOLDS, held: f };
        let control = FitControl {
            fold: Some(fold),
            inflation: Some(vec![s]),
        };
        let m = fit_with(&[po], family, start, bounds, LmMode::Subspace, &control).model;
        held.add(po, &m.q(0), &m.g, &s, &|i| fold.holds_out(i));
    }
    held
}

/// Each log held out in turn: `family` fitted to the others, applied to it rebiased.
fn sessions(
    objs: &[&PoseObjective],
    family: Family,
    start: &SessionModels,
    bounds: &Bounds,
    s: &[Inflation],
) -> Held {
    let mut held = Held::default();
    for (h, po) in objs.iter().enumerate() {
        let others: Vec<&PoseObjective> = objs
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != h)
            .map(|(_, o)| *o)
            .collect();
        let st = SessionModels {
            biases: start
                .biases
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != h)
                .map(|(_, b)| *b)
                .collect(),
            ..start.clone()
        };
        let inflation: Vec<Inflation> = s
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != h)
            .map(|(_, x)| *x)
            .collect();
        let control = FitControl {
            fold: None,
            inflation: Some(inflation),
        };
        let m = fit_with(&others, family, &st, bounds, LmMode::Subspace, &control).model;
        let b = if family == Family::Nominal {
            [0.0; 3]
        } else {
            rebias(&po.poses, &m.p, &m.g).unwrap_or([0.0; 3])
        };
        let q = SessionModels {
            biases: vec![b],
            ..m
        };
        held.add(po, &q.q(0), &q.g, &s[h], &|_| true);
    }
    held
}

/// Run the self-check on the logs' pose objectives `objs` from `start` (one bias per
/// log); `None` when there is too little to hold out.
pub fn self_check(
    objs: &[&PoseObjective],
    start: &SessionModels,
    bounds: &Bounds,
) -> Option<SelfCheck> {
    let full = fit_family(objs, Family::Full, start, bounds, LmMode::Subspace);
    let inflation = full.inflation.clone();
    let items: usize = objs
        .iter()
        .map(|p| p.transitions.len() + p.poses.len() + p.turns.len())
        .sum();
    let cross = objs.len() > 1;
    if !cross && items < MIN_HELD_OUT {
        return None;
    }
    let fams = Family::ALL;
    let runs: Vec<Held> = fams
        .iter()
        .map(|&f| {
            if cross {
                sessions(objs, f, &full.model, bounds, &inflation)
            } else {
                folds(objs[0], f, &full.model, bounds, inflation[0])
            }
        })
        .collect();
    let n = runs[0].items.len();
    if n < MIN_HELD_OUT {
        return None;
    }
    let in_sample: Vec<InSample> = fams
        .iter()
        .map(|&f| {
            let fit = fit_family(objs, f, &full.model, bounds, LmMode::Subspace);
            InSample {
                log_lik: profile_log_lik(objs, &fit, bounds),
                params: fit.n_params,
            }
        })
        .collect();
    Some(verdict(&runs, &in_sample, cross, objs.len()))
}

/// A family fitted to all the data.
struct InSample {
    /// Its profile log-likelihood ([`profile_log_lik`]).
    log_lik: f64,
    /// Unknowns fitted.
    params: usize,
}

/// The significance level of the in-sample likelihood-ratio test that makes the
/// self-check take a larger family than the held-out check needs: the conventional 5 %.
/// It only chooses among families the held-out check has already found harmless (not
/// beaten, not worse than bias only), so a false positive costs a few parameters fitted
/// near zero, not a worse calibration.
pub const LR_LEVEL: f64 = 0.05;

/// The profile log-likelihood of `fit` on `objs` with each group's variance its noise
/// floor's times `s_g² = max(1, RSS_g / (n_g - Σ_g h))` (the variance component with the
/// group's leverages `h` taken out, as an unbiased variance estimate does, and never below
/// the floor the log's statics measure): `ℓ = -½ Σ_g (n_g ln s_g² + RSS_g / s_g²)`, the
/// RSS with the floors' σ. A transition counts 2 residuals (its third component is of
/// second order), a pose and a turn 3.
fn profile_log_lik(objs: &[&PoseObjective], fit: &FamilyFit, bounds: &Bounds) -> f64 {
    let model = &fit.model;
    let h = leverages(objs, fit.family, model, bounds, &fit.inflation);
    let mut ll = 0.0;
    let mut at = 0;
    for (s, po) in objs.iter().enumerate() {
        let r = po.residuals(&model.q(s), &model.g);
        let (nt, np) = (3 * po.transitions.len(), 3 * po.poses.len());
        let hs = &h[at..at + r.len()];
        at += r.len();
        let groups = [
            (0..nt, 2 * po.transitions.len()),
            (nt..nt + np, np),
            (nt + np..r.len(), 3 * po.turns.len()),
        ];
        for (range, n) in groups {
            if n == 0 {
                continue;
            }
            let rss: f64 = r[range.clone()].iter().map(|v| v * v).sum();
            let spent: f64 = hs[range].iter().sum();
            let dof = (n as f64 - spent).max(1.0);
            let s2 = (rss / dof).max(1.0);
            ll -= 0.5 * (n as f64 * s2.ln() + rss / s2);
        }
    }
    ll
}

/// The likelihood-ratio test of nested families: `Λ = 2 (ℓ_b - ℓ_a)`, its p-value
/// `P(χ²(p_b - p_a) > Λ)` (1 when b adds nothing).
fn nested_lr_p(a: &InSample, b: &InSample) -> f64 {
    if b.params <= a.params {
        return 1.0;
    }
    let lr = 2.0 * (b.log_lik - a.log_lik);
    crate::stats::chi2_survival(lr, (b.params - a.params) as f64)
}

/// The scores, the best family and the chosen one.
fn verdict(runs: &[Held], in_sample: &[InSample], cross: bool, logs: usize) -> SelfCheck {
    let fams = Family::ALL;
    let n = runs[0].items.len();
    let totals: Vec<f64> = runs.iter().map(|r| r.items.iter().sum()).collect();
    // calibrated families only (nominal is a baseline, not a candidate): index 1..
    let better = |a: usize, c: usize| {
        signed_rank_z(&runs[c].items, &runs[a].items) > Z_SIGNIFICANT
            && !significantly_worse(&runs[a].items, &runs[c].items)
    };
    let dominated: Vec<bool> = (0..fams.len())
        .map(|c| (1..fams.len()).any(|a| a != c && better(a, c)))
        .collect();
    let by_total =
        |set: &mut dyn Iterator<Item = usize>| set.min_by(|&a, &b| totals[a].total_cmp(&totals[b]));
    let best = by_total(&mut (1..fams.len()).filter(|&c| !dominated[c]))
        .or_else(|| by_total(&mut (1..fams.len())))
        .unwrap_or(1);
    let bias = 1;
    let candidates: Vec<usize> = (1..fams.len())
        .filter(|&c| !dominated[c] && !significantly_worse(&runs[c].items, &runs[bias].items))
        .collect();
    // the simplest candidate, then a larger one whenever the data demand its extra
    // parameters (the held-out check cannot judge a parameter that only one held-out
    // item measures, e.g. the g-sensitivity of the only pose on an axis)
    let mut chosen = candidates.first().copied().unwrap_or(bias);
    let mut lr_tests = Vec::new();
    for &c in candidates.iter().skip(1) {
        let p = nested_lr_p(&in_sample[chosen], &in_sample[c]);
        lr_tests.push(LrTest {
            from: fams[chosen],
            to: fams[c],
            p_value: p,
        });
        if p < LR_LEVEL {
            chosen = c;
        }
    }
    let scores = fams
        .iter()
        .zip(runs)
        .enumerate()
        .map(|(i, (&family, r))| FamilyScore {
            family,
            log_lik: in_sample[i].log_lik,
            transition_rms_deg: (r.angles.iter().map(|a| a * a).sum::<f64>()
                / r.angles.len().max(1) as f64)
                .sqrt()
                .to_degrees(),
            max_static_deg_s: r.max_static.to_degrees(),
            chi: (r.items.iter().sum::<f64>() / (3 * n) as f64).sqrt(),
            worse_than_best: i != best && dominated[i],
        })
        .collect();
    SelfCheck {
        split: if cross {
            format!(
                "each of the {logs} logs held out in turn: fitted on the others, applied with \
                 its bias re-estimated from its own static poses"
            )
        } else {
            format!(
                "{FOLDS}-fold cross-validation over the log's {n} transitions, poses and turns \
                 (each held out once)"
            )
        },
        held_out_items: n,
        scores,
        best: fams[best],
        chosen: fams[chosen],
        lr_tests,
    }
}

/// The z of a one-sided test at about 2.3 %: two standard errors.
const Z_SIGNIFICANT: f64 = 2.0;

/// True when the items' scores `a` are worse than `b`'s by more than two standard errors
/// of their mean paired difference (a paired t-test on the sums: what the held-out sum
/// of squares says).
fn significantly_worse(a: &[f64], b: &[f64]) -> bool {
    let n = a.len().min(b.len());
    if n < 2 {
        return false;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    mean > Z_SIGNIFICANT * (var / n as f64).sqrt()
}

/// The start of a fit: P = I, G = 0, each log's bias from its static poses.
pub fn static_start(objs: &[&PoseObjective]) -> SessionModels {
    let mut m = SessionModels::nominal(objs.len());
    for (s, po) in objs.iter().enumerate() {
        m.biases[s] = rebias(&po.poses, &m.p, &[0.0; NG]).unwrap_or([0.0; 3]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paired_test_needs_a_consistent_difference() {
        let b = vec![1.0, 2.0, 1.5, 0.5, 1.2, 0.9];
        let a: Vec<f64> = b.iter().map(|v| v + 0.5).collect();
        assert!(significantly_worse(&a, &b));
        assert!(!significantly_worse(&b, &a));
        let noisy = [1.5, 1.0, 2.5, 0.0, 1.9, 0.4];
        assert!(!significantly_worse(&noisy, &b));
    }
}
