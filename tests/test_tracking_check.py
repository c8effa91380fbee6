"""`check_tracking_uri`: a tracking server that does not answer stops a command within the
stated budget, in one line naming the URI; a SQLite store that cannot be written is refused
(#19: a stage silent for 248 s, then five tracebacks)."""

from __future__ import annotations

import http.server
import os
import socket
import threading
import time
from pathlib import Path

import pytest

from drillpinn import cli, tracking_check
from drillpinn.errors import InputError
from drillpinn.tracking_check import check_model_store, check_tracking_uri


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens on it once closed


@pytest.fixture
def silent_server():
    """A socket that accepts connections (the kernel's backlog) and never answers."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(8)
        yield f"http://127.0.0.1:{s.getsockname()[1]}"


class _Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


def _serve(handler: type[http.server.BaseHTTPRequestHandler]):
    """Serve `handler` on a free local port in a thread; yields its URL (fixture body)."""
    server = http.server.HTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.fixture
def answering_server():
    class NotFound(_Quiet):
        def do_GET(self):
            self.send_error(404)

    yield from _serve(NotFound)


def test_a_server_that_answers_passes(answering_server):
    check_tracking_uri(answering_server)  # any HTTP answer, a 404 included


def test_a_refused_connection_is_one_line_naming_the_uri():
    uri = f"http://127.0.0.1:{_closed_port()}"
    with pytest.raises(InputError) as err:
        check_tracking_uri(uri, budget_s=1.5)
    message = str(err.value)
    assert message.startswith(f"tracking server {uri} does not answer") and "\n" not in message
    assert "unset MLFLOW_TRACKING_URI" in message


def test_a_silent_server_is_given_up_within_the_budget(silent_server):
    t0 = time.monotonic()
    with pytest.raises(InputError, match="does not answer"):
        check_tracking_uri(silent_server, budget_s=1.5, connect_timeout_s=0.5)
    assert time.monotonic() - t0 < 3.0


def test_the_stated_budget_is_at_most_15_s():
    assert tracking_check.BUDGET_S <= 15 and tracking_check.CONNECT_TIMEOUT_S < 15


def test_a_request_to_a_server_that_died_mid_run_is_bounded_by_15_s_in_all():
    """Each try waits HTTP_TIMEOUT_S; with its retries the request stays within issue 19's
    15 s (benchmarks/tracking_timeout.py measures it: 10.0 s against a silent socket)."""
    from drillpinn import tracking

    assert tracking.HTTP_TIMEOUT_S * (tracking.HTTP_RETRIES + 1) <= 15
    assert tracking.HTTP_TIMEOUT_S >= 2  # a live server's slow answer is not cut off


def test_sqlite_store_in_a_missing_directory_is_refused(tmp_path):
    check_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert list(tmp_path.iterdir()) == []  # the check creates nothing
    with pytest.raises(InputError, match="does not exist"):
        check_tracking_uri(f"sqlite:///{tmp_path / 'nope' / 'mlflow.db'}")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_read_only_sqlite_store_is_refused(tmp_path):
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"")
    db.chmod(0o400)
    with pytest.raises(InputError, match="is read-only"):
        check_tracking_uri(f"sqlite:///{db}")


def _deny_access(monkeypatch, denied) -> None:
    """os.access, as tracking_check asks it, answers False for `denied`: a read-only file
    without relying on file modes, which root ignores."""
    real_access = os.access
    monkeypatch.setattr(
        tracking_check.os,
        "access",
        lambda p, mode, *a, **k: Path(p) != denied and real_access(p, mode, *a, **k),
    )


def test_read_only_sqlite_store_is_refused_as_root_too(tmp_path, monkeypatch):
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"")
    _deny_access(monkeypatch, db)
    with pytest.raises(InputError) as err:
        check_tracking_uri(f"sqlite:///{db}")
    assert str(err.value) == (
        f"tracking store sqlite:///{db} is read-only; make it writable or point "
        "MLFLOW_TRACKING_URI at another store"
    )
    _deny_access(monkeypatch, tmp_path)  # a store yet to be created in a read-only directory
    with pytest.raises(InputError, match="is not writable"):
        check_tracking_uri(f"sqlite:///{tmp_path / 'new.db'}")


def _project_with_data(tmp_path, monkeypatch, shrunk_mapping, shrunk_data) -> None:
    """Work in tmp_path: the shrunk params.yaml and simulated wells, nothing else."""
    import shutil

    import yaml

    data, _ = shrunk_data
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    shutil.copytree(data, tmp_path / "data" / "sim")
    monkeypatch.chdir(tmp_path)


def test_a_stage_with_a_read_only_store_stops_before_work_in_one_line(
    tmp_path, monkeypatch, shrunk_mapping, shrunk_data, mlflow_uri, capsys
):
    """`drillpinn split` in a project with data: a read-only mlflow.db (it gave five tracebacks,
    #19) is one line, exit 2, and no data/split."""
    _project_with_data(tmp_path, monkeypatch, shrunk_mapping, shrunk_data)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", mlflow_uri)
    _deny_access(monkeypatch, tmp_path / "mlflow.db")
    assert cli.main(["split"]) == 2
    err = capsys.readouterr().err
    assert err == f"drillpinn: error: tracking store {mlflow_uri} is read-only; make it " + (
        "writable or point MLFLOW_TRACKING_URI at another store\n"
    )
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["sim"]


def test_a_stage_with_a_dead_server_stops_at_once_in_one_line(
    tmp_path, monkeypatch, shrunk_mapping, shrunk_data, capsys
):
    _project_with_data(tmp_path, monkeypatch, shrunk_mapping, shrunk_data)
    uri = f"http://127.0.0.1:{_closed_port()}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.setattr(tracking_check, "BUDGET_S", 1.5)
    assert cli.main(["split"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drillpinn: error: tracking server {uri} does not answer")
    assert len(err.splitlines()) == 1
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["sim"]


def test_a_model_lookup_needs_an_existing_store(tmp_path):
    missing = f"sqlite:///{tmp_path / 'mlflow.db'}"
    with pytest.raises(InputError, match=f"tracking store {missing} does not exist"):
        check_model_store(missing, "models:/m/1")
    with pytest.raises(InputError, match="does not exist"):
        check_model_store((tmp_path / "mlruns").as_uri(), "runs:/abc/model")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "mlflow.db").write_bytes(b"")
    check_model_store(missing, "models:/m/1")


LOCKER = """
import sqlite3, sys
con = sqlite3.connect(sys.argv[1], isolation_level=None)
con.execute("BEGIN EXCLUSIVE")
print("locked", flush=True)
sys.stdin.read()  # hold the lock until the test closes our stdin
"""


@pytest.fixture
def locked_store(tmp_path):
    """An SQLite store that another process holds under an exclusive lock."""
    import sqlite3
    import subprocess
    import sys

    db = tmp_path / "mlflow.db"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE t (x)")
    con.close()
    with subprocess.Popen(
        [sys.executable, "-c", LOCKER, str(db)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    ) as locker:
        assert locker.stdout.readline() == "locked\n"
        yield f"sqlite:///{db}"
        locker.stdin.close()
        locker.wait(timeout=10)


def test_a_locked_store_is_refused_after_a_bounded_wait(locked_store, monkeypatch):
    monkeypatch.setattr(tracking_check, "LOCK_WAIT_S", 0.5)
    t0 = time.monotonic()
    with pytest.raises(InputError) as err:
        check_tracking_uri(locked_store)
    assert time.monotonic() - t0 < 3.0
    message = str(err.value)
    assert message.startswith(f"tracking store {locked_store} is locked by another process")
    assert message.endswith("(waited 0.5 s)") and "\n" not in message
    assert "point MLFLOW_TRACKING_URI at another store" in message


def test_the_lock_check_leaves_the_store_unlocked(tmp_path):
    import sqlite3

    db = tmp_path / "mlflow.db"
    sqlite3.connect(db).close()
    check_tracking_uri(f"sqlite:///{db}")
    con = sqlite3.connect(db, timeout=0, isolation_level=None)
    con.execute("BEGIN EXCLUSIVE")  # would raise "database is locked" had the check kept it
    con.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mlflow.db"]


def test_a_stage_on_a_locked_store_stops_in_one_line(
    tmp_path, monkeypatch, shrunk_mapping, shrunk_data, capsys, locked_store
):
    _project_with_data(tmp_path, monkeypatch, shrunk_mapping, shrunk_data)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", locked_store)
    monkeypatch.setattr(tracking_check, "LOCK_WAIT_S", 0.5)
    assert cli.main(["split"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drillpinn: error: tracking store {locked_store} is locked")
    assert len(err.splitlines()) == 1
    assert sorted(p.name for p in (tmp_path / "data").iterdir()) == ["sim"]


def test_is_locked_sees_the_sqlite_error_behind_mlflows_wrappers():
    import sqlite3

    import sqlalchemy.exc
    from mlflow.exceptions import MlflowException

    def wrapped(orig: Exception) -> Exception:
        try:
            try:
                raise sqlalchemy.exc.OperationalError("INSERT …", {}, orig) from orig
            except sqlalchemy.exc.OperationalError as err:
                raise MlflowException(str(err)) from err
        except MlflowException as err:
            return err

    assert tracking_check.is_locked(wrapped(sqlite3.OperationalError("database is locked")))
    assert not tracking_check.is_locked(wrapped(sqlite3.OperationalError("no such table: runs")))


@pytest.fixture
def dying_server():
    """A server whose /health answers (the start check passes) and that drops every MLflow API
    request unanswered: a tracking server that dies after the stage started."""

    class HealthOnly(_Quiet):
        def do_GET(self):
            if self.path == "/health":
                self.send_response(200)
                self.end_headers()
            else:
                self.close_connection = True  # no response at all

        do_POST = do_GET

    yield from _serve(HealthOnly)


def test_mlflow_requests_to_a_server_are_bounded_unless_the_user_set_them(monkeypatch):
    from drillpinn import tracking

    for var in ("MLFLOW_HTTP_REQUEST_TIMEOUT", "MLFLOW_HTTP_REQUEST_MAX_RETRIES"):
        monkeypatch.delenv(var, raising=False)
    tracking.bound_http_requests("sqlite:///x.db")
    assert "MLFLOW_HTTP_REQUEST_TIMEOUT" not in os.environ
    tracking.bound_http_requests("http://127.0.0.1:5000")
    assert os.environ["MLFLOW_HTTP_REQUEST_TIMEOUT"] == str(tracking.HTTP_TIMEOUT_S)
    assert os.environ["MLFLOW_HTTP_REQUEST_MAX_RETRIES"] == str(tracking.HTTP_RETRIES)
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_TIMEOUT", "3")
    tracking.bound_http_requests("https://tracking.example")
    assert os.environ["MLFLOW_HTTP_REQUEST_TIMEOUT"] == "3"


def test_a_server_that_dies_after_the_start_check_stops_the_stage_in_one_line(
    tmp_path, monkeypatch, shrunk_mapping, shrunk_data, capsys, dying_server
):
    _project_with_data(tmp_path, monkeypatch, shrunk_mapping, shrunk_data)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", dying_server)
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_TIMEOUT", "2")  # the test's bound, not the default
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    assert cli.main(["split"]) != 0
    err = capsys.readouterr().err
    assert err.startswith(f"drillpinn: error: tracking server {dying_server} stopped answering")
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err


def test_is_unreachable_tells_a_dead_server_from_other_mlflow_errors():
    from mlflow.exceptions import MlflowException

    def wrapped(orig: Exception) -> Exception:
        try:
            raise MlflowException(f"API request failed with exception {orig}") from orig
        except MlflowException as err:
            return err

    assert tracking_check.is_unreachable(wrapped(ConnectionRefusedError(111, "refused")))
    assert not tracking_check.is_unreachable(wrapped(ValueError("RESOURCE_DOES_NOT_EXIST")))
