"""gyrocomp: calibrate the MEMS gyroscope of a drilling tool from numpy arrays.

Type stubs of the Rust extension (``gyrocomp._gyrocomp``). Every option is the command
line's under the same name with underscores for dashes; the defaults shown are the
command line's (``None`` for an option also means its default).
"""

import os
from typing import Any, Literal, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, os.PathLike[str]]
ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]
JsonInput = Union[PathLike, dict[str, Any], "Calibration"]
"""A params or sections input: a path, a JSON-like dict, or a Calibration."""

GyroUnit = Literal["rad/s", "deg/s"]
AccelUnit = Literal["m/s2", "g"]
Clock = Literal["auto", "as-is", "fit"]
Method = Literal["pso", "moa", "imoa", "lm", "imoa+lm"]
ObjectiveKind = Literal["auto", "eq5", "poses"]

class Log:
    """An IMU log in SI units: times (s), gyro (rad/s), accelerometer (m/s^2),
    optionally magnetometer, temperature (deg C) and measured depth (m).

    Built from arrays: ``t`` of shape (n,) (or ``rate_hz``: t = row / rate_hz),
    ``gyro``, ``accel``, ``mag`` of shape (n, 3); anything numpy turns into float64
    (numpy arrays, pandas frames and columns, lists). The reading options convert units
    as the command line's do, and every row goes through the CSV reader's checks with its
    messages: a NaN, time that does not increase, an implausible step, a wrong unit, a
    wrong shape or length raise ``ValueError`` (``line N`` in a message is row N of the
    arrays, 0-based).

    The log owns its samples: one pass in Rust (no Python loop, any strides) copies
    them out of the arrays while checking and converting them. ``t``, ``gyro``, ... are
    read-only numpy views of the log's own memory (no copy).
    """

    def __init__(
        self,
        t: ArrayLike | None = None,
        gyro: ArrayLike | None = None,
        accel: ArrayLike | None = None,
        mag: ArrayLike | None = None,
        *,
        temp_c: ArrayLike | None = None,
        md: ArrayLike | None = None,
        name: str | None = "<arrays>",
        rate_hz: float | None = None,
        gyro_unit: GyroUnit = "rad/s",
        accel_unit: AccelUnit = "m/s2",
        max_accel_g: float = 50.0,
        min_step_s: float = 1e-05,
        max_step_s: float = 10.0,
        gyro_scale: float | None = None,
        accel_scale: float | None = None,
        zero_offset: float = 0.0,
    ) -> None: ...
    @property
    def t(self) -> F64:
        """Sample times, s, shape (n,) (read-only view)."""
    @property
    def gyro(self) -> F64:
        """Gyro rates, rad/s, shape (n, 3) (read-only view)."""
    @property
    def accel(self) -> F64:
        """Accelerometer specific force, m/s^2, shape (n, 3) (read-only view)."""
    @property
    def mag(self) -> F64 | None:
        """Magnetometer, the log's unit, shape (n, 3), or None."""
    @property
    def temp_c(self) -> F64 | None:
        """Temperature, deg C, shape (n,), or None."""
    @property
    def md(self) -> F64 | None:
        """Measured depth, m, shape (n,), or None."""
    @property
    def name(self) -> str:
        """The log's name in messages: its file, or the name given."""
    @property
    def rate_hz(self) -> float:
        """Mean sample rate, Hz."""
    @property
    def duration_s(self) -> float:
        """First to last sample, s."""
    def __len__(self) -> int: ...
    def write_csv(self, path: PathLike) -> None:
        """Write the log as a canonical CSV (SI units, shortest round-trip values)."""

def read_log(
    path: PathLike,
    *,
    gyro_unit: GyroUnit = "rad/s",
    accel_unit: AccelUnit = "m/s2",
    rate_hz: float | None = None,
    max_accel_g: float = 50.0,
    min_step_s: float = 1e-05,
    max_step_s: float = 10.0,
    gyro_scale: float | None = None,
    accel_scale: float | None = None,
    zero_offset: float = 0.0,
    accel_file: PathLike | None = None,
) -> Log:
    """Read a log file as the command line does (CSV with a header and its aliases,
    whitespace-separated files, raw counts, imu_tk's pair with ``accel_file``)."""

class Calibration:
    """A calibration: what ``gyrocomp calibrate`` writes to params.json, as attributes.

    ``to_json()`` is the params.json text itself: the same bytes the command line
    writes for the same log and options, but for ``elapsed_s`` and the log's name.
    """

    @property
    def P(self) -> F64:
        """The compensation matrix (3, 3): omega = P (raw - bias - G f)."""
    @property
    def bias(self) -> F64:
        """The gyro bias, rad/s (3,)."""
    @property
    def bias_deg_s(self) -> F64:
        """The gyro bias, deg/s (3,)."""
    @property
    def G(self) -> F64 | None:
        """The g-sensitivity, rad/s per g (3, 3), or None."""
    @property
    def q(self) -> F64:
        """The paper's 12-vector Q = [P11 .. P33, bx, by, bz] (bias in rad/s)."""
    @property
    def method(self) -> str:
        """The method that found the model ("imoa", "lm", "imoa+lm", ...)."""
    @property
    def seed(self) -> int: ...
    @property
    def objective_kind(self) -> Literal["gravity", "poses"]:
        """The objective it ran on: the paper's eq. 5, or pose to pose."""
    @property
    def objective_reason(self) -> str: ...
    @property
    def objective_deg(self) -> float:
        """J at the estimate, deg."""
    @property
    def objective_initial_deg(self) -> float:
        """J at the nominal model, deg."""
    @property
    def evaluations(self) -> int: ...
    @property
    def iterations(self) -> int: ...
    @property
    def elapsed_s(self) -> float: ...
    @property
    def identifiability(self) -> dict[str, Any]:
        """Which of the 12 directions the log determines (``identifiable``,
        ``determined``, ``standard_errors``, ``poorly_determined``, ...)."""
    @property
    def parameters(self) -> list[dict[str, Any]]:
        """Each parameter: name, value, determined, standard_error (when determined)."""
    @property
    def history(self) -> dict[str, npt.NDArray[Any]]:
        """The convergence: ``iter``, ``evals``, ``best_deg`` arrays."""
    @property
    def accel(self) -> dict[str, Any] | None:
        """The accelerometer calibration applied (``T``, ``K``, ``bias_m_s2``)."""
    @property
    def logs(self) -> list[dict[str, Any]]:
        """Each log: bias, clock, static intervals, accelerometer fit, pose checks."""
    @property
    def warnings(self) -> list[str]: ...
    def to_json(self) -> str:
        """params.json's text."""
    def to_dict(self) -> dict[str, Any]:
        """params.json as a dict."""
    def save(self, path: PathLike) -> None:
        """Write params.json (atomically)."""

def calibrate(
    logs: Log | PathLike | Sequence[Log | PathLike],
    *,
    objective: ObjectiveKind = "auto",
    sections: JsonInput | Sequence[JsonInput] | None = None,
    accel_params: JsonInput | None = None,
    no_accel_fit: bool = False,
    clock: Clock = "auto",
    gravity: float | None = None,
    latitude: float | None = None,
    method: Method = "imoa",
    search: Literal["auto", "always"] = "auto",
    gyro_timing: Literal["leading", "trailing", "centred"] = "leading",
    gyro_delay_ms: float | None = None,
    seed: int = 1,
    pop: int = 50,
    iters: int | None = None,
    max_evals: int | None = None,
    target_deg: float | None = None,
    max_time_s: float | None = None,
    threads: int | None = None,
    p_half_width: float = 0.1,
    bias_half_width: float = 2.0,
    lm_mode: Literal["subspace", "prior"] = "subspace",
    lm_fixed_attitude: bool = False,
    lm_reference_offset: bool = False,
    imoa_reference: Literal["lm", "best"] = "lm",
    eq6: Literal["working", "printed"] = "working",
    ident_se: float = 0.1,
    no_team: bool = False,
    epoch_every: int | None = None,
    accel_window: float = 1.0,
    static_only: bool = False,
    aggregate: Literal["mean", "rms"] = "mean",
    align_window: float = 1.0,
    no_mag: bool = False,
    residual_floor: float = 0.05,
    gyro_unit: GyroUnit = "rad/s",
    accel_unit: AccelUnit = "m/s2",
    rate_hz: float | None = None,
    max_accel_g: float = 50.0,
    min_step_s: float = 1e-05,
    max_step_s: float = 10.0,
    gyro_scale: float | None = None,
    accel_scale: float | None = None,
    zero_offset: float = 0.0,
    accel_file: PathLike | None = None,
) -> Calibration:
    """Calibrate the gyro (and the accelerometer) from one or several logs of one
    sensor, as ``gyrocomp calibrate`` does (see ``gyrocomp calibrate --help`` and
    docs/cli.md for each option).

    ``logs``: a Log, a path, or a list of them (several sessions of one sensor: one P
    and G, a bias each). The reading options apply to paths. ``sections``: imucal's
    format, one per log. ``iters``: 500 for eq. 5; 100 in the pose-to-pose global stage.
    The GIL is released while the core works; the same seed gives the same result on
    any number of threads. Bad input raises ``ValueError`` with the command line's
    message; a file that cannot be read ``OSError``.
    """

def calibrate_defaults() -> dict[str, Any]:
    """The defaults of calibrate's options (the command line's), by option name."""

def objective(
    log: Log | PathLike,
    params: JsonInput | None = None,
    *,
    objective: ObjectiveKind = "auto",
    sections: JsonInput | None = None,
    epoch_every: int | None = None,
    accel_window: float = 1.0,
    static_only: bool = False,
    aggregate: Literal["mean", "rms"] = "mean",
    align_window: float = 1.0,
    no_mag: bool = False,
    latitude: float | None = None,
    residual_floor: float = 0.05,
    **read_options: Any,
) -> dict[str, Any]:
    """J of a log under a model (None: the raw gyro), as ``gyrocomp objective --json``:
    ``{"objective_deg", "objective", "epochs" | "transitions", "log", "samples",
    "warnings"}``. With params, J is evaluated on the log as the calibration saw it,
    reproducing its ``objective_deg`` (give the pose objective the calibration's
    ``sections``)."""

class Compensated:
    """A compensated log: what ``gyrocomp compensate`` writes, and what it did."""

    @property
    def log(self) -> Log: ...
    @property
    def t(self) -> F64:
        """Sample times, s (n,)."""
    @property
    def gyro(self) -> F64:
        """Compensated gyro rates, rad/s (n, 3)."""
    @property
    def accel(self) -> F64:
        """Accelerometer (calibrated when the params have an accel block), m/s^2."""
    @property
    def model(self) -> dict[str, Any]:
        """The model applied (P, bias_rad_s, q, ...; its bias re-estimated with rebias)."""
    @property
    def notes(self) -> list[str]: ...
    @property
    def warnings(self) -> list[str]: ...
    def write_csv(self, path: PathLike) -> None:
        """Write the compensated log as ``gyrocomp compensate --out`` does."""

def compensate(
    log: Log | PathLike,
    params: JsonInput,
    *,
    rebias: bool = False,
    no_accel: bool = False,
    clock: Clock = "auto",
    latitude: float | None = None,
    **read_options: Any,
) -> Compensated:
    """Apply a calibration to a log, as ``gyrocomp compensate``: the log on its clock,
    the params' accelerometer block applied, omega = P (raw - bias - G f)."""

def survey(
    log: Log | PathLike,
    params: JsonInput | None = None,
    *,
    every: float = 30.0,
    every_m: float | None = None,
    truth: PathLike | None = None,
    accel_window: float = 1.0,
    align_window: float = 1.0,
    latitude: float | None = None,
    rebias: bool = False,
    no_accel: bool = False,
    clock: Clock = "auto",
    **read_options: Any,
) -> dict[str, Any]:
    """Inclination, toolface (and azimuth) every ``every`` s, accelerometer vs gyro, as
    ``gyrocomp survey``; with ``every_m``, stations by measured depth. Returns
    ``{"stations": {column: array}, "csv": str, ...}`` with survey.csv's columns; with
    ``truth`` (a truth_inclination.csv: ``t_s``, ``inc_true_deg``), also ``"truth"``:
    the stations in its span and the gyro's and the accelerometer's RMS against it, as
    ``gyrocomp survey --truth``."""

def allan(
    log: Log | PathLike,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    threads: int | None = None,
    **read_options: Any,
) -> dict[str, Any]:
    """The noise of a static log, as ``gyrocomp allan --json``: six axes' overlapping
    Allan deviation and fitted noise terms."""

class Simulation:
    """A simulated log and its truth."""

    @property
    def log(self) -> Log: ...
    @property
    def truth(self) -> dict[str, Any]:
        """truth.json: scenario, seeds, the sensor, the true model, the phases."""
    @property
    def true_angles(self) -> dict[str, F64]:
        """``t_s``, ``inc_true_deg``, ``gtf_true_deg`` of every sample."""
    def write(self, dir: PathLike) -> None:
        """Write imu.csv, truth.json, truth_inclination.csv (``simulate --out``)."""

def simulate(
    scenario: Literal["turntable", "multiaxis", "drilling", "handheld"],
    *,
    seed: int = 1,
    truth: PathLike | dict[str, Any] | None = None,
    out: PathLike | None = None,
    **options: Any,
) -> Simulation:
    """Simulate a log with known truth, as ``gyrocomp simulate SCENARIO``. Options are
    the library's names of the scenario's parameters, which the command line spells with
    dashes (``duration_s=600``, ``tool_seed=2``, ``mag=True``, ``pose_min_s=8``):
    ``simulate_options(scenario)`` lists them with their defaults."""

def simulate_options(scenario: str) -> str:
    """The scenario's options with their defaults, one ``name = default`` a line (the
    names carry their units; ``gyrocomp simulate SCENARIO --help`` describes each)."""
