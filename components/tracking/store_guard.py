"""The tracking store is opened, and found writable, before any work; and locked where two processes meet.

MLflow reports a store it cannot use only when the first run is written: a read-only store
after about 100 s of retries, an unreachable server after minutes, a corrupt SQLite file or a
folder after a whole evaluation, each as a long traceback. :func:`check_store` asks first and
says what is wrong in one line (a :class:`~components.tracking.store.TrackingError`; the
command line reports it with exit status 2). An in-memory SQLite store is refused: what it
holds is gone when the process ends.

:func:`store_lock` serialises what two processes on one local store must not do at once:
create the SQLite schema (two first runs on a new file raced to ``duplicate column name``),
pick a run name, look up and log a shared evaluation.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import sqlite3
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote, urlparse

from mlflow.tracking import MlflowClient

from components.tracking.store import TrackingError, default_uri, local_store_dir, store_error

#: Seconds a tracking server has to answer its health check (the issue's limit is 30).
SERVER_TIMEOUT_S = 10.0
SQLITE_MAGIC = b"SQLite format 3\x00"
#: Tables an Optuna storage holds and an MLflow store does not.
OPTUNA_TABLES = frozenset({"studies", "trials", "version_info"})


@contextlib.contextmanager
def store_lock(uri: str) -> Iterator[None]:
    """Hold an exclusive lock on a local store's folder (nothing for a server).

    ``flock`` on the folder itself: no lock file is left behind, and the OS drops the lock
    when its holder dies, so a killed process never leaves it stuck.
    """
    folder = local_store_dir(uri)
    if folder is None or not folder.is_dir():
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


@contextlib.contextmanager
def _quiet(*names: str) -> Iterator[None]:
    """Hold back the INFO lines a new store's schema creation prints (a refusal stays one line)."""
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.WARNING)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


def _fail(uri: str, reason: str) -> TrackingError:
    return store_error(uri, RuntimeError(reason))


def _sqlite_path(uri: str) -> Path | None:
    path = uri.split(":///", 1)[1].split("?", 1)[0] if ":///" in uri else ""
    return None if path in ("", ":memory:") else Path(path)


def _check_sqlite(uri: str) -> None:
    """The SQLite file is a database this process may write, or can be created."""
    path = _sqlite_path(uri)
    if path is None:
        raise _fail(uri, "an in-memory SQLite store loses every run when the process ends; name a file "
                         "such as sqlite:///mlflow.db")
    folder = path.parent if path.parent != Path("") else Path(".")
    if path.is_dir():
        raise _fail(uri, f"{str(path)!r} is a folder, not a SQLite file")
    if not folder.is_dir():
        raise _fail(uri, f"the folder {str(folder)!r} does not exist")
    try:
        if path.exists():
            with open(path, "r+b") as handle:  # opened for writing, nothing written
                head = handle.read(len(SQLITE_MAGIC))
            if head and head != SQLITE_MAGIC:
                raise _fail(uri, f"{str(path)!r} is not a SQLite database (a damaged or foreign file)")
            if OPTUNA_TABLES <= sqlite_tables(path) and "experiments" not in sqlite_tables(path):
                raise _fail(uri, f"{str(path)!r} is an Optuna storage (study.storage), not an MLflow store; "
                                 "MLflow's tables would be written into it")
        with open(os.path.join(folder, f".{path.name}.probe-{os.getpid()}"), "wb"):
            pass  # SQLite writes its journal beside the file
        os.unlink(os.path.join(folder, f".{path.name}.probe-{os.getpid()}"))
    except OSError as err:
        raise _fail(uri, f"{str(path)!r} cannot be written: {err.strerror or err}") from err


def sqlite_tables(path: str | Path) -> set[str]:
    """The table names of the SQLite file at ``path``, read without writing (empty: no file, not SQLite)."""
    if not Path(path).is_file():
        return set()
    try:
        with contextlib.closing(sqlite3.connect(f"file:{quote(str(Path(path).absolute()))}?mode=ro", uri=True)) as db:
            return {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    except sqlite3.Error:
        return set()


def _check_server(uri: str) -> None:
    """An ``http(s)://`` store answers within :data:`SERVER_TIMEOUT_S` (any HTTP answer counts)."""
    try:
        with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=SERVER_TIMEOUT_S):
            pass
    except urllib.error.HTTPError:
        return  # it answered; MLflow's own calls say what it thinks of us
    except (urllib.error.URLError, OSError, ValueError) as err:
        reason = getattr(err, "reason", err)
        raise _fail(uri, f"no answer from the server within {SERVER_TIMEOUT_S:.0f} s: {reason}") from err


def check_existing_store(given: str | None) -> str:
    """The URI of a store that already exists, looked at without writing anything (for a reader: the UI).

    A mistyped SQLite path must not become a new, empty store: the file must exist, be a
    SQLite database and hold MLflow's tables. A server must answer its health check.

    Raises:
        TrackingError: in one line, what is wrong and which store to name instead.
    """
    uri = default_uri(given)
    scheme = urlparse(uri).scheme
    if scheme == "sqlite":
        path = _sqlite_path(uri)
        if path is None:
            raise _fail(uri, "an in-memory SQLite store holds no runs; name the file your runs were logged to")
        if not path.is_file():
            what = "a folder" if path.is_dir() else "no such file"
            raise _fail(uri, f"{what} {str(path)!r}; expected the SQLite file your runs were logged to (a training "
                             "or an evaluation creates it; nothing was created now)")
        with open(path, "rb") as handle:
            head = handle.read(len(SQLITE_MAGIC))
        if head and head != SQLITE_MAGIC:
            raise _fail(uri, f"{str(path)!r} is not a SQLite database (a damaged or foreign file)")
        tables = sqlite_tables(path)
        if "experiments" not in tables:
            kind = "an Optuna storage (study.storage)" if OPTUNA_TABLES <= tables else "a database without them"
            raise _fail(uri, f"{str(path)!r} holds no MLflow tables: it is {kind}, not an MLflow store")
    elif scheme in ("http", "https"):
        _check_server(uri)
    return uri


def check_store(given: str | None) -> str:
    """Open the store ``given`` names (creating a new SQLite store's tables under :func:`store_lock`); its URI.

    Raises:
        TrackingError: an unknown scheme, a folder, an in-memory, corrupt or read-only SQLite
            file, a server that does not answer.
    """
    uri = default_uri(given)
    scheme = urlparse(uri).scheme
    if scheme == "sqlite":
        _check_sqlite(uri)
    elif scheme in ("http", "https"):
        _check_server(uri)
    with store_lock(uri), _quiet("mlflow.store.db.utils", "alembic"):
        try:
            MlflowClient(tracking_uri=uri).search_experiments(max_results=1)
        except Exception as err:  # noqa: BLE001 - whatever the store raises, the user gets one line
            raise store_error(uri, err) from err
    return uri
