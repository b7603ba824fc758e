//! Logs of any length: `compensate` and `survey` stream a log longer than
//! `workflow::stream::WHOLE_LIMIT` samples in two passes. What a user relies on: the
//! streamed result is the whole-log result (the same compensated samples to the bit, the
//! same stations, times on the fitted clock to a fraction of the jitter), and bad rows
//! far into the file are still errors with their line and column, with nothing written.

use gyrocomp::imu::{read_csv, ImuLog, ReadOptions};
use gyrocomp::model::ErrorModel;
use gyrocomp::session::AccelModel;
use gyrocomp::survey::{survey, SurveyOptions};
use gyrocomp::workflow::apply::{apply_calibration, Applied, ApplyOptions};
use gyrocomp::workflow::stream::WHOLE_LIMIT;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrocomp"))
}

/// splitmix64 uniforms and Box-Muller normals.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A 100 Hz log of `n` samples on a jittered host clock (0-4 ms late) with three drops
/// (one just past the first 2^18 samples): 30 s at rest, then 15 s turning about the
/// vertical at 30 deg/s, over and over.
fn jittered_csv(n: usize) -> String {
    let mut rng = Rng(11);
    let drops = [50_000usize, WHOLE_LIMIT + 5, 290_000];
    let mut s = String::with_capacity(n * 130);
    s.push_str("t,gx,gy,gz,ax,ay,az\n");
    let mut num = 0u64;
    for k in 0..n {
        if drops.contains(&k) {
            num += 2;
        }
        let t = 0.01 * num as f64 + 0.004 * rng.uniform();
        let turning = (num / 100) % 45 >= 30;
        let wz = if turning { 30f64.to_radians() } else { 0.0 };
        let g = [
            0.002 + 1e-3 * rng.normal(),
            -0.001 + 1e-3 * rng.normal(),
            wz + 0.003 + 1e-3 * rng.normal(),
        ];
        let a = [
            0.05 + 0.01 * rng.normal(),
            -0.03 + 0.01 * rng.normal(),
            -9.81 + 0.01 * rng.normal(),
        ];
        let _ = writeln!(
            s,
            "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            g[0], g[1], g[2], a[0], a[1], a[2]
        );
        num += 1;
    }
    s
}

/// A params file with a full P, a bias and an accelerometer block.
fn params(dir: &Path) -> (std::path::PathBuf, ErrorModel, AccelModel) {
    let q = [
        1.01, 0.002, -0.001, 0.0015, 0.99, 0.003, -0.002, 0.001, 1.02, 0.002, -0.001, 0.003,
    ];
    let model = ErrorModel::from_q(&q);
    let accel = AccelModel::new(
        [0.001, -0.002, 0.0005],
        [1.01, 0.99, 1.002],
        [0.05, -0.03, 0.01],
    )
    .expect("a valid accelerometer model");
    let mut doc = serde_json::to_value(model.to_json()).expect("model json");
    doc["accel"] = serde_json::to_value(&accel).expect("accel json");
    let p = dir.join("params.json");
    std::fs::write(&p, serde_json::to_string_pretty(&doc).expect("json")).expect("write params");
    (p, model, accel)
}

/// `gyrocomp CMD LOG --params P --out OUT`.
fn apply_cmd(cmd: &str, log: &Path, params: &Path, out: &Path) -> std::process::Output {
    bin()
        .arg(cmd)
        .arg(log)
        .arg("--params")
        .arg(params)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run gyrocomp")
}

/// The whole-log path through the library: the log applied (clock, accel block) and its
/// compensated copy.
fn whole_path(log: &Path, model: &ErrorModel, accel: &AccelModel) -> (Applied, ImuLog) {
    let raw = read_csv(log, &ReadOptions::default()).expect("read whole");
    let ap = apply_calibration(&raw, model, Some(accel), &ApplyOptions::default()).expect("apply");
    let mut whole = ap.log.clone();
    let ImuLog { gyro, accel: f, .. } = &mut whole;
    ap.model.compensate_all(gyro, f);
    (ap, whole)
}

/// The byte offset where (1-based) line `line` of `text` starts.
fn line_start(text: &str, line: usize) -> usize {
    text.match_indices('\n')
        .nth(line - 2)
        .map(|(i, _)| i + 1)
        .expect("line")
}

#[test]
fn a_long_jittered_log_streams_to_the_whole_logs_result() {
    let dir = tempfile::tempdir().expect("tempdir");
    let n = 300_000;
    assert!(n > WHOLE_LIMIT, "the log must be long enough to stream");
    let log_path = dir.path().join("long.csv");
    std::fs::write(&log_path, jittered_csv(n)).expect("write log");
    let (p, model, accel) = params(dir.path());
    let out = dir.path().join("comp.csv");
    let o = apply_cmd("compensate", &log_path, &p, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // the three drops are found, the jittered times replaced by the fit
    assert_eq!(
        err.matches("sample(s) missing after sample").count(),
        3,
        "{err}"
    );
    assert!(err.contains("replaced by the fit"), "{err}");

    // the whole-log path, through the library
    let (ap, whole) = whole_path(&log_path, &model, &accel);
    let streamed = read_csv(&out, &ReadOptions::default()).expect("read output");
    assert_eq!(streamed.len(), n);
    assert_eq!(streamed.gyro, whole.gyro, "compensated gyro differs");
    assert_eq!(
        streamed.accel, whole.accel,
        "calibrated accelerometer differs"
    );
    // one fitted clock against the other: within 1 % of the 1.2 ms jitter
    let dt = streamed
        .t
        .iter()
        .zip(&whole.t)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dt < 1.2e-5, "fitted times differ by {dt} s");

    // survey: the same stations, the same quasi-static verdicts
    let sv = dir.path().join("survey.csv");
    let o = apply_cmd("survey", &log_path, &p, &sv);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let expected = survey(&ap.log, &ap.model, &SurveyOptions::default());
    let text = std::fs::read_to_string(&sv).expect("survey csv");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), expected.len());
    let at_rest = expected.iter().filter(|s| s.quasi_static).count();
    assert!(
        at_rest > 10 && at_rest < expected.len(),
        "{at_rest} of {}",
        expected.len()
    );
    for (r, e) in rows.iter().zip(&expected) {
        assert!((r[0] - e.t_s).abs() < 1e-4, "{} vs {}", r[0], e.t_s);
        assert_eq!(r[1], e.inc_accel_deg);
        assert!(
            (r[2] - e.inc_gyro_deg).abs() < 1e-6,
            "{} vs {}",
            r[2],
            e.inc_gyro_deg
        );
        assert_eq!(r[4] == 1.0, e.quasi_static, "station at {} s", e.t_s);
    }
}

#[test]
fn a_bad_row_past_the_first_chunk_is_an_error_with_its_line_and_nothing_is_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut text = jittered_csv(WHOLE_LIMIT + 20_000);
    // line 270 001 (the header is line 1): its gyro x is not a number
    let start = line_start(&text, 270_001);
    let comma = start + text[start..].find(',').expect("comma");
    text.insert(comma + 1, 'x');
    let log_path = dir.path().join("bad.csv");
    std::fs::write(&log_path, text).expect("write");
    let (p, _, _) = params(dir.path());
    for cmd in ["compensate", "survey"] {
        let out = dir.path().join(format!("{cmd}.csv"));
        let o = apply_cmd(cmd, &log_path, &p, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("line 270001") && err.contains("gx"),
            "{cmd}: {err}"
        );
        assert!(!out.exists(), "{cmd} wrote {}", out.display());
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(left.is_empty(), "{cmd} left {left:?}");
    }
}

#[test]
fn a_quoted_cell_past_the_first_chunk_falls_back_to_the_csv_reader() {
    let dir = tempfile::tempdir().expect("tempdir");
    let n = WHOLE_LIMIT + 10_000;
    let mut text = jittered_csv(n);
    // line 265 001: its gyro z quoted, as a spreadsheet writes it
    let start = line_start(&text, 265_001);
    let end = start + text[start..].find('\n').expect("end");
    let mut cells: Vec<String> = text[start..end].split(',').map(str::to_string).collect();
    cells[3] = format!("\"{}\"", cells[3]);
    text.replace_range(start..end, &cells.join(","));
    let log_path = dir.path().join("quoted.csv");
    std::fs::write(&log_path, text).expect("write");
    let (p, model, accel) = params(dir.path());
    let out = dir.path().join("comp.csv");
    let o = apply_cmd("compensate", &log_path, &p, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, whole) = whole_path(&log_path, &model, &accel);
    let streamed = read_csv(&out, &ReadOptions::default()).expect("read output");
    assert_eq!(streamed.len(), n);
    assert_eq!(streamed.gyro, whole.gyro);
}

/// A params file's gyro timing is applied to a long log too: `compensate` streamed gives
/// the whole-log path's compensated gyro (re-timed, the same lag) to 1e-9 deg/s (the
/// whole path's lag comes from the median step of its times, the streamed one's from the
/// clock's fitted period), says so in a note, and no longer warns.
#[test]
fn a_long_logs_gyro_is_retimed_as_the_whole_logs() {
    use gyrocomp::imu::{GyroLag, GyroTiming};
    let dir = tempfile::tempdir().expect("tempdir");
    let n = WHOLE_LIMIT + 30_000;
    let log_path = dir.path().join("long.csv");
    std::fs::write(&log_path, jittered_csv(n)).expect("write log");
    let (p, model, accel) = params(dir.path());
    let timing = GyroLag {
        convention: GyroTiming::Trailing,
        delay_s: 0.002,
    };
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).expect("params")).expect("json");
    doc["gyro_timing"] = serde_json::to_value(timing).expect("timing json");
    std::fs::write(&p, doc.to_string()).expect("write params");
    let out = dir.path().join("comp.csv");
    let o = apply_cmd("compensate", &log_path, &p, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("the gyro re-timed by"), "{err}");
    assert!(!err.contains("not applied"), "{err}");

    let raw = read_csv(&log_path, &ReadOptions::default()).expect("read whole");
    let opts = ApplyOptions {
        timing,
        ..ApplyOptions::default()
    };
    let ap = apply_calibration(&raw, &model, Some(&accel), &opts).expect("apply");
    let mut whole = ap.log.clone();
    let ImuLog { gyro, accel: f, .. } = &mut whole;
    ap.model.compensate_all(gyro, f);
    let streamed = read_csv(&out, &ReadOptions::default()).expect("read output");
    assert_eq!(streamed.len(), n);
    let worst = streamed
        .gyro
        .iter()
        .zip(&whole.gyro)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-9f64.to_radians(),
        "re-timed gyro differs by {worst} rad/s"
    );
    // and the timing did something: the untimed output differs
    let (_, untimed) = whole_path(&log_path, &model, &accel);
    assert_ne!(streamed.gyro, untimed.gyro);
}
