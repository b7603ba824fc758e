#!/usr/bin/env python3
"""Run every command block of README.md as written, in order, from the repository's root.

A block fenced as ```sh runs in bash (-euo pipefail), one fenced as ```python in Python;
blocks fenced otherwise (```text: the command synopsis, the layout) are not commands.
Python and pip are a fresh virtual environment's (.venv-readme), first on PATH, as a
user's would be after `python3 -m venv` and `activate`. Matplotlib draws off screen.

Run by .ci/run on a clean clone: the README's test command (`cargo test --release`, in
the first block) is run here, once, as written.
"""

import os
import re
import shutil
import subprocess
import sys
import time
import venv

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FENCE = re.compile(r"^```(\w*)\s*$")


def blocks(text):
    """(line, language, body) of every fenced block."""
    out, lang, start, body = [], None, 0, []
    for n, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line)
        if m and lang is None:
            lang, start, body = m.group(1), n, []
        elif line.strip() == "```" and lang is not None:
            out.append((start, lang, "\n".join(body) + "\n"))
            lang = None
        elif lang is not None:
            body.append(line)
    if lang is not None:
        sys.exit(f"README.md:{start}: a block is never closed")
    return out


def main():
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        runnable = [b for b in blocks(f.read()) if b[1] in ("sh", "python")]
    if not runnable:
        sys.exit("README.md: no ```sh or ```python block to run")
    env_dir = os.path.join(ROOT, ".venv-readme")
    shutil.rmtree(env_dir, ignore_errors=True)
    venv.EnvBuilder(with_pip=True).create(env_dir)
    env = dict(os.environ)
    env["VIRTUAL_ENV"] = env_dir
    env["PATH"] = os.path.join(env_dir, "bin") + os.pathsep + env["PATH"]
    env["MPLBACKEND"] = "Agg"
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    for line, lang, body in runnable:
        print(f"--- README.md:{line} ({lang})\n{body}", flush=True)
        start = time.time()
        if lang == "sh":
            cmd = ["bash", "-euo", "pipefail", "-c", body]
        else:
            cmd = [os.path.join(env_dir, "bin", "python"), "-c", body]
        r = subprocess.run(cmd, cwd=ROOT, env=env)
        took = time.time() - start
        if r.returncode != 0:
            sys.exit(f"README.md:{line}: the block failed (exit {r.returncode}) after {took:.0f} s")
        print(f"--- README.md:{line}: ok in {took:.0f} s", flush=True)


if __name__ == "__main__":
    main()
