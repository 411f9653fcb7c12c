"""Run ``python -m pipeline.run`` in this process: the real argv handling, Hydra and error report,
without a new interpreter's start-up (seconds each on a busy 2-core machine)."""

from __future__ import annotations

import contextlib
import io
import os
import runpy
import sys
from pathlib import Path

import mlflow


def run_cli(args: list[str], cwd: Path) -> tuple[int, str]:
    """``python -m pipeline.run ARGS`` in ``cwd``, run as ``__main__`` here; (exit status, stderr)."""
    err = io.StringIO()
    old_argv, old_cwd, old_uri = sys.argv, os.getcwd(), mlflow.get_tracking_uri()
    sys.argv = ["pipeline.run", *args]
    os.chdir(cwd)
    code = 0
    try:
        with contextlib.redirect_stderr(err):
            runpy.run_module("pipeline.run", run_name="__main__", alter_sys=True)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        sys.argv = old_argv
        os.chdir(old_cwd)
        if mlflow.active_run() is not None:
            mlflow.end_run()
        mlflow.set_tracking_uri(old_uri)
    return code, err.getvalue()


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def assert_one_line_error(code: int, stderr: str, message: str = "") -> str:
    """Exit status 2, exactly one ``error:`` line (containing ``message``), no traceback."""
    assert "Traceback" not in stderr, stderr[-2000:]
    lines = error_lines(stderr)
    assert code == 2 and len(lines) == 1, (code, stderr[-2000:])
    assert message in lines[0], lines[0]
    return lines[0]
