//! Tests of reading and writing logs (the reader's contract: aliases, units, time
//! sources, every bad input with its file, line and column, round trips).

use super::columns::{classify, role_aliases, Role, ALL_ROLES};
use super::*;
use std::fmt::Write as _;
use std::path::Path;

const SESSION: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/imucal_ferraris/session.csv"
);

fn opts() -> ReadOptions {
    ReadOptions::default()
}

/// A valid canonical log as text: `n` rows at 100 Hz, level and static-ish, each number
/// written as the shortest round trip.
fn good_text(n: usize) -> String {
    rows_text(n, None)
}

/// [`good_text`]'s rows with every number written with `decimals` decimals (a fixed-point
/// writer's `%.6f`), or as the shortest round trip (`None`).
fn rows_text(n: usize, decimals: Option<usize>) -> String {
    let mut s = String::from("t,gx,gy,gz,ax,ay,az\n");
    for k in 0..n {
        let t = k as f64 / 100.0;
        let row = [
            t,
            0.01 * (k as f64).sin(),
            -0.002,
            2.5,
            0.01,
            -0.02,
            -9.80665,
        ];
        let cells: Vec<String> = row
            .iter()
            .map(|v| match decimals {
                Some(d) => format!("{v:.d$}"),
                None => format!("{v}"),
            })
            .collect();
        let _ = writeln!(s, "{}", cells.join(","));
    }
    s
}

/// `good_text(20)` with line `line` (1-based, header = 1) replaced.
fn with_line(line: usize, replacement: &str) -> String {
    let text = good_text(20);
    let mut lines: Vec<&str> = text.lines().collect();
    lines[line - 1] = replacement;
    lines.join("\n") + "\n"
}

fn read(text: &str) -> Result<ImuLog, ImuError> {
    read_csv_str(text, "test.csv", &opts())
}

fn sample_log(n: usize, mag: bool, temp: bool) -> ImuLog {
    let tricky = [0.0, -0.0, 1e-7, 1.0 / 3.0, -2.5e-300, 5e-324, 0.1 + 0.2];
    let mut log = ImuLog::default();
    for k in 0..n {
        let x = tricky[k % tricky.len()];
        log.t.push(1e-3 + k as f64 / 102.4);
        log.gyro.push([
            x,
            -1.234_567_890_123_456_7 * (k as f64).cos(),
            1e-9 * k as f64,
        ]);
        log.accel
            .push([x, 0.1 * (k as f64).sin(), -G0 + 1e-12 * k as f64]);
    }
    if mag {
        log.mag = Some(
            (0..n)
                .map(|k| [1e300, -4.7e-5 * k as f64, tricky[k % tricky.len()]])
                .collect(),
        );
    }
    if temp {
        log.temp_c = Some(
            (0..n)
                .map(|k| 25.123_456_789_012_345 + k as f64 * 1e-3)
                .collect(),
        );
    }
    log
}

fn bits3(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
    v.iter().map(|a| a.map(f64::to_bits)).collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn round_trip_is_bit_exact() {
    for (mag, temp) in [(false, false), (true, false), (false, true), (true, true)] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("imu.csv");
        let log = sample_log(50, mag, temp);
        write_csv(&path, &log).unwrap();
        let back = read_csv(&path, &opts()).unwrap();
        assert_eq!(bits(&back.t), bits(&log.t));
        assert_eq!(bits3(&back.gyro), bits3(&log.gyro));
        assert_eq!(bits3(&back.accel), bits3(&log.accel));
        assert_eq!(back.mag.is_some(), mag);
        assert_eq!(back.temp_c.is_some(), temp);
        if let (Some(a), Some(b)) = (&back.mag, &log.mag) {
            assert_eq!(bits3(a), bits3(b));
        }
        if let (Some(a), Some(b)) = (&back.temp_c, &log.temp_c) {
            assert_eq!(bits(a), bits(b));
        }
        assert_eq!(back.source.as_deref(), Some(path.as_path()));
        let header = std::fs::read_to_string(&path).unwrap();
        let header = header.lines().next().unwrap().to_string();
        let mut want = String::from("t,gx,gy,gz,ax,ay,az");
        if mag {
            want.push_str(",mx,my,mz");
        }
        if temp {
            want.push_str(",temp_c");
        }
        assert_eq!(header, want);
        // Only the target is in the folder: no temporary file left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("imu.csv")]);
    }
}

#[test]
fn valid_100_sample_log_is_accepted() {
    let log = read(&good_text(100)).unwrap();
    assert_eq!(log.len(), 100);
    assert_eq!(log.t[99], 0.99);
    assert_eq!(log.gyro[5][2], 2.5);
    assert_eq!(log.accel[0], [0.01, -0.02, -9.80665]);
    assert!(log.mag.is_none() && log.temp_c.is_none());
    assert_eq!(log.source.as_deref(), Some(Path::new("test.csv")));
}

#[test]
fn minimum_sample_count_is_accepted() {
    assert_eq!(read(&good_text(MIN_SAMPLES)).unwrap().len(), MIN_SAMPLES);
    let e = read(&good_text(MIN_SAMPLES - 1)).unwrap_err();
    assert!(matches!(e, ImuError::TooFewSamples { found, .. } if found == MIN_SAMPLES - 1));
}

#[test]
fn real_session_loads() {
    let o = ReadOptions {
        gyro_unit: GyroUnit::DegPerS,
        accel_unit: AccelUnit::MPerS2,
        rate_hz: Some(102.4),
        ..Default::default()
    };
    let log = read_csv(Path::new(SESSION), &o).unwrap();
    assert_eq!(log.len(), 10376);
    assert_eq!(log.duration(), 10375.0 / 102.4);
    assert!((log.duration() - 101.318_359_375).abs() < 1e-9);
    assert_eq!(log.t[0], 0.0);
    assert_eq!(log.gyro[0][0], (-0.6103515625f64).to_radians());
    assert_eq!(log.gyro[0][1], (-0.30517578125f64).to_radians());
    assert_eq!(
        log.accel[0],
        [10.332114257812501, -0.5795947265625, 0.51732421875]
    );
    assert!((log.rate_hz() - 102.4).abs() < 1e-9);
    assert!(log.mag.is_none() && log.temp_c.is_none());
}

#[test]
fn real_session_without_flags_fails_clearly() {
    // n_samples is an index: the rate is required.
    let e = read_csv(Path::new(SESSION), &opts()).unwrap_err();
    assert!(matches!(e, ImuError::RateRequired { .. }), "{e}");
    assert!(e.to_string().contains("n_samples"), "{e}");
    // deg/s read as rad/s.
    let o = ReadOptions {
        rate_hz: Some(102.4),
        ..opts()
    };
    let e = read_csv(Path::new(SESSION), &o).unwrap_err();
    assert!(matches!(e, ImuError::GyroOutOfRange { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("option `gyro_unit=deg/s`"), "{msg}");
    assert!(msg.contains("session.csv"), "{msg}");
    assert!(msg.contains("line "), "{msg}");
}

#[test]
fn aliases_and_unit_flags() {
    let mut s = String::from(
        " Time (s) , GYR_X ,gyro_y,Wz,acc_x,Accel_Y,f_z, magn_x,mag_y,MZ, Temperature , junk\n",
    );
    for k in 0..12 {
        let _ = writeln!(
            s,
            " {} ,90, -180 ,0.5,0, 0 ,-1 ,20,-3,40, 21.5 , hello",
            0.5 + k as f64 * 0.25
        );
    }
    let o = ReadOptions {
        gyro_unit: GyroUnit::DegPerS,
        accel_unit: AccelUnit::G,
        rate_hz: None,
        ..Default::default()
    };
    let log = read_csv_str(&s, "x", &o).unwrap();
    assert_eq!(log.len(), 12);
    assert_eq!(log.t[0], 0.5);
    assert_eq!(log.t[11], 3.25);
    assert_eq!(
        log.gyro[3],
        [
            90f64.to_radians(),
            (-180f64).to_radians(),
            0.5f64.to_radians()
        ]
    );
    assert_eq!(log.accel[0], [0.0, 0.0, -G0]);
    assert_eq!(log.mag.as_ref().unwrap()[0], [20.0, -3.0, 40.0]);
    assert_eq!(log.temp_c.as_ref().unwrap()[0], 21.5);

    // Every documented alias form is recognised.
    for (h, role) in [
        ("t", Role::Time),
        ("time", Role::Time),
        ("timestamp", Role::Time),
        ("time_s", Role::Time),
        ("t_s", Role::Time),
        ("Time [ms]", Role::Time),
        ("n_samples", Role::Index),
        ("sample", Role::Index),
        ("index", Role::Index),
        ("sample_index", Role::Index),
        ("gx", Role::Gyro(0)),
        ("gyr_y", Role::Gyro(1)),
        ("gyro_z", Role::Gyro(2)),
        ("wx", Role::Gyro(0)),
        ("omega_y", Role::Gyro(1)),
        ("gyr_x_rad_s", Role::Gyro(0)),
        ("Gyro X (deg/s)", Role::Gyro(0)),
        ("ax", Role::Accel(0)),
        ("acc_y", Role::Accel(1)),
        ("accel_z", Role::Accel(2)),
        ("f_x", Role::Accel(0)),
        ("acc_x [m/s^2]", Role::Accel(0)),
        ("acc_x_g", Role::Accel(0)),
        ("mx", Role::Mag(0)),
        ("mag_y", Role::Mag(1)),
        ("magn_z", Role::Mag(2)),
        ("mag_x_uT", Role::Mag(0)),
        ("temp_c", Role::Temp),
        ("temp", Role::Temp),
        ("temperature", Role::Temp),
        ("Temp (°C)", Role::Temp),
    ] {
        assert_eq!(classify(h).map(|c| c.0), Some(role), "{h}");
    }
    for h in ["", "foo", "gyro", "gx2", "accel_w", "t_c", "status"] {
        assert!(classify(h).is_none(), "{h}");
    }
    // No alias belongs to two roles.
    for r1 in ALL_ROLES {
        for r2 in ALL_ROLES {
            if r1 != r2 {
                for b in role_aliases(r1).0 {
                    assert_ne!(classify(&b).map(|c| c.0), Some(r2), "{b}");
                }
            }
        }
    }
}

#[test]
fn unit_suffixes_in_names() {
    let mut s =
        String::from("time_ms,gyr_x_deg_s,gyr_y_dps,gyr_z_rad_s,acc_x_g,acc_y_mg,acc_z_m_s2\n");
    for k in 0..10 {
        let _ = writeln!(s, "{},180,-90,1,0,1000,-9.8", 10 * k);
    }
    let log = read(&s).unwrap();
    assert_eq!(log.t[3], 0.03);
    assert_eq!(
        log.gyro[0],
        [180f64.to_radians(), (-90f64).to_radians(), 1.0]
    );
    assert_eq!(log.accel[0][1], G0);
    assert_eq!(log.accel[0][2], -9.8);
    // The name's unit wins over the default option; an explicit contrary option is an
    // error.
    let o = ReadOptions {
        gyro_unit: GyroUnit::DegPerS,
        ..opts()
    };
    let e = read_csv_str(&s, "u.csv", &o).unwrap_err();
    assert!(matches!(e, ImuError::UnitConflict { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("gyr_z_rad_s") && msg.contains("option `gyro_unit=deg/s`"),
        "{msg}"
    );
}

#[test]
fn time_sources() {
    // Index column with a rate: t = index / rate (gaps kept).
    let mut s = String::from("sample,gx,gy,gz,ax,ay,az\n");
    for k in [0, 1, 2, 4, 5, 6, 7, 8, 9, 10] {
        let _ = writeln!(s, "{k},0,0,0,0,0,9.8");
    }
    let o = ReadOptions {
        rate_hz: Some(50.0),
        ..opts()
    };
    let log = read_csv_str(&s, "i", &o).unwrap();
    assert_eq!(log.t[3], 4.0 / 50.0);
    // No time column: t = row / rate.
    let s2: String = s
        .lines()
        .map(|l| format!("{}\n", l.split_once(',').unwrap().1))
        .collect();
    assert!(s2.starts_with("gx,"));
    let log = read_csv_str(&s2, "r", &o).unwrap();
    assert_eq!(log.t[3], 3.0 / 50.0);
    let e = read_csv_str(&s2, "r.csv", &opts()).unwrap_err();
    assert!(matches!(e, ImuError::RateRequired { .. }), "{e}");
    assert!(e.to_string().contains("r.csv") && e.to_string().contains("option `rate_hz`"));
    // A seconds column with a rate: one of the two is wrong.
    let e = read_csv_str(&good_text(20), "s.csv", &o).unwrap_err();
    assert!(matches!(e, ImuError::RateConflict { .. }), "{e}");
    assert!(
        e.to_string().contains("s.csv") && e.to_string().contains("`t`"),
        "{e}"
    );
    // Seconds column and index column without a rate: the seconds are used.
    let s4 = "n_samples,t,gx,gy,gz,ax,ay,az\n".to_string()
        + &(0..10)
            .map(|k| format!("{k},{},0,0,0,0,0,9.8\n", 2.0 * k as f64))
            .collect::<String>();
    assert_eq!(read(&s4).unwrap().t[9], 18.0);
}

#[test]
fn overflow_after_conversion_is_not_finite() {
    let o = ReadOptions {
        accel_unit: AccelUnit::G,
        ..opts()
    };
    let text = with_line(4, "0.02,0,0,0,1e308,0,-1").replace("-9.80665", "-1");
    let e = read_csv_str(&text, "test.csv", &o).unwrap_err();
    assert!(matches!(e, ImuError::NotFinite { line: 4, .. }), "{e}");
    assert_cell_err(&e, 4, "ax");
    let o = ReadOptions {
        rate_hz: Some(1e-310),
        ..opts()
    };
    let no_time: String = good_text(20)
        .lines()
        .map(|l| format!("{}\n", l.split_once(',').unwrap().1))
        .collect();
    let e = read_csv_str(&no_time, "test.csv", &o).unwrap_err();
    assert!(matches!(e, ImuError::NotFinite { line: 3, .. }), "{e}");
}

#[test]
fn invalid_rate() {
    for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let o = ReadOptions {
            rate_hz: Some(rate),
            ..opts()
        };
        let e = read_csv_str(&good_text(20), "r.csv", &o).unwrap_err();
        assert!(matches!(e, ImuError::InvalidRate { .. }), "{e}");
        assert!(e.to_string().contains("r.csv"));
    }
}

/// Assert `e` is the expected variant and its message names file, line and column.
fn assert_cell_err(e: &ImuError, line: u64, column: &str) {
    let msg = e.to_string();
    assert!(msg.starts_with("test.csv: "), "{msg}");
    assert!(msg.contains(&format!("line {line}")), "{msg}");
    assert!(msg.contains(&format!("`{column}`")), "{msg}");
}

#[test]
fn bad_cells() {
    let e = read(&with_line(5, "0.03,0,abc,0,0,0,-9.8")).unwrap_err();
    assert!(matches!(&e, ImuError::NotNumeric { line: 5, .. }), "{e}");
    assert_cell_err(&e, 5, "gy");
    assert!(e.to_string().contains("\"abc\""));

    let e = read(&with_line(7, "0.05,0,0,0,0,,-9.8")).unwrap_err();
    assert!(matches!(&e, ImuError::NotNumeric { line: 7, .. }), "{e}");
    assert_cell_err(&e, 7, "ay");

    for bad in ["NaN", "nan", "inf", "-inf", "1e999"] {
        let e = read(&with_line(3, &format!("0.01,0,0,{bad},0,0,-9.8"))).unwrap_err();
        assert!(matches!(&e, ImuError::NotFinite { line: 3, .. }), "{e}");
        assert_cell_err(&e, 3, "gz");
    }
    let e = read(&with_line(6, "nan,0,0,0,0,0,-9.8")).unwrap_err();
    assert!(matches!(&e, ImuError::NotFinite { .. }), "{e}");
    assert_cell_err(&e, 6, "t");
}

#[test]
fn bad_structure() {
    let e = read("").unwrap_err();
    assert!(matches!(e, ImuError::Empty { .. }), "{e}");
    assert!(e.to_string().contains("test.csv"));
    let e = read("\n\n  \n").unwrap_err();
    assert!(matches!(e, ImuError::Empty { .. }), "{e}");

    let e = read(&good_text(20).replace("gy,", "gyy,")).unwrap_err();
    assert!(
        matches!(&e, ImuError::MissingColumn { column, .. } if column == "gy"),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("test.csv: line 1") && msg.contains("`gy`"),
        "{msg}"
    );
    assert!(
        msg.contains("gyr_y") && msg.contains("gyro_y") && msg.contains("`gyy`"),
        "{msg}"
    );

    let e = read(&good_text(20).replace(",az", ",zz")).unwrap_err();
    assert!(
        matches!(&e, ImuError::MissingColumn { column, .. } if column == "az"),
        "{e}"
    );

    // Partial magnetometer.
    let e = read(&with_line(1, "t,gx,gy,gz,ax,ay,mx")).unwrap_err();
    assert!(
        matches!(&e, ImuError::MissingColumn { column, .. } if column == "az"),
        "{e}"
    );
    let text = good_text(20).replace("az\n", "az,mx,my\n");
    let e = read(&text).unwrap_err();
    assert!(
        matches!(&e, ImuError::MissingColumn { column, .. } if column == "mz"),
        "{e}"
    );

    let e = read(&with_line(1, "t,gx,gy,gz,ax,ay,az,acc_z")).unwrap_err();
    assert!(matches!(e, ImuError::DuplicateColumn { .. }), "{e}");
    assert!(e.to_string().contains("`az`") && e.to_string().contains("`acc_z`"));

    let e = read(&with_line(9, "0.07,0,0,0,0,-9.8")).unwrap_err();
    assert!(
        matches!(
            e,
            ImuError::FieldCount {
                line: 9,
                expected: 7,
                found: 6,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("line 9"));
    let e = read(&with_line(9, "0.07,0,0,0,0,0,-9.8,1")).unwrap_err();
    assert!(matches!(e, ImuError::FieldCount { found: 8, .. }), "{e}");

    let e = read(&with_line(8, "0.05,0,0,0,0,0,-9.8")).unwrap_err();
    assert!(
        matches!(e, ImuError::NonIncreasingTime { line: 8, .. }),
        "{e}"
    );
    assert_cell_err(&e, 8, "t");
    assert!(e.to_string().contains("0.05 after 0.05"), "{e}");
    let e = read(&with_line(8, "0.01,0,0,0,0,0,-9.8")).unwrap_err();
    assert!(e.to_string().contains("0.01 after 0.05"), "{e}");

    let e = read("t,gx,gy,gz,ax,ay,az\n").unwrap_err();
    assert!(matches!(e, ImuError::TooFewSamples { found: 0, .. }), "{e}");
    assert!(e.to_string().contains("test.csv"));

    // A non-increasing sample index.
    let text = good_text(20)
        .replace("t,", "index,")
        .replace("0.06,", "0.04,");
    let o = ReadOptions {
        rate_hz: Some(10.0),
        ..opts()
    };
    let e = read_csv_str(&text, "test.csv", &o).unwrap_err();
    assert!(
        matches!(e, ImuError::NonIncreasingTime { line: 8, .. }),
        "{e}"
    );
    assert_cell_err(&e, 8, "index");
}

#[test]
fn wrong_units_are_caught() {
    // Accelerometer in g read as m/s^2.
    let text = good_text(20).replace("-9.80665", "-1.0");
    let e = read(&text).unwrap_err();
    assert!(matches!(e, ImuError::AccelNotGravity { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("test.csv") && msg.contains("option `accel_unit=g`"),
        "{msg}"
    );
    assert!(msg.contains("median"), "{msg}");
    // ... and m/s^2 read as g.
    let o = ReadOptions {
        accel_unit: AccelUnit::G,
        ..opts()
    };
    let e = read_csv_str(&good_text(20), "test.csv", &o).unwrap_err();
    assert!(e.to_string().contains("option `accel_unit=m/s2`"), "{e}");
    // ... and nonsense, within the accelerometer's physical range.
    let e = read(&good_text(20).replace("-9.80665", "-300")).unwrap_err();
    assert!(matches!(e, ImuError::AccelNotGravity { .. }), "{e}");
    assert!(!e.to_string().contains("try"), "{e}");
    // A few shocks do not matter (the median is used).
    let text = with_line(4, "0.02,0,0,0,400,0,-9.8");
    assert!(read(&text).is_ok());
    // Beyond the physical range, one cell is an error with its line and column.
    let e = read(&with_line(4, "0.02,0,0,0,5000,0,-9.8")).unwrap_err();
    assert!(
        matches!(e, ImuError::ImplausibleAccel { line: 4, .. }),
        "{e}"
    );
    assert_cell_err(&e, 4, "ax");
    let e = read(&with_line(4, "0.02,0,0,0,1e200,0,-9.8")).unwrap_err();
    assert!(matches!(e, ImuError::ImplausibleAccel { .. }), "{e}");
    // So is a time step beyond [1e-5, 10] s.
    let e = read(&with_line(4, "30,0,0,0,0,0,-9.8")).unwrap_err();
    assert!(
        matches!(e, ImuError::ImplausibleStep { line: 4, .. }),
        "{e}"
    );
    let e = read(&with_line(4, "0.010000001,0,0,0,0,0,-9.8")).unwrap_err();
    assert!(
        matches!(e, ImuError::ImplausibleStep { line: 4, .. }),
        "{e}"
    );

    // Gyro in deg/s read as rad/s.
    let e = read(&with_line(12, "0.1,0,-180,0,0,0,-9.8")).unwrap_err();
    assert!(matches!(&e, ImuError::GyroOutOfRange { line: 12, max, .. } if *max == -180.0));
    assert_cell_err(&e, 12, "gy");
    assert!(e.to_string().contains("option `gyro_unit=deg/s`"), "{e}");
    // Beyond range even as deg/s: no deg/s suggestion.
    let o = ReadOptions {
        gyro_unit: GyroUnit::DegPerS,
        ..opts()
    };
    let text = with_line(12, "0.1,0,32768,0,0,0,-9.8");
    let e = read_csv_str(&text, "test.csv", &o).unwrap_err();
    assert!(matches!(e, ImuError::GyroOutOfRange { .. }), "{e}");
    assert!(
        !e.to_string().contains("try option `gyro_unit=deg/s`"),
        "{e}"
    );
    // The limit itself is accepted.
    assert!(read(&with_line(12, "0.1,0,-50,0,0,0,-9.8")).is_ok());
}

#[test]
fn tolerant_syntax() {
    // BOM, CRLF, blank lines, quotes, spaces.
    let text = "\u{feff}\"t\", gx ,gy,gz,ax,ay,az\r\n\r\n".to_string()
        + &(0..10)
            .map(|k| format!(" {k} , \"0.5\" ,0,0,0,0,-9.8\r\n\r\n"))
            .collect::<String>();
    let log = read(&text).unwrap();
    assert_eq!(log.len(), 10);
    assert_eq!(log.gyro[9][0], 0.5);
    // Lines are physical lines even with blank lines in between.
    let bad = text.replace(" 4 , \"0.5\"", " 4 , \"x\"");
    let e = read(&bad).unwrap_err();
    assert_cell_err(&e, 11, "gx");
    // LF with blank lines and a quoted multi-line header cell.
    let text = "\"t\n(s)\",gx,gy,gz,ax,ay,az\n\n".to_string()
        + &(0..10)
            .map(|k| format!("{k},0,0,0,0,0,-9.8\n\n"))
            .collect::<String>();
    assert_eq!(read(&text).unwrap().t[9], 9.0); // `t (s)` is time in seconds
    let bad = text.replace("\n3,0,", "\n3,y,");
    let e = read(&bad).unwrap_err();
    // Header: lines 1-2, blank 3; row k on line 4 + 2k.
    assert_cell_err(&e, 10, "gx");
}

#[test]
fn io_errors() {
    let e = read_csv(Path::new("/nonexistent/dir/imu.csv"), &opts()).unwrap_err();
    assert!(matches!(e, ImuError::Io { .. }), "{e}");
    assert!(e.to_string().contains("/nonexistent/dir/imu.csv"));
    let log = sample_log(20, false, false);
    let e = write_csv(Path::new("/nonexistent/dir/imu.csv"), &log).unwrap_err();
    assert!(matches!(e, ImuError::Io { .. }), "{e}");
    assert!(e.to_string().contains("cannot write"));
}

#[test]
fn write_refuses_invalid_logs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    let mut log = sample_log(20, true, false);
    log.gyro[3][1] = f64::NAN;
    let e = write_csv(&path, &log).unwrap_err();
    assert!(matches!(e, ImuError::InvalidLog { .. }), "{e}");
    assert!(e.to_string().contains("sample 3") && e.to_string().contains("gy"));
    let mut log = sample_log(20, true, false);
    log.mag.as_mut().unwrap().pop();
    let e = write_csv(&path, &log).unwrap_err();
    assert!(matches!(e, ImuError::InvalidLog { .. }), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

proptest::proptest! {
    #[test]
    fn never_panics_on_garbage(text in "[tgxyzamn_,0-9.eE+\\-\n \"]{0,400}") {
        let _ = read(&text);
        let o = ReadOptions { rate_hz: Some(10.0), ..opts() };
        let _ = read_csv_str(&text, "p", &o);
    }

    #[test]
    fn never_panics_on_mutated_rows(line in 2usize..12, cell in "[0-9a-z.,\"\\-]{0,12}") {
        let _ = read(&with_line(line, &cell));
    }
}

#[test]
fn whitespace_logs_with_a_commented_header_read_as_csv() {
    let csv = good_text(20);
    let want = read(&csv).unwrap();
    // `# t gx ...` header, blanks and tabs between values, a comment line, CRLF
    let mut ws = String::new();
    for (i, l) in csv.lines().enumerate() {
        if i == 0 {
            ws.push_str("# ");
        }
        ws.push_str(&l.replace(',', if i % 2 == 0 { "  " } else { "\t" }));
        ws.push_str(if i % 3 == 0 { "\r\n" } else { "\n" });
        if i == 5 {
            ws.push_str("# a comment\n");
        }
    }
    let got = read_csv_str(&ws, "test.csv", &opts()).unwrap();
    assert_eq!(got, want);
    // a `#` header in a CSV, on both reading paths
    let hashed = format!("#{csv}");
    assert_eq!(read(&hashed).unwrap(), want);
    assert_eq!(
        read_csv_str_by_csv_crate(&hashed, "test.csv", &opts()).unwrap(),
        want
    );
    // a bad word names its line and column
    let bad = ws.replacen("-0.002", "x", 1);
    let e = read_csv_str(&bad, "test.csv", &opts())
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 2") && e.contains("`gy`"), "{e}");
}

#[test]
fn raw_counts_take_a_scale_and_a_zero_offset() {
    // 16-bit counts around 32768: gyro 0.01 deg/s per count, accel 1 mg per count
    let mut s = String::from("t,gx,gy,gz,ax,ay,az\n");
    for k in 0..20 {
        let _ = writeln!(
            s,
            "{},32868,32768,32668,32768,32768,{}",
            k as f64 / 100.0,
            32768 - 1000
        );
    }
    let o = ReadOptions {
        gyro_unit: GyroUnit::DegPerS,
        accel_unit: AccelUnit::G,
        gyro_scale: Some(0.01),
        accel_scale: Some(1e-3),
        zero_offset: 32768.0,
        ..opts()
    };
    let log = read_csv_str(&s, "c.csv", &o).unwrap();
    let deg = std::f64::consts::PI / 180.0;
    assert!(
        (log.gyro[0][0] - 1.0 * deg).abs() < 1e-15 && (log.gyro[0][2] + 1.0 * deg).abs() < 1e-15
    );
    assert!((log.accel[0][2] + G0).abs() < 1e-12 && log.accel[0][0] == 0.0);
    // without the options the counts are far beyond any gyro: refused with a hint
    assert!(read_csv_str(&s, "c.csv", &opts()).is_err());
    let bad = ReadOptions {
        gyro_scale: Some(0.0),
        ..o
    };
    let e = read_csv_str(&s, "c.csv", &bad).unwrap_err().to_string();
    assert!(e.contains("option `gyro_scale`"), "{e}");
}

#[test]
fn imu_tk_pairs_are_matched_row_by_row() {
    let dir = tempfile::tempdir().unwrap();
    let (g, a) = (dir.path().join("gyro.mat"), dir.path().join("acc.mat"));
    let mut gs = String::from("# imu_tk gyro\n");
    let mut acc = String::new();
    for k in 0..20 {
        let t = 0.5 + k as f64 * 0.01;
        let _ = writeln!(gs, "{t} 0.01 -0.02 {}", 0.001 * k as f64);
        let _ = writeln!(acc, "{t}   0.1 -0.2 -9.8");
    }
    std::fs::write(&g, &gs).unwrap();
    std::fs::write(&a, &acc).unwrap();
    let log = read_imu_tk_pair(&g, &a, &opts()).unwrap();
    assert_eq!(log.len(), 20);
    assert_eq!(log.gyro[3], [0.01, -0.02, 0.003]);
    assert_eq!(log.accel[3], [0.1, -0.2, -9.8]);
    assert!((log.t[0] - 0.5).abs() < 1e-15);
    // rows that do not match, a short row: named with their lines
    std::fs::write(&a, acc.replacen("0.51 ", "0.58 ", 1)).unwrap();
    let e = read_imu_tk_pair(&g, &a, &opts()).unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("line 2"), "{e}");
    std::fs::write(&a, acc.replacen("0.1 -0.2 -9.8", "0.1 -0.2", 1)).unwrap();
    let e = read_imu_tk_pair(&g, &a, &opts()).unwrap_err().to_string();
    assert!(e.contains("acc.mat") && e.contains("line 1"), "{e}");
}

#[test]
fn a_depth_column_is_read_in_metres_or_feet() {
    let mut s = String::from("t,gx,gy,gz,ax,ay,az,MD (ft)\n");
    for k in 0..20 {
        let _ = writeln!(
            s,
            "{},0,0,0,0,0,-9.8,{}",
            k as f64 / 100.0,
            1000.0 + k as f64
        );
    }
    let log = read(&s).unwrap();
    let md = log.md.as_ref().unwrap();
    assert!((md[0] - 304.8).abs() < 1e-12 && (md[1] - 1001.0 * 0.3048).abs() < 1e-12);
    // and written back as `md` in metres, read back exactly
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.csv");
    write_csv(&p, &log).unwrap();
    let back = read_csv(&p, &opts()).unwrap();
    assert_eq!(back.md, log.md);
}

#[test]
fn a_preamble_of_key_value_lines_before_the_header_is_skipped_on_both_paths() {
    let plain = good_text(50);
    let with = format!("Fs,100\nDevice,MPU6050\nRange,250 dps\n\n{plain}");
    let base = read_csv_str(&plain, "test.csv", &opts()).unwrap();
    for log in [
        read_csv_str(&with, "test.csv", &opts()).unwrap(),
        read_csv_str_by_csv_crate(&with, "test.csv", &opts()).unwrap(),
    ] {
        assert_eq!(
            (&log.t, &log.gyro, &log.accel),
            (&base.t, &base.gyro, &base.accel)
        );
    }
    // a data row's error names its line in the file
    let bad = with.replacen("\n0.", "\nNaN_", 3);
    let e = read_csv_str(&bad, "test.csv", &opts())
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 7"), "{e}");
    // a broken header after a preamble is reported at its own line
    let broken = format!("Fs,100\n{}", plain.replacen("gx", "gyro_xx", 1));
    let e = read_csv_str(&broken, "test.csv", &opts())
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 2: missing required column `gx`"), "{e}");
    // rows of numbers without any header are no preamble: line 1 is the error
    let headless: String = plain.lines().skip(1).map(|l| format!("{l}\n")).collect();
    let e = read_csv_str(&headless, "test.csv", &opts())
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 1: missing required column"), "{e}");
}

/// The three text paths (streaming, block by block, the csv crate) on one text.
fn read_every_way(text: &str) -> [Result<ImuLog, ImuError>; 3] {
    [
        read(text),
        read_csv_str_in_blocks(text, "test.csv", &opts(), 64),
        read_csv_str_by_csv_crate(text, "test.csv", &opts()),
    ]
}

#[test]
fn a_last_line_cut_while_being_written_is_refused_on_every_path() {
    let whole = rows_text(30, Some(6));
    // cut inside the last number (`-9.835650` -> `-9.83`) and inside the row (fewer fields)
    let inside_number = &whole[..whole.len() - 4];
    let inside_row = &whole[..whole.len() - 25];
    for (text, what) in [(inside_number, "decimal"), (inside_row, "fields")] {
        for r in read_every_way(text) {
            let e = r.unwrap_err();
            assert!(
                matches!(&e, ImuError::CutLine { line: 31, .. }) && e.to_string().contains(what),
                "{e}"
            );
            assert!(e.to_string().contains("delete the line"), "{e}");
        }
    }
    // the same file without its final newline, and whole, are read as written
    for text in [&whole[..whole.len() - 1], &whole[..]] {
        for r in read_every_way(text) {
            assert_eq!(r.unwrap().len(), 30);
        }
    }
}

#[test]
fn a_short_last_number_from_a_round_trip_writer_is_taken_as_written() {
    // `{}` writes the shortest round trip: the decimals differ from row to row, so a
    // last line without a newline cannot be told from a cut one and is kept
    let whole = good_text(30);
    let text = whole.trim_end_matches('\n');
    for r in read_every_way(text) {
        assert_eq!(r.unwrap().len(), 30);
    }
    assert_eq!(decimals_of("-8.5986"), Some(4));
    assert_eq!(decimals_of("12"), Some(0));
    assert_eq!(decimals_of("1e-5"), None);
    assert_eq!(decimals_of("+.5"), Some(1));
    assert_eq!(decimals_of("-"), None);
}

fn decimals_of(s: &str) -> Option<usize> {
    super::parse::decimals_for_tests(s.as_bytes())
}

#[test]
fn a_semicolon_separated_file_is_named_at_its_header_with_what_to_do() {
    let text = good_text(20).replace(',', ";");
    for r in read_every_way(&text) {
        let e = r.unwrap_err();
        let m = e.to_string();
        assert!(matches!(&e, ImuError::MissingColumn { line: 1, .. }), "{m}");
        assert!(
            m.contains("separated by `;`") && m.contains("`.` as the decimal mark"),
            "{m}"
        );
    }
    // a comma file's missing column says nothing of separators
    let e = read(&good_text(20).replace("gx", "gq"))
        .unwrap_err()
        .to_string();
    assert!(!e.contains("separated by"), "{e}");
}

/// The fast cell parser (Eisel-Lemire on the bytes) is std's parser on every cell: the
/// same value bit for bit, or the same error. Cells from the shortest round trip of random
/// doubles over 600 decades, fixed-point text of 1 to 25 digits, and mutations of both
/// (a byte inserted, dropped or replaced by one of the characters a number or a bad cell
/// is made of), beside the edge cases by hand.
#[test]
fn the_fast_cell_parser_is_std_s() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let alphabet = b"0123456789+-.eE ,\"x_infaINFNa\t";
    let mut cells: Vec<Vec<u8>> = [
        "",
        " ",
        "1",
        "-0",
        "+0",
        "0.",
        ".5",
        "-.5",
        "+.5",
        ".",
        "-",
        "+",
        "e5",
        "1e",
        "1e+",
        "1e-",
        "1.e5",
        "1E+05",
        "1e400",
        "-1e400",
        "1e-400",
        "inf",
        "-inf",
        "Infinity",
        "nan",
        "NaN",
        "1_0",
        "0x10",
        "1,5",
        " 1.5",
        "1.5 ",
        "\"1.5\"",
        "1.5e3.2",
        "--1",
        "+-1",
        "4.9406564584124654e-324",
        "2.2250738585072011e-308",
        "1.7976931348623157e308",
        "1.7976931348623159e308",
        "0.1000000000000000055511151231257827",
        "9007199254740993",
        "00000000000000000000001.5",
        "1.00000000000000000000000000000000000000001",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect();
    for _ in 0..20_000 {
        let v = f64::from_bits(rng.gen::<u64>());
        let scaled = rng.gen_range(-1.0f64..1.0) * 10f64.powi(rng.gen_range(-300..300));
        cells.push(format!("{v:?}").into_bytes());
        cells.push(format!("{scaled:?}").into_bytes());
        cells.push(format!("{scaled:e}").into_bytes());
        let digits = rng.gen_range(1..25);
        cells.push(format!("{:.*}", digits, scaled * 1e-3).into_bytes());
    }
    let base = cells.len();
    for i in 0..base {
        let mut c = cells[i].clone();
        for _ in 0..rng.gen_range(1..3) {
            let ch = alphabet[rng.gen_range(0..alphabet.len())];
            let at = rng.gen_range(0..=c.len());
            match rng.gen_range(0..3) {
                0 => c.insert(at, ch),
                1 if at < c.len() => {
                    c.remove(at);
                }
                _ if at < c.len() => c[at] = ch,
                _ => c.push(ch),
            }
        }
        cells.push(c);
    }
    let mut numbers = 0;
    for c in &cells {
        let [fast, slow] = super::parse::parse_cell_both_for_tests(c);
        let text = String::from_utf8_lossy(c);
        match (&fast, &slow) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.to_bits(), b.to_bits(), "`{text}`");
                numbers += 1;
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "`{text}`"),
            _ => panic!("`{text}`: fast {fast:?}, std {slow:?}"),
        }
    }
    // most cells are numbers, and a good share of the mutated ones are not
    assert!(
        numbers > base * 9 / 10 && numbers < cells.len() - base / 10,
        "{numbers}"
    );
}

/// A row of plain numbers read in one pass (the streaming path's fast way) gives the
/// numbers, bit for bit, and the last field the cells read one by one give: on random
/// lines of numbers (shortest, fixed, exponent), blanks, tabs and form feeds around them,
/// empty and odd fields (quotes, CRs, words, `nan`, `1e400`, `+.5`), a field more or
/// less, with random fields read and not. Where the one-pass way declines a line, the
/// line is read the other way, so only its answers are held to it; it must take most of
/// the plain lines, though.
#[test]
fn plain_rows_read_what_the_cells_read() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let odd = [
        "", " ", "abc", "\"1\"", "1\r2", "nan", "-inf", "1e400", "+.5", "5.", ".", "-", "1e",
        "1_0", "0x1", "1.5.2", "ü",
    ];
    let pads = ["", "", "", " ", "  ", "\t", "\x0c"];
    let (mut taken, mut plain_lines, mut lines) = (0, 0, 0);
    for _ in 0..20_000 {
        let expected: usize = rng.gen_range(1..12);
        let fields = match rng.gen_range(0..10) {
            0 => expected + 1,
            1 => expected.saturating_sub(1).max(1),
            _ => expected,
        };
        let mut plain = true;
        let cells: Vec<String> = (0..fields)
            .map(|_| {
                let v = rng.gen_range(-1.0f64..1.0) * 10f64.powi(rng.gen_range(-8..6));
                let body = match rng.gen_range(0..12) {
                    0..=4 => format!("{v}"),
                    5..=7 => format!("{v:.6}"),
                    8 => format!("{v:e}"),
                    9 => format!("{}", rng.gen_range(-1000..1000)),
                    _ => {
                        plain = false;
                        odd[rng.gen_range(0..odd.len())].to_string()
                    }
                };
                let (a, b) = (
                    pads[rng.gen_range(0..pads.len())],
                    pads[rng.gen_range(0..pads.len())],
                );
                plain &= !a.contains('\x0c') && !b.contains('\x0c');
                format!("{a}{body}{b}")
            })
            .collect();
        let line = cells.join(",");
        let read: u64 = rng.gen::<u64>() & ((1u64 << expected) - 1) | 1;
        let [fast, general] =
            super::parse::plain_row_both_for_tests(line.as_bytes(), read, expected);
        lines += 1;
        if let Some((v, last)) = &fast {
            let (w, glast) = general
                .as_ref()
                .unwrap_or_else(|| panic!("{line:?}: {fast:?}, the cells give none"));
            let bits = |x: &[f64]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(v), bits(w), "{line:?}");
            assert_eq!(last, glast, "{line:?}");
            taken += 1;
        }
        if plain && fields == expected {
            plain_lines += 1;
        }
    }
    // (the plain lines with every field a number and no form feed: those it must take)
    assert!(
        taken >= plain_lines * 9 / 10 && taken < lines,
        "{taken} of {plain_lines} plain, {lines} lines"
    );
}

/// `good_text(n)`'s rows with a column the reader does not read (a logger's status word)
/// between the gyro and the accelerometer.
fn with_status_column(n: usize) -> String {
    let mut out = String::new();
    for (k, line) in good_text(n).lines().enumerate() {
        let (gyro, accel) = line.split_at(line.match_indices(',').nth(3).map_or(0, |(i, _)| i));
        let word = if k == 0 {
            "status"
        } else {
            ["ok", "warm up", "OK 2", ""][k % 4]
        };
        let _ = writeln!(out, "{gyro},{word}{accel}");
    }
    out
}

/// On every pool size, the streaming reader (its pieces read beside each other, the next
/// block read meanwhile) gives the serial reader's log and the csv crate's, also with a
/// column it skips; and a read error in a block read ahead is the serial reader's error.
#[test]
fn the_read_ahead_reader_reads_what_the_serial_one_reads() {
    use std::io::Read;
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
    };
    let pools = [pool(1), pool(2), pool(3)];
    for text in [good_text(60_000), with_status_column(60_000)] {
        let csv = read_csv_str_by_csv_crate(&text, "f.csv", &opts()).expect("reads");
        for p in &pools {
            for block in [300 << 10, 1 << 20, 8 << 20] {
                let mut log = p
                    .install(|| {
                        super::parse::read_stream_for_tests(
                            text.as_bytes(),
                            text.len() as u64,
                            block,
                        )
                    })
                    .expect("reads")
                    .expect("no quotes");
                log.source.clone_from(&csv.source);
                assert!(log == csv, "block {block}");
            }
        }
    }
    /// The text, until the disk goes away at byte `fail_at`.
    struct Failing<'a> {
        text: &'a [u8],
        pos: usize,
        fail_at: usize,
    }
    impl Read for Failing<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.pos >= self.fail_at {
                return Err(std::io::Error::other("the disk went away"));
            }
            let n = buf.len().min(self.fail_at - self.pos);
            buf[..n].copy_from_slice(&self.text[self.pos..self.pos + n]);
            self.pos += n;
            Ok(n)
        }
    }
    let text = good_text(60_000);
    for fail_at in [text.len() / 3, text.len() * 2 / 3, text.len() - 10] {
        for p in &pools {
            let src = Failing {
                text: text.as_bytes(),
                pos: 0,
                fail_at,
            };
            let e = p
                .install(|| super::parse::read_stream_for_tests(src, text.len() as u64, 1 << 20))
                .expect_err("the read fails");
            assert_eq!(
                e.to_string(),
                "f.csv: cannot read: the disk went away",
                "at {fail_at}"
            );
        }
    }
}
