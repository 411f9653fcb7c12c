"""``python -m pipeline.ui`` on what a user mistypes: one line, exit status 2, nothing created.

A junk file, a mistyped path, a folder, an Optuna storage; a port in use, out of range, or a
host not of this machine: each is said in one line before ``mlflow server`` starts (it used
to print a SQLAlchemy traceback, make an empty store and say "no runs yet", or log a dozen
lines and exit with code 3).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.ui import main

ROOT = Path(__file__).resolve().parents[2]


def ui(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    # Without MLFLOW_TRACKING_URI: an earlier test's mlflow.set_tracking_uri exports it, and the
    # default store is what these tests look at.
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    return subprocess.run([sys.executable, "-m", "pipeline.ui", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120, env={**env, "PYTHONPATH": str(ROOT)})


def _store(folder: Path) -> str:
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{folder}/mlflow.db"
    MlflowClient(tracking_uri=uri).create_experiment("cleaning-robot")
    return uri


@pytest.mark.parametrize("what, make, words", [
    ("junk file", lambda d: (d / "junk.db").write_bytes(bytes(range(256)) * 8) and "junk.db",
     "'{d}/junk.db' is not a SQLite database"),
    ("mistyped path", lambda d: "mlfow.db", "no such file '{d}/mlfow.db'"),
    ("mistyped folder", lambda d: "nope/mlflow.db", "no such file '{d}/nope/mlflow.db'"),
    ("folder", lambda d: (d / "f").mkdir() or "f", "a folder '{d}/f'"),
    ("optuna storage", lambda d: __import__("optuna").create_study(storage=f"sqlite:///{d}/o.db") and "o.db",
     "holds no MLflow tables: it is an Optuna storage"),
    ("in memory", lambda d: ":memory:", "an in-memory SQLite store holds no runs"),
])
def test_ui__a_store_that_is_not_there_is_one_line_and_nothing_is_created(tmp_path, capsys, what, make, words):
    name = make(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    assert main([f"tracking.uri=sqlite:///{name if name == ':memory:' else tmp_path / name}", "serve=false"]) == 2
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: tracking.uri: ") and "Traceback" not in out.err, out.err
    assert words.format(d=tmp_path) in lines[0] and out.out == ""
    assert sorted(tmp_path.rglob("*")) == before  # no folder, no database made


def test_ui__the_default_store_missing_is_said_not_made(tmp_path):
    out = ui(["serve=false"], tmp_path)
    assert out.returncode == 2 and f"no such file '{tmp_path}/mlflow.db'" in out.stderr
    assert list(tmp_path.iterdir()) == []


def test_ui__a_port_in_use_or_out_of_range_or_a_foreign_host_is_one_line_before_the_server(tmp_path, capsys):
    uri = _store(tmp_path)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        out = ui([f"tracking.uri={uri}", f"port={port}"], tmp_path)  # the real command, exit status and all
    assert out.returncode == 2 and out.stderr.strip() == (
        f"error: pipeline.ui: port {port} on 127.0.0.1 is in use (another server?); expected a free port, "
        f"e.g. port={port + 1}")
    capsys.readouterr()  # what making the store logged
    for port in ("99999", "0", "-1", "http"):  # the same entry point in this process (no interpreter each)
        assert main([f"tracking.uri={uri}", f"port={port}"]) == 2
        assert capsys.readouterr().err.strip() == (
            f"error: pipeline.ui: port expected a number from 1 to 65535, got {port!r}")
    assert main([f"tracking.uri={uri}", "host=192.0.2.1"]) == 2  # TEST-NET-1: no machine's own address
    err = capsys.readouterr().err
    assert "cannot listen on 192.0.2.1:5000" in err
    assert "host=127.0.0.1 (this machine only)" in err and len(err.strip().splitlines()) == 1


def test_ui__an_existing_store_still_prints_its_links(tmp_path, capsys):
    uri = _store(tmp_path)
    assert main([f"tracking.uri={uri}", "serve=false", "port=5999"]) == 0
    assert "cleaning-robot: runs table  http://127.0.0.1:5999/#/experiments/1/runs" in capsys.readouterr().out
