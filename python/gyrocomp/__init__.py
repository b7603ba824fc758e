"""gyrocomp: calibrate the MEMS gyroscope of a drilling tool from numpy arrays.

The Rust library behind the ``gyrocomp`` command line, as a Python module: the
12-parameter error model omega = P (raw - b) (with the optional g-sensitivity G),
PSO, MOA, the paper's IMOA and Levenberg-Marquardt, the real-log pipeline (clock fit,
static detection, accelerometer calibration, pose-to-pose objective, self-check),
survey, Allan deviation and the simulators.

    import gyrocomp
    log = gyrocomp.Log(gyro=g, accel=a, rate_hz=102.4, gyro_unit="deg/s")
    cal = gyrocomp.calibrate(log, sections="sections.json")
    omega = gyrocomp.compensate(log, cal).gyro      # (n, 3), rad/s

Options are the command line's, with underscores for dashes, and so are their
defaults; ``cal.to_json()`` is the params.json ``gyrocomp calibrate`` writes for the
same log and options. Bad input raises ``ValueError`` with the command line's message.
See docs/python.md.
"""

from ._gyrocomp import (
    Calibration,
    Compensated,
    Log,
    Simulation,
    __version__,
    allan,
    calibrate,
    calibrate_defaults,
    compensate,
    objective,
    read_log,
    simulate,
    simulate_options,
    survey,
)

__all__ = [
    "Calibration",
    "Compensated",
    "Log",
    "Simulation",
    "__version__",
    "allan",
    "calibrate",
    "calibrate_defaults",
    "compensate",
    "objective",
    "read_log",
    "simulate",
    "simulate_options",
    "survey",
]
