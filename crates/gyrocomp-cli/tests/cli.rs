//! The command-line contract (docs/design.md §8): what users and scripts rely on.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrocomp"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("gyrocomp runs")
}

fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "gyrocomp {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("read json")).expect("parse json")
}

fn simulate(dir: &Path, scenario: &str, seed: u64, extra: &[&str]) -> PathBuf {
    let out = dir.join(format!("{scenario}-{seed}"));
    let seed = seed.to_string();
    let mut args = vec!["simulate", scenario, "--out", s(&out), "--seed", &seed];
    args.extend_from_slice(extra);
    ok(&args);
    out
}

fn q_of(v: &Value) -> Vec<f64> {
    v["q"]
        .as_array()
        .expect("q")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn every_command_has_help() {
    for c in [
        "simulate",
        "objective",
        "calibrate",
        "calibrate-accel",
        "compensate",
        "survey",
        "allan",
        "export",
        "import",
        "experiment",
        "demo",
        "bench",
    ] {
        let o = ok(&[c, "--help"]);
        assert!(String::from_utf8_lossy(&o.stdout).contains("Usage"), "{c}");
    }
}

#[test]
fn multiaxis_lm_recovers_every_entry_and_turntable_is_rank_deficient() {
    let d = tmp();
    let ma = simulate(d.path(), "multiaxis", 3, &[]);
    let out = d.path().join("ma.json");
    ok(&[
        "calibrate",
        s(&ma.join("imu.csv")),
        "--method",
        "lm",
        "--out",
        s(&out),
    ]);
    let p = json(&out);
    let truth = json(&ma.join("truth.json"));
    for (k, (a, b)) in q_of(&p).iter().zip(q_of(&truth)).enumerate() {
        assert!((a - b).abs() < 2e-3, "q[{k}]: {a} vs {b}");
    }
    assert_eq!(p["identifiability"]["identifiable"], 12);
    for key in [
        "method",
        "seed",
        "P",
        "bias_rad_s",
        "bias_deg_h",
        "q",
        "objective_initial_deg",
        "objective_deg",
        "evaluations",
        "iterations",
        "elapsed_s",
        "bounds",
        "identifiability",
        "history",
    ] {
        assert!(!p[key].is_null(), "params.json lacks {key}");
    }

    let tt = simulate(d.path(), "turntable", 1, &[]);
    let out = d.path().join("tt.json");
    let o = ok(&[
        "calibrate",
        s(&tt.join("imu.csv")),
        "--method",
        "lm",
        "--out",
        s(&out),
    ]);
    let p = json(&out);
    let ident = p["identifiability"]["identifiable"].as_u64().unwrap();
    // the two tilt directions and at most the weak z-scale one
    assert!((2..=3).contains(&ident), "turntable identifiable {ident}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning: this log determines only"));
    // an undetermined parameter is marked as such, without a standard error
    for prm in p["parameters"].as_array().unwrap() {
        if !prm["determined"].as_bool().unwrap() {
            assert!(prm["standard_error"].is_null(), "{prm}");
        }
    }
}

#[test]
fn metaheuristics_improve_reproduce_and_ignore_thread_count() {
    let d = tmp();
    let tt = simulate(d.path(), "turntable", 2, &["--samples", "1500"]);
    let log = tt.join("imu.csv");
    for m in ["pso", "moa", "imoa"] {
        let a = d.path().join(format!("{m}-a.json"));
        let b = d.path().join(format!("{m}-b.json"));
        let common = [
            "--method", m, "--search", "always", "--pop", "20", "--iters", "25", "--seed", "7",
        ];
        let mut args = vec!["calibrate", s(&log), "--out", s(&a), "--threads", "1"];
        args.extend_from_slice(&common);
        ok(&args);
        let mut args = vec!["calibrate", s(&log), "--out", s(&b), "--threads", "2"];
        args.extend_from_slice(&common);
        ok(&args);
        let (pa, pb) = (json(&a), json(&b));
        assert_eq!(q_of(&pa), q_of(&pb), "{m}: same seed, other thread count");
        assert!(
            pa["objective_deg"].as_f64().unwrap() < pa["objective_initial_deg"].as_f64().unwrap(),
            "{m} improves the objective"
        );
        assert_eq!(pa["history"].as_array().unwrap().len(), 26); // iteration 0 and 25 more
    }
}

#[test]
fn objective_json_and_truth_beats_nominal() {
    let d = tmp();
    let tt = simulate(d.path(), "turntable", 4, &[]);
    let log = tt.join("imu.csv");
    let j = |extra: &[&str]| {
        let mut args = vec![
            "objective",
            s(&log),
            "--json",
            "--epoch-every",
            "1",
            "--accel-window",
            "0",
        ];
        args.extend_from_slice(extra);
        let o = ok(&args);
        let v: Value = serde_json::from_slice(&o.stdout).expect("one JSON object on stdout");
        v["objective_deg"].as_f64().expect("objective_deg")
    };
    let nominal = j(&[]);
    let truth = j(&["--params", s(&tt.join("truth.json"))]);
    assert!(truth < 0.2 * nominal, "truth {truth} vs nominal {nominal}");
}

#[test]
fn survey_and_compensate() {
    let d = tmp();
    let dr = simulate(
        d.path(),
        "drilling",
        1,
        &["--duration-s", "120", "--connection-at-s", "60"],
    );
    let log = dr.join("imu.csv");
    let sv = d.path().join("survey.csv");
    let truth = dr.join("truth_inclination.csv");
    let o = ok(&[
        "survey",
        s(&log),
        "--every",
        "30",
        "--truth",
        s(&truth),
        "--json",
        "--out",
        s(&sv),
    ]);
    let text = std::fs::read_to_string(&sv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t_s,inc_accel_deg,inc_gyro_deg,gtf_gyro_deg,quasi_static")
    );
    assert_eq!(lines.count(), 5); // 0, 30, 60, 90, 120 s
                                  // the summary compares with the accelerometer only at the quasi-static stations (the
                                  // start at rest at least, and not all: the string rotates at some), and with the truth
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let n = v["gyro_vs_accel_at_rest"]["stations"].as_u64().unwrap();
    assert!((1..5).contains(&n), "{v}");
    assert_eq!(v["truth"]["stations"], 5);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("quasi-static stations of 5"), "{err}");
    // the true model brings the gyro to the truth, far below raw
    let raw_rms = v["truth"]["gyro_rms_deg"].as_f64().unwrap();
    let o = ok(&[
        "survey",
        s(&log),
        "--params",
        s(&dr.join("truth.json")),
        "--truth",
        s(&truth),
        "--json",
        "--out",
        s(&sv),
    ]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let cal_rms = v["truth"]["gyro_rms_deg"].as_f64().unwrap();
    assert!(
        cal_rms < 0.35 && cal_rms < raw_rms,
        "{cal_rms} vs raw {raw_rms}"
    );
    // a truth file without the columns is bad input
    let bad = write(d.path(), "bad_truth.csv", "t,inc\n0,1\n");
    let o = run(&["survey", s(&log), "--truth", s(&bad), "--out", s(&sv)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("line 1"));
    let comp = d.path().join("comp.csv");
    ok(&[
        "compensate",
        s(&log),
        "--params",
        s(&dr.join("truth.json")),
        "--out",
        s(&comp),
    ]);
    // the compensated log surveyed raw equals the raw log surveyed with the model
    let a = d.path().join("a.csv");
    let b = d.path().join("b.csv");
    ok(&["survey", s(&comp), "--out", s(&a)]);
    ok(&[
        "survey",
        s(&log),
        "--params",
        s(&dr.join("truth.json")),
        "--out",
        s(&b),
    ]);
    let col = |p: &Path| -> Vec<f64> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
            .collect()
    };
    for (x, y) in col(&a).iter().zip(col(&b)) {
        assert!((x - y).abs() < 1e-9);
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn good_rows(n: usize) -> String {
    let mut t = String::from("t,gx,gy,gz,ax,ay,az\n");
    for k in 0..n {
        t.push_str(&format!(
            "{},0.001,-0.002,0.01,0.01,-0.02,-9.80665\n",
            k as f64 * 0.01
        ));
    }
    t
}

#[test]
fn bad_input_exits_2_naming_file_line_and_column_and_writes_nothing() {
    let d = tmp();
    let good = good_rows(100);
    // replace a cell of data row `row` (line row + 2) in column `col`
    let edit = |row: usize, col: usize, v: &str| -> String {
        let mut lines: Vec<String> = good.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
        cells[col] = v.to_string();
        lines[row + 1] = cells.join(",");
        lines.join("\n") + "\n"
    };
    let mut cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("missing.csv", good.replace("gz,", "gq,"), vec!["gz"]),
        ("text.csv", edit(2, 1, "abc"), vec!["line 4", "gx"]),
        ("nan.csv", edit(5, 2, "NaN"), vec!["line 7", "gy"]),
        ("time.csv", edit(5, 0, "0.03"), vec!["line 7", "`t`"]),
        ("empty.csv", String::new(), vec!["empty.csv"]),
        ("short.csv", good_rows(5), vec!["short.csv"]),
        ("g.csv", good.replace("-9.80665", "-1.0"), vec!["accel"]),
    ];
    let mut deg = String::from("t,gx,gy,gz,ax,ay,az\n");
    for k in 0..100 {
        deg.push_str(&format!("{},0.5,-0.3,180.0,0,0,-9.8\n", k as f64 * 0.01));
    }
    cases.push(("degs.csv", deg, vec!["deg/s"]));
    for (name, text, needles) in cases {
        let p = write(d.path(), name, &text);
        let out = d.path().join(format!("{name}.json"));
        let o = run(&["calibrate", s(&p), "--method", "lm", "--out", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name), "{name}: message names the file: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: message mentions {n}: {err}");
        }
        assert!(!out.exists(), "{name}: nothing written");
        assert!(std::fs::read_dir(d.path()).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp.")));
    }
    // a valid 100-sample log is accepted
    let p = write(d.path(), "ok.csv", &good);
    ok(&["objective", s(&p), "--json"]);
    // bad options are bad usage too
    let o = run(&["objective", s(&p), "--epoch-every", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["calibrate", s(&p), "--method", "nope", "--out", "x.json"]);
    assert_eq!(o.status.code(), Some(2));
    let bad_params = write(d.path(), "bad.json", "{\"q\": [1, 2, 3]}");
    let o = run(&["objective", s(&p), "--params", s(&bad_params)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.json"));
}

#[test]
fn the_real_log_loads_with_its_units() {
    let real = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/imucal_ferraris/session.csv");
    if !real.exists() {
        panic!("the real log is expected at {}", real.display());
    }
    let o = ok(&[
        "objective",
        s(&real),
        "--gyro-unit",
        "deg/s",
        "--rate-hz",
        "102.4",
        "--json",
    ]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["objective_deg"].as_f64().unwrap() > 0.0);
    // read as rad/s it is rejected: far beyond any MEMS range
    let o = run(&["objective", s(&real), "--rate-hz", "102.4"]);
    assert_eq!(o.status.code(), Some(2));
}

fn real_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/imucal_ferraris")
}

/// The times column of a canonical CSV.
fn times(p: &Path) -> Vec<f64> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_jittery_handheld_session_is_calibrated_and_compensated_on_its_fitted_clock() {
    let d = tmp();
    let hh = simulate(d.path(), "handheld", 4, &["--poses", "20"]);
    let log = hh.join("imu.csv");
    // the host stamps jitter: steps far from uniform
    let t = times(&log);
    let worst = t
        .windows(2)
        .map(|w| (w[1] - w[0] - 0.01).abs())
        .fold(0.0, f64::max);
    assert!(worst > 1e-3, "the simulated stamps should jitter ({worst})");
    let p = d.path().join("p.json");
    let o = ok(&["calibrate", s(&log), "--out", s(&p)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("objective: pose-to-pose"), "{err}");
    assert!(err.contains("clock fitted"), "{err}");
    let doc = json(&p);
    assert!(
        !doc["accel"].is_null(),
        "params.json carries the accelerometer block"
    );
    assert!(doc["self_check"]["scores"].as_array().unwrap().len() == 5);
    assert!(!doc["model_family"]["reason"].as_str().unwrap().is_empty());
    // compensate: written on the fitted clock, the steps uniform to 0.01 % of the true
    // period (the fitted clock's offset aside, each step is the fitted period)
    let comp = d.path().join("comp.csv");
    ok(&["compensate", s(&log), "--params", s(&p), "--out", s(&comp)]);
    let t = times(&comp);
    // drops leave whole missing periods; every other step is one period
    let mut steps = 0;
    for w in t.windows(2) {
        let n = ((w[1] - w[0]) / 0.01).round().max(1.0);
        let step = (w[1] - w[0]) / n;
        assert!((step / 0.01 - 1.0).abs() < 1e-4, "step {step}");
        steps += 1;
    }
    assert!(steps > 1000);
    // --rebias on the same log leaves the bias where the calibration put it
    let o = ok(&[
        "compensate",
        s(&log),
        "--params",
        s(&p),
        "--rebias",
        "--out",
        s(&comp),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("rebias: bias re-estimated"));
}

#[test]
fn calibrate_accel_on_the_real_log_and_its_bad_inputs() {
    let d = tmp();
    let r = real_dir();
    let (log, sections) = (r.join("session.csv"), r.join("sections.json"));
    let read = ["--gyro-unit", "deg/s", "--rate-hz", "102.4"];
    let out = d.path().join("accel.json");
    let mut args = vec![
        "calibrate-accel",
        s(&log),
        "--sections",
        s(&sections),
        "--out",
        s(&out),
    ];
    args.extend_from_slice(&read);
    ok(&args);
    let doc = json(&out);
    assert!(doc["fit"]["norm_after"]["rms_m_s2"].as_f64().unwrap() < 0.005);
    assert!(doc["fit"]["norm_before"]["rms_m_s2"].as_f64().unwrap() > 0.1);
    // the accel file is accepted by calibrate --accel-params
    let p = d.path().join("p.json");
    let mut args = vec![
        "calibrate",
        s(&log),
        "--sections",
        s(&sections),
        "--accel-params",
        s(&out),
        "--out",
        s(&p),
    ];
    args.extend_from_slice(&read);
    ok(&args);
    assert!(json(&p)["logs"][0]["accel"]["given"].as_bool().unwrap());
    // bad sections: overlapping, beyond the log, unknown names -> exit 2, nothing written
    for (name, text) in [
        (
            "overlap.json",
            r#"{"x_p":{"start":540,"end":1271},"x_a":{"start":1200,"end":2361}}"#,
        ),
        ("range.json", r#"{"x_p":{"start":540,"end":99999999}}"#),
        ("names.json", r#"{"sideways":{"start":540,"end":1271}}"#),
    ] {
        let bad = write(d.path(), name, text);
        let o2 = d.path().join(format!("{name}.out.json"));
        for cmd in ["calibrate-accel", "calibrate"] {
            let mut args = vec![cmd, s(&log), "--sections", s(&bad), "--out", s(&o2)];
            args.extend_from_slice(&read);
            let o = run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{cmd} {name}: {err}");
            assert!(err.contains(name), "{cmd} {name}: names the file: {err}");
            assert!(!o2.exists(), "{cmd} {name}: nothing written");
        }
    }
    // a log without static poses cannot calibrate an accelerometer: exit 2, no file
    let tt = simulate(d.path(), "turntable", 1, &["--samples", "1500"]);
    let o2 = d.path().join("tt-accel.json");
    let o = run(&["calibrate-accel", s(&tt.join("imu.csv")), "--out", s(&o2)]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!o2.exists());
    // and the pose objective cannot be forced on it
    let o = run(&[
        "calibrate",
        s(&tt.join("imu.csv")),
        "--objective",
        "poses",
        "--out",
        s(&o2),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--objective poses"));
    assert!(!o2.exists());
}

#[test]
fn the_trust_reproducers_exit_2_with_nothing_written() {
    let d = tmp();
    let rows = |n: usize, f: &dyn Fn(usize) -> String| {
        let mut t = String::from("t,gx,gy,gz,ax,ay,az\n");
        for k in 0..n {
            t.push_str(&f(k));
        }
        t
    };
    let cases = [
        (
            "a1e200_10.csv",
            rows(10, &|k| {
                format!(
                    "{},0,0,0,{},0,-9.81\n",
                    k as f64 * 0.1,
                    if k == 5 { "1e200" } else { "0" }
                )
            }),
            "beyond",
        ),
        (
            "a1e200_400.csv",
            rows(400, &|k| {
                format!(
                    "{},0,0,0,{},0,-9.81\n",
                    k as f64 * 0.1,
                    if k == 200 { "1e200" } else { "0" }
                )
            }),
            "beyond",
        ),
        (
            "t1e300.csv",
            rows(12, &|k| format!("{:e},0,0,0,0,0,-9.81\n", k as f64 * 1e300)),
            "time step",
        ),
        (
            "t1e9.csv",
            rows(10, &|k| format!("{:e},0,0,0,0,0,-9.81\n", k as f64 * 1e9)),
            "time step",
        ),
    ];
    for (name, text, needle) in &cases {
        let p = write(d.path(), name, text);
        for cmd in [
            vec!["objective", s(&p)],
            vec!["calibrate", s(&p), "--method", "lm", "--out"],
            vec!["survey", s(&p), "--out"],
        ] {
            let out = d.path().join(format!("{name}.out"));
            let mut args = cmd.clone();
            if args.last() == Some(&"--out") {
                args.push(s(&out));
            }
            let o = run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(
                err.contains(name) && err.contains(needle),
                "{args:?}: {err}"
            );
            assert!(!err.contains("panicked") && !out.exists(), "{args:?}");
        }
    }
    // params: huge entries, a singular P, q and P that disagree
    let log = write(d.path(), "ok.csv", &good_rows(200));
    for (name, text) in [
        ("huge.json", r#"{"q": [1e300,0,0,0,1,0,0,0,1,0,0,0]}"#),
        ("zero.json", r#"{"q": [0,0,0,0,0,0,0,0,0,0,0,0]}"#),
        (
            "disagree.json",
            r#"{"P": [[1,0,0],[0,1,0],[0,0,1]], "bias_rad_s": [0,0,0], "q": [1.5,0,0,0,1,0,0,0,1,0,0,0]}"#,
        ),
    ] {
        let p = write(d.path(), name, text);
        let out = d.path().join("c.csv");
        for args in [
            vec!["objective", s(&log), "--params", s(&p)],
            vec!["compensate", s(&log), "--params", s(&p), "--out", s(&out)],
        ] {
            let o = run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{name}: {err}");
            assert!(err.contains(name), "{name}: {err}");
            assert!(!out.exists());
        }
    }
    // --rate-hz with a time column in seconds: one of them is wrong
    let o = run(&["objective", s(&log), "--rate-hz", "100"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--rate-hz"));
    // an output folder that does not exist: exit 2 before any work
    let o = run(&[
        "calibrate",
        s(&log),
        "--out",
        s(&d.path().join("no/such/p.json")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
    // no iterations: the nominal model, never a worse one
    let tt = simulate(d.path(), "turntable", 1, &["--samples", "1500"]);
    for m in ["pso", "moa", "imoa"] {
        let p = d.path().join(format!("{m}0.json"));
        ok(&[
            "calibrate",
            s(&tt.join("imu.csv")),
            "--method",
            m,
            "--iters",
            "0",
            "--out",
            s(&p),
        ]);
        let v = json(&p);
        let (j0, j) = (
            v["objective_initial_deg"].as_f64().unwrap(),
            v["objective_deg"].as_f64().unwrap(),
        );
        assert!(j <= j0, "{m}: {j} > nominal {j0}");
    }
}

/// Mean of the compensated gyro (rad/s) over samples `a..b` of a canonical CSV's rows.
fn mean_rate(rows: &[Vec<f64>], a: usize, b: usize) -> [f64; 3] {
    let n = (b - a) as f64;
    core::array::from_fn(|k| rows[a..b].iter().map(|r| r[1 + k]).sum::<f64>() / n)
}

#[test]
fn the_real_log_round_trips_through_params_json() {
    // what calibrate writes, compensate and objective read back: the g-sensitivity
    // (the self-check picks it on this log), the accelerometer block, the objective kind
    let d = tmp();
    let real = real_dir();
    let (log, sec) = (real.join("session.csv"), real.join("sections.json"));
    let unit = ["--gyro-unit", "deg/s", "--rate-hz", "102.4"];
    let p = d.path().join("p.json");
    let mut args = vec!["calibrate", s(&log), "--sections", s(&sec), "--out", s(&p)];
    args.extend_from_slice(&unit);
    ok(&args);
    let doc = json(&p);
    assert!(
        doc["model_family"]["family"]
            .as_str()
            .is_some_and(|f| f.ends_with("_g")),
        "{}",
        doc["model_family"]
    );
    assert!(doc["G_rad_s_per_g"].is_array(), "params.json holds G");
    // objective --params reproduces objective_deg (pose to pose, found from the file)
    let mut args = vec![
        "objective",
        s(&log),
        "--params",
        s(&p),
        "--sections",
        s(&sec),
    ];
    args.extend_from_slice(&unit);
    args.push("--json");
    let v: Value = serde_json::from_slice(&ok(&args).stdout).unwrap();
    assert_eq!(v["objective"], "pose to pose");
    let (got, want) = (
        v["objective_deg"].as_f64().unwrap(),
        doc["objective_deg"].as_f64().unwrap(),
    );
    // exactly: params.json's numbers round-trip (serde_json's float_roundtrip)
    assert_eq!(got.to_bits(), want.to_bits(), "{got} vs {want}");
    // compensate applies P, b, G and the accelerometer: at rest in imucal's six poses
    // the rate is zero to the statics' noise (calibrate's own check: < 0.005 deg/s),
    // and the three known turns integrate to what calibrate reports (within 0.001 deg)
    let reported: Vec<f64> = doc["logs"][0]["calibrated"]["turn_integrals_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let comp = d.path().join("comp.csv");
    let mut args = vec!["compensate", s(&log), "--params", s(&p), "--out", s(&comp)];
    args.extend_from_slice(&unit);
    ok(&args);
    let rows = csv_rows(&comp);
    let sections = json(&sec);
    let dt = 1.0 / 102.4;
    for (name, span) in sections.as_object().unwrap() {
        let (a, b) = (
            span["start"].as_u64().unwrap() as usize,
            span["end"].as_u64().unwrap() as usize,
        );
        if name.ends_with("_rot") {
            let axis = ["x_rot", "y_rot", "z_rot"]
                .iter()
                .position(|n| n == name)
                .unwrap();
            let turn = mean_rate(&rows, a, b)[axis] * (b - a) as f64 * dt;
            assert!(
                (turn.to_degrees() - reported[axis]).abs() < 1e-3,
                "{name}: {} vs {}",
                turn.to_degrees(),
                reported[axis]
            );
            assert!((turn.abs().to_degrees() - 360.0).abs() < 0.72, "{name}");
        } else {
            let m = mean_rate(&rows, a, b);
            assert!(
                m.iter().all(|v| v.to_degrees().abs() < 0.005),
                "{name}: {m:?}"
            );
        }
    }
    // the paper's eq. 5 with LM: its nuisance values are stored and reproduced too
    let p5 = d.path().join("p5.json");
    let mut args = vec![
        "calibrate",
        s(&log),
        "--method",
        "lm",
        "--objective",
        "eq5",
        "--out",
        s(&p5),
    ];
    args.extend_from_slice(&unit);
    ok(&args);
    let doc = json(&p5);
    let mut args = vec!["objective", s(&log), "--params", s(&p5), "--json"];
    args.extend_from_slice(&unit);
    let v: Value = serde_json::from_slice(&ok(&args).stdout).unwrap();
    let (got, want) = (
        v["objective_deg"].as_f64().unwrap(),
        doc["objective_deg"].as_f64().unwrap(),
    );
    // exactly: params.json's numbers round-trip (serde_json's float_roundtrip)
    assert_eq!(got.to_bits(), want.to_bits(), "{got} vs {want}");
}

#[test]
fn allan_reports_every_axis_and_writes_its_files() {
    let d = tmp();
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gyrocomp/tests/data/allan_input.csv");
    let out = d.path().join("noise");
    let o = ok(&["allan", s(&log), "--out", s(&out), "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let axes = v["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 6);
    // gyro x: white noise of 2e-3 rad/s per sample at 100 Hz (scripts/allan_reference.py)
    // is an angle random walk of 2e-3 * sqrt(0.01) rad/sqrt(s) = 0.6875 deg/sqrt(h)
    let arw = axes[0]["white"]["value"].as_f64().unwrap();
    assert!((arw / 0.6875 - 1.0).abs() < 0.1, "ARW {arw}");
    assert_eq!(axes[0]["white"]["determined"], true);
    for f in ["allan.csv", "allan.json", "allan.svg", "allan.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("ARW") && err.contains("deg/sqrt(h)"), "{err}");
    assert!(!err.contains("at rest in only"), "{err}");
    // a drilling log is mostly motion: said so
    let dr = simulate(
        d.path(),
        "drilling",
        1,
        &["--duration-s", "120", "--connection-at-s", "60"],
    );
    let o = ok(&["allan", s(&dr.join("imu.csv"))]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("at rest in only"));
    // a window of the log: its samples only; an empty or reversed one is bad input
    let o = ok(&[
        "allan",
        s(&log),
        "--start-s",
        "10",
        "--end-s",
        "30",
        "--json",
    ]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["samples"], 2001);
    let o = run(&["allan", s(&log), "--start-s", "30", "--end-s", "10"]);
    assert_eq!(o.status.code(), Some(2));
    // bad input: exit 2
    let bad = write(d.path(), "bad.csv", "t,gx\n0,1\n");
    assert_eq!(run(&["allan", s(&bad)]).status.code(), Some(2));
}

/// The rows of a canonical CSV as numbers.
fn csv_rows(p: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Every value of `a` within `tol` (relative to the value, absolute below 1) of `b`.
fn rows_close(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: rows");
    for (k, (ra, rb)) in a.iter().zip(b).enumerate() {
        for (x, y) in ra.iter().zip(rb) {
            assert!(
                (x - y).abs() <= tol * x.abs().max(1.0),
                "{what}: row {k}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn exported_calibrations_apply_as_their_tools_apply_them() {
    // the committed exports are what gyrocomp writes, and imucal (the package) and imu_tk's
    // model (scripts/interop_reference.py) applied to them give gyrocomp's compensated log
    let d = tmp();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gyrocomp/tests/data");
    let params = data.join("interop_params.json");
    let raw = data.join("interop_raw.csv");
    let cal = d.path().join("cal.json");
    ok(&["export", s(&params), "--format", "imucal", "--out", s(&cal)]);
    assert_eq!(json(&cal), json(&data.join("interop_imucal.json")));
    let prefix = d.path().join("tk");
    let o = ok(&[
        "export",
        s(&params),
        "--format",
        "imu_tk",
        "--out",
        s(&prefix),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no g-sensitivity"));
    for f in ["gyro", "acc"] {
        let ours = std::fs::read_to_string(d.path().join(format!("tk_{f}.calib"))).unwrap();
        let committed = std::fs::read_to_string(data.join(format!("interop_{f}.calib"))).unwrap();
        assert_eq!(ours, committed, "{f}");
    }
    // imucal: P, b, G and the accelerometer block, as gyrocomp's compensate
    let comp = d.path().join("comp.csv");
    ok(&[
        "compensate",
        s(&raw),
        "--params",
        s(&params),
        "--clock",
        "as-is",
        "--out",
        s(&comp),
    ]);
    rows_close(
        &csv_rows(&comp),
        &csv_rows(&data.join("interop_applied_imucal.csv")),
        1e-12,
        "imucal",
    );
    // imu_tk has no G: compare with the params it gives back (G dropped)
    let back = d.path().join("back.json");
    ok(&[
        "import",
        s(&d.path().join("tk_gyro.calib")),
        "--accel",
        s(&d.path().join("tk_acc.calib")),
        "--format",
        "imu_tk",
        "--out",
        s(&back),
    ]);
    ok(&[
        "compensate",
        s(&raw),
        "--params",
        s(&back),
        "--clock",
        "as-is",
        "--out",
        s(&comp),
    ]);
    rows_close(
        &csv_rows(&comp),
        &csv_rows(&data.join("interop_applied_imu_tk.csv")),
        1e-12,
        "imu_tk",
    );
    // import then export round trip: the same params to 1e-12
    ok(&["import", s(&cal), "--format", "imucal", "--out", s(&back)]);
    let (a, b) = (q_of(&json(&params)), q_of(&json(&back)));
    for k in 0..12 {
        assert!((a[k] - b[k]).abs() < 1e-12, "q[{k}] {} vs {}", a[k], b[k]);
    }
    // Kalibr: noise from a static log, in Kalibr's keys
    let yaml = d.path().join("imu.yaml");
    ok(&[
        "export",
        s(&data.join("allan_input.csv")),
        "--format",
        "kalibr",
        "--out",
        s(&yaml),
    ]);
    let y = std::fs::read_to_string(&yaml).unwrap();
    for key in [
        "gyroscope_noise_density:",
        "gyroscope_random_walk:",
        "accelerometer_noise_density:",
        "update_rate: 100",
    ] {
        assert!(y.contains(key), "{key}\n{y}");
    }
    // a log too short to fit its noise: refused, not written as zeros
    let text = std::fs::read_to_string(data.join("allan_input.csv")).unwrap();
    let tiny: String = text.lines().take(12).map(|l| format!("{l}\n")).collect();
    let tiny = write(d.path(), "tiny.csv", &tiny);
    let o = run(&["export", s(&tiny), "--format", "kalibr", "--out", s(&yaml)]);
    assert_eq!(o.status.code(), Some(2));
    // a channel that never changes (its Allan terms are 0 or not numbers): refused, or
    // finite numbers, never `inf` or `NaN` with exit 0
    let flat: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("{l}\n")
            } else {
                let mut c: Vec<&str> = l.split(',').collect();
                c[3] = "0.001";
                format!("{}\n", c.join(","))
            }
        })
        .collect();
    let flat = write(d.path(), "flat.csv", &flat);
    let o = run(&["export", s(&flat), "--format", "kalibr", "--out", s(&yaml)]);
    if o.status.success() {
        let y = std::fs::read_to_string(&yaml).unwrap().to_lowercase();
        assert!(
            [": inf", ": -inf", ": nan"].iter().all(|v| !y.contains(v)),
            "{y}"
        );
    } else {
        assert_eq!(o.status.code(), Some(2));
    }
    // bad files: exit 2
    let bad = write(d.path(), "bad.calib", "1 2 x\n");
    assert_eq!(
        run(&["import", s(&bad), "--format", "imu_tk", "--out", s(&back)])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn a_drilling_log_with_depth_is_surveyed_by_measured_depth() {
    // the simulator's md column (rate of penetration while rotating); stations every 5 m,
    // positions by minimum curvature: with the true model the near-vertical hole (0.3 deg
    // mean inclination, 0.15 deg wobble) stays within 1 deg of vertical, the raw gyro's
    // drift moves it by metres
    let d = tmp();
    let dr = simulate(
        d.path(),
        "drilling",
        3,
        &["--duration-s", "1200", "--rop-m-h", "60"],
    );
    let log = dr.join("imu.csv");
    let head = std::fs::read_to_string(&log).unwrap();
    assert!(head.lines().next().unwrap().ends_with(",md"));
    let out = d.path().join("depth.csv");
    let o = ok(&[
        "survey",
        s(&log),
        "--every-m",
        "5",
        "--params",
        s(&dr.join("truth.json")),
        "--json",
        "--out",
        s(&out),
    ]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["stations"].as_u64().unwrap() >= 3, "{v}");
    let last = &v["last"];
    let dmd = last["md_m"].as_f64().unwrap() - 1000.0;
    let cal = &last["compensated"];
    let horiz = cal["north_m"]
        .as_f64()
        .unwrap()
        .hypot(cal["east_m"].as_f64().unwrap());
    assert!(
        horiz < dmd * 1f64.to_radians().sin(),
        "compensated drifts {horiz} m over {dmd} m"
    );
    assert!((cal["tvd_m"].as_f64().unwrap() - dmd).abs() < 0.01, "{cal}");
    assert!(
        last["raw_minus_compensated_m"].as_f64().unwrap() > 10.0 * horiz,
        "{v}"
    );
    // a log without depth: bad input
    let tt = simulate(d.path(), "turntable", 1, &[]);
    let o = run(&[
        "survey",
        s(&tt.join("imu.csv")),
        "--every-m",
        "5",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("measured-depth"));
}

/// The gyro columns of `src` times `f`, written to `dst`.
fn scale_gyro(src: &Path, dst: &Path, f: f64) {
    let text = std::fs::read_to_string(src).expect("read log");
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(line);
        } else {
            let v: Vec<String> = line
                .split(',')
                .enumerate()
                .map(|(c, x)| match c {
                    1..=3 => (x.parse::<f64>().expect("number") * f).to_string(),
                    _ => x.to_string(),
                })
                .collect();
            out.push_str(&v.join(","));
        }
        out.push('\n');
    }
    std::fs::write(dst, out).expect("write log");
}

#[test]
fn a_gyro_in_the_wrong_unit_is_refused_with_the_unit_to_give() {
    let d = tmp();
    // slow moves (peaks near 20 deg/s): in deg/s read as rad/s they stay within any
    // gyro's range, so only gravity can tell
    let hh = simulate(
        d.path(),
        "handheld",
        3,
        &["--poses", "12", "--move-min-s", "6", "--move-max-s", "8"],
    );
    // in deg/s, read as rad/s (the default)
    let in_deg = d.path().join("deg.csv");
    scale_gyro(&hh.join("imu.csv"), &in_deg, 1f64.to_degrees());
    // and the simulator's rad/s, declared deg/s
    let in_rad = hh.join("imu.csv");
    for (log, declared, unit) in [(&in_deg, "rad/s", "deg/s"), (&in_rad, "deg/s", "rad/s")] {
        let p = d.path().join("p.json");
        let o = run(&["calibrate", s(log), "--gyro-unit", declared, "--out", s(&p)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{unit}: {err}");
        assert!(err.contains(&format!("--gyro-unit {unit}")), "{err}");
        assert!(!p.exists(), "nothing written");
    }
}

#[test]
fn the_summary_counts_the_warnings_it_prints() {
    // the eq. 5 path adds its identifiability warning to the run's own (a turntable
    // determines 3 of 12); the pose path prints only the run's
    let d = tmp();
    for (scenario, extra) in [("turntable", &[][..]), ("handheld", &["--poses", "8"][..])] {
        let sim = simulate(d.path(), scenario, 3, extra);
        let out = d.path().join(format!("{scenario}.json"));
        let o = ok(&["calibrate", s(&sim.join("imu.csv")), "--out", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        let printed = err.lines().filter(|l| l.starts_with("warning: ")).count();
        let said = if err.contains(". No warning.") {
            0
        } else {
            let k = err.find(" warning(s) at the end").expect("a count");
            let head = &err[..k];
            head[head.rfind(' ').map_or(0, |i| i + 1)..]
                .parse::<usize>()
                .expect("a number")
        };
        assert_eq!(said, printed, "{scenario}:\n{err}");
    }
}

/// A log too short to determine anything (10 samples, no static pose) is refused with exit
/// 2 and a message in the user's terms; nothing is written. Before, it calibrated with
/// exit 0 ("J 0.0073 -> 0.0000 deg") and wrote the nominal model as a calibration.
#[test]
fn a_log_that_determines_nothing_is_refused() {
    let d = tmp();
    let log = write(d.path(), "ten.csv", &good_rows(10));
    let out = d.path().join("p.json");
    let o = run(&["calibrate", s(&log), "--out", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("determines none of the 12") && err.contains("nothing was written"),
        "{err}"
    );
    assert!(!err.contains("::"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_params_file_is_read_by_the_type_that_wrote_it() {
    // calibrate writes a versioned file; compensate reads it back strictly: a misspelt
    // field is refused with its line and column, and nothing is written
    let d = tmp();
    let sim = d.path().join("sim");
    let o = run(&["simulate", "multiaxis", "--out", s(&sim), "--seed", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = sim.join("imu.csv");
    let p = d.path().join("p.json");
    let o = run(&["calibrate", s(&log), "--out", s(&p)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("\"format_version\": 1"), "{text}");
    let out = d.path().join("c.csv");
    let o = run(&["compensate", s(&log), "--params", s(&p), "--out", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let typo = d.path().join("typo.json");
    std::fs::write(&typo, text.replacen("\"bias_deg_h\"", "\"bias_deg_hr\"", 1)).unwrap();
    let out2 = d.path().join("c2.csv");
    let o = run(&[
        "compensate",
        s(&log),
        "--params",
        s(&typo),
        "--out",
        s(&out2),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("typo.json: line ") && err.contains("unknown field `bias_deg_hr`"),
        "{err}"
    );
    assert!(!out2.exists());
    // a document without the version (a truth.json) is still a model
    let o = run(&[
        "compensate",
        s(&log),
        "--params",
        s(&sim.join("truth.json")),
        "--out",
        s(&out2),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
