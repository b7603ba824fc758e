//! Criterion benchmark of `gyrocomp allan`'s computation: the overlapping Allan deviation
//! and noise fit of six axes of a 24 h, 100 Hz static log (8.64 M samples of white
//! noise), axes in parallel as the command runs them. Run with `cargo bench --bench allan`.

use criterion::{criterion_group, criterion_main, Criterion};
use gyrocomp::imu::ImuLog;
use gyrocomp::noise::analyse;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn allan(c: &mut Criterion) {
    let n = 8_640_000;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut v = || rng.gen_range(-1e-3..1e-3);
    let log = ImuLog {
        t: (0..n).map(|k| k as f64 * 0.01).collect(),
        gyro: (0..n).map(|_| [v(), v(), v()]).collect(),
        accel: (0..n).map(|_| [v(), v(), v() - 9.80665]).collect(),
        ..Default::default()
    };
    let mut g = c.benchmark_group("allan_24h_100hz");
    g.sample_size(10);
    g.bench_function("six_axes", |b| {
        b.iter(|| black_box(analyse(&log).axes.len()))
    });
    g.finish();
}

criterion_group!(benches, allan);
criterion_main!(benches);
