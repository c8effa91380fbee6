"""`check_storage`: a storage Optuna cannot open is refused in one line that names it and the
allowed forms, before any work (#19, #18: unknown scheme, missing driver, unreachable
server, unwritable path)."""

from __future__ import annotations

import os
import re
import socket
import sys
from pathlib import Path

import pytest

from drillpinn.errors import InputError
from drillpinn.tuning.storage import check_storage


@pytest.fixture
def read_only_dir(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    yield folder
    folder.chmod(0o700)


def test_usable_storages_pass(tmp_path):
    check_storage(tmp_path / "new" / "deeper" / "study.journal")  # directories get created
    check_storage(f"sqlite:///{tmp_path / 'optuna.db'}")
    check_storage("sqlite://")  # in memory: one worker only, but valid
    assert list(tmp_path.iterdir()) == []  # checking creates nothing


@pytest.mark.parametrize(
    ("target", "expected"),
    [
        ("foo://host/db", "is not a usable URL"),
        ("http://127.0.0.1:9", "is not a usable URL"),
        ("://nothing", "is not a usable URL"),
        ("mysql://user:secret@host/db", "needs the database driver MySQLdb"),
        ("sqlite:///{tmp}/missing/optuna.db", "missing' does not exist"),
        ("{tmp}", "is a directory"),
    ],
)
def test_unusable_storage_is_refused_naming_it_and_the_allowed_forms(tmp_path, target, expected):
    target = target.format(tmp=tmp_path)
    with pytest.raises(InputError) as err:
        check_storage(target)
    message = str(err.value)
    assert expected in message and "\n" not in message
    assert "secret" not in message  # the password is never shown
    if "URL" in expected or "driver" in expected:
        assert "allowed: a journal file path" in message and "sqlite:///PATH.db" in message


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_place_is_refused(read_only_dir):
    with pytest.raises(InputError, match="is not writable"):
        check_storage(read_only_dir / "study.journal")
    with pytest.raises(InputError, match="is not writable"):
        check_storage(f"sqlite:///{read_only_dir / 'optuna.db'}")


def test_unwritable_place_is_refused_as_root_too(tmp_path, monkeypatch):
    """The same refusals with the directory's (and an existing file's) write permission denied
    through os.access, which the check asks: root ignores file modes, the check must not."""
    from drillpinn.tuning import storage

    folder = tmp_path / "ro"
    folder.mkdir()
    existing = folder / "old.journal"
    existing.write_text("")
    real_access = os.access

    def access(path, mode, *args, **kwargs):
        if Path(path) in (folder, existing) and mode & os.W_OK:
            return False
        return real_access(path, mode, *args, **kwargs)

    monkeypatch.setattr(storage.os, "access", access)
    with pytest.raises(InputError, match=re.escape(f"directory '{folder}' is not writable")):
        check_storage(folder / "study.journal")
    with pytest.raises(InputError, match=re.escape(f"directory '{folder}' is not writable")):
        check_storage(f"sqlite:///{folder / 'optuna.db'}")
    with pytest.raises(InputError, match=re.escape(f"storage '{existing}' is not writable")):
        check_storage(existing)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed again when the test connects: refused at once


def test_unreachable_database_server_is_refused_in_one_line():
    target = f"postgresql://user:secret@127.0.0.1:{_closed_port()}/optuna"
    with pytest.raises(InputError, match="cannot be reached") as err:
        check_storage(target)
    message = str(err.value)
    assert "\n" not in message and "secret" not in message
    assert "postgresql://user:***@127.0.0.1" in message and "start the database server" in message


def test_missing_postgresql_driver_names_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "psycopg", None)  # import psycopg raises ImportError
    with pytest.raises(InputError) as err:
        check_storage("postgresql://user:secret@127.0.0.1/optuna")
    message = str(err.value)
    assert (
        "needs the database driver psycopg" in message
        and "pip install 'psycopg[binary]'" in message
    )
    assert "\n" not in message and "secret" not in message
