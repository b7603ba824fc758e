//! Every option of every command, given an absurd value (NaN, ±inf, 0, -1, 2^64, 1e308),
//! ends in a result (exit 0: the value is one the option allows, like `--seed 0`) or a
//! bad-input error (exit 2, naming the option): never a panic (101), an abort (134), an
//! internal error (1) or a run without end. The options are read from the command line's
//! own definition (clap), so a new option is covered the day it is added.

use clap::CommandFactory;
use gyrocomp_cli::args::Cli;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The values every option is given.
const VALUES: [&str; 7] = [
    "NaN",
    "inf",
    "-inf",
    "0",
    "-1",
    "18446744073709551616",
    "1e308",
];
/// A run that takes longer than this is unbounded (the slowest legitimate case here, an
/// experiment of 2 iterations, takes about a second).
const LIMIT: Duration = Duration::from_secs(120);

/// Options that name files or folders (a number there is a file name, not a value).
const PATHS: [&str; 9] = [
    "out",
    "accel-params",
    "params",
    "sections",
    "accel-file",
    "accel",
    "data",
    "plot",
    "truth",
];

/// Options whose every value is legal but whose absurd values make a log nothing can be
/// done with, so the refusal is of the log, not the option (a zero offset of 1e308 leaves
/// no static pose to fit an accelerometer to).
const CONSEQUENCES: [(&str, &str); 1] = [("calibrate-accel", "--zero-offset")];

/// (command, flag) of a case.
fn what_of<'a>(args: &'a [String], flag: &'a str) -> (&'a str, &'a str) {
    (args[0].as_str(), flag)
}

/// The base arguments of `cmd` (`LOG` and `DIR` filled in), and options that keep its
/// run short, each dropped when it is the option under test.
fn base(cmd: &str, log: &str, params: &str, dir: &str) -> Option<(Vec<String>, Vec<[String; 2]>)> {
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let o = |a: &[[&str; 2]]| {
        a.iter()
            .map(|[k, x]| [k.to_string(), x.to_string()])
            .collect::<Vec<_>>()
    };
    let out = format!("{dir}/out");
    Some(match cmd {
        "objective" => (v(&[cmd, log]), o(&[])),
        "calibrate" => (v(&[cmd, log, "--out", &format!("{out}.json")]), o(&[])),
        "calibrate-accel" => (v(&[cmd, log, "--out", &format!("{out}.json")]), o(&[])),
        "compensate" => (
            v(&[cmd, log, "--params", params, "--out", &format!("{out}.csv")]),
            o(&[]),
        ),
        "survey" => (v(&[cmd, log, "--out", &format!("{out}.csv")]), o(&[])),
        "allan" => (v(&[cmd, log, "--out", &out]), o(&[])),
        "export" => (v(&[cmd, params, "--out", &format!("{out}.yaml")]), o(&[])),
        "experiment" => (
            v(&[cmd, "turntable", "--out", &out]),
            o(&[["--runs", "1"], ["--iters", "2"], ["--pop", "4"]]),
        ),
        "bench" => (v(&[cmd]), o(&[["--iters", "1"], ["--pop", "4"]])),
        _ => return None,
    })
}

/// Run `args` with a time limit: the exit code (`None` when killed) and stderr.
fn run(args: &[String], cwd: &Path) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gyrocomp"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("gyrocomp starts");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .expect("stderr")
                .read_to_string(&mut err)
                .ok();
            return (status.code(), err);
        }
        if start.elapsed() > LIMIT {
            child.kill().ok();
            child.wait().ok();
            return (None, String::new());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Every option that takes a value, of `cmd` and its subcommands: (subcommand path, name).
fn value_options(cmd: &clap::Command) -> Vec<String> {
    cmd.get_arguments()
        .filter(|a| a.get_long().is_some() && a.get_action().takes_values())
        .filter(|a| a.get_possible_values().is_empty())
        .map(|a| a.get_long().expect("long").to_string())
        .filter(|l| !PATHS.contains(&l.as_str()))
        .collect()
}

#[test]
fn absurd_option_values_give_exit_2_or_a_result_never_a_crash() {
    let d = tempfile::tempdir().expect("temp dir");
    let dir = d.path();
    let sim = dir.join("sim");
    let ok = |args: &[&str]| {
        let (code, err) = run(&args.iter().map(|s| s.to_string()).collect::<Vec<_>>(), dir);
        assert_eq!(code, Some(0), "{args:?}: {err}");
    };
    let s = |p: &Path| p.to_str().expect("utf-8").to_string();
    ok(&["simulate", "handheld", "--out", &s(&sim), "--poses", "8"]);
    let log = s(&sim.join("imu.csv"));
    let params = s(&dir.join("p.json"));
    ok(&["calibrate", &log, "--out", &params]);
    let cli = Cli::command();
    let mut cases = Vec::new();
    for sub in cli.get_subcommands() {
        let name = sub.get_name().to_string();
        if name == "simulate" {
            for scenario in sub.get_subcommands() {
                let sc = scenario.get_name().to_string();
                for opt in value_options(scenario)
                    .into_iter()
                    .chain(value_options(sub))
                {
                    let out = s(&dir.join("simout"));
                    let args = vec!["simulate".into(), sc.clone(), "--out".into(), out];
                    cases.push((args, Vec::new(), opt));
                }
            }
            continue;
        }
        let Some((args, short)) = base(&name, &log, &params, &s(dir)) else {
            continue;
        };
        for opt in value_options(sub) {
            cases.push((args.clone(), short.clone(), opt));
        }
    }
    assert!(cases.len() > 100, "{} options found", cases.len());
    let jobs: Vec<(Vec<String>, String)> = cases
        .iter()
        .flat_map(|(args, short, opt)| {
            VALUES.iter().map(move |v| {
                let mut a = args.clone();
                for [k, x] in short.iter().filter(|[k, _]| k[2..] != *opt) {
                    a.extend([k.clone(), x.clone()]);
                }
                // `--opt=-1`: a value, not an option
                a.push(format!("--{opt}={v}"));
                (a, format!("--{opt} {v}"))
            })
        })
        .collect();
    // two workers (the machine's cores); each case's verdict in the case's order
    let next = std::sync::atomic::AtomicUsize::new(0);
    let bad = std::sync::Mutex::new(Vec::new());
    let accepted = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((args, what)) = jobs.get(i) else {
                    break;
                };
                let (code, err) = run(args, dir);
                // a message speaks in the user's options and units, never in the code's
                // names (`StaticOptions::window_s`) nor in the library's spelling of an
                // option (``option `rate_hz` ``, which the command line respells); a
                // refusal names the option refused
                let flag = what.split(' ').next().unwrap_or("");
                let fine = matches!(code, Some(0) | Some(2))
                    && !err.contains("panicked")
                    && !err.contains("::")
                    && !err.contains("option `")
                    && (code != Some(2)
                        || err.contains(flag)
                        || CONSEQUENCES.contains(&what_of(args, flag)));
                if code == Some(0) {
                    accepted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if std::env::var_os("SHOW_ACCEPTED").is_some() {
                        eprintln!("accepted: {} {} {what}", args[0], args[1]);
                    }
                }
                if !fine {
                    bad.lock().expect("lock").push(format!(
                        "{} {what}: exit {code:?}: {}",
                        args[0],
                        err.lines().last().unwrap_or("")
                    ));
                }
            });
        }
    });
    eprintln!(
        "{} cases ({} options), {} accepted",
        jobs.len(),
        cases.len(),
        accepted.into_inner()
    );
    let mut bad = bad.into_inner().expect("lock");
    bad.sort();
    assert!(
        bad.is_empty(),
        "{} of {} cases:\n{}",
        bad.len(),
        jobs.len(),
        bad.join("\n")
    );
}
