"""Python and the command line on the same log with the same options and seed: the same
params.json bit for bit (but for the wall time), and the same compensated log, objective,
survey and Allan deviation."""

import json

import numpy as np
import pandas as pd
import pytest

import gyrocomp
from conftest import REAL, REAL_ARGS, SECTIONS, SESSION, assert_same_params, run


def real_from_dataframe(name=SESSION):
    df = pd.read_csv(f"../shared/data/imucal_ferraris/session.csv")
    return gyrocomp.Log(
        gyro=df[["gyr_x", "gyr_y", "gyr_z"]],
        accel=df[["acc_x", "acc_y", "acc_z"]],
        name=name,
        **REAL,
    )


def test_the_real_log_from_a_path_a_file_and_a_dataframe(cli, at_root, tmp_path):
    out = tmp_path / "p.json"
    run(cli, "calibrate", SESSION, *REAL_ARGS, "--sections", SECTIONS, "--out", out)
    from_path = gyrocomp.calibrate(SESSION, sections=SECTIONS, **REAL)
    assert_same_params(from_path.to_json(), out)
    from_file = gyrocomp.calibrate(gyrocomp.read_log(SESSION, **REAL), sections=SECTIONS)
    assert_same_params(from_file.to_json(), out)
    # pandas parses the file's decimals to the same doubles the Rust reader does
    from_frame = gyrocomp.calibrate(real_from_dataframe(), sections=SECTIONS)
    assert_same_params(from_frame.to_json(), out)
    # the attributes are params.json's
    doc = json.loads(out.read_text())
    assert from_frame.P.tolist() == doc["P"]
    assert from_frame.bias.tolist() == doc["bias_rad_s"]
    assert from_frame.q.tolist() == doc["q"]
    assert from_frame.objective_kind == doc["objective"]["kind"] == "poses"
    assert from_frame.identifiability == doc["identifiability"]
    assert from_frame.history["best_deg"].tolist() == [h["best_deg"] for h in doc["history"]]
    assert from_frame.to_dict()["parameters"] == doc["parameters"]


@pytest.mark.parametrize(
    "options, args",
    [
        (dict(method="lm", objective="eq5"), ["--method", "lm", "--objective", "eq5"]),
        (
            dict(method="pso", objective="eq5", iters=15, pop=12, seed=7, latitude=52.0),
            ["--method", "pso", "--objective", "eq5", "--iters", "15", "--pop", "12", "--seed", "7",
             "--latitude", "52"],
        ),
        (
            dict(method="imoa+lm", iters=10, p_half_width=0.2, no_accel_fit=True, clock="as-is"),
            ["--method", "imoa+lm", "--iters", "10", "--p-half-width", "0.2", "--no-accel-fit",
             "--clock", "as-is"],
        ),
    ],
    ids=["lm-eq5", "pso-eq5", "imoa+lm-poses"],
)
def test_the_real_log_with_other_options(cli, at_root, tmp_path, options, args):
    out = tmp_path / "p.json"
    run(cli, "calibrate", SESSION, *REAL_ARGS, "--sections", SECTIONS, *args, "--out", out)
    cal = gyrocomp.calibrate(real_from_dataframe(), sections=SECTIONS, **options)
    assert_same_params(cal.to_json(), out)


def test_a_simulated_hand_held_session_far_off(cli, tmp_path):
    # 31 % scale error, jittery clock, dropped samples: the global search, the clock fit
    opts = dict(poses=12, pose_min_s=8, pose_max_s=10, move_min_s=2, move_max_s=3,
                gyro_scale_error=0.31)
    args = ["--poses", "12", "--pose-min-s", "8", "--pose-max-s", "10", "--move-min-s", "2",
            "--move-max-s", "3", "--gyro-scale-error", "0.31"]
    run(cli, "simulate", "--out", tmp_path / "cli", "handheld", "--seed", "12", *args)
    sim = gyrocomp.simulate("handheld", seed=12, out=tmp_path / "py", **opts)
    # the same simulator: the same file, byte for byte
    assert (tmp_path / "py" / "imu.csv").read_bytes() == (tmp_path / "cli" / "imu.csv").read_bytes()
    assert json.loads((tmp_path / "py" / "truth.json").read_text()) == sim.truth
    csv = tmp_path / "cli" / "imu.csv"
    run(cli, "calibrate", csv, "--out", tmp_path / "p.json")
    # the in-memory log is the file's (the CSV holds every value in round-trip form)
    log = gyrocomp.Log(sim.log.t, sim.log.gyro, sim.log.accel, temp_c=sim.log.temp_c, name=str(csv))
    cal = gyrocomp.calibrate(log)
    assert_same_params(cal.to_json(), tmp_path / "p.json")
    assert cal.objective_kind == "poses"


def test_two_sessions_and_a_drilling_log_on_eq5(cli, tmp_path):
    for seed in (1, 2):
        run(cli, "simulate", "--out", tmp_path / f"s{seed}", "handheld", "--seed", seed,
            "--poses", "10")
    logs = [str(tmp_path / f"s{s}" / "imu.csv") for s in (1, 2)]
    run(cli, "calibrate", *logs, "--out", tmp_path / "two.json")
    assert_same_params(gyrocomp.calibrate(logs).to_json(), tmp_path / "two.json")
    run(cli, "simulate", "--out", tmp_path / "d", "drilling", "--duration-s", "90",
        "--connection-at-s", "40", "--connection-s", "10")
    d = str(tmp_path / "d" / "imu.csv")
    # The defaults run LM from the statics' bias first; `always` runs the method as asked.
    run(cli, "calibrate", d, "--method", "imoa", "--iters", "8", "--pop", "10",
        "--objective", "eq5", "--search", "always", "--out", tmp_path / "d.json")
    cal = gyrocomp.calibrate(d, method="imoa", iters=8, pop=10, objective="eq5",
                             search="always")
    assert_same_params(cal.to_json(), tmp_path / "d.json")
    assert cal.objective_kind == "gravity" and len(cal.history["iter"]) >= 8


def test_compensate_objective_survey_and_allan(cli, at_root, tmp_path):
    p = tmp_path / "p.json"
    run(cli, "calibrate", SESSION, *REAL_ARGS, "--sections", SECTIONS, "--out", p)
    cal = gyrocomp.calibrate(real_from_dataframe(), sections=SECTIONS)
    log = real_from_dataframe()
    # compensate: the CLI's CSV holds the same doubles as Python's arrays
    run(cli, "compensate", SESSION, *REAL_ARGS, "--params", p, "--out", tmp_path / "c.csv")
    back = gyrocomp.read_log(tmp_path / "c.csv")
    for params in (cal, str(p), json.loads(p.read_text())):
        out = gyrocomp.compensate(log, params)
        assert np.array_equal(out.gyro, back.gyro) and np.array_equal(out.accel, back.accel)
        assert np.array_equal(out.t, back.t)
    out.write_csv(tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_bytes() == (tmp_path / "c.csv").read_bytes()
    # objective under the calibration, on its own poses: params.json's objective_deg
    j = json.loads(run(cli, "objective", SESSION, *REAL_ARGS, "--params", p, "--sections",
                       SECTIONS, "--json").stdout)
    mine = gyrocomp.objective(log, cal, sections=SECTIONS)
    assert {k: mine[k] for k in j} == j
    # the params' model read back from JSON text (serde_json's parse, as the command line
    # reads params.json, exact both ways) reproduces objective_deg to the bit
    assert mine["objective_deg"] == cal.objective_deg
    j = json.loads(run(cli, "objective", SESSION, *REAL_ARGS, "--objective", "eq5", "--json").stdout)
    mine = gyrocomp.objective(log, objective="eq5")
    assert {k: mine[k] for k in j} == j
    # survey: survey.csv's text
    run(cli, "survey", SESSION, *REAL_ARGS, "--params", p, "--every", "5", "--out", tmp_path / "s.csv")
    s = gyrocomp.survey(log, cal, every=5)
    assert s["csv"] == (tmp_path / "s.csv").read_text()
    assert s["stations"]["t_s"].tolist() == pd.read_csv(tmp_path / "s.csv")["t_s"].tolist()
    # allan on the first static pose
    j = json.loads(run(cli, "allan", SESSION, *REAL_ARGS, "--start-s", "5", "--end-s", "12",
                       "--json").stdout)
    assert gyrocomp.allan(SESSION, start_s=5, end_s=12, **REAL) == j


def test_results_do_not_depend_on_the_thread_count(at_root):
    log = real_from_dataframe()
    one = gyrocomp.calibrate(log, sections=SECTIONS, threads=1, iters=20, method="imoa+lm")
    two = gyrocomp.calibrate(log, sections=SECTIONS, threads=2, iters=20, method="imoa+lm")
    a, b = json.loads(one.to_json()), json.loads(two.to_json())
    a.pop("elapsed_s"), b.pop("elapsed_s")
    assert a == b


def test_a_survey_against_the_truth(cli, tmp_path):
    # the library's comparison with a known inclination, from Python and from the CLI
    sim = gyrocomp.simulate("drilling", seed=4, duration_s=120, connection_at_s=60,
                            out=tmp_path / "sim")
    truth = tmp_path / "sim" / "truth_inclination.csv"
    out = run(cli, "survey", tmp_path / "sim" / "imu.csv", "--truth", truth,
              "--out", tmp_path / "s.csv", "--json")
    cli_doc = json.loads(out.stdout)
    py = gyrocomp.survey(tmp_path / "sim" / "imu.csv", truth=truth)
    assert py["truth"] == cli_doc["truth"]
    assert py["truth"]["stations"] == len(py["stations"]["t_s"])
