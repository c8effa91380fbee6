"""Is the MLflow store usable? Checked before a stage or command starts (standard library only).

MLflow retries a tracking server that does not answer for minutes (a stage was silent for 248 s
with `MLFLOW_TRACKING_URI=http://127.0.0.1:9`, then printed five chained tracebacks). Here a
server gets `CONNECT_TIMEOUT_S` per try and `BUDGET_S` in all, then the command stops with one
line naming the URI; a SQLite store that cannot be written is refused the same way, and so is
one that another process holds locked after `LOCK_WAIT_S` (MLflow waits 20 s on every query, then
prints a traceback). `is_locked` recognises the lock in an error raised later, mid-run.
"""

from __future__ import annotations

import os
import sqlite3
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

from drillpinn.errors import InputError

CONNECT_TIMEOUT_S = 5.0
BUDGET_S = 15.0
RETRY_PAUSE_S = 1.0
LOCK_WAIT_S = 10.0  # a lock held longer is another process's long transaction, not a blip
HINT = "start the server, or unset MLFLOW_TRACKING_URI to use the project's mlflow.db"


def check_tracking_uri(
    uri: str, budget_s: float | None = None, connect_timeout_s: float | None = None
) -> None:
    """Refuse a tracking URI whose server does not answer within `budget_s` seconds (tries of
    `connect_timeout_s` each; defaults BUDGET_S, CONNECT_TIMEOUT_S), or whose SQLite file or
    directory cannot be written.

    Raises:
        InputError: naming the URI and what is wrong.
    """
    scheme = urllib.parse.urlsplit(uri).scheme
    if scheme in ("http", "https"):
        _check_server(uri, budget_s or BUDGET_S, connect_timeout_s or CONNECT_TIMEOUT_S)
    elif scheme == "sqlite":
        _check_sqlite(uri)


def check_model_store(uri: str, spec: str) -> None:
    """`check_tracking_uri` for a lookup of the model `spec` (`models:/…`, `runs:/…`): a local
    store that does not exist is refused too, since MLflow would create an empty one (in the
    current directory when no project is above it) only to answer that the model is not there.

    Raises:
        InputError: naming the model, the URI and what to do.
    """
    path = _local_path(uri)
    if path is not None and not path.exists():
        raise InputError(
            f"cannot look up {spec!r}: tracking store {uri} does not exist; register a model "
            "with `dvc repro train`, point MLFLOW_TRACKING_URI at the store that holds it, or "
            "pass --model FILE"
        )
    check_tracking_uri(uri)


def _local_path(uri: str) -> Path | None:
    """The file of a `sqlite:///` store or the directory of a `file:` store; None for a
    server, an in-memory database or a scheme MLflow resolves itself."""
    parts = urllib.parse.urlsplit(uri)
    if parts.scheme == "sqlite":
        path = parts.path[1:]  # sqlite:///abs -> /abs
        return None if path in ("", ":memory:") else Path(path)
    if parts.scheme == "file":
        return Path(urllib.request.url2pathname(parts.path))
    return None


def _check_server(uri: str, budget_s: float, connect_timeout_s: float) -> None:
    deadline = time.monotonic() + budget_s
    tries = 0
    while True:
        tries += 1
        timeout = max(0.1, min(connect_timeout_s, deadline - time.monotonic()))
        try:
            with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=timeout):
                return
        except urllib.error.HTTPError:
            return  # it answered; whether the route exists is MLflow's business
        except OSError as err:  # refused, unreachable, timed out (URLError is one)
            reason = getattr(err, "reason", err)
        if time.monotonic() + RETRY_PAUSE_S >= deadline:
            raise InputError(
                f"tracking server {uri} does not answer ({reason}; {tries} tries in "
                f"{budget_s:g} s); {HINT}"
            )
        time.sleep(RETRY_PAUSE_S)


def _check_sqlite(uri: str) -> None:
    path = _local_path(uri)
    if path is None:
        return
    if path.exists():
        if not os.access(path, os.R_OK | os.W_OK):
            raise InputError(
                f"tracking store {uri} is read-only; make it writable or point "
                "MLFLOW_TRACKING_URI at another store"
            )
        _check_unlocked(uri, path)
        return
    if not path.parent.is_dir():
        raise InputError(f"tracking store {uri}: directory {str(path.parent)!r} does not exist")
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise InputError(f"tracking store {uri}: directory {str(path.parent)!r} is not writable")


def _check_unlocked(uri: str, path: Path) -> None:
    """Take the store's write lock (waiting up to LOCK_WAIT_S) and give it back at once."""
    try:
        con = sqlite3.connect(
            f"{path.as_uri()}?mode=rw", uri=True, timeout=LOCK_WAIT_S, isolation_level=None
        )
        try:
            con.execute("BEGIN IMMEDIATE")
            con.execute("ROLLBACK")
        finally:
            con.close()
    except sqlite3.DatabaseError as err:
        if is_locked(err):
            raise InputError(f"{locked_message(uri)} (waited {LOCK_WAIT_S:g} s)") from None
        raise InputError(f"tracking store {uri} cannot be opened: {err}") from None


def _chain(err: BaseException) -> list[BaseException]:
    """`err` and every error behind it (SQLAlchemy and MLflow wrap the real one)."""
    seen: set[int] = set()
    out: list[BaseException] = []
    pending: list[BaseException | None] = [err]
    while pending:
        e = pending.pop()
        if e is None or id(e) in seen:
            continue
        seen.add(id(e))
        out.append(e)
        pending += [e.__cause__, e.__context__]
    return out


def is_locked(err: BaseException) -> bool:
    """Whether `err` or an error behind it is SQLite's "database is locked"."""
    return any(
        isinstance(e, sqlite3.OperationalError) and "database is locked" in str(e)
        for e in _chain(err)
    )


def is_unreachable(err: BaseException) -> bool:
    """Whether `err` is MLflow giving up on a tracking server that stopped answering mid-run
    (its requests time out or are refused after the retries `tracking.configure` bounds)."""
    return any(
        isinstance(e, ConnectionError | TimeoutError)
        or type(e).__name__ in ("MaxRetryError", "ConnectionError", "ReadTimeout")
        or (type(e).__name__ == "MlflowException" and "Max retries exceeded" in str(e))
        for e in _chain(err)
    )


def unreachable_message(uri: str, stage: str) -> str:
    """One line: the server `uri` stopped answering during `stage`, and what to do."""
    return (
        f"tracking server {uri} stopped answering during the {stage} stage (its MLflow run "
        f"could not be written); {HINT}, then rerun the stage"
    )


def locked_message(uri: str) -> str:
    """One line: the store `uri` is locked, and what to do."""
    path = _local_path(uri)
    who = f" (`fuser {path}` names it)" if path is not None else ""
    return (
        f"tracking store {uri} is locked by another process; wait until it ends{who} or point "
        "MLFLOW_TRACKING_URI at another store"
    )
