"""Ctrl-C and SIGTERM that are never lost, and end a run in its true state.

Python raises ``KeyboardInterrupt`` wherever the main thread happens to be when SIGINT
arrives. If that is inside a finalizer or a weak-reference callback (SQLAlchemy runs some
during garbage collection), Python prints "Exception ignored in ..." and drops it, and the
training went on as if nothing had been pressed. :func:`install` keeps a note of the
signal as well, and :func:`check` (called after every training iteration and before a run
is marked finished) raises it again when the first one was swallowed; the "Exception ignored"
traceback Python would print for it is held back.

SIGTERM (what ``timeout``, ``docker stop`` and job schedulers send) is handled the same way:
it raises :class:`Terminated`, a ``KeyboardInterrupt``, so the run ends KILLED, a study's
trial FAIL, and the command exits with status 143. Optuna logs the interrupt that ends a
trial with its traceback; :func:`install` keeps the line and drops the traceback (the
command's own ``interrupted:`` line says what happened).
"""

from __future__ import annotations

import logging
import signal
import sys
from types import FrameType
from typing import Any

#: The logger Optuna reports a failed trial on (with the exception's traceback).
OPTUNA_TRIAL_LOGGER = "optuna.study._optimize"


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: stop as for Ctrl-C."""

    signum = signal.SIGTERM


_pending: int | None = None


def _handler(signum: int, frame: FrameType | None) -> None:
    global _pending
    _pending = signum
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


class _NoInterruptTraceback(logging.Filter):
    """Keep a log record but drop its traceback when it is an interrupt's."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and isinstance(record.exc_info[1], KeyboardInterrupt):
            record.exc_info = None
        return True


_QUIET = _NoInterruptTraceback()
_previous_unraisable = sys.unraisablehook


def _unraisable(info: Any) -> None:
    """An interrupt Python had to drop (it landed in a finalizer) is noted, not printed as a traceback."""
    if isinstance(info.exc_value, KeyboardInterrupt) and _pending is not None:
        return  # check() raises it again after the current training iteration
    _previous_unraisable(info)


def install() -> None:
    """Take over SIGINT and SIGTERM, unless ignored (a background job's SIGINT stays ignored)."""
    global _pending, _previous_unraisable
    _pending = None
    logging.getLogger(OPTUNA_TRIAL_LOGGER).addFilter(_QUIET)  # a filter added twice is kept once
    if sys.unraisablehook is not _unraisable:  # other exceptions still reach the hook that was there
        _previous_unraisable, sys.unraisablehook = sys.unraisablehook, _unraisable
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _handler)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _handler)


def check() -> None:
    """Raise the interrupt again if a signal came since :func:`install` (once is enough)."""
    global _pending
    if _pending is not None:
        signum, _pending = _pending, None
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def signal_of(err: BaseException) -> int:
    """The signal an interrupt stands for: SIGTERM for :class:`Terminated`, else SIGINT."""
    return int(getattr(err, "signum", signal.SIGINT))
