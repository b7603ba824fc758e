//! Smoke tests of the experiments' reports: tiny logs, populations and budgets, every
//! output file written and readable.

use super::common::Meta;
use super::runs::Tracker;
use super::settings::Settings;
use super::{drilling, real, turntable};
use gyrocomp::calibrate::MethodSet;
use gyrocomp::optim::Termination;
use gyrocomp::sim::DrillingParams;
use std::path::Path;

fn tiny(runs: usize) -> Settings {
    Settings {
        methods: MethodSet::default().with_pop(6),
        runs,
        budget: Termination::iters(3),
        ..Default::default()
    }
}

fn meta() -> Meta {
    Meta {
        machine: crate::machine(),
        date: "2000-01-01 00:00 UTC".into(),
        command: "gyrocomp test".into(),
    }
}

/// Every figure reads well by the checks a person would make (legends off the plots,
/// no text cut off, no mostly empty axis, no look-alike series, labelled axes).
fn check_figures(figs: Vec<(&'static str, crate::Figure)>) {
    assert!(!figs.is_empty());
    for (stem, f) in figs {
        let found = crate::figure::problems(&f).unwrap();
        assert!(found.is_empty(), "{stem}: {found:?}");
    }
}

/// The report opens (right after its title) with the plain-language paragraph, before
/// any table or singular value, and the paragraph carries the measured `numbers`.
fn check_opening(dir: &Path, numbers: &[String]) {
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let first = md.split("\n\n").nth(1).unwrap();
    assert!(first.starts_with("**In short.**"), "{first}");
    assert!(first.contains("What to trust"), "{first}");
    for n in numbers {
        assert!(first.contains(n.as_str()), "{n} not in: {first}");
    }
    let opening_end = md.find(first).unwrap() + first.len();
    for later in ["|---", "singular value", "σ ="] {
        if let Some(i) = md.find(later) {
            assert!(i > opening_end, "{later} before the opening ends");
        }
    }
}

fn check_outputs(dir: &Path, figs: &[&str]) {
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("nproc") && md.contains("2000-01-01"), "{md}");
    for f in figs {
        assert!(md.contains(&format!("]({f}.svg)")), "{f} not embedded");
        assert!(dir.join(format!("{f}.svg")).is_file());
        let png = std::fs::read(dir.join(format!("{f}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
    let csv = std::fs::read_to_string(dir.join("table.csv")).unwrap();
    assert!(csv.lines().count() >= 3);
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(js["meta"]["machine"]["nproc"].as_u64().unwrap() >= 1);
}

#[test]
fn turntable_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = turntable::Config::new(tiny(2), 1);
    cfg.params.samples = 600;
    cfg.window_s = 5.0;
    let out = turntable::compute(&cfg, &Tracker::silent()).unwrap();
    let table = turntable::report::report(&out, dir.path(), &meta()).unwrap();
    assert_eq!(table.rows.len(), 7); // raw, 5 methods, truth
    check_outputs(dir.path(), &["fig1_convergence", "fig2_gyro_axes"]);
    check_figures(turntable::report::figures(&out));
    let best = out
        .rows
        .iter()
        .min_by(|a, b| a.objective_deg.mean.total_cmp(&b.objective_deg.mean))
        .unwrap();
    check_opening(
        dir.path(),
        &[
            format!(
                "{:.3} and {:.3} deg/s (raw gyro)",
                out.raw.rate_rms_deg_s[0], out.raw.rate_rms_deg_s[1]
            ),
            format!(
                "{:.3} and {:.3} deg/s;",
                best.rate_rms_deg_s[0], best.rate_rms_deg_s[1]
            ),
            format!("determines {} of the 12", out.identifiable),
        ],
    );
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("## Identifiability"));
}

#[test]
fn drilling_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = drilling::Config::new(tiny(2), 1);
    cfg.params = DrillingParams {
        rate_hz: 50.0,
        duration_s: 40.0,
        static_start_s: 5.0,
        connection_at_s: 20.0,
        connection_s: 5.0,
        ..Default::default()
    };
    cfg.every_s = 10.0;
    let out = drilling::compute(&cfg, &Tracker::silent()).unwrap();
    let table = drilling::report::report(&out, dir.path(), &meta()).unwrap();
    assert_eq!(table.rows.len(), 7);
    assert_eq!(table.rows[0][0], "raw gyro");
    check_outputs(dir.path(), &["fig3_drilling_log", "fig4_inclination_error"]);
    check_figures(drilling::report::figures(&out));
    // the best is judged on the held-out log, and named with both of its numbers
    let best = out
        .rows
        .iter()
        .min_by(|a, b| {
            a.held_out_rmse_deg
                .mean
                .total_cmp(&b.held_out_rmse_deg.mean)
        })
        .unwrap();
    check_opening(
        dir.path(),
        &[
            format!(
                "the best method is {}",
                crate::experiment::common::label(best.method)
            ),
            format!("RMSE {:.3} deg there", best.held_out_rmse_deg.mean),
            format!("(raw gyro {:.2} deg)", out.raw.held_out_rmse_deg),
            format!(
                "itself {:.3} deg (raw {:.2} deg",
                best.rmse_deg.mean, out.raw.rmse_deg
            ),
            format!("floor of {:.3} deg", out.truth.rmse_deg),
        ],
    );
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(js["methods"].as_array().unwrap().len(), 5);
    assert_eq!(js["raw"]["stations"].as_array().unwrap().len(), 4);
}

#[test]
fn real_pipeline() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/imucal_ferraris");
    if !data.join("session.csv").is_file() {
        eprintln!("skipped: no real log at {}", data.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = real::Config::new(tiny(1), data);
    let out = real::compute(&cfg, &Tracker::silent()).unwrap();
    assert!(out.rows.len() >= 5);
    let table = real::report::report(&out, dir.path(), &meta()).unwrap();
    assert_eq!(table.rows.len(), out.rows.len());
    check_outputs(dir.path(), &["fig5_real_log", "fig6_real_checks"]);
    check_figures(real::report::figures(&out));
    let raw = &out.rows[0].checks;
    let mut numbers = vec![format!("from {:.3} deg/s (raw)", raw.worst_static_deg_s)];
    if let Some(p) = out.pipeline_row() {
        numbers.push(format!("to {:.4} deg/s", p.checks.worst_static_deg_s));
    }
    check_opening(dir.path(), &numbers);
}
