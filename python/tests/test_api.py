"""The Python API itself: zero-copy views, layouts, the GIL, the stubs and docstrings,
the simulator's options."""

import ast
import pathlib
import threading
import time

import numpy as np
import pandas as pd
import pytest

import gyrocomp
from conftest import REAL, SECTIONS, SESSION

STUB = pathlib.Path(gyrocomp.__file__).with_name("__init__.pyi")


def test_views_are_read_only_and_share_the_logs_memory():
    sim = gyrocomp.simulate("multiaxis", seed=3)
    log = sim.log
    g1, g2 = log.gyro, log.gyro
    assert g1.shape == (len(log), 3) and g1.dtype == np.float64
    assert np.shares_memory(g1, g2)  # both are views of the log's own samples
    assert not g1.flags.writeable and not log.t.flags.writeable
    with pytest.raises(ValueError):
        g1[0, 0] = 1.0
    del log
    assert np.isfinite(g1).all()  # the view keeps the log alive


def test_any_layout_and_dtype_gives_the_same_log():
    n = 1000
    rng = np.random.default_rng(4)
    t = np.arange(n) / 50.0
    g = rng.normal(0, 0.1, (n, 3))
    a = rng.normal(0, 0.05, (n, 3)) + [0, 0, -9.8]
    base = gyrocomp.Log(t, g, a)
    fortran = gyrocomp.Log(t, np.asfortranarray(g), np.asfortranarray(a))
    wide = np.zeros((n, 7))
    wide[:, 1:4], wide[:, 4:7] = g, a
    strided = gyrocomp.Log(t, wide[:, 1:4], wide[:, 4:7])  # views into a wider array
    frame = pd.DataFrame(np.hstack([g, a]), columns=list("abcdef"))
    from_frame = gyrocomp.Log(t, frame[["a", "b", "c"]], frame[["d", "e", "f"]])
    lists = gyrocomp.Log(t.tolist(), g.tolist(), a.tolist())
    ints = gyrocomp.Log(np.arange(n), g, a, rate_hz=None)  # int64 times, converted
    for other in (fortran, strided, from_frame, lists):
        assert np.array_equal(other.gyro, base.gyro) and np.array_equal(other.accel, base.accel)
        assert np.array_equal(other.t, base.t)
    assert ints.t[1] == 1.0
    # units convert as the reader's do
    deg = gyrocomp.Log(t, np.degrees(g), a / 9.80665, gyro_unit="deg/s", accel_unit="g")
    assert np.allclose(deg.gyro, g, rtol=1e-15) and np.allclose(deg.accel, a, rtol=1e-15)


def test_a_million_samples_without_a_python_loop():
    n = 1_000_000
    t = np.arange(n) / 100.0
    g = np.tile([0.01, 0.02, -0.03], (n, 1))
    a = np.tile([0.1, 0.2, -9.8], (n, 1))
    start = time.perf_counter()
    log = gyrocomp.Log(t, g, a)
    took = time.perf_counter() - start
    assert len(log) == n and np.array_equal(log.gyro, g)
    # a Python-level loop over a million rows alone takes seconds; the copy takes
    # milliseconds (generous bound for a busy machine)
    assert took < 3.0, took


def test_the_gil_is_released_while_the_core_works(at_root):
    log = gyrocomp.read_log(SESSION, **REAL)
    started = threading.Event()
    result = {}

    def work():
        started.set()
        result["cal"] = gyrocomp.calibrate(log, sections=SECTIONS, method="imoa+lm", iters=60)

    th = threading.Thread(target=work)
    th.start()
    started.wait()
    ticks = 0
    while th.is_alive():
        ticks += 1
    th.join()
    assert result["cal"].objective_deg < result["cal"].objective_initial_deg
    # with the GIL held, this thread could not have run until calibrate returned
    assert ticks > 10_000, ticks


def stub_functions():
    tree = ast.parse(STUB.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.ClassDef):
            out[node.name] = node
    return out


def test_the_stubs_cover_the_module_and_state_the_command_lines_defaults():
    stubs = stub_functions()
    assert set(gyrocomp.__all__) - {"__version__"} <= set(stubs)
    calibrate = stubs["calibrate"]
    names = [a.arg for a in calibrate.args.kwonlyargs]
    defaults = dict(zip(names, [ast.literal_eval(d) for d in calibrate.args.kw_defaults]))
    assert defaults == gyrocomp.calibrate_defaults()
    # the stated defaults, given explicitly, calibrate as leaving them out does
    reading = {"gyro_unit", "accel_unit", "rate_hz", "max_accel_g", "min_step_s",
               "max_step_s", "gyro_scale", "accel_scale", "zero_offset", "accel_file"}
    stated = {k: v for k, v in defaults.items() if v is not None and k not in reading}
    stated["method"] = "lm"  # fast
    log = gyrocomp.simulate("multiaxis", seed=2).log
    a = gyrocomp.calibrate(log, method="lm").to_dict()
    b = gyrocomp.calibrate(log, **stated).to_dict()
    a.pop("elapsed_s"), b.pop("elapsed_s")
    assert a == b


def test_docstrings_explain_every_public_name():
    for name in gyrocomp.__all__:
        obj = getattr(gyrocomp, name)
        if name == "__version__":
            continue
        assert obj.__doc__ and len(obj.__doc__) > 40, name
    assert "ValueError" in gyrocomp.calibrate.__doc__
    assert "GIL" in gyrocomp.calibrate.__doc__


def test_simulate_takes_the_command_lines_options():
    sim = gyrocomp.simulate("drilling", seed=2, duration_s=60, connection_at_s=30, connection_s=10, rpm=80.0, mag=True)
    assert len(sim.log) == 6001 and sim.log.mag is not None
    assert sim.truth["scenario"] == "drilling" and sim.truth["seed"] == 2
    assert sim.true_angles["inc_true_deg"].shape == (6001,)
    again = gyrocomp.simulate("drilling", seed=2, duration_s=60, connection_at_s=30, connection_s=10, rpm=80.0, mag=True)
    assert np.array_equal(again.log.gyro, sim.log.gyro)
    other_tool = gyrocomp.simulate("drilling", seed=2, duration_s=60, connection_at_s=30, connection_s=10, rpm=80.0, tool_seed=9)
    assert not np.array_equal(other_tool.log.gyro, sim.log.gyro)
    same_tool = gyrocomp.simulate("drilling", seed=2, duration_s=60, connection_at_s=30, connection_s=10, rpm=80.0, mag=True,
                                  truth=sim.truth)
    # the same tool (its S and bias read back from truth.json's numbers, as `--truth` reads
    # them: exactly)
    assert np.array_equal(same_tool.log.gyro, sim.log.gyro)
    assert "duration_s = 360.0" in gyrocomp.simulate_options("drilling")


def test_survey_and_allan_return_arrays_and_the_reports():
    sim = gyrocomp.simulate("drilling", seed=1, duration_s=120, connection_at_s=60)
    s = gyrocomp.survey(sim.log, every=30)
    st = s["stations"]
    assert set(st) >= {"t_s", "inc_accel_deg", "inc_gyro_deg", "gtf_gyro_deg", "quasi_static"}
    assert st["t_s"].dtype == np.float64 and len(st["t_s"]) >= 4
    assert s["every_s"] == 30 and "gyro_vs_accel_at_rest" in s
    r = gyrocomp.allan(sim.log, end_s=14)
    assert [a["axis"] for a in r["axes"]][:3] == ["gyro x", "gyro y", "gyro z"]
    assert r["samples"] > 1000
