"""Ctrl-C that is never lost.

Python raises ``KeyboardInterrupt`` wherever the main thread happens to be when SIGINT
arrives. If that is inside a finalizer or a weak-reference callback (SQLAlchemy runs some
during garbage collection), Python prints "Exception ignored in ..." and drops it, and the
training went on as if nothing had been pressed. :func:`install` keeps a note of the
signal as well, and :func:`check` (called after every training iteration and before a run
is marked finished) raises ``KeyboardInterrupt`` again when the first one was swallowed.
"""

from __future__ import annotations

import signal
from types import FrameType

_pressed = False


def _handler(signum: int, frame: FrameType | None) -> None:
    global _pressed
    _pressed = True
    raise KeyboardInterrupt


def install() -> None:
    """Take over SIGINT, unless it is ignored (a background job: then it stays ignored)."""
    global _pressed
    _pressed = False
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _handler)


def check() -> None:
    """Raise ``KeyboardInterrupt`` if SIGINT came since :func:`install` (once is enough)."""
    global _pressed
    if _pressed:
        _pressed = False
        raise KeyboardInterrupt
