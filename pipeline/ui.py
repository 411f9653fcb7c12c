"""``python -m pipeline.ui``: the MLflow UI on the project's store, with the links that answer.

MLflow 3.18 opens every experiment in its GenAI view unless the address says otherwise
(:mod:`components.tracking.links`), so this command prints the direct links first: each
experiment's runs table in the model-training view (a study's: its training runs, best
objective first) and, for each study, its parent run's page (the results table) and the
compare view of its training runs. Then it becomes
``mlflow server`` on that store (same process id, so stopping it stops the server).

Usage: ``python -m pipeline.ui [tracking.uri=sqlite:///mlflow.db] [host=127.0.0.1] [port=5000]
[serve=true]`` (``serve=false``: print the links and exit).
"""

from __future__ import annotations

import json
import errno
import os
import socket
import sys
from collections.abc import Sequence

from mlflow.tracking import MlflowClient

from components.tracking.links import TRAINING_VIEW, run_page_url
from components.tracking.schema import OBJECTIVE
from components.tracking.store import DEFAULT_URI, store_error
from components.tracking.store_guard import check_existing_store
from components.tracking.tags import COLUMNS_TAG, COMPARE_TAG, ROLE_TAG
from components.tracking.views import default_view, experiment_kind

KEYS = {"tracking.uri": None, "host": "127.0.0.1", "port": "5000", "serve": "true"}
#: The experiments list in the model-training view: where the UI's address should land.
EXPERIMENTS_PAGE = f"#/experiments?{TRAINING_VIEW}"


def main(argv: Sequence[str]) -> int:
    try:
        args = parse(argv)
        uri = check_existing_store(args["tracking.uri"])  # nothing is created for a mistyped path
        base = f"http://{args['host']}:{args['port']}/"
        try:
            found = links(uri, base)
        except Exception as err:  # noqa: BLE001 - whatever the store raises (SQLAlchemy's own), one line
            raise store_error(uri, err) from err
        if args["serve"] == "true":
            check_port(str(args["host"]), int(str(args["port"])))
    except ValueError as err:  # TrackingError included
        print(f"error: {err}", file=sys.stderr)
        return 2
    # The bare address opens MLflow's GenAI welcome page: the first link is the experiments list in the
    # model-training view (each experiment's description says what it holds).
    print(f"MLflow UI for {uri} at {base}{EXPERIMENTS_PAGE} (model-training view; in the sidebar, 'Model training' "
          "keeps it for the browser):")
    width = max((len(what) for what, _ in found), default=0)
    for what, url in found:
        print(f"  {what:<{width}}  {url}")
    if not found:
        print(f"  (no runs yet in {uri}; default store {DEFAULT_URI})")
    sys.stdout.flush()
    if args["serve"] == "false":
        return 0
    command = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", uri, "--host", str(args["host"]),
               "--port", str(args["port"]), "--workers", "1"]
    os.execv(sys.executable, command)  # the server takes this process over
    return 0  # pragma: no cover - execv does not return


def parse(argv: Sequence[str]) -> dict[str, str | None]:
    """``key=value`` arguments over :data:`KEYS`; ValueError naming the allowed keys otherwise."""
    out = dict(KEYS)
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in KEYS:
            raise ValueError(f"pipeline.ui: expected key=value with a key of {sorted(KEYS)}, got {arg!r}")
        out[key] = value
    if not str(out["port"]).isdigit() or not 1 <= int(str(out["port"])) <= 65535:
        raise ValueError(f"pipeline.ui: port expected a number from 1 to 65535, got {out['port']!r}")
    if out["serve"] not in ("true", "false"):
        raise ValueError(f"pipeline.ui: serve expected true or false, got {out['serve']!r}")
    return out


def links(uri: str, base: str) -> list[tuple[str, str]]:
    """``(what, address)`` for every experiment of the store and every study parent in it.

    Each experiment's runs table opens on a default view saved on the experiment
    (:func:`components.tracking.views.default_view`): the columns that answer, not Dataset or Source.
    """
    client = MlflowClient(tracking_uri=uri)
    out = []
    for exp in sorted(client.search_experiments(), key=lambda e: int(e.experiment_id) if e.experiment_id.isdigit()
                      else 0):
        if exp.name == "Default" and not client.search_runs([exp.experiment_id], max_results=1):
            continue
        parents = client.search_runs([exp.experiment_id], f"tags.{ROLE_TAG} = 'parent'",
                                     order_by=["attributes.start_time ASC"])
        if parents:  # a study's experiment: its training runs as rows, best objective first
            columns = json.loads(parents[-1].data.tags.get(COLUMNS_TAG, "[]"))
            out.append((f"{exp.name}: training runs, best first", base + default_view(
                client, exp.experiment_id, "study", f"tags.{ROLE_TAG} = 'train'", f"metrics.`{OBJECTIVE}`",
                columns=columns)))
        else:
            kind = experiment_kind(client, exp.experiment_id, exp.tags, exp.name)
            out.append((f"{exp.name}: runs table", base + default_view(client, exp.experiment_id, kind)))
        for parent in parents:
            name = parent.info.run_name
            out.append((f"{name}: results table", base + run_page_url(exp.experiment_id, parent.info.run_id)))
            if COMPARE_TAG in parent.data.tags:
                out.append((f"{name}: compare its training runs", base + parent.data.tags[COMPARE_TAG]))
    return out


def check_port(host: str, port: int) -> None:
    """Refuse a port the server could not listen on (in use, or a host not of this machine).

    ``mlflow server`` would find out only after it started, in a dozen log lines.
    """
    try:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server sets it
            probe.bind((host, port))
    except OSError as err:
        if err.errno == errno.EADDRINUSE:
            raise ValueError(f"pipeline.ui: port {port} on {host} is in use (another server?); expected a free "
                             f"port, e.g. port={port + 1 if port < 65535 else 5000}") from err
        raise ValueError(f"pipeline.ui: cannot listen on {host}:{port} ({err.strerror or err}); expected "
                         "host=127.0.0.1 (this machine only) or host=0.0.0.0 (all its addresses)") from err


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
