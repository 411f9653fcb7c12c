"""A tracking server that stops answering during a run: a bounded wait, then one line.

MLflow retries each HTTP request 7 times with exponential backoff (about 4 minutes) and
waits up to 120 s for each answer. A training whose server was killed froze at its next
metric flush with no message, then spent as long again on each call that ends the run, and
was still alive after 6 minutes. The command line bounds that wait instead
(:func:`bound_http_retries`: 3 retries 2, 4 and 8 s apart, 20 s for each answer, so a
server that is gone is given up after about 15 s and one that hangs after about 95 s); a
variable the user sets in the environment wins. Once the store failed, the calls that would
end the run are tried once each, without retries (:func:`give_up_on_store`): the server
cannot mark the run FAILED then, and the error line says so. The checkpoint was written
before the metrics it holds were sent (:mod:`pipeline.train.metrics_queue`), so
``train.resume=true`` continues the run, with nothing lost, once the server answers.
"""

from __future__ import annotations

import os

from mlflow.exceptions import MlflowException

#: MLflow's HTTP settings the command line bounds, unless the environment sets them.
HTTP_LIMITS = {"MLFLOW_HTTP_REQUEST_MAX_RETRIES": "3", "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": "2",
               "MLFLOW_HTTP_REQUEST_TIMEOUT": "20"}
#: What MLflow's REST client says when a request got no answer after its retries.
_NO_ANSWER = ("failed with exception", "Max retries exceeded", "too many 5")


def bound_http_retries() -> None:
    """Bound how long an MLflow HTTP call may wait for a server (see the module's text)."""
    for name, value in HTTP_LIMITS.items():
        os.environ.setdefault(name, value)


def is_outage(err: BaseException) -> bool:
    """Whether ``err`` is the tracking server not answering (refused, timed out, 5xx after retries)."""
    if not isinstance(err, MlflowException):
        return False
    text = str(err)
    return text.startswith("API request to ") and any(words in text for words in _NO_ANSWER)


#: The retries the failed call was given (the environment's value before :func:`give_up_on_store`).
_retries_given: list[str] = []


def give_up_on_store() -> None:
    """From now on an MLflow HTTP call is tried once and waits at most 5 s (the process is ending)."""
    if not _retries_given:
        _retries_given.append(os.environ.get("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "7"))
    os.environ.update({"MLFLOW_HTTP_REQUEST_MAX_RETRIES": "0", "MLFLOW_HTTP_REQUEST_TIMEOUT": "5"})


def note_run(err: BaseException, run: str, ended: bool) -> None:
    """Keep on ``err`` which run the outage hit (``name (id)``) and whether its end reached the store."""
    err.tracking_run = (run, ended)  # type: ignore[attr-defined]


def outage_line(err: BaseException) -> str:
    """The one line for a server that stopped answering (and the run it left open, if any)."""
    text = " ".join(str(err).split())
    url = text[len("API request to "):].split(" failed", 1)[0]
    server = url.split("/api/", 1)[0] if "/api/" in url else url
    cause = "connection refused" if "refused" in text.lower() else "timed out" if "timed out" in text.lower() \
        else "no answer"
    retries = (_retries_given or [os.environ.get("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "7")])[0]
    run, ended = getattr(err, "tracking_run", (None, False))
    if run is None:
        where = "run the command again once the server answers"
    else:
        state = "is marked FAILED" if ended else "could not be marked FAILED there and shows RUNNING"
        where = f"the run {run} {state}; a training's checkpoint is kept: train.resume=true continues it once " \
                "the server answers"
    return (f"tracking.uri: the server {server} stopped answering ({cause}, after {retries} retries; "
            f"MLFLOW_HTTP_REQUEST_MAX_RETRIES and MLFLOW_HTTP_REQUEST_TIMEOUT set how long to wait); {where}")
