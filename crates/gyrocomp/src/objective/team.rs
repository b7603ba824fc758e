//! A team of threads that stay awake between the batches of one optimisation run.
//!
//! A metaheuristic evaluates a batch of 25-50 candidates, then does a few microseconds
//! of serial work, then evaluates the next batch. Handing each batch to rayon's pool
//! costs 30-80 µs on this 2-core virtual machine (measured with `examples/throughput`:
//! 50 candidates in 300 µs on two threads against 220 µs of kernel work), because an
//! idle rayon worker falls asleep within tens of microseconds and waking it takes
//! longer than a register pass (60 µs). A [`Team`] keeps `threads - 1` helpers spinning
//! for the duration of one run (then yielding, if no batch comes for a millisecond):
//! the leader posts a batch, every member claims chunks of [`kernel::chunk_plan`] from
//! one atomic counter, and the leader waits for the last chunk.
//!
//! Results are the kernel's per-chunk results, which do not depend on the thread that
//! computes them, so a team gives the same bits as rayon and as one thread (tested).
//! This departs from "split across threads with rayon" for the metaheuristics' batches
//! only; everything else (experiments running calibrations side by side, LM, the
//! figures) stays on rayon, and a team is only started by a calibration that has the
//! machine to itself (`CalibOptions::team`).

use super::epochs::Track;
use super::kernel::{self, ChunkSums};
use crate::model::NQ;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// One posted batch: candidates, their chunks, and the chunks' results.
struct Job {
    qs: Vec<[f64; NQ]>,
    plan: Vec<(usize, usize)>,
    quality: bool,
    /// Next chunk to claim.
    next: AtomicUsize,
    /// Chunks finished.
    done: AtomicUsize,
    results: Mutex<Vec<Option<ChunkSums>>>,
}

impl Job {
    /// Claim and evaluate chunks until none is left.
    fn work(&self, obj: &Track) {
        loop {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            if i >= self.plan.len() {
                return;
            }
            let (s, n) = self.plan[i];
            let r = kernel::eval_chunk_any(obj, &self.qs[s..s + n], self.quality);
            self.results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
            self.done.fetch_add(1, Ordering::Release);
        }
    }
}

/// State shared by the leader and the helpers.
struct Shared {
    /// Bumped (after `job` is set) each time a batch is posted.
    generation: AtomicU64,
    stop: AtomicBool,
    /// Set when a helper panicked (the leader then panics instead of waiting forever).
    poisoned: AtomicBool,
    job: Mutex<Option<Arc<Job>>>,
}

/// Spin on `ready` (then yield, after `SPIN` without success) until it holds.
fn wait(ready: impl Fn() -> bool) {
    const SPIN: Duration = Duration::from_millis(1);
    let start = Instant::now();
    let mut k = 0u32;
    while !ready() {
        k = k.wrapping_add(1);
        if k.is_multiple_of(64) && start.elapsed() > SPIN {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Sets `poisoned` if the helper unwinds.
struct PanicFlag<'a>(&'a AtomicBool);

impl Drop for PanicFlag<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Release);
        }
    }
}

/// A leader (the calling thread) and helpers that evaluate batches of one objective
/// (see the module docs). Invariant: the helpers run until [`Team::run`] returns.
pub struct Team<'a> {
    obj: &'a Track,
    shared: Arc<Shared>,
    threads: usize,
}

impl<'a> Team<'a> {
    /// Run `f` with a team of `threads` (the caller and `threads - 1` helpers) on `obj`,
    /// at most one member per core (spinning helpers must not outnumber the cores).
    pub fn run<R>(obj: &'a Track, threads: usize, f: impl FnOnce(&Team<'a>) -> R) -> R {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            poisoned: AtomicBool::new(false),
            job: Mutex::new(None),
        });
        let team = Team {
            obj,
            shared: shared.clone(),
            threads: threads.clamp(1, cores),
        };
        std::thread::scope(|scope| {
            for _ in 1..team.threads {
                let shared = shared.clone();
                scope.spawn(move || helper(obj, &shared));
            }
            // stop the helpers however `f` ends
            struct Stop<'s>(&'s AtomicBool);
            impl Drop for Stop<'_> {
                fn drop(&mut self) {
                    self.0.store(true, Ordering::Release);
                }
            }
            let _stop = Stop(&shared.stop);
            f(&team)
        })
    }

    /// Members, the leader included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// [`super::Objective::eval_batch`] of the team's objective, on the team.
    pub fn eval_batch(&self, qs: &[[f64; NQ]], out: &mut [f64], quality: Option<&mut [f64]>) {
        kernel::check_batch(qs, out, quality.as_deref());
        let plan = kernel::chunk_plan(qs.len(), self.threads);
        let job = Arc::new(Job {
            qs: qs.to_vec(),
            results: Mutex::new(vec![None; plan.len()]),
            plan,
            quality: quality.is_some(),
            next: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
        });
        if self.threads > 1 && job.plan.len() > 1 {
            *self.shared.job.lock().unwrap_or_else(|e| e.into_inner()) = Some(job.clone());
            self.shared.generation.fetch_add(1, Ordering::Release);
        }
        job.work(self.obj);
        let n = job.plan.len();
        wait(|| {
            job.done.load(Ordering::Acquire) == n || self.shared.poisoned.load(Ordering::Acquire)
        });
        assert!(
            !self.shared.poisoned.load(Ordering::Acquire),
            "a team helper panicked"
        );
        let results = job.results.lock().unwrap_or_else(|e| e.into_inner());
        let sums: Vec<ChunkSums> = results
            .iter()
            .map(|r| r.expect("every chunk done"))
            .collect();
        kernel::finish_batch(self.obj, &job.plan, &sums, out, quality);
    }
}

/// A helper's loop: wait for a new batch (or the stop), work on it, repeat.
fn helper(obj: &Track, shared: &Shared) {
    let _flag = PanicFlag(&shared.poisoned);
    let mut seen = 0u64;
    loop {
        wait(|| {
            shared.generation.load(Ordering::Acquire) != seen || shared.stop.load(Ordering::Acquire)
        });
        if shared.stop.load(Ordering::Acquire) {
            return;
        }
        seen = shared.generation.load(Ordering::Acquire);
        let job = shared.job.lock().unwrap_or_else(|e| e.into_inner()).clone();
        if let Some(job) = job {
            job.work(obj);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::tests_support::wobble_log;
    use crate::objective::{ObjectiveOptions, Track};

    #[test]
    fn team_gives_the_bits_of_rayon_and_of_one_thread() {
        let log = wobble_log(1500, 100.0);
        for opts in [
            ObjectiveOptions::default(),
            ObjectiveOptions {
                epoch_every: Some(1),
                accel_window_s: 0.0,
                ..Default::default()
            },
        ] {
            let obj = Track::build(&log, &opts).unwrap();
            for pop in [1, 7, 16, 25, 50] {
                let qs: Vec<[f64; NQ]> = (0..pop)
                    .map(|i| {
                        let mut q = crate::model::ErrorModel::nominal().to_q();
                        q[(i * 7) % 12] += 0.002 * i as f64;
                        q
                    })
                    .collect();
                let mut want = vec![0.0; pop];
                let mut want_q = vec![0.0; pop];
                kernel::eval_batch(&obj, &qs, &mut want, Some(&mut want_q));
                for threads in [1, 2, 3] {
                    let (got, got_q) = Team::run(&obj, threads, |team| {
                        // several batches in a row, as an optimiser posts them
                        let mut got = vec![0.0; pop];
                        let mut got_q = vec![0.0; pop];
                        for _ in 0..3 {
                            team.eval_batch(&qs, &mut got, Some(&mut got_q));
                        }
                        (got, got_q)
                    });
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&got), bits(&want), "pop {pop} threads {threads}");
                    assert_eq!(bits(&got_q), bits(&want_q), "pop {pop} threads {threads}");
                }
            }
        }
    }
}
