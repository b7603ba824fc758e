"""Bad input raises ValueError with the library's message (the command line's, for the
same input); files that cannot be read raise OSError; options of the wrong type
TypeError."""

import numpy as np
import pytest

import gyrocomp
from conftest import REAL, REAL_ARGS, SECTIONS, SESSION, as_flags, cli_error


def arrays(n=200, rate=100.0):
    t = np.arange(n) / rate
    gyro = np.zeros((n, 3)) + [0.01, -0.02, 0.005]
    accel = np.zeros((n, 3)) + [0.0, 0.0, -9.81]
    return t, gyro, accel


def test_good_arrays_make_a_log():
    t, g, a = arrays()
    log = gyrocomp.Log(t, g, a)
    assert len(log) == 200 and log.name == "<arrays>"
    assert np.array_equal(log.t, t) and np.array_equal(log.gyro, g)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda t, g, a: (t, g[:, :2], a), "gyro: expected an array of shape (n, 3), got shape [200, 2]"),
        (lambda t, g, a: (t, g[:, 0], a), "gyro: expected an array of shape (n, 3), got shape [200]"),
        (lambda t, g, a: (t, g, a[:150]), "accel has 150 rows but gyro has 200"),
        (lambda t, g, a: (t[:199], g, a), "t has 199 rows but gyro has 200"),
        (lambda t, g, a: (np.stack([t, t], 1), g, a), "t: expected an array of shape (n,), got shape [200, 2]"),
        (lambda t, g, a: (t, np.zeros((200, 3, 1)), a), "gyro: expected an array of shape (n, 3)"),
    ],
    ids=["gyro-2-columns", "gyro-1-d", "accel-short", "t-short", "t-2-d", "gyro-3-d"],
)
def test_wrong_shapes_are_value_errors(change, message):
    t, g, a = change(*arrays())
    with pytest.raises(ValueError) as e:
        gyrocomp.Log(t, g, a)
    assert message in str(e.value)


@pytest.mark.parametrize("dtype", [complex, str, bool, object])
def test_arrays_of_other_than_real_numbers_are_refused(dtype):
    t, g, a = arrays()
    with pytest.raises(ValueError, match="expected an array of real numbers"):
        gyrocomp.Log(t, g.astype(dtype), a)


def test_absurd_option_values_are_value_errors():
    t, g, a = arrays(3000)
    log = gyrocomp.Log(t, g, a)
    for kw in ({"pop": 2**64}, {"max_time_s": 1e20}, {"iters": 2**40}, {"threads": 2**40},
               {"accel_window": 1e100}, {"residual_floor": float("nan")},
               {"p_half_width": 1e308}):
        with pytest.raises(ValueError):
            gyrocomp.calibrate(log, objective="eq5", **kw)


def test_nan_and_inf_name_the_row_and_column():
    t, g, a = arrays()
    g[5, 1] = np.nan
    with pytest.raises(ValueError, match=r"<arrays>: line 5, column `gyro\[:, 1\]`: value is not finite: \"NaN\""):
        gyrocomp.Log(t, g, a)
    t, g, a = arrays()
    a[17, 2] = np.inf
    with pytest.raises(ValueError, match=r"line 17, column `accel\[:, 2\]`: value is not finite"):
        gyrocomp.Log(t, g, a)
    t, g, a = arrays()
    t[3] = np.nan
    with pytest.raises(ValueError, match=r"line 3, column `t`: value is not finite"):
        gyrocomp.Log(t, g, a)


def test_time_must_increase_with_a_plausible_step():
    t, g, a = arrays()
    t[7] = t[6]
    with pytest.raises(ValueError, match=r"line 7, column `t`: time does not increase: 0.06 after 0.06"):
        gyrocomp.Log(t, g, a)
    t, g, a = arrays()
    t[50:] += 100.0
    with pytest.raises(ValueError, match=r"line 50: column `t`: time step .* is outside"):
        gyrocomp.Log(t, g, a)
    t, g, a = arrays()
    with pytest.raises(ValueError, match="give the sample rate with option `rate_hz`"):
        gyrocomp.Log(gyro=g, accel=a)
    assert len(gyrocomp.Log(gyro=g, accel=a, rate_hz=100.0)) == 200


def test_the_readers_whole_log_checks():
    t, g, a = arrays(5)
    with pytest.raises(ValueError, match="<arrays>: only 5 samples; at least 10 are needed"):
        gyrocomp.Log(t, g, a)
    t, g, a = arrays()
    with pytest.raises(ValueError, match='the values look like g: try option `accel_unit="g"`'):
        gyrocomp.Log(t, g, a / 9.81)
    assert len(gyrocomp.Log(t, g, a / 9.81, accel_unit="g")) == 200
    with pytest.raises(ValueError, match='try option `gyro_unit="deg/s"`'):
        gyrocomp.Log(t, g + [0, 0, 100.0], a, name="x")
    with pytest.raises(ValueError, match="accelerometer value .* is beyond"):
        gyrocomp.Log(t, g, a * 60)


def test_a_files_error_is_the_command_lines(cli, tmp_path, at_root):
    text = (tmp_path / "in.csv")
    rows = ["t,gx,gy,gz,ax,ay,az"] + [f"{i / 100},0.01,0,0,0,0,-9.81" for i in range(50)]
    rows[20] = "0.19,0.01,nan,0,0,0,-9.81"
    text.write_text("\n".join(rows) + "\n")
    msg = cli_error(cli, "objective", text)
    with pytest.raises(ValueError) as e:
        gyrocomp.read_log(text)
    assert str(e.value) == msg
    with pytest.raises(ValueError) as e:
        gyrocomp.calibrate(str(text))
    assert str(e.value) == msg
    missing = tmp_path / "missing.csv"
    msg = cli_error(cli, "objective", missing)
    with pytest.raises(OSError) as e:
        gyrocomp.read_log(missing)
    assert str(e.value) == msg
    # a sections file that does not fit the log
    bad = tmp_path / "sections.json"
    bad.write_text('{"x_p": {"start": 10, "end": 99999}}')
    msg = cli_error(cli, "calibrate", SESSION, *REAL_ARGS, "--sections", bad, "--out", tmp_path / "p.json")
    with pytest.raises(ValueError) as e:
        gyrocomp.calibrate(SESSION, sections=str(bad), **REAL)
    assert str(e.value) == msg
    msg = cli_error(cli, "calibrate", SESSION, *REAL_ARGS, "--max-time-s=-1", "--out", tmp_path / "p.json")
    with pytest.raises(ValueError) as e:
        gyrocomp.calibrate(SESSION, max_time_s=-1, **REAL)
    assert "option `max_time_s`" in str(e.value) and as_flags(str(e.value)) == msg
    msg = cli_error(cli, "calibrate", SESSION, *REAL_ARGS, "--threads", "0", "--out", tmp_path / "p.json")
    with pytest.raises(ValueError) as e:
        gyrocomp.calibrate(SESSION, threads=0, **REAL)
    assert "option `threads`" in str(e.value) and as_flags(str(e.value)) == msg


def test_bad_options():
    t, g, a = arrays()
    log = gyrocomp.Log(t, g, a)
    with pytest.raises(ValueError, match="method: 'xyz' is not one of 'pso', 'moa', 'imoa', 'lm', 'imoa\\+lm'"):
        gyrocomp.calibrate(log, method="xyz")
    with pytest.raises(TypeError, match="unexpected keyword argument 'methd'"):
        gyrocomp.calibrate(log, methd="lm")
    with pytest.raises(TypeError, match="option `pop`"):
        gyrocomp.calibrate(log, pop="many")
    with pytest.raises(ValueError, match="option `pop`"):
        gyrocomp.calibrate(log, pop=-3)
    with pytest.raises(ValueError, match="reading options apply to logs given as paths"):
        gyrocomp.calibrate(log, gyro_unit="deg/s")
    with pytest.raises(ValueError, match="option `sections` gives 2 files for 1 logs"):
        gyrocomp.calibrate(log, sections=[{}, {}])
    with pytest.raises(ValueError, match="<params>: "):
        gyrocomp.compensate(log, {"q": [1.0, 2.0]})
    with pytest.raises(TypeError, match="expected a path, a dict or a Calibration"):
        gyrocomp.compensate(log, 3.5)
    with pytest.raises(ValueError, match="option `rebias` needs option `params`"):
        gyrocomp.survey(log, rebias=True)
    with pytest.raises(ValueError, match=r"option `every` must be a number within \[0.001, 1e7\] s"):
        gyrocomp.survey(log, every=0)
    with pytest.raises(TypeError, match="drilling has no option 'rpmm'; its options are rate_hz"):
        gyrocomp.simulate("drilling", rpmm=3)
    with pytest.raises(ValueError, match="invalid value \"fast\" for 'rpm': .*expected a number"):
        gyrocomp.simulate("drilling", rpm="fast")
    with pytest.raises(ValueError, match="is not one of 'turntable'"):
        gyrocomp.simulate_options("flight")
