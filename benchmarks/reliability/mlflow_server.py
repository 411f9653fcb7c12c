"""A real ``mlflow server`` for the fault matrix and the tests, in a process group of its own.

``mlflow server`` starts uvicorn and a job runner with its consumers as children; killing
the first process leaves them serving. :func:`kill_server` ends the whole group at once,
as a crash or ``docker kill`` would.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

#: A loaded 2-core machine takes a minute or more to start a server; an idle one seconds.
START_S = 300


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(store: Path, port: int) -> subprocess.Popen:
    """``mlflow server`` on ``127.0.0.1:port`` over ``store/mlflow.db`` (artefacts served by it), answering."""
    store.mkdir(parents=True, exist_ok=True)
    with (store / "server.log").open("a") as log:
        proc = subprocess.Popen([sys.executable, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port),
                                 "--backend-store-uri", f"sqlite:///{store}/mlflow.db", "--artifacts-destination",
                                 str(store / "artefacts"), "--workers", "1"], cwd=store, stdout=subprocess.DEVNULL,
                                stderr=log, start_new_session=True)
    deadline = time.time() + START_S
    while True:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=2)
            return proc
        except OSError:
            if proc.poll() is not None or time.time() > deadline:
                kill_server(proc)
                raise RuntimeError(f"mlflow server did not start: {(store / 'server.log').read_text()[-2000:]}")
            time.sleep(0.5)


def kill_server(proc: subprocess.Popen) -> None:
    """SIGKILL to the server's whole process group (uvicorn, the job runner and its consumers too)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)
