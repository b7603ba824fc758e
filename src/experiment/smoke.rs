//! Smoke tests of the experiments' reports: tiny logs, populations and budgets, every
//! output file written and readable.

use super::common::Meta;
use super::runs::Tracker;
use super::settings::Settings;
use super::{drilling, real, turntable};
use crate::calibrate::MethodSet;
use crate::optim::Termination;
use crate::sim::DrillingParams;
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
        machine: crate::report::machine(),
        date: "2000-01-01 00:00 UTC".into(),
        command: "gyrocomp test".into(),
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
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(js["methods"].as_array().unwrap().len(), 5);
    assert_eq!(js["raw"]["stations"].as_array().unwrap().len(), 4);
}

#[test]
fn real_pipeline() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imucal_ferraris");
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
}
