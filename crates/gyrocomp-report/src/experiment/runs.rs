//! Running every method over independent seeds, in parallel, with progress.
//!
//! Each run's seed is fixed before anything is scheduled (`first_seed + r` for run `r`),
//! and every calibration is bit-for-bit reproducible from its seed whatever the thread
//! count (docs/algorithms.md), so the results do not depend on scheduling. Only the measured
//! wall times do: runs share the worker threads, so a run's time is its time under that
//! load (with 2 runs on 2 cores, roughly its single-core time).

use super::settings::Settings;
use gyrocomp::calibrate::{calibrate, refine_with_lm, Calibration, MethodKind};
use gyrocomp::error::Result;
use gyrocomp::objective::Objective;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicU64, Ordering};

/// Where long work reports its progress (the command line draws a bar on stderr).
pub trait ProgressSink: Sync {
    /// `done` of `total` work units are finished.
    fn update(&self, done: u64, total: u64);
    /// What is being worked on now.
    fn message(&self, msg: &str);
}

/// Counts abstract work units of parallel runs and forwards them to a sink.
pub struct Tracker<'a> {
    sink: Option<&'a dyn ProgressSink>,
    total: u64,
    done: AtomicU64,
}

impl<'a> Tracker<'a> {
    /// A tracker of `total` units reporting to `sink` (none: silent).
    pub fn new(total: u64, sink: Option<&'a dyn ProgressSink>) -> Self {
        Self {
            sink,
            total: total.max(1),
            done: AtomicU64::new(0),
        }
    }

    /// A tracker that reports nowhere.
    pub fn silent() -> Tracker<'static> {
        Tracker::new(1, None)
    }

    /// Add `n` finished units.
    pub fn add(&self, n: u64) {
        let pos = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if let Some(s) = self.sink {
            s.update(pos, self.total);
        }
    }

    /// Say what is being worked on.
    pub fn message(&self, msg: &str) {
        if let Some(s) = self.sink {
            s.message(msg);
        }
    }
}

/// Relative cost of one iteration of each method (objective evaluations per iteration,
/// measured: PSO ~1 pop, MOA ~1.7 pop, IMOA ~5 pop), for the progress bar.
fn iter_cost(m: MethodKind) -> u64 {
    match m {
        MethodKind::Pso => 2,
        MethodKind::Moa => 3,
        MethodKind::Imoa | MethodKind::ImoaLm => 10,
        MethodKind::Lm => 0,
    }
}

/// Cost of one LM solve in the same units (about 20 PSO iterations).
const LM_COST: u64 = 40;

/// Work units of one run of `m` with `iters` iterations, scaled by the log's size.
pub fn run_cost(m: MethodKind, iters: u64, samples: usize) -> u64 {
    let per = iter_cost(m) * iters
        + match m {
            MethodKind::Lm => LM_COST,
            MethodKind::Imoa | MethodKind::ImoaLm => 2 * LM_COST,
            _ => 0,
        };
    (per * samples as u64 / 1000).max(1)
}

/// Total work units of all runs of `s` on a log of `samples` samples.
pub fn cost(s: &Settings, samples: usize) -> u64 {
    let derive = s.derives_imoa_lm();
    s.kinds
        .iter()
        .map(|&m| {
            let per = if derive && m == MethodKind::ImoaLm {
                run_cost(MethodKind::Lm, 0, samples)
            } else {
                run_cost(m, s.iters(), samples)
            };
            s.seeds(m).len() as u64 * per
        })
        .sum()
}

/// All runs of one method.
#[derive(Clone, Debug, Serialize)]
pub struct MethodRuns {
    /// The method.
    pub method: MethodKind,
    /// One calibration per seed, in seed order.
    pub runs: Vec<Calibration>,
}

impl MethodRuns {
    /// The index of the run with the lowest objective (the one a user would keep).
    pub fn best_run(&self) -> usize {
        (0..self.runs.len())
            .min_by(|&a, &b| self.runs[a].objective.total_cmp(&self.runs[b].objective))
            .unwrap_or(0)
    }
}

/// Index of the median of `values` (the lower middle for an even count).
pub fn median_index(values: &[f64]) -> usize {
    let mut idx: Vec<usize> = (0..values.len()).collect();
    idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    idx.get(values.len().saturating_sub(1) / 2)
        .copied()
        .unwrap_or(0)
}

/// Run every method of `s` on `obj` over its seeds, in parallel; `tracker` advances by
/// [`run_cost`] units per run (iteration by iteration for the metaheuristics).
///
/// When both IMOA and IMOA+LM are listed, each IMOA+LM run is IMOA's run of the same seed
/// refined by LM ([`refine_with_lm`]): exactly what `calibrate` does for `imoa+lm`, without
/// running the same IMOA twice.
pub fn run_all(obj: &Objective, s: &Settings, tracker: &Tracker) -> Result<Vec<MethodRuns>> {
    let derive = s.derives_imoa_lm();
    let jobs: Vec<(MethodKind, u64)> = s
        .kinds
        .iter()
        .filter(|&&m| !(derive && m == MethodKind::ImoaLm))
        .flat_map(|&m| s.seeds(m).into_iter().map(move |seed| (m, seed)))
        .collect();
    let samples = obj.samples();
    let results: Vec<Result<Calibration, _>> = jobs
        .par_iter()
        .map(|&(m, seed)| {
            let mut opts = s.options(m, seed);
            // calibrations side by side share the pool: no spinning team each
            opts.team = jobs.len() == 1;
            let total = run_cost(m, s.iters(), samples);
            let per_iter = iter_cost(m) * samples as u64 / 1000;
            let mut sent = 0u64;
            let mut obs = |_: &gyrocomp::optim::State| {
                if per_iter > 0 && sent + per_iter <= total {
                    sent += per_iter;
                    tracker.add(per_iter);
                }
            };
            let r = calibrate(obj, &opts, Some(&mut obs));
            tracker.add(total.saturating_sub(sent));
            r
        })
        .collect();
    let mut out: Vec<MethodRuns> = s
        .kinds
        .iter()
        .map(|&m| MethodRuns {
            method: m,
            runs: Vec::new(),
        })
        .collect();
    for ((m, _), r) in jobs.into_iter().zip(results) {
        let cal = r?;
        if let Some(x) = out.iter_mut().find(|x| x.method == m) {
            x.runs.push(cal);
        }
    }
    if derive {
        derive_imoa_lm(obj, s, tracker, &mut out);
    }
    Ok(out)
}

/// Fill IMOA+LM's runs from IMOA's, each refined by LM.
fn derive_imoa_lm(obj: &Objective, s: &Settings, tracker: &Tracker, out: &mut [MethodRuns]) {
    let Some(imoa) = out.iter().find(|x| x.method == MethodKind::Imoa) else {
        return;
    };
    let samples = obj.samples();
    let refined: Vec<Calibration> = imoa
        .runs
        .par_iter()
        .map(|c| {
            let opts = s.options(MethodKind::ImoaLm, c.seed);
            let r = refine_with_lm(obj, c, &s.methods.lm, &opts);
            tracker.add(run_cost(MethodKind::Lm, 0, samples));
            r
        })
        .collect();
    if let Some(x) = out.iter_mut().find(|x| x.method == MethodKind::ImoaLm) {
        x.runs = refined;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocomp::calibrate::CalibOptions;
    use gyrocomp::objective::ObjectiveOptions;
    use gyrocomp::sim::{turntable, TurntableParams};

    #[test]
    fn costs_and_medians() {
        let s = Settings {
            runs: 3,
            ..Default::default()
        };
        assert!(cost(&s, 5000) > 0);
        assert!(run_cost(MethodKind::Imoa, 100, 5000) > run_cost(MethodKind::Pso, 100, 5000));
        assert_eq!(median_index(&[3.0, 1.0, 2.0]), 2);
        assert_eq!(median_index(&[4.0, 1.0, 2.0, 3.0]), 2);
    }

    #[test]
    fn run_all_equals_calibrate_run_by_run() {
        let p = TurntableParams {
            samples: 600,
            ..Default::default()
        };
        let sim = turntable::simulate(&p, 3).unwrap();
        let obj = Objective::new(&sim.log, &ObjectiveOptions::default()).unwrap();
        let s = Settings {
            methods: gyrocomp::calibrate::MethodSet::default().with_pop(8),
            kinds: vec![MethodKind::Imoa, MethodKind::Lm, MethodKind::ImoaLm],
            runs: 2,
            first_seed: 5,
            budget: gyrocomp::optim::Termination::iters(4),
            ..Default::default()
        };
        let all = run_all(&obj, &s, &Tracker::silent()).unwrap();
        assert_eq!(all[0].runs.len(), 2);
        assert_eq!(all[1].runs.len(), 1);
        let direct = |k, seed| {
            let o: CalibOptions = s.options(k, seed);
            calibrate(&obj, &o, None).unwrap()
        };
        let d = direct(MethodKind::ImoaLm, 6);
        assert_eq!(all[2].runs[1].seed, 6);
        assert_eq!(all[2].runs[1].model, d.model);
        assert_eq!(all[2].runs[1].history, d.history);
        assert_eq!(all[0].runs[0].model, direct(MethodKind::Imoa, 5).model);
    }
}
