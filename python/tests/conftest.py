"""Shared fixtures: the repository, the shipped real log, the command line built from
this checkout (the comparisons need the CLI of the same source as the module)."""

import json
import os
import pathlib
import re
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data" / "imucal_ferraris"
# the paths as the command line is given them, relative to the repository's root
REL_DATA = "../shared/data/imucal_ferraris"
SESSION = f"{REL_DATA}/session.csv"
SECTIONS = f"{REL_DATA}/sections.json"
REAL = dict(gyro_unit="deg/s", rate_hz=102.4)
REAL_ARGS = ["--gyro-unit", "deg/s", "--rate-hz", "102.4"]


@pytest.fixture(scope="session")
def cli():
    """The `gyrocomp` binary of this checkout (`cargo build --release`, a no-op when it is
    up to date; .ci/run has built it already)."""
    exe = os.environ.get("GYROCOMP_CLI")
    if exe:
        return exe
    if shutil.which("cargo") is None:
        pytest.skip("cargo is not installed: the command line cannot be built")
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "gyrocomp"],
        cwd=ROOT,
        check=True,
    )
    return str(ROOT / "target" / "release" / "gyrocomp")


@pytest.fixture
def at_root(monkeypatch):
    """Run from the repository's root (the relative data paths resolve there)."""
    monkeypatch.chdir(ROOT)
    return ROOT


def run(cli, *args, ok=True):
    """Run the command line from the repository's root; its CompletedProcess."""
    p = subprocess.run([cli, *map(str, args)], cwd=ROOT, capture_output=True, text=True)
    if ok and p.returncode != 0:
        raise AssertionError(f"gyrocomp {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p


def as_flags(msg):
    """A Python message in the command line's spelling: each ``option `name` `` as
    `--name`, ``option `name="v"` `` as `--name v` (gyrocomp::spelling, the other way)."""
    def flag(m):
        value = f" {m[2]}" if m[2] is not None else ""
        return "--" + m[1].replace("_", "-") + value
    return re.sub(r'option `([a-z][a-z0-9_]*)(?:="?([^`"]*)"?)?`', flag, msg)


def cli_error(cli, *args):
    """The message the command line prints for a failing command (after `error: `)."""
    p = run(cli, *args, ok=False)
    assert p.returncode == 2, p.stderr
    line = [l for l in p.stderr.splitlines() if l.startswith("error: ")][-1]
    return line[len("error: "):]


# params.json fields that legitimately differ between two runs of one calibration: the
# wall time. (The log's name also appears in `log`, `logs[i].log` and the warnings; the
# tests give Python logs the command line's path, so that names agree too.)
TIMING = ("elapsed_s",)


def differences(a, b, path=""):
    """Every path where two JSON values differ (numbers compared exactly)."""
    out = []
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            p = f"{path}/{k}"
            if k in TIMING and path == "":
                continue
            if k not in a or k not in b:
                out.append(f"{p}: only in {'python' if k in a else 'cli'}")
            else:
                out += differences(a[k], b[k], p)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} vs {len(b)} entries")
        else:
            for i, (x, y) in enumerate(zip(a, b)):
                out += differences(x, y, f"{path}[{i}]")
    elif type(a) is not type(b) or a != b:
        out.append(f"{path}: python {a!r} vs cli {b!r}")
    return out


def assert_same_params(py_text, cli_path):
    """Python's params.json text against the command line's file: the same document, every
    number bit for bit, but for the timing; and the same text but for that line."""
    cli_text = pathlib.Path(cli_path).read_text()
    a, b = json.loads(py_text), json.loads(cli_text)
    assert isinstance(a["elapsed_s"], float) and isinstance(b["elapsed_s"], float)
    diff = differences(a, b)
    assert not diff, "\n".join(diff[:20])

    def without_timing(t):
        return [l for l in t.splitlines() if not l.startswith('  "elapsed_s":')]

    assert without_timing(py_text) == without_timing(cli_text)
