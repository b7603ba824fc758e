//! Criterion benchmark of the log reader: a 200,000-sample drilling log (canonical
//! columns at full precision, ~25 MB) read from a file, by the streaming path and by the
//! `csv` crate path, beside a plain `wc -l` of the same file (the floor: the bytes read
//! and their line ends found, nothing parsed). Throughput in bytes, so criterion prints
//! MiB/s. Run with `cargo bench --bench read`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gyrocomp::imu::{read_csv, read_csv_str_by_csv_crate, write_csv, ReadOptions};
use gyrocomp::sim::drilling::{simulate, DrillingParams};
use std::hint::black_box;

fn read(c: &mut Criterion) {
    let p = DrillingParams {
        duration_s: 2000.0,
        ..Default::default()
    };
    let log = simulate(&p, 1).expect("drilling log").log;
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("imu.csv");
    write_csv(&path, &log).expect("write");
    let text = std::fs::read_to_string(&path).expect("read back");
    let opts = ReadOptions::default();
    let mut g = c.benchmark_group("read_200k_samples");
    g.throughput(Throughput::Bytes(text.len() as u64));
    g.sample_size(10);
    g.bench_function("streaming_file", |b| {
        b.iter(|| black_box(read_csv(&path, &opts).expect("reads").len()))
    });
    g.bench_function("wc_l_file", |b| {
        b.iter(|| {
            let out = std::process::Command::new("wc")
                .arg("-l")
                .arg(&path)
                .output()
                .expect("wc runs");
            black_box(out.stdout.len())
        })
    });
    g.bench_function("csv_crate_in_memory", |b| {
        b.iter(|| {
            black_box(
                read_csv_str_by_csv_crate(&text, "imu.csv", &opts)
                    .expect("reads")
                    .len(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, read);
criterion_main!(benches);
