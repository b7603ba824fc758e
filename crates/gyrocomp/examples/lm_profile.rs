//! LM's iterations on one log's eq. 5 (defaults, from the nominal model): the cost after
//! each, the time per iteration. `cargo run --release --example lm_profile -- LOG
//! [SAMPLES]`; `LM_PRIOR=1` damps toward the nominal model instead of the subspace steps.
use gyrocomp::calibrate::{lm_refine, Bounds, LmSettings};
use gyrocomp::imu::{read_csv, ReadOptions};
use gyrocomp::model::ErrorModel;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mut log = read_csv(std::path::Path::new(&args[1]), &ReadOptions::default())?;
    if let Some(n) = args.get(2) {
        log = log.slice(0..n.parse::<usize>()?.min(log.len()));
    }
    let t = Instant::now();
    let obj = Objective::new_owned(log, &ObjectiveOptions::default())?;
    eprintln!("objective built in {:.3} s", t.elapsed().as_secs_f64());
    let q0 = ErrorModel::nominal().to_q();
    let t = Instant::now();
    let mut lm = LmSettings::default();
    if std::env::var_os("LM_PRIOR").is_some() {
        lm.mode = gyrocomp::calibrate::LmMode::Prior;
    }
    let out = lm_refine(&obj, &q0, &Bounds::default(), &lm);
    let s = t.elapsed().as_secs_f64();
    eprintln!(
        "{} iterations, {} evaluations, {:.3} s ({:.3} s per iteration)",
        out.iterations,
        out.evaluations,
        s,
        s / out.iterations as f64
    );
    let c0 = out.history.first().copied().unwrap_or(f64::NAN);
    for (k, c) in out.history.iter().enumerate() {
        eprintln!("{k:3} cost {c:.12e}  rel to first {:.3e}", (c0 - c) / c0);
    }
    Ok(())
}
