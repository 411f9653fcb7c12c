"""Progress of a long evaluation: steps and coverage so far, so a large room is not silent.

A 2000x2000 room used to print nothing for minutes. An evaluation that has run for
:data:`QUIET_S` starts reporting: on a terminal one line rewritten in place about every
second, in logs (stderr not a terminal) one ``INFO`` line every :data:`LOG_EVERY_S`.
"""

from __future__ import annotations

import logging
import sys
import time

import numpy as np

log = logging.getLogger(__name__)
#: Seconds an evaluation runs before it reports anything (short ones stay quiet).
QUIET_S = 2.0
#: Seconds between two progress lines in logs.
LOG_EVERY_S = 10.0
#: Seconds between two updates of the terminal line.
TTY_EVERY_S = 1.0


class EvalProgress:
    """Reports ``step``, rows still playing and mean coverage of one planner's evaluation.

    Args:
        label: what is evaluated (a planner's name).
        tty: write a terminal line instead of log lines (default: whether stderr is a terminal).
    """

    def __init__(self, label: str, tty: bool | None = None) -> None:
        self.label = label
        self.tty = sys.stderr.isatty() if tty is None else tty
        self.start = time.monotonic()
        self._next = self.start + QUIET_S
        self._shown = False

    def update(self, step: int, alive: np.ndarray, dirty_left: np.ndarray, reachable: np.ndarray) -> None:
        """Called every step; reports when due (cheap otherwise)."""
        now = time.monotonic()
        if now < self._next:
            return
        coverage = float(np.mean(1.0 - dirty_left / np.maximum(reachable, 1)))
        line = (f"evaluating {self.label}: step {step}, {int(alive.sum())}/{alive.size} rows playing, "
                f"coverage {100 * coverage:.1f}% ({now - self.start:.0f} s)")
        if self.tty:
            sys.stderr.write("\r" + line + "\033[K")
            sys.stderr.flush()
            self._shown = True
            self._next = now + TTY_EVERY_S
        else:
            log.info(line)
            self._next = now + LOG_EVERY_S

    def close(self) -> None:
        """End the terminal line (nothing to do in logs)."""
        if self._shown:
            sys.stderr.write("\n")
            sys.stderr.flush()
