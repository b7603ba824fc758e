//! Time `read_csv` on a file, `n` times in this process (the first read is what a command
//! pays; later ones reuse the memory the first freed): the first, the fastest and the
//! median, in ms and MiB/s.
//!
//! `cargo run --release -p gyrocomp --example read_time -- FILE [N]`

use gyrocomp::imu::{read_csv, ReadOptions};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().ok_or("usage: read_time FILE [N]")?);
    let n: usize = args.next().map_or(Ok(5), |s| s.parse())?.max(1);
    let mib = std::fs::metadata(&path)?.len() as f64 / (1u64 << 20) as f64;
    let mut ms = Vec::with_capacity(n);
    for _ in 0..n {
        let t0 = Instant::now();
        let log = read_csv(&path, &ReadOptions::default())?;
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(log.len());
    }
    let first = ms[0];
    ms.sort_by(f64::total_cmp);
    let rate = |t: f64| mib / t * 1e3;
    println!(
        "{}: first {first:.1} ms ({:.0} MiB/s), fastest {:.1} ms ({:.0} MiB/s), median {:.1} ms of {n}",
        path.display(),
        rate(first),
        ms[0],
        rate(ms[0]),
        ms[n / 2]
    );
    Ok(())
}
