//! `gyrocomp bench`: measure this machine. Prints the objective's cost in ns per sample
//! per candidate (whole population, all threads) against the machine's limit for the
//! kernel's counted operations ([`super::machine`]), and the end-to-end times of PSO,
//! MOA and IMOA on the paper's turntable log and of LM on a multi-axis log.

use crate::experiment::machine::Machine;
use gyrocomp::calibrate::{calibrate, CalibOptions, ImoaReference, MethodKind, MethodSet};
use gyrocomp::error::Result;
use gyrocomp::model::{ErrorModel, NQ};
use gyrocomp::objective::opcount::{self, OpCounts};
use gyrocomp::objective::{kernel, Objective, ObjectiveOptions};
use gyrocomp::optim::Termination;
use gyrocomp::sim::{multiaxis, turntable};
use serde::Serialize;
use std::time::Instant;

/// One objective-throughput measurement.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Throughput {
    /// What was measured.
    pub case: String,
    /// Samples in the log.
    pub samples: usize,
    /// Candidates per batch.
    pub candidates: usize,
    /// Mean wall time of one batch evaluation, s.
    pub batch_s: f64,
    /// ns per sample per candidate.
    pub ns_per_sample_candidate: f64,
    /// The kernel's operations per sample per candidate on this case (counted).
    pub ops: OpCounts,
    /// The machine's limit for them, ns per sample per candidate ([`Machine::limit_ns`]).
    pub limit_ns: f64,
}

/// A population of `pop` candidates spread around the nominal model (deterministic).
pub fn population(pop: usize) -> Vec<[f64; NQ]> {
    (0..pop)
        .map(|i| {
            let mut q = ErrorModel::nominal().to_q();
            for (k, v) in q.iter_mut().enumerate() {
                let s = if k < 9 { 0.01 } else { 1e-3 };
                *v += s * ((((i * 31 + k * 17) % 23) as f64) / 11.0 - 1.0);
            }
            q
        })
        .collect()
}

/// Time batch evaluations of `pop` candidates on `obj` (by rayon) for about
/// `budget_s` seconds.
pub fn throughput(case: &str, obj: &Objective, pop: usize, budget_s: f64) -> Throughput {
    timed(case, obj, pop, budget_s, &|qs, out| {
        obj.eval_batch(qs, out, None)
    })
}

/// [`throughput`] with the batches on a [`gyrocomp::objective::Team`] of the pool's size, as a calibration
/// evaluates them.
pub fn team_throughput(case: &str, obj: &Objective, pop: usize, budget_s: f64) -> Throughput {
    obj.with_team(rayon::current_num_threads(), |team| {
        timed(case, obj, pop, budget_s, &|qs, out| {
            team.eval_batch(qs, out, None)
        })
    })
}

/// One batch evaluation: candidates in, J out.
type BatchEval<'a> = &'a dyn Fn(&[[f64; NQ]], &mut [f64]);

fn timed(case: &str, obj: &Objective, pop: usize, budget_s: f64, eval: BatchEval) -> Throughput {
    let qs = population(pop);
    let mut out = vec![0.0; pop];
    eval(&qs, &mut out); // warm up
    let start = Instant::now();
    let mut reps = 0u64;
    while reps < 3 || start.elapsed().as_secs_f64() < budget_s {
        eval(&qs, &mut out);
        reps += 1;
    }
    let batch_s = start.elapsed().as_secs_f64() / reps as f64;
    Throughput {
        case: case.into(),
        samples: obj.samples(),
        candidates: pop,
        batch_s,
        ns_per_sample_candidate: batch_s * 1e9 / (obj.samples() * pop) as f64,
        ops: OpCounts::default(),
        limit_ns: f64::NAN,
    }
}

/// What `gyrocomp bench` measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchConfig {
    /// Population size.
    pub pop: usize,
    /// Iterations of the end-to-end runs.
    pub iters: u64,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            pop: 50,
            iters: 500,
        }
    }
}

/// One end-to-end calibration's time.
#[derive(Clone, Debug, Serialize)]
pub struct EndToEnd {
    /// The method.
    pub method: MethodKind,
    /// Population (metaheuristics).
    pub pop: Option<usize>,
    /// Iterations asked for (metaheuristics) or made (LM).
    pub iters: u64,
    /// Samples of the log.
    pub samples: usize,
    /// The log's duration, s.
    pub duration_s: f64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// Evaluations.
    pub evaluations: u64,
    /// Identifiable directions at the estimate.
    pub identifiable: usize,
}

/// What `gyrocomp bench` measured on this machine.
#[derive(Clone, Debug, Serialize)]
pub struct BenchOutcome {
    /// Worker threads.
    pub threads: usize,
    /// Candidates per wide chunk.
    pub lanes: usize,
    /// Candidates per register.
    pub narrow_lanes: usize,
    /// The kernel's instruction set here.
    pub instruction_set: &'static str,
    /// The machine: CPU, vector width as executed, cores, clock.
    pub machine: Machine,
    /// The objective's throughput.
    pub objective: Vec<Throughput>,
    /// The end-to-end calibrations.
    pub end_to_end: Vec<EndToEnd>,
}

impl BenchOutcome {
    /// The lines `gyrocomp bench` prints on stderr.
    pub fn text(&self) -> String {
        let m = &self.machine;
        let mut s = format!(
            "gyrocomp bench: {} ({}, family {} model {}: {}), {} core(s), clock {:.2} GHz (measured); {}; {} worker threads, {} candidates per wide chunk ({} per register)\n",
            if m.brand.is_empty() { &m.vendor } else { &m.brand },
            m.vendor,
            m.family,
            m.model,
            m.microarchitecture,
            m.cores,
            m.clock_ghz,
            m.width_in_words(),
            self.threads,
            self.lanes,
            self.narrow_lanes
        );
        for t in &self.objective {
            s.push_str(&format!(
                "objective  {:<58} {:>6} samples x {:>3} candidates: {:>9.3} ms/batch  {:>6.3} ns/sample/candidate\n",
                t.case,
                t.samples,
                t.candidates,
                t.batch_s * 1e3,
                t.ns_per_sample_candidate
            ));
            let o = &t.ops;
            s.push_str(&format!(
                "           limit here {:.3} ns ({:.0} FMA + {:.0} mul + {:.0} add + {:.1} div/sqrt per sample and candidate on {} FMA and {} add pipe(s) of {} bits): the kernel at {:.0} % of it\n",
                t.limit_ns,
                o.fma,
                o.mul,
                o.add,
                o.div_sqrt,
                m.fma_pipes,
                m.add_pipes,
                m.datapath_bits,
                100.0 * t.limit_ns / t.ns_per_sample_candidate
            ));
        }
        for e in &self.end_to_end {
            if e.method == MethodKind::Lm {
                s.push_str(&format!(
                    "end-to-end lm    on the multi-axis log ({} samples, {:.1} s): {:.1} ms, {} iterations, {} identifiable\n",
                    e.samples,
                    e.duration_s,
                    e.elapsed_s * 1e3,
                    e.iters,
                    e.identifiable
                ));
            } else {
                s.push_str(&format!(
                    "end-to-end {:<5} {}x{} on the turntable ({} samples, every sample): {:>7.3} s, {} evaluations, {:.3} ns/sample/evaluation\n",
                    e.method.name(),
                    e.pop.unwrap_or(0),
                    e.iters,
                    e.samples,
                    e.elapsed_s,
                    e.evaluations,
                    e.elapsed_s * 1e9 / (e.evaluations as f64 * e.samples as f64)
                ));
            }
        }
        s
    }
}

/// Measure this machine: the objective's throughput on the paper's turntable log, the
/// metaheuristics end to end on it, and LM on a multi-axis log. Runs on the current
/// rayon pool (the command line's).
pub fn run(a: &BenchConfig) -> Result<BenchOutcome> {
    let tt = turntable::simulate(&turntable::TurntableParams::default(), 1)?.log;
    let ma = multiaxis::simulate(&multiaxis::MultiaxisParams::default(), 1)?.log;
    let exact = ObjectiveOptions {
        epoch_every: Some(1),
        accel_window_s: 0.0,
        ..Default::default()
    };
    let obj_exact = Objective::new(&tt, &exact)?;
    let obj_default = Objective::new(&tt, &ObjectiveOptions::default())?;
    let machine = Machine::detect(kernel::instruction_set());
    let mut tp = Vec::new();
    for (case, obj, team) in [
        ("turntable, every sample, no filter", &obj_exact, false),
        (
            "turntable, every sample, no filter, on a team",
            &obj_exact,
            true,
        ),
        (
            "turntable, defaults (10 Hz epochs, 1 s matched filter)",
            &obj_default,
            false,
        ),
    ] {
        let mut t = if team {
            team_throughput(case, obj, a.pop, 1.0)
        } else {
            throughput(case, obj, a.pop, 1.0)
        };
        t.ops = opcount::count(obj.track(), &ErrorModel::nominal().to_q());
        t.limit_ns = machine.limit_ns(&t.ops, rayon::current_num_threads());
        tp.push(t);
    }
    let mut set = MethodSet::default().with_pop(a.pop);
    set.imoa.reference = ImoaReference::Best;
    let mut e2e = Vec::new();
    for kind in [MethodKind::Pso, MethodKind::Moa, MethodKind::Imoa] {
        let opts = CalibOptions {
            method: set.method(kind),
            budget: Termination::iters(a.iters),
            ..Default::default()
        };
        let cal = calibrate(&obj_exact, &opts, None)?;
        e2e.push(EndToEnd {
            method: kind,
            pop: Some(a.pop),
            iters: a.iters,
            samples: tt.len(),
            duration_s: tt.duration(),
            elapsed_s: cal.elapsed_s,
            evaluations: cal.evaluations,
            identifiable: cal.identifiability.identifiable,
        });
    }
    let obj_ma = Objective::new(&ma, &ObjectiveOptions::default())?;
    let start = Instant::now();
    let lm = calibrate(
        &obj_ma,
        &CalibOptions {
            method: set.method(MethodKind::Lm),
            ..Default::default()
        },
        None,
    )?;
    e2e.push(EndToEnd {
        method: MethodKind::Lm,
        pop: None,
        iters: lm.iterations,
        samples: ma.len(),
        duration_s: ma.duration(),
        elapsed_s: start.elapsed().as_secs_f64(),
        evaluations: lm.evaluations,
        identifiable: lm.identifiability.identifiable,
    });
    Ok(BenchOutcome {
        threads: rayon::current_num_threads(),
        lanes: kernel::LANES,
        narrow_lanes: kernel::NARROW_LANES,
        instruction_set: kernel::instruction_set(),
        machine,
        objective: tp,
        end_to_end: e2e,
    })
}
