//! Criterion benchmarks: one objective evaluation of 50 candidates on the 5000-sample
//! turntable log; PSO, MOA and IMOA at 50 x 500 on it; LM on the 40 s multi-axis log;
//! one of LM's passes on a 2000 s drilling log (200,001 samples, both cores): the
//! residuals of a trial point, and the normal equations of the 14 directions LM steps in.
//! Run with `cargo bench` (results in target/criterion).
//!
//! The benchmarks run on a worker of a rayon pool (the bench thread joins it), as every
//! `gyrocomp` command does: the caller then evaluates its share of each batch.

use criterion::{criterion_group, criterion_main, Criterion};
use gyrocomp::calibrate::{calibrate, CalibOptions, ImoaReference, MethodKind, MethodSet};
use gyrocomp::model::{ErrorModel, NQ};
use gyrocomp::objective::NNUIS;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::{drilling, multiaxis, turntable};
use gyrocomp_report::experiment::bench::population;
use std::hint::black_box;
use std::sync::OnceLock;
use std::time::Duration;

/// Make the bench thread worker 0 of a pool with one worker per core (once).
fn join_pool() {
    static POOL: OnceLock<rayon::ThreadPool> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .use_current_thread()
            .build()
            .expect("rayon pool")
    });
}

fn objective(c: &mut Criterion) {
    join_pool();
    let log = turntable::simulate(&turntable::TurntableParams::default(), 1)
        .expect("default turntable")
        .log;
    let qs = population(50);
    let mut out = vec![0.0; qs.len()];
    let mut g = c.benchmark_group("objective_50_candidates_5000_samples");
    for (name, opts) in [
        (
            "every_sample_unfiltered",
            ObjectiveOptions {
                epoch_every: Some(1),
                accel_window_s: 0.0,
                ..Default::default()
            },
        ),
        ("defaults_10hz_matched_filter", ObjectiveOptions::default()),
    ] {
        let obj = Objective::new(&log, &opts).expect("objective");
        g.bench_function(name, |b| {
            b.iter(|| obj.eval_batch(black_box(&qs), &mut out, None))
        });
        if name == "every_sample_unfiltered" {
            // the same batches on a team, as a calibration evaluates them
            obj.with_team(rayon::current_num_threads(), |team| {
                g.bench_function("every_sample_unfiltered_on_a_team", |b| {
                    b.iter(|| team.eval_batch(black_box(&qs), &mut out, None))
                });
            });
        }
    }
    g.finish();
}

fn optimisers(c: &mut Criterion) {
    join_pool();
    let log = turntable::simulate(&turntable::TurntableParams::default(), 1)
        .expect("default turntable")
        .log;
    let obj = Objective::new(
        &log,
        &ObjectiveOptions {
            epoch_every: Some(1),
            accel_window_s: 0.0,
            ..Default::default()
        },
    )
    .expect("objective");
    let mut g = c.benchmark_group("calibrate_turntable_50x500");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let mut set = MethodSet::default();
    set.imoa.reference = ImoaReference::Best;
    for kind in [MethodKind::Pso, MethodKind::Moa, MethodKind::Imoa] {
        let opts = CalibOptions {
            method: set.method(kind),
            ..Default::default()
        };
        g.bench_function(kind.name(), |b| {
            b.iter(|| calibrate(&obj, &opts, None).expect("calibrate"))
        });
    }
    g.finish();
}

fn lm(c: &mut Criterion) {
    join_pool();
    let log = multiaxis::simulate(&multiaxis::MultiaxisParams::default(), 1)
        .expect("default multiaxis")
        .log;
    let obj = Objective::new(&log, &ObjectiveOptions::default()).expect("objective");
    let opts = CalibOptions {
        method: MethodSet::default().method(MethodKind::Lm),
        ..Default::default()
    };
    c.bench_function("lm_multiaxis_40s", |b| {
        b.iter(|| calibrate(&obj, &opts, None).expect("calibrate"))
    });
}

fn lm_passes(c: &mut Criterion) {
    join_pool();
    let log = drilling::simulate(
        &drilling::DrillingParams {
            duration_s: 2000.0,
            ..Default::default()
        },
        5,
    )
    .expect("drilling")
    .log;
    let obj = Objective::new(&log, &ObjectiveOptions::default()).expect("objective");
    let q = ErrorModel::nominal().to_q();
    let nuisance = [0.0; NNUIS];
    let mut g = c.benchmark_group("lm_pass_drilling_200k_samples");
    g.sample_size(20);
    g.bench_function("residuals", |b| {
        b.iter(|| obj.residuals(black_box(&q), &nuisance))
    });
    g.bench_function("normal_equations_14_directions", |b| {
        b.iter(|| obj.normal_equations_of(black_box(&q), &nuisance, NQ + 2))
    });
    g.finish();
}

criterion_group!(benches, objective, optimisers, lm, lm_passes);
criterion_main!(benches);
