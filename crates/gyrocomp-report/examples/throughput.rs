//! Objective throughput on the default turntable log, per population size and thread
//! count: `cargo run --release --example throughput` prints a table;
//! `cargo run --release --example throughput -- THREADS POP REPS [EVERY]` runs REPS
//! batch evaluations of POP candidates on THREADS threads (for `perf` or `time`), with
//! an epoch every EVERY samples and no filter (EVERY = 0: the default objective).
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::turntable;
use gyrocomp_report::experiment::bench::{population, throughput};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let log = turntable::simulate(&turntable::TurntableParams::default(), 1)?.log;
    let args = std::env::args()
        .skip(1)
        .map(|a| {
            a.parse::<usize>()
                .map_err(|e| format!("not a count: {a}: {e}"))
        })
        .collect::<Result<Vec<usize>, String>>()?;
    let every = args.get(3).copied().unwrap_or(1);
    let opts = if every == 0 {
        ObjectiveOptions::default()
    } else {
        ObjectiveOptions {
            epoch_every: Some(every),
            accel_window_s: 0.0,
            ..Default::default()
        }
    };
    let obj = Objective::new(&log, &opts)?;
    if let [threads, pop, reps, ..] = args[..] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let qs = population(pop);
        let mut out = vec![0.0; qs.len()];
        pool.install(|| {
            for _ in 0..reps {
                obj.eval_batch(&qs, &mut out, None);
            }
        });
        println!("J of the first candidate: {} rad", out[0]);
        return Ok(());
    }
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        for pop in [8, 16, 32, 48, 50, 64] {
            let t = pool.install(|| throughput("", &obj, pop, 1.0));
            println!(
                "threads {threads} pop {pop}: {:.3} ns/sample/candidate",
                t.ns_per_sample_candidate
            );
        }
    }
    Ok(())
}
