use gyrocomp::experiment::bench::throughput;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::sim::turntable;
fn main() -> anyhow::Result<()> {
    let log = turntable::simulate(&turntable::TurntableParams::default(), 1)?.log;
    let every: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1);
    let o = ObjectiveOptions {
        epoch_every: Some(every),
        accel_window_s: 0.0,
        ..Default::default()
    };
    let obj = Objective::new(&log, &o)?;
    let t = throughput("", &obj, 48, 3.0);
    println!(
        "every {every}: {:.3} ns/sample/candidate",
        t.ns_per_sample_candidate
    );
    Ok(())
}
