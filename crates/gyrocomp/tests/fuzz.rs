//! Fuzzing what users feed the tool: random bytes and mutations of valid logs (byte
//! flips, truncation, columns added and removed, unicode, huge and tiny numbers, absurd
//! time steps, duplicated rows) and of valid params files, through what `objective`,
//! `calibrate --method lm` and `survey` run. Every case must end in a result whose
//! numbers are finite, or in a bad-input error: no panic, no NaN, no internal error.
//!
//! 10,000 log cases and 2,000 params cases, from a fixed seed (a failure prints the case
//! to reproduce it). The mutations are drawn serially from one ChaCha8 stream.

use gyrocomp::calibrate::{CalibOptions, Method, MethodKind, MethodSet};
use gyrocomp::error::Kind;
use gyrocomp::imu::{read_csv_str, ImuLog, ReadOptions};
use gyrocomp::model::ErrorModel;
use gyrocomp::objective::{Objective, ObjectiveOptions};
use gyrocomp::survey::{survey, SurveyOptions};
use gyrocomp::workflow::{calibrate_logs, PipelineOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const LOG_CASES: usize = 10_000;
const PARAMS_CASES: usize = 2_000;

fn base_log(n: usize, rng: &mut ChaCha8Rng) -> String {
    let mut s = String::from("t,gx,gy,gz,ax,ay,az\n");
    let w: f64 = rng.gen_range(0.0..0.5);
    for k in 0..n {
        let t = k as f64 * 0.01;
        s.push_str(&format!(
            "{t},{},{},{},{},{},{}\n",
            0.01 * (k as f64 * 0.1).sin(),
            -0.002,
            w * (k as f64 * 0.05).cos(),
            0.01,
            -0.02,
            -9.80665
        ));
    }
    s
}

const ODD: &[&str] = &[
    "1e200",
    "-1e200",
    "1e300",
    "1e-300",
    "0",
    "-0",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e9",
    "12345678901234567890",
    "0.0000001",
    "-5",
    "3.4e38",
    "",
    "  ",
    "abc",
    "ü",
    "\"x\"",
    "1e308",
    "-1e308",
    "4.9e-324",
    "0x10",
    "1_000",
    "١٢",
];

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let n = lines.len();
    match rng.gen_range(0..10) {
        0 => {
            // one cell
            let i = rng.gen_range(1..n.max(2));
            if let Some(l) = lines.get_mut(i) {
                let mut c: Vec<String> = l.split(',').map(String::from).collect();
                let j = rng.gen_range(0..c.len());
                c[j] = ODD[rng.gen_range(0..ODD.len())].to_string();
                *l = c.join(",");
            }
        }
        1 => {
            // byte flips
            let mut b = text.as_bytes().to_vec();
            for _ in 0..rng.gen_range(1..6) {
                if !b.is_empty() {
                    let k = rng.gen_range(0..b.len());
                    b[k] = rng.gen();
                }
            }
            return String::from_utf8_lossy(&b).into_owned();
        }
        2 => {
            // truncation
            let k = rng.gen_range(0..text.len().max(1));
            return text.chars().take(k).collect();
        }
        3 => {
            // a column added
            for l in &mut lines {
                l.push_str(",7");
            }
        }
        4 => {
            // a column removed
            let j = rng.gen_range(0..7);
            for l in &mut lines {
                let c: Vec<&str> = l.split(',').collect();
                *l = c
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != j)
                    .map(|(_, v)| *v)
                    .collect::<Vec<_>>()
                    .join(",");
            }
        }
        5 => {
            // the time scaled (absurd steps)
            let f = [1e-9, 1e-6, 1e-3, 1e3, 1e9, 1e300][rng.gen_range(0..6)];
            for l in lines.iter_mut().skip(1) {
                let mut c: Vec<String> = l.split(',').map(String::from).collect();
                if let Ok(t) = c[0].parse::<f64>() {
                    c[0] = format!("{:e}", t * f);
                }
                *l = c.join(",");
            }
        }
        6 => {
            // a row duplicated
            let i = rng.gen_range(1..n.max(2)).min(n - 1);
            let r = lines[i].clone();
            lines.insert(i, r);
        }
        7 => {
            // unicode and blank lines
            let i = rng.gen_range(0..n);
            lines.insert(
                i,
                ["", "ü,ß,∂", "\u{feff}", " , , "][rng.gen_range(0..4)].to_string(),
            );
        }
        8 => {
            // random bytes
            let len = rng.gen_range(0..400);
            let b: Vec<u8> = (0..len).map(|_| rng.gen()).collect();
            return String::from_utf8_lossy(&b).into_owned();
        }
        _ => {
            // several cells
            for _ in 0..rng.gen_range(2..6) {
                let i = rng.gen_range(1..n.max(2)).min(n - 1);
                let mut c: Vec<String> = lines[i].split(',').map(String::from).collect();
                let j = rng.gen_range(0..c.len());
                c[j] = ODD[rng.gen_range(0..ODD.len())].to_string();
                lines[i] = c.join(",");
            }
        }
    }
    lines.join("\n") + "\n"
}

/// Everything the commands compute on a log that was read: finite, or bad input.
fn exercise(log: &ImuLog, case: usize, lm: bool) {
    let what = |e: &gyrocomp::Error| format!("case {case}: {e}");
    match Objective::new(log, &ObjectiveOptions::default()) {
        Ok(obj) => {
            let j = obj.eval(&ErrorModel::nominal().to_q());
            assert!(j.is_finite(), "case {case}: J = {j}");
        }
        Err(e) => {
            let e: gyrocomp::Error = e.into();
            assert_ne!(e.kind(), Kind::Internal, "{}", what(&e));
        }
    }
    let st = survey(log, &ErrorModel::nominal(), &SurveyOptions::default());
    for s in &st {
        assert!(
            s.inc_gyro_deg.is_finite() && s.inc_accel_deg.is_finite(),
            "case {case}: survey NaN"
        );
    }
    if lm {
        let o = PipelineOptions {
            calib: CalibOptions {
                method: MethodSet::default().method(MethodKind::Lm),
                ..CalibOptions::default()
            },
            ..PipelineOptions::default()
        };
        assert!(matches!(o.calib.method, Method::Lm(_)));
        match calibrate_logs(std::slice::from_ref(log), &o) {
            Ok(r) => {
                assert!(
                    r.calibration.model.is_finite(),
                    "case {case}: model not finite"
                );
                assert!(
                    r.calibration.objective.is_finite(),
                    "case {case}: J not finite"
                );
            }
            Err(e) => assert_ne!(e.kind(), Kind::Internal, "{}", what(&e)),
        }
    }
}

#[test]
fn mutated_logs_give_finite_numbers_or_bad_input() {
    let mut rng = ChaCha8Rng::seed_from_u64(20261215);
    let (mut read, mut refused) = (0, 0);
    for case in 0..LOG_CASES {
        let n = [10, 12, 30, 60, 200][rng.gen_range(0..5)];
        let base = base_log(n, &mut rng);
        let text = mutate(&base, &mut rng);
        match read_csv_str(&text, "fuzz.csv", &ReadOptions::default()) {
            Ok(log) => {
                read += 1;
                // LM on every tenth readable log keeps the suite quick
                exercise(&log, case, case % 10 == 0);
            }
            Err(e) => {
                refused += 1;
                let msg = e.to_string();
                assert!(
                    msg.contains("fuzz.csv"),
                    "case {case}: the message names the file: {msg}"
                );
                let e: gyrocomp::Error = e.into();
                assert_ne!(e.kind(), Kind::Internal, "case {case}: {msg}");
            }
        }
    }
    // both kinds occur (the mutations are neither all harmless nor all fatal)
    assert!(
        read > 1000 && refused > 1000,
        "read {read}, refused {refused}"
    );
}

#[test]
fn mutated_params_files_give_a_plausible_model_or_bad_input() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let log = read_csv_str(&base_log(200, &mut rng), "ok.csv", &ReadOptions::default()).unwrap();
    let obj = Objective::new(&log, &ObjectiveOptions::default()).unwrap();
    let good = ErrorModel::from_q(&[
        1.01, 0.002, -0.001, 0.0, 0.99, 0.003, 0.001, -0.002, 1.0, 0.001, -0.002, 0.0005,
    ]);
    let text = serde_json::to_string(&good.to_json()).unwrap();
    let odd = [
        "1e300", "-1e300", "0", "1e-300", "NaN", "\"x\"", "null", "[]", "{}", "[1,2]", "1e9", "-1",
    ];
    let mut accepted = 0;
    for case in 0..PARAMS_CASES {
        let mut t = text.clone();
        match rng.gen_range(0..3) {
            0 => {
                // replace one number
                let nums: Vec<(usize, usize)> = number_spans(&t);
                if let Some(&(a, b)) = nums.get(rng.gen_range(0..nums.len().max(1))) {
                    t.replace_range(a..b, odd[rng.gen_range(0..odd.len())]);
                }
            }
            1 => {
                let mut b = t.into_bytes();
                for _ in 0..rng.gen_range(1..4) {
                    let k = rng.gen_range(0..b.len());
                    b[k] = rng.gen();
                }
                t = String::from_utf8_lossy(&b).into_owned();
            }
            _ => {
                let k = rng.gen_range(0..t.len());
                t.truncate(k);
            }
        }
        if let Ok(m) = ErrorModel::from_json_str(&t) {
            accepted += 1;
            let j = obj.eval(&m.to_q());
            assert!(j.is_finite(), "case {case}: J = {j} for {t}");
            let mut gyro = log.gyro.clone();
            m.compensate_all(&mut gyro, &log.accel);
            assert!(
                gyro.iter().flatten().all(|v| v.is_finite()),
                "case {case}: {t}"
            );
        }
    }
    assert!(accepted > 50, "accepted {accepted}");
}

/// Byte ranges of the JSON numbers in `t`.
fn number_spans(t: &str) -> Vec<(usize, usize)> {
    let b = t.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'-' || b[i].is_ascii_digit() {
            let a = i;
            while i < b.len() && (b[i].is_ascii_digit() || b"-+.eE".contains(&b[i])) {
                i += 1;
            }
            out.push((a, i));
        } else {
            i += 1;
        }
    }
    out
}

/// CRLF line ends on some lines, a quoted cell, a line end at the very end or not.
fn line_ends(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut out = String::new();
    for l in text.lines() {
        out.push_str(l);
        match rng.gen_range(0..12) {
            0 => out.push_str("\r\n"),
            1 => out.push('\r'),
            2 => out.push_str(" \t\n"),
            3 => out.push_str(",\"1\"\n"),
            _ => out.push('\n'),
        }
    }
    if rng.gen_bool(0.3) {
        out.pop();
    }
    out
}

#[test]
fn the_streaming_reader_and_the_csv_crate_agree() {
    // the same log, or the same error message, for every mutated file, read in blocks of
    // random size (lines straddle blocks) and in the default block
    use gyrocomp::imu::{read_csv_str_by_csv_crate, read_csv_str_in_blocks};
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let opts = ReadOptions::default();
    let (mut same_ok, mut same_err) = (0, 0);
    for case in 0..LOG_CASES {
        let n = [10, 12, 30][rng.gen_range(0..3)];
        let base = base_log(n, &mut rng);
        let mut text = mutate(&base, &mut rng);
        if rng.gen_bool(0.3) {
            text = line_ends(&text, &mut rng);
        }
        let block = [1, 2, 3, 7, 64, 1 << 20][rng.gen_range(0..6)];
        // a header without a comma makes a whitespace-separated file, which only the
        // streaming path reads (the csv crate splits at commas): nothing to compare
        let first = text.lines().find(|l| !l.trim().is_empty());
        if first.is_some_and(|l| !l.contains(',')) {
            continue;
        }
        let fast = read_csv_str_in_blocks(&text, "f.csv", &opts, block);
        let slow = read_csv_str_by_csv_crate(&text, "f.csv", &opts);
        match (fast, slow) {
            (Ok(a), Ok(b)) => {
                assert!(
                    a == b,
                    "case {case} (block {block}): the logs differ\n{text:?}"
                );
                same_ok += 1;
            }
            (Err(a), Err(b)) => {
                assert_eq!(
                    a.to_string(),
                    b.to_string(),
                    "case {case} (block {block}): {text:?}"
                );
                same_err += 1;
            }
            (a, b) => panic!(
                "case {case} (block {block}): streaming {:?} vs csv crate {:?}\n{text:?}",
                a.map(|l| l.len()),
                b.map(|l| l.len())
            ),
        }
    }
    assert!(same_ok > 1000 && same_err > 1000, "{same_ok} {same_err}");
}

/// The parallel reader (pieces of each block read beside each other, [`gyrocomp::imu`]'s
/// streaming path) gives the log or the error of the serial one (a pool of one thread)
/// and of the `csv` crate, on logs long enough to be shared out (1-2.6 MB: 2-20 pieces
/// of a block), each mutated up to three times anywhere (or not at all) (a bad cell, time running
/// back, a field more or less, a quote, line ends), read on pools of 2, 3 and 8 threads
/// in blocks of 300 KiB and 1 MiB.
#[test]
fn the_parallel_reader_reads_what_the_serial_one_reads() {
    use gyrocomp::imu::{read_csv_str_by_csv_crate, read_csv_str_in_blocks};
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
    };
    let (one, pools) = (pool(1), [pool(2), pool(3), pool(8)]);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let opts = ReadOptions::default();
    let (mut same_ok, mut same_err) = (0, 0);
    for case in 0..120 {
        let n = rng.gen_range(16_000..40_000);
        let mut text = base_log(n, &mut rng);
        for _ in 0..[0, 0, 1, 2, 3][rng.gen_range(0..5)] {
            text = mutate(&text, &mut rng);
        }
        if rng.gen_bool(0.2) {
            text = line_ends(&text, &mut rng);
        }
        let block = [300 << 10, 1 << 20][rng.gen_range(0..2)];
        let serial = one.install(|| read_csv_str_in_blocks(&text, "f.csv", &opts, block));
        let parallel =
            pools[case % 3].install(|| read_csv_str_in_blocks(&text, "f.csv", &opts, block));
        let show = |r: &Result<ImuLog, gyrocomp::imu::ImuError>| match r {
            Ok(l) => format!("{} samples", l.len()),
            Err(e) => e.to_string(),
        };
        match (&parallel, &serial) {
            (Ok(a), Ok(b)) => {
                assert!(a == b, "case {case}: the logs differ");
                same_ok += 1;
            }
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string(), "case {case}");
                same_err += 1;
            }
            _ => panic!(
                "case {case}: parallel {} vs serial {}",
                show(&parallel),
                show(&serial)
            ),
        }
        let first = text.lines().find(|l| !l.trim().is_empty());
        if first.is_some_and(|l| l.contains(',')) {
            let csv = read_csv_str_by_csv_crate(&text, "f.csv", &opts);
            assert_eq!(
                show(&parallel),
                show(&csv),
                "case {case}: against the csv crate"
            );
        }
    }
    assert!(same_ok > 30 && same_err > 30, "{same_ok} {same_err}");
}
