"""How a tracked run ends when its work stops early: the state it is really in, and why.

Anything that stops a run after it exists (a full disk, a store that stops answering, a
crash) ends it FAILED with the one-line reason as its ``error`` tag; an interrupt (Ctrl-C,
SIGINT, SIGTERM) or a pruned study trial ends it KILLED. Without this MLflow's exit hook would mark
a crashed run FINISHED, or leave it RUNNING.
"""

from __future__ import annotations

import logging
import signal

import optuna

from components.tracking.mlflow_run import TrackedRun
from pipeline.runs.interrupts import signal_of
from pipeline.runs.outage import give_up_on_store, is_outage, note_run
from pipeline.settings.command_line import one_line

log = logging.getLogger(__name__)
#: Run tag holding the one-line reason a run failed or was stopped.
ERROR_TAG = "error"


def reason(err: BaseException) -> str:
    """``err`` in one line: its type and message (an interrupt is just "interrupted")."""
    if isinstance(err, KeyboardInterrupt):
        return f"interrupted ({signal.Signals(signal_of(err)).name})"
    text = one_line(err) or "no message"
    return f"{type(err).__name__}: {text}"


def end_status(err: BaseException) -> str:
    """``KILLED`` for an interrupt or a pruned trial (stopped on purpose), ``FAILED`` otherwise."""
    return "KILLED" if isinstance(err, (KeyboardInterrupt, optuna.TrialPruned)) else "FAILED"


def end_run(tracker: TrackedRun, err: BaseException) -> None:
    """End ``tracker``'s run in the state ``err`` leaves it in, with the reason as a tag.

    Never raises: the store itself may be what failed (a full disk under SQLite), and the
    error the user sees must stay the original one. After a tracking server stopped
    answering, each step is tried once, without MLflow's retries, and ``err`` keeps whether
    the run's end reached the store (:mod:`pipeline.runs.outage`: the error line says so).
    """
    status, outage = end_status(err), is_outage(err)
    if outage:
        give_up_on_store()
    steps = [lambda: tracker.set_tags({ERROR_TAG: reason(err)})] if status == "FAILED" or \
        isinstance(err, KeyboardInterrupt) else []
    steps += [tracker.flush, lambda: tracker.finish(status)]
    ended = True
    for step in steps:  # each on its own: a tag that cannot be written still lets the run end
        try:
            step()
        except Exception as second:  # noqa: BLE001 - reported, the first error wins
            ended = False
            if is_outage(second):  # the server went away meanwhile: the other steps are tried once
                give_up_on_store()
            if not outage:  # an outage's line says it
                log.warning("run %s: could not record its end (%s): %s", tracker.run_id, status,
                            one_line(second, 200))
    if outage:
        note_run(err, f"{tracker.run_name} ({tracker.run_id})", ended)
