"""The run lock: one owner at a time, and a killed owner never leaves it stuck."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from components.training.run_state.run_lock import RunLock, RunLocked

ROOT = Path(__file__).resolve().parents[2]


def test_run_lock__a_second_owner_is_refused_with_the_first_ones_pid(tmp_path):
    first = RunLock(tmp_path / "run")
    with pytest.raises(RunLocked, match=f"process {os.getpid()} is training it now"):
        RunLock(tmp_path / "run")
    first.release()
    RunLock(tmp_path / "run").release()


def test_run_lock__a_killed_owner_does_not_leave_it_stuck(tmp_path):
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from components.training.run_state.run_lock import RunLock; "
            f"lock = RunLock({str(tmp_path / 'run')!r}); print('held', flush=True); import time; time.sleep(120)")
    owner = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert owner.stdout.readline().strip() == "held"
        with pytest.raises(RunLocked, match=f"process {owner.pid}"):
            RunLock(tmp_path / "run")
    finally:
        owner.send_signal(signal.SIGKILL)
        owner.wait()
    time.sleep(0.1)
    RunLock(tmp_path / "run").release()  # the OS dropped the dead owner's lock
