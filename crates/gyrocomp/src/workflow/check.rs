//! The self-check: which model family the logs support, judged on data the fit did not
//! see, with the burden of proof on the larger model.
//!
//! **Held out.** With one log, a cross-validation over contiguous blocks of time: the
//! log's transitions and poses are cut into up to [`FOLDS`] blocks in time order with
//! about as many transitions each; each block is held out in turn (its poses too:
//! nothing it measured reaches the fit) and scored by the model fitted to the rest.
//! Known turns are never held out: the user vouches for their angles, and a turn is the
//! only measure of its axis' scale, so they always inform the fit, and the check judges
//! what they imply on the transitions and poses. Blocks in time, not interleaved items: neighbouring
//! items share a drifting bias and the hand's habits, so an item's neighbours would tell
//! the fit what the item is to judge. With several logs, each is held out in turn: the
//! family is fitted to the others and applied to it with its bias re-estimated from its
//! own static poses (`--rebias`), which shows whether P carries over to the next session.
//! A fold's fit starts from the all-data fit only along what the fold's own data
//! determine ([`crate::calibrate::pose_fit::fit_with`]): nothing of a held-out item
//! reaches its fold through the start.
//!
//! **Scored** in angles, as a user meets them: a transition by the angle between the
//! carried and the reference gravity, a pose by its compensated rate over the mean
//! transition's duration, a known turn by its integrated error (J's terms, rad²). The
//! families' mean losses are compared pairwise with a standard error that respects
//! correlation: the larger of the items' and the blocks' (the blocks' sums of paired
//! differences) standard errors of the mean difference.
//!
//! **Chosen** (the one-standard-error rule): the simplest calibrated family whose mean
//! held-out loss is within one standard error of the best's. A larger family must show it
//! is better on held-out data; "not significantly worse" is no reason to take it. An
//! in-sample likelihood-ratio test may then add parameters that no held-out item can
//! judge (the g-sensitivity along an axis one pose alone sees) only when the larger
//! family's held-out loss does not grow (its point estimate, to a [`NEGLIGIBLE`]
//! fraction) and its fit leaves the residuals that inform those parameters near their
//! noise floor ([`CHI_NEAR_FLOOR`]; known turns fitted exactly count as near: the user
//! vouches for them): on a misspecified fit an in-sample test proves nothing. **Final guard**: the chosen family's held-out
//! loss is never above bias-only's (or the raw gyro's, where that is better than
//! bias-only by more than its standard error); where it would be, the simpler one is
//! chosen and the reason says so.

use crate::calibrate::pose_fit::{
    fit_family, fit_with, information_by_group, leverages, Family, FamilyFit, FitControl, Fold,
    SessionModels,
};
use crate::calibrate::{Bounds, LmMode};
use crate::objective::{rebias, Inflation, PoseObjective, NG};
use rayon::prelude::*;
use serde::Serialize;

/// Blocks of the single-log cross-validation.
pub const FOLDS: usize = 5;

/// The fewest held-out items for a verdict.
pub const MIN_HELD_OUT: usize = 6;

/// A held-out loss this fraction above another's is no worse (2 % of a mean squared
/// angle, 1 % of its RMS: far below what a user can tell).
pub const NEGLIGIBLE: f64 = 0.02;

/// A fit whose normalised residuals stay below this (1 = the noise floor its static poses
/// predict) explains its data: an in-sample test on it means something.
pub const CHI_NEAR_FLOOR: f64 = 2.0;

/// One family on the held-out data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FamilyScore {
    /// The family.
    pub family: Family,
    /// Pose-to-pose RMS angle of the held-out transitions, deg.
    pub transition_rms_deg: f64,
    /// Largest |mean compensated rate| of the held-out poses, deg/s.
    pub max_static_deg_s: f64,
    /// RMS of the held-out items' angles (transitions, poses over the mean transition,
    /// turns), deg: what the family is judged by.
    pub held_out_rms_deg: f64,
    /// The standard error of its mean loss against the best family's, as an RMS angle
    /// difference at the best's level, deg (0 for the best).
    pub se_vs_best_deg: f64,
    /// True when its mean held-out loss is within one standard error of the best's.
    pub within_one_se: bool,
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
    /// `P(χ² > Λ)`: below [`LR_LEVEL`] the larger family may be taken.
    pub p_value: f64,
    /// True when the test could decide (the larger family's held-out loss does not
    /// grow and its fit is near its noise floor); else it was not used.
    pub admissible: bool,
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
    /// The calibrated family with the lowest held-out loss.
    pub best: Family,
    /// The family chosen (see the module docs).
    pub chosen: Family,
    /// Why, in one line.
    pub reason: String,
    /// The likelihood-ratio tests considered, in order.
    pub lr_tests: Vec<LrTest>,
}

/// What one family did on the held-out items.
#[derive(Clone, Default)]
struct Held {
    /// Each item's loss, rad².
    items: Vec<f64>,
    /// Each item's block.
    blocks: Vec<usize>,
    /// The held-out transitions' angles, rad.
    angles: Vec<f64>,
    /// Largest |compensated rate| of the held-out poses, rad/s.
    max_static: f64,
}

impl Held {
    /// Add the held-out items of `po` (those `keep` selects) under model `q`, `g`, as
    /// block `block`.
    fn add(
        &mut self,
        po: &PoseObjective,
        q: &[f64; 12],
        g: &[f64; NG],
        block: usize,
        keep: &dyn Fn(usize) -> bool,
    ) {
        let angles = po.transition_angles(q, g);
        let rates = po.static_rates(q, g);
        let turns = po.turn_integrals(q, g);
        let nt = po.transitions.len();
        let np = po.poses.len();
        for i in 0..nt + np + po.turns.len() {
            if !keep(i) {
                continue;
            }
            let loss = if i < nt {
                self.angles.push(angles[i]);
                angles[i] * angles[i]
            } else if i < nt + np {
                let r = rates[i - nt];
                self.max_static = r.iter().fold(self.max_static, |m, v| m.max(v.abs()));
                po.tau_s * po.tau_s * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
            } else {
                let t = &po.turns[i - nt - np];
                let e = &turns[i - nt - np];
                (0..3).map(|c| (e[c] - t.target[c]).powi(2)).sum()
            };
            self.items.push(loss);
            self.blocks.push(block);
        }
    }
}

/// The time of each item of `po` (transitions, poses, turns), as a sample index.
fn item_keys(po: &PoseObjective) -> Vec<usize> {
    let mut k: Vec<usize> = po
        .transitions
        .iter()
        .map(|t| po.poses[t.from].span.end)
        .collect();
    k.extend(po.poses.iter().map(|p| p.span.start));
    k.extend(po.turns.iter().map(|t| t.turn.start));
    k
}

/// The block of an item never held out: a known turn (the user vouches for its angle,
/// and only it measures its axis' scale: it always informs the fit).
const ALWAYS_FITTED: usize = usize::MAX;

/// Each item's block: up to [`FOLDS`] contiguous blocks in time with about as many
/// transitions each (the items a pose-to-pose check scores most); known turns are
/// [`ALWAYS_FITTED`].
fn time_blocks(po: &PoseObjective) -> (Vec<usize>, usize) {
    let keys = item_keys(po);
    let (nt, np) = (po.transitions.len(), po.poses.len());
    let mut scored: Vec<usize> = keys[..nt].to_vec();
    scored.sort_unstable();
    let k = FOLDS.min(scored.len()).max(1);
    // block b starts at the first transition of its share
    let starts: Vec<usize> = (1..k).map(|b| scored[b * scored.len() / k]).collect();
    let blocks = keys
        .iter()
        .enumerate()
        .map(|(i, key)| {
            if i >= nt + np {
                ALWAYS_FITTED
            } else {
                starts.iter().filter(|&&s| *key >= s).count()
            }
        })
        .collect();
    (blocks, k)
}

/// Cross-validation of `family` over contiguous time blocks of one log.
///
/// With `forward`, each block from the second on is scored by the model fitted to the
/// blocks before it alone (what a calibration meets on the poses after it: a rolling
/// origin), else by the model fitted to every other block.
fn folds(
    po: &PoseObjective,
    family: Family,
    start: &SessionModels,
    bounds: &Bounds,
    s: Inflation,
    forward: bool,
) -> Held {
    let (blocks, k) = time_blocks(po);
    let folds: Vec<(usize, Fold)> = ((forward as usize)..k)
        .map(|b| {
            let held = blocks
                .iter()
                .map(|&x| {
                    if forward {
                        x >= b && x != ALWAYS_FITTED
                    } else {
                        x == b
                    }
                })
                .collect();
            (b, Fold { held })
        })
        .filter(|(_, fold)| !fold.held.iter().all(|h| *h))
        .collect();
    // the folds' fits are independent: on every core at once, scored in fold order
    let models: Vec<SessionModels> = folds
        .par_iter()
        .map(|(_, fold)| {
            // the fold's biases from its own poses (the held-out ones unseen)
            let mut st = start.clone();
            let kept: Vec<_> = po
                .poses
                .iter()
                .enumerate()
                .filter(|(i, _)| !fold.holds_out(po.transitions.len() + i))
                .map(|(_, p)| *p)
                .collect();
            if let Some(b0) = rebias(&kept, &st.p, &st.g) {
                st.biases[0] = b0;
            }
            let control = FitControl {
                fold: Some(fold.clone()),
                inflation: Some(vec![s]),
            };
            fit_with(&[po], family, &st, bounds, LmMode::Subspace, &control).model
        })
        .collect();
    let mut held = Held::default();
    for ((b, _), m) in folds.iter().zip(&models) {
        held.add(po, &m.q(0), &m.g, *b, &|i: usize| blocks[i] == *b);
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
    let others = |h: usize| (0..objs.len()).filter(move |&i| i != h);
    // each log's fit to the others is independent: on every core at once, scored in
    // log order
    let models: Vec<SessionModels> = (0..objs.len())
        .into_par_iter()
        .map(|h| {
            let train: Vec<&PoseObjective> = others(h).map(|i| objs[i]).collect();
            let st = SessionModels {
                biases: others(h).map(|i| start.biases[i]).collect(),
                ..start.clone()
            };
            let control = FitControl {
                fold: None,
                inflation: Some(others(h).map(|i| s[i]).collect()),
            };
            fit_with(&train, family, &st, bounds, LmMode::Subspace, &control).model
        })
        .collect();
    let mut held = Held::default();
    for ((h, po), m) in objs.iter().enumerate().zip(models) {
        let b = if family == Family::Nominal {
            [0.0; 3]
        } else {
            rebias(&po.poses, &m.p, &m.g).unwrap_or([0.0; 3])
        };
        let q = SessionModels {
            biases: vec![b],
            ..m
        };
        held.add(po, &q.q(0), &q.g, h, &|_| true);
    }
    held
}

/// Run the self-check on the logs' pose objectives `objs` from `start` (one bias per
/// log; the fit all the data reach); `None` when there is too little to hold out.
pub fn self_check(
    objs: &[&PoseObjective],
    start: &SessionModels,
    bounds: &Bounds,
) -> Option<SelfCheck> {
    let items: usize = objs
        .iter()
        .map(|p| p.transitions.len() + p.poses.len() + p.turns.len())
        .sum();
    let cross = objs.len() > 1;
    if !cross && (items < MIN_HELD_OUT || objs[0].transitions.len() < 2) {
        return None;
    }
    let full = fit_family(objs, Family::Full, start, bounds, LmMode::Subspace);
    let mut c = Candidates {
        objs,
        bounds,
        start: full.model,
        cross,
        done: Vec::new(),
    };
    for f in [
        Family::Nominal,
        Family::Bias,
        Family::BiasScale,
        Family::Full,
    ] {
        c.get(f);
    }
    if c.get(Family::Nominal).held.items.len() < MIN_HELD_OUT {
        return None;
    }
    Some(verdict(&mut c))
}

/// One family, fitted to all the data and checked on the held-out data.
struct Candidate {
    /// The fit to all the data.
    fit: FamilyFit,
    /// Its held-out items.
    held: Held,
    /// Its items held out forward (each block by the blocks before it; the sessions' own
    /// check with several logs), once asked for.
    forward: Option<Held>,
    /// Its in-sample statistics.
    in_sample: InSample,
}

impl Candidate {
    /// The mean held-out loss, rad².
    fn mean(&self) -> f64 {
        self.held.items.iter().sum::<f64>() / self.held.items.len().max(1) as f64
    }
}

/// The families checked so far, each fitted and held out once, on demand.
struct Candidates<'a> {
    objs: &'a [&'a PoseObjective],
    bounds: &'a Bounds,
    start: SessionModels,
    cross: bool,
    done: Vec<Candidate>,
}

impl Candidates<'_> {
    /// The candidate of `f`: every family is fitted to all the data from the 12-parameter
    /// fit (its likelihood, and the weights and start its folds take), then held out.
    fn get(&mut self, f: Family) -> &Candidate {
        if let Some(i) = self.done.iter().position(|c| c.fit.family == f) {
            return &self.done[i];
        }
        let (objs, bounds) = (self.objs, self.bounds);
        let fit = fit_family(objs, f, &self.start, bounds, LmMode::Subspace);
        let held = if self.cross {
            sessions(objs, f, &fit.model, bounds, &fit.inflation)
        } else {
            folds(objs[0], f, &fit.model, bounds, fit.inflation[0], false)
        };
        let (log_lik, groups) = profile_log_lik(objs, &fit, bounds);
        let in_sample = InSample {
            log_lik,
            params: fit.n_params,
            groups,
        };
        self.done.push(Candidate {
            fit,
            held,
            forward: None,
            in_sample,
        });
        &self.done[self.done.len() - 1]
    }

    /// The mean loss of `f` held out forward ([`folds`] with `forward`), rad².
    fn forward_mean(&mut self, f: Family) -> f64 {
        self.get(f);
        let (objs, bounds, cross) = (self.objs, self.bounds, self.cross);
        let c = self
            .done
            .iter_mut()
            .find(|c| c.fit.family == f)
            .expect("checked");
        let held = c.forward.get_or_insert_with(|| {
            if cross {
                c.held.clone()
            } else {
                folds(objs[0], f, &c.fit.model, bounds, c.fit.inflation[0], true)
            }
        });
        held.items.iter().sum::<f64>() / held.items.len().max(1) as f64
    }

    /// The group of residuals (transitions, poses, turns) that informs most what `big`
    /// adds over `small` (both checked already).
    fn evidence(&mut self, big: Family, small: Family) -> usize {
        let fit = self.get(big).fit.clone();
        let info = information_by_group(
            self.objs,
            big,
            small,
            &fit.model,
            self.bounds,
            &fit.inflation,
        );
        (0..3)
            .max_by(|&a, &b| info[a].total_cmp(&info[b]))
            .unwrap_or(0)
    }

    /// Mean held-out losses of `a` and `b` and the paired standard error of `a - b`.
    fn compare(&mut self, a: Family, b: Family) -> (f64, f64, f64) {
        self.get(a);
        self.get(b);
        let ca = self
            .done
            .iter()
            .find(|c| c.fit.family == a)
            .expect("checked");
        let cb = self
            .done
            .iter()
            .find(|c| c.fit.family == b)
            .expect("checked");
        (ca.mean(), cb.mean(), paired_se(&ca.held, &cb.held))
    }

    /// Whether an in-sample test may take `big` over `small` (module docs): `big`'s
    /// held-out point estimate not worse (beyond a [`NEGLIGIBLE`] fraction), and the group
    /// of residuals that informs what it adds near its noise floor in `big`'s fit; with
    /// the test's p-value.
    fn lr_test(&mut self, small: Family, big: Family) -> LrTest {
        let (mb, ms, _) = self.compare(big, small);
        let group = self.evidence(big, small);
        let small_fit = self.get(small).in_sample.clone();
        let p = nested_lr_p(&small_fit, &self.get(big).in_sample);
        let near = self.get(big).in_sample.groups[group].near_floor(group == 2);
        LrTest {
            from: small,
            to: big,
            p_value: p,
            admissible: mb <= ms * (1.0 + NEGLIGIBLE) && near,
        }
    }
}

/// A family fitted to all the data.
#[derive(Clone)]
struct InSample {
    /// Its profile log-likelihood ([`profile_log_lik`]).
    log_lik: f64,
    /// Unknowns fitted.
    params: usize,
    /// Its residual groups over every log (transitions, poses, turns).
    groups: [GroupFit; 3],
}

/// One residual group of a fit to all the data, with the σ's of the noise floors.
#[derive(Clone, Copy, Default)]
struct GroupFit {
    /// Sum of squares of its normalised residuals.
    rss: f64,
    /// Residuals it counts (a transition 2, a pose and a turn 3).
    n: f64,
    /// Unknowns it spends: the sum of its leverages.
    spent: f64,
}

impl GroupFit {
    /// True when the fit leaves this group near its noise floor, its leverage-corrected
    /// variance `RSS / (n - Σh)` at most [`CHI_NEAR_FLOOR`]² with at least 2 degrees of
    /// freedom left to judge by. A group of known turns fitted exactly (no degree of
    /// freedom left) counts as near: the user vouches for their angles.
    fn near_floor(&self, known_turns: bool) -> bool {
        let dof = self.n - self.spent;
        if self.n == 0.0 {
            return false;
        }
        if known_turns && dof < 0.5 {
            return true;
        }
        dof >= 2.0 && self.rss / dof <= CHI_NEAR_FLOOR * CHI_NEAR_FLOOR
    }
}

/// The significance level of the in-sample likelihood-ratio test that may make the
/// self-check take a larger family than the held-out check needs: the conventional 5 %,
/// and only where the test is admissible (module docs).
pub const LR_LEVEL: f64 = 0.05;

/// The profile log-likelihood of `fit` on `objs` with each group's variance its noise
/// floor's times `s_g² = max(1, RSS_g / (n_g - Σ_g h))` (the variance component with the
/// group's leverages `h` taken out, as an unbiased variance estimate does, and never below
/// the floor the log's statics measure): `ℓ = -½ Σ_g (n_g ln s_g² + RSS_g / s_g²)`, the
/// RSS with the floors' σ. A transition counts 2 residuals (its third component is of
/// second order), a pose and a turn 3.
fn profile_log_lik(
    objs: &[&PoseObjective],
    fit: &FamilyFit,
    bounds: &Bounds,
) -> (f64, [GroupFit; 3]) {
    let model = &fit.model;
    let h = leverages(objs, fit.family, model, bounds, &fit.inflation);
    let mut ll = 0.0;
    let mut at = 0;
    let mut total = [GroupFit::default(); 3];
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
        for (g, (range, n)) in groups.into_iter().enumerate() {
            if n == 0 {
                continue;
            }
            let rss: f64 = r[range.clone()].iter().map(|v| v * v).sum();
            let spent: f64 = hs[range].iter().sum();
            total[g].rss += rss;
            total[g].n += n as f64;
            total[g].spent += spent;
            let dof = (n as f64 - spent).max(1.0);
            let s2 = (rss / dof).max(1.0);
            ll -= 0.5 * (n as f64 * s2.ln() + rss / s2);
        }
    }
    (ll, total)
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

/// The standard error of the mean of the paired differences `a - b` of the items' losses:
/// the larger of the items' (`sd / √n`) and the blocks' (the blocks' sums of differences,
/// `sd · √K / n`), so that correlated neighbours do not pass for independent evidence.
fn paired_se(a: &Held, b: &Held) -> f64 {
    let n = a.items.len().min(b.items.len());
    if n < 2 {
        return f64::INFINITY;
    }
    let d: Vec<f64> = a.items.iter().zip(&b.items).map(|(x, y)| x - y).collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let se_items = (var / n as f64).sqrt();
    let k = a.blocks.iter().copied().max().map_or(0, |m| m + 1);
    let mut sums = vec![0.0; k];
    for (i, v) in d.iter().enumerate() {
        sums[a.blocks[i]] += v;
    }
    let se_blocks = if k >= 2 {
        let m = sums.iter().sum::<f64>() / k as f64;
        let v = sums.iter().map(|s| (s - m).powi(2)).sum::<f64>() / (k - 1) as f64;
        (v * k as f64).sqrt() / n as f64
    } else {
        0.0
    };
    se_items.max(se_blocks)
}

/// The best of `levels` on the held-out data and the simplest within one standard error
/// of it.
fn one_se_choice(c: &mut Candidates<'_>, levels: &[Family]) -> (Family, Family) {
    let mut best = levels[0];
    for &f in levels {
        if c.get(f).mean() < c.get(best).mean() {
            best = f;
        }
    }
    for &f in levels {
        let (mf, mb, se) = c.compare(f, best);
        if f == best || mf - mb <= se {
            return (best, f);
        }
    }
    (best, best)
}

/// The scores, the best family and the chosen one (module docs): the P the held-out data
/// support (bias, scale, the 12), then whether G joins it, then the final guard.
fn verdict(c: &mut Candidates<'_>) -> SelfCheck {
    let levels = [Family::Bias, Family::BiasScale, Family::Full];
    let mean = |c: &mut Candidates<'_>, f: Family| c.get(f).mean();
    let (best, mut chosen) = one_se_choice(c, &levels);
    let mut reason = if chosen == best {
        format!("{} has the lowest held-out loss", chosen.name())
    } else {
        format!(
            "{} scored best on the held-out data, but {}, simpler, is within one standard \
             error of it (a larger family must show it is better)",
            best.name(),
            chosen.name()
        )
    };
    // parameters no held-out item can judge: an in-sample test, where it is admissible
    let mut lr_tests = Vec::new();
    let take = |reason: &mut String, t: &LrTest| {
        *reason = format!(
            "{reason}; {} adds parameters the held-out items cannot judge, and a \
             likelihood-ratio test on all the data (whose residuals that inform them are \
             near their noise floor) finds them significant (p = {:.1e}), so it is taken",
            t.to.name(),
            t.p_value
        );
    };
    let larger: Vec<Family> = levels.iter().copied().filter(|&f| f > chosen).collect();
    for f in larger {
        let t = c.lr_test(chosen, f);
        if t.admissible && t.p_value < LR_LEVEL {
            take(&mut reason, &t);
            chosen = f;
        }
        lr_tests.push(t);
    }
    // the g-sensitivity on top of that P: better held out, or an admissible test
    let with_g = chosen.with_g();
    let (mg, mc, se) = c.compare(with_g, chosen);
    if mg < mc - se {
        reason = format!("{reason}; G improves the held-out data beyond their noise");
        chosen = with_g;
    } else {
        let t = c.lr_test(chosen, with_g);
        if t.admissible && t.p_value < LR_LEVEL {
            take(&mut reason, &t);
            chosen = with_g;
        }
        lr_tests.push(t);
    }
    // the final guard: never worse held out than bias only (or the raw gyro, where that
    // is better than bias only by more than its noise), on the blocks held out as the
    // check did and on each block held out forward, by the blocks before it alone
    let (m_nom, m_bias, se_nb) = c.compare(Family::Nominal, Family::Bias);
    let reference = if m_nom < m_bias - se_nb {
        Family::Nominal
    } else {
        Family::Bias
    };
    let fails = |c: &mut Candidates<'_>, f: Family| -> Option<&'static str> {
        if f == reference {
            None
        } else if mean(c, f) > mean(c, reference) {
            Some("on the held-out data")
        } else if c.forward_mean(f) > c.forward_mean(reference) {
            Some("on the blocks held out forward (each fitted on the blocks before it)")
        } else {
            None
        }
    };
    if let Some(why) = fails(c, chosen) {
        // the simpler families the chain passed, largest first, then the reference
        let simpler = [
            chosen.without_g(),
            Family::Full,
            Family::BiasScale,
            Family::Bias,
        ];
        let checked: Vec<Family> = simpler
            .into_iter()
            .filter(|&f| f < chosen && f >= reference && c.done.iter().any(|x| x.fit.family == f))
            .collect();
        let mut fallback = reference;
        for f in checked {
            if fails(c, f).is_none() {
                fallback = f;
                break;
            }
        }
        reason = format!(
            "{} would score worse {why} than {}, so {} is written",
            chosen.name(),
            reference.name(),
            fallback.name()
        );
        chosen = fallback;
    } else if reference == Family::Nominal && chosen == Family::Bias {
        reason = "the raw gyro scores better on the held-out data than a bias correction by \
                  more than its noise, so nothing is corrected"
            .to_string();
        chosen = Family::Nominal;
    }
    report(c, chosen, reason, lr_tests)
}

/// The self-check's report of every family checked, simplest first.
fn report(
    c: &mut Candidates<'_>,
    chosen: Family,
    reason: String,
    lr_tests: Vec<LrTest>,
) -> SelfCheck {
    let mean = |c: &mut Candidates<'_>, f: Family| c.get(f).mean();
    c.done.sort_by_key(|x| x.fit.family);
    let overall = c
        .done
        .iter()
        .filter(|x| x.fit.family != Family::Nominal)
        .min_by(|a, b| a.mean().total_cmp(&b.mean()))
        .map_or(Family::Bias, |x| x.fit.family);
    let m_best = mean(c, overall);
    let families: Vec<Family> = c.done.iter().map(|x| x.fit.family).collect();
    let scores = families
        .iter()
        .map(|&family| {
            let (m, _, se) = c.compare(family, overall);
            let se = if family == overall { 0.0 } else { se };
            let log_lik = c.get(family).in_sample.log_lik;
            let r = &c.get(family).held;
            FamilyScore {
                family,
                log_lik,
                transition_rms_deg: (r.angles.iter().map(|a| a * a).sum::<f64>()
                    / r.angles.len().max(1) as f64)
                    .sqrt()
                    .to_degrees(),
                max_static_deg_s: r.max_static.to_degrees(),
                held_out_rms_deg: m.sqrt().to_degrees(),
                se_vs_best_deg: ((m_best + se).sqrt() - m_best.sqrt()).to_degrees(),
                within_one_se: m - m_best <= se,
            }
        })
        .collect();
    let logs = c.objs.len();
    let cross = c.cross;
    let held = &c.get(Family::Nominal).held;
    let n = held.items.len();
    SelfCheck {
        split: if cross {
            format!(
                "each of the {logs} logs held out in turn: fitted on the others, applied with \
                 its bias re-estimated from its own static poses"
            )
        } else {
            let k = held.blocks.iter().copied().max().map_or(0, |m| m + 1);
            format!(
                "{k} blocks of the log in time order, each held out in turn ({n} transitions \
                 and poses; known turns always fitted)"
            )
        },
        held_out_items: n,
        scores,
        best: overall,
        chosen,
        reason,
        lr_tests,
    }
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

    fn held(items: &[f64], blocks: &[usize]) -> Held {
        Held {
            items: items.to_vec(),
            blocks: blocks.to_vec(),
            ..Default::default()
        }
    }

    /// Independent items: the items' standard error. Items whose differences agree within
    /// a block but not between blocks: the blocks' (larger) one.
    #[test]
    fn the_paired_standard_error_respects_blocks() {
        let b = held(&[1.0, 2.0, 1.5, 0.5, 1.2, 0.9], &[0, 0, 1, 1, 2, 2]);
        let a = held(&[1.5, 2.4, 2.1, 0.9, 1.8, 1.3], &[0, 0, 1, 1, 2, 2]);
        let d = [0.5, 0.4, 0.6, 0.4, 0.6, 0.4];
        let m = d.iter().sum::<f64>() / 6.0;
        let sd = (d.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 5.0).sqrt();
        let se = paired_se(&a, &b);
        assert!((se - (sd / 6f64.sqrt()).max(0.0)).abs() < 1e-12 || se > sd / 6f64.sqrt());
        // the same differences, but each block's pair moves together: +1, +1, -1, -1, ...
        let c = held(&[2.0, 3.0, 0.5, -0.5, 2.2, 1.9], &[0, 0, 1, 1, 2, 2]);
        let se_c = paired_se(&c, &b);
        let dc: Vec<f64> = c.items.iter().zip(&b.items).map(|(x, y)| x - y).collect();
        let sums = [dc[0] + dc[1], dc[2] + dc[3], dc[4] + dc[5]];
        let ms = sums.iter().sum::<f64>() / 3.0;
        let vs = sums.iter().map(|s| (s - ms).powi(2)).sum::<f64>() / 2.0;
        assert!((se_c - (vs * 3.0).sqrt() / 6.0).abs() < 1e-12, "{se_c}");
        assert_eq!(
            paired_se(&held(&[1.0], &[0]), &held(&[2.0], &[0])),
            f64::INFINITY
        );
    }
}
