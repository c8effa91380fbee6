"""`pipeline.stage`: `stage_main`, the `main()` of every stage script (the user's problems are one
line and an exit status, anything else is a bug and raises), and the runs of killed stages."""

from __future__ import annotations

import pytest


def test_stage_main_reports_input_errors_and_raises_bugs(tmp_path, monkeypatch, capsys):
    from drillpinn.errors import InputError
    from drillpinn.pipeline.stage import stage_main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("simulate: {}\n")  # invalid: a ConfigError
    assert stage_main("split", lambda *a: {}, []) == 2  # it lists every bad key, a line each
    assert capsys.readouterr().err.startswith("split: error: ")

    def run_raising(exc):
        from drillpinn.pipeline import stage

        monkeypatch.setattr(stage, "run_tracked", lambda *a, **k: (_ for _ in ()).throw(exc))
        return stage_main("split", lambda *a: {}, [])

    assert run_raising(InputError("dataset data/sim is incomplete")) == 2
    assert capsys.readouterr().err == "split: error: dataset data/sim is incomplete\n"
    with pytest.raises(ValueError, match="bug"):
        run_raising(ValueError("bug"))


def test_runs_of_a_killed_stage_are_closed_at_its_next_start(tmp_path, mlflow_uri):
    """A SIGKILLed stage cannot end its MLflow run; the next start of that stage ends it (and
    its nested runs) FAILED, and leaves running the runs of live or foreign processes."""
    import os
    import socket
    import subprocess
    import sys

    import mlflow

    from drillpinn import tracking
    from drillpinn.pipeline.stage import tracked_stage

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid now names no process
    here = socket.gethostname()
    experiment = tracking.configure(mlflow_uri, tmp_path)
    client = mlflow.MlflowClient(mlflow_uri)

    def running(stage: str, host: str, pid: int, parent: str | None = None) -> str:
        tags = {"stage": stage, "host": host, "pid": str(pid)}
        if parent is not None:
            tags = {"mlflow.parentRunId": parent}
        return client.create_run(experiment, tags=tags).info.run_id

    killed = running("split", here, dead.pid)
    child = running("split", here, dead.pid, parent=killed)
    alive = running("split", here, os.getpid())
    elsewhere = running("split", "another-host", dead.pid)
    other_stage = running("train", here, dead.pid)
    with tracked_stage("split", {}, tmp_path, mlflow_uri) as metrics:
        metrics["n_val"] = 2.0
        new = mlflow.active_run().info.run_id
    status = {
        r: client.get_run(r).info.status
        for r in (killed, child, alive, elsewhere, other_stage, new)
    }
    assert status == {
        killed: "FAILED",
        child: "FAILED",
        alive: "RUNNING",
        elsewhere: "RUNNING",
        other_stage: "RUNNING",
        new: "FINISHED",
    }
    assert "gone (split restarted)" in client.get_run(killed).data.tags["end_reason"]
    assert "end_reason" not in client.get_run(alive).data.tags
    assert client.get_run(new).data.tags["pid"] == str(os.getpid())


def test_a_store_locked_during_the_stage_ends_it_in_one_line(
    tmp_path, monkeypatch, capsys, shrunk_mapping, mlflow_uri
):
    """A lock taken after the start check: MLflow's write gives up after its 20-s wait with a
    chain of SQLAlchemy and MLflow errors; the stage reports the store in one line, exit 1."""
    import sqlite3

    import mlflow
    import sqlalchemy.exc
    import yaml

    from drillpinn.pipeline.stage import stage_main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", mlflow_uri)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))

    def locked_mid_run(*args):
        orig = sqlite3.OperationalError("database is locked")
        try:
            raise sqlalchemy.exc.OperationalError("INSERT INTO metrics …", {}, orig) from orig
        except sqlalchemy.exc.OperationalError as err:
            raise mlflow.exceptions.MlflowException(str(err)) from err

    assert stage_main("split", locked_mid_run, []) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"split: error: tracking store {mlflow_uri} is locked by another")
    assert len(err.splitlines()) == 1
    with pytest.raises(ValueError, match="bug"):  # other errors are still bugs
        stage_main("split", lambda *a: (_ for _ in ()).throw(ValueError("bug")), [])


def _broken_params(mapping: dict, problem: str) -> tuple[str, str]:
    """The shrunk params.yaml as text with a YAML syntax error or a key given twice, and the
    start of the message that names it."""
    import yaml

    text = yaml.safe_dump(mapping, sort_keys=False)
    line = "  n_wells: 8\n"  # simulate.n_wells, the first n_wells of the file
    number = text[: text.index(line)].count("\n") + 1
    if problem == "syntax":  # an unclosed list: PyYAML reports it where the flow breaks
        return text.replace(line, "  n_wells: [8\n", 1), "not valid YAML (line "
    twice = f"not valid YAML (line {number + 1}, column 3): duplicate key 'n_wells'"
    return text.replace(line, line + "  n_wells: 10\n", 1), twice


@pytest.mark.parametrize("problem", ["syntax", "duplicate"])
@pytest.mark.parametrize("entry", ["stages/validate.py", "stages/split.py", "drillpinn split"])
def test_broken_params_yaml_is_one_line_through_every_entry_point(
    tmp_path, monkeypatch, capsys, shrunk_mapping, repo_root, entry, problem
):
    """A YAML syntax error or a duplicated key (PyYAML would keep the later value) stops the
    stage scripts and the CLI with exit 2 and one stderr line naming the file and the place,
    before any work (#19): no traceback, no data/, no mlflow.db."""
    import os
    import subprocess
    import sys

    from drillpinn import cli

    text, expected = _broken_params(shrunk_mapping, problem)
    (tmp_path / "params.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    if entry == "drillpinn split":
        rc, err, prog = cli.main(["split"]), capsys.readouterr().err, "drillpinn"
    else:
        done = subprocess.run(
            [sys.executable, str(repo_root / entry)],
            capture_output=True,
            text=True,
            env=dict(os.environ),
        )
        rc, err, prog = done.returncode, done.stderr, entry.split("/")[1].removesuffix(".py")
    assert rc == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"{prog}: error: {tmp_path / 'params.yaml'}: {expected}"), err
    if problem == "syntax":
        assert "expected ',' or ']'" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.yaml"]
