"""The interrupt plumbing of the command line: what it prints and holds back (the signals
themselves are sent to real processes in ``test_sigterm_cli.py``)."""

from __future__ import annotations

import logging
import signal
import sys
from types import SimpleNamespace

import pytest

from pipeline.runs import interrupts


@pytest.fixture
def installed():
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    seen = []
    sys.unraisablehook = seen.append  # stands for the hook that was there before
    try:
        interrupts.install()
        yield seen
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        sys.unraisablehook = hook
        logging.getLogger(interrupts.OPTUNA_TRIAL_LOGGER).removeFilter(interrupts._QUIET)
        interrupts._pending = None


def test_interrupts__a_dropped_interrupt_is_noted_not_printed_and_raised_again(installed):
    with pytest.raises(interrupts.Terminated):
        interrupts._handler(signal.SIGTERM, None)  # as if it landed in a finalizer, which drops it
    sys.unraisablehook(SimpleNamespace(exc_value=interrupts.Terminated()))
    other = SimpleNamespace(exc_value=RuntimeError("a finalizer's own error"))
    sys.unraisablehook(other)
    assert installed == [other]  # the interrupt held back, anything else passed on
    with pytest.raises(interrupts.Terminated):
        interrupts.check()
    interrupts.check()  # once is enough


def test_interrupts__optunas_failed_trial_line_loses_only_an_interrupts_traceback(installed, caplog):
    logger = logging.getLogger(interrupts.OPTUNA_TRIAL_LOGGER)
    for err in (interrupts.Terminated(), ValueError("a crash")):
        try:
            raise err
        except BaseException:
            logger.warning("Trial 0 failed because of the following error: %r.", err, exc_info=True)
    interrupted, crashed = [r for r in caplog.records if r.name == interrupts.OPTUNA_TRIAL_LOGGER]
    assert "Terminated()" in interrupted.getMessage() and interrupted.exc_info is None
    assert crashed.exc_info is not None  # a real crash keeps its traceback
