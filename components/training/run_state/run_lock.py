"""One process at a time owns a run's checkpoint folder.

Two resumes of one killed run used to both train and both write ``last.pt`` (65 duplicated
metric steps, two model versions). The owner holds ``fcntl.flock`` on ``<run folder>/lock``:
the OS releases it when the process ends however it ends (``kill -9`` included), so a killed
owner never leaves the run stuck, and there is no stale-lock guessing.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

LOCK_FILE = "lock"


class RunLocked(RuntimeError):
    """Another live process owns the run (its pid, when it wrote it, is :attr:`pid`)."""

    def __init__(self, folder: Path, pid: int | None) -> None:
        self.folder, self.pid = folder, pid
        who = f"process {pid}" if pid is not None else "another process"
        super().__init__(f"{who} is training it now (lock {str(folder / LOCK_FILE)!r})")


class RunLock:
    """An exclusive, non-blocking lock on a run folder; released by :meth:`release` or at process exit.

    Args:
        folder: the run's checkpoint folder (created if missing).

    Raises:
        RunLocked: another live process holds it.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._fd: int | None = os.open(self.folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _read_pid(self._fd)
            os.close(self._fd)
            self._fd = None
            raise RunLocked(self.folder, pid) from None
        os.ftruncate(self._fd, 0)
        os.write(self._fd, str(os.getpid()).encode())  # for the message a second process shows

    def release(self) -> None:
        """Give the run up (closing the descriptor drops the lock)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __del__(self) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None
