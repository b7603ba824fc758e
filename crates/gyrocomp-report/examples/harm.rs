//! Do no harm over drawn sessions: `cargo run --release --example harm -- FIRST COUNT`.
use gyrocomp_report::experiment::harm::evaluate_seed;

use gyrocomp::workflow::CalibrateSettings;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let (first, count) = (
        args.first().copied().unwrap_or(1),
        args.get(1).copied().unwrap_or(20),
    );
    let settings = CalibrateSettings::default().check()?;
    if std::env::var("SHOW").is_ok() {
        for seed in first..first + count {
            let d = gyrocomp::sim::classes::draw(seed);
            let (head, _) = gyrocomp_report::experiment::harm::head(&d)?;
            let (r, _) =
                gyrocomp::workflow::calibrate_with_settings_owned(vec![head], &settings, None)?;
            for line in gyrocomp_report::summary::real_lines(&r, "head") {
                eprintln!("{line}");
            }
            if let Some(c) = r.poses.as_ref().and_then(|p| p.check.as_ref()) {
                for t in &c.lr_tests {
                    eprintln!(
                        "  lr {:?} -> {:?}: p {:.3e} admissible {}",
                        t.from, t.to, t.p_value, t.admissible
                    );
                }
                for s in &c.scores {
                    eprintln!(
                        "  {:?}: se vs best {:.4} deg within {}",
                        s.family, s.se_vs_best_deg, s.within_one_se
                    );
                }
            }
        }
        return Ok(());
    }
    if let Ok(dir) = std::env::var("DUMP") {
        for seed in first..first + count {
            let d = gyrocomp::sim::classes::draw(seed);
            let (head, sim) = gyrocomp_report::experiment::harm::head(&d)?;
            let out = std::path::Path::new(&dir).join(format!("s{seed}"));
            sim.write(&out)?;
            gyrocomp::imu::write_csv(&out.join("head.csv"), &head)?;
            println!("{seed}: {} -> {}", d.label(), out.display());
        }
        return Ok(());
    }
    let mut harmed = 0;
    for seed in first..first + count {
        match evaluate_seed(seed, &settings) {
            Ok(r) => {
                harmed += r.harmed as usize;
                println!(
                    "{:4} {:48} later {:3} (+{} clip) raw {:8.3} bias {:7.3} written {:7.3} truth {:6.3} {:>7.2}s {:24} {}",
                    r.seed, r.label, r.later, r.clipped, r.raw_deg, r.bias_deg, r.written_deg, r.truth_deg,
                    r.elapsed_s, r.family, if r.harmed { "HARM" } else if r.beyond_tolerance { "worse (within noise)" } else { "" }
                );
            }
            Err(e) => println!("{seed:4} error: {e}"),
        }
    }
    println!("harmed {harmed} of {count}");
    Ok(())
}
