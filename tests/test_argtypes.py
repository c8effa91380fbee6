"""`exit_status`, the one place where what went wrong becomes an exit code: the user's problems
and signals are one line, anything else raises (#19: Ctrl-C / SIGTERM, no traceback)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import mlflow
import pytest

from drillpinn import tracking
from drillpinn.argtypes import CommandFailed, exit_status
from drillpinn.errors import InputError


def _raising(exc: BaseException):
    def call() -> int:
        raise exc

    return call


@pytest.mark.parametrize(
    ("exc", "status", "line"),
    [
        (
            InputError("input file 'x.csv' does not exist"),
            2,
            "error: input file 'x.csv' does not exist",
        ),
        (CommandFailed("well 0 turned non-finite"), 1, "error: well 0 turned non-finite"),
        (KeyboardInterrupt(), 130, "interrupted (SIGINT)"),
        (KeyboardInterrupt(f"signal {signal.SIGTERM}"), 143, "interrupted (SIGTERM)"),
    ],
)
def test_the_users_problems_are_one_line_and_a_status(capsys, exc, status, line):
    assert exit_status("prog", _raising(exc)) == status
    assert capsys.readouterr().err == f"prog: {line}\n"


def test_lightnings_exit_after_an_interrupt_is_the_interrupt(capsys):
    """Lightning answers a KeyboardInterrupt in `fit` with sys.exit(1): still an interrupt."""

    def fit() -> int:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            sys.exit(1)

    assert exit_status("train", fit) == 130
    assert capsys.readouterr().err == "train: interrupted (SIGINT)\n"


def test_anything_else_raises():
    with pytest.raises(ValueError, match="a bug"):
        exit_status("prog", _raising(ValueError("a bug")))
    with pytest.raises(SystemExit):
        exit_status("prog", _raising(SystemExit(0)))


def test_sigterm_handler_is_restored():
    before = signal.getsignal(signal.SIGTERM)
    exit_status("prog", lambda: 0)
    assert signal.getsignal(signal.SIGTERM) == before


# A command that writes its output atomically and is stopped halfway: the temporary file is gone,
# the MLflow run it was in is FAILED, stderr is one line.
COMMAND = """
import signal
import sys
import time
from pathlib import Path

# A process started in the background by a non-interactive shell (a CI runner, `nohup`)
# inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler: restore what
# a terminal gives, which is the case under test.
signal.signal(signal.SIGINT, signal.default_int_handler)

from drillpinn import files, tracking
from drillpinn.argtypes import exit_status

out = Path(sys.argv[1])
tracking.configure(sys.argv[2], out.parent)


def work() -> int:
    with tracking.tracked_run("stage"), files.atomic_open(out) as f:
        f.write(b"partial")
        (out.parent / "ready").touch()
        time.sleep(60)
    return 0


sys.exit(exit_status("stage", work))
"""


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_a_command_in_one_line_and_leaves_nothing(
    tmp_path, mlflow_uri, signum, status
):
    out = tmp_path / "result.txt"
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(COMMAND), str(out), mlflow_uri],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not (tmp_path / "ready").exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=90)  # a loaded 2-core machine needs the margin
    assert proc.returncode == status, err
    assert err == f"stage: interrupted ({signal.Signals(signum).name})\n"
    left = sorted(p.name for p in tmp_path.iterdir() if "result" in p.name)
    assert left == [], "the interrupted write left its output or its temporary file"
    client = mlflow.MlflowClient(mlflow_uri)
    experiment = client.get_experiment_by_name(tracking.EXPERIMENT).experiment_id
    assert [r.info.status for r in client.search_runs([experiment])] == ["FAILED"]


# Real training stopped by a signal: it stops at the next batch boundary (never inside an MLflow
# write, `training.fit._StopAtBatchEnd`), Lightning's own notices ("Received SIGTERM", "Detected
# KeyboardInterrupt ...") are not printed, and the command's one line is the last on stderr.
TRAINING = """
import signal
import sys
from pathlib import Path

signal.signal(signal.SIGINT, signal.default_int_handler)

import lightning.pytorch as pl

from drillpinn import tracking
from drillpinn.argtypes import exit_status
from drillpinn.config import load_params
from drillpinn.training.fit import FitBudget, fit

params_file, data, split, models, uri = sys.argv[1:6]
params = load_params(Path(params_file))
tracking.configure(uri, Path(models).parent)


class Ready(pl.Callback):
    def on_train_epoch_start(self, trainer, module):
        if trainer.current_epoch == 1:
            (Path(models).parent / "ready").touch()


def work() -> int:
    with tracking.tracked_run("train"):
        fit(params.train, params.simulate, Path(data), Path(split), Path(models), uri,
            progress=False, budget=FitBudget(max_epochs=10_000), estimators=("dual_pinn",),
            extra_callbacks=[Ready()])
    return 0


sys.exit(exit_status("train", work))
"""


@pytest.mark.slow
def test_a_signal_during_training_is_one_line_without_lightnings_notices(
    tmp_path, shrunk_mapping, shrunk_data, mlflow_uri
):
    """SIGTERM (a scheduler, dvc) gives both of Lightning's notices; Ctrl-C the second."""
    import yaml

    signum, status = signal.SIGTERM, 143

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(shrunk_mapping))
    data, split = shrunk_data
    args = [str(params), str(data), str(split), str(tmp_path / "models"), mlflow_uri]
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(TRAINING), *args],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (tmp_path / "ready").exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=90)
    assert proc.returncode == status, err
    assert "Received SIG" not in err and "Detected KeyboardInterrupt" not in err, err
    assert "Traceback" not in err, err
    assert err.endswith(f"train: interrupted ({signal.Signals(signum).name})\n"), err
    client = mlflow.MlflowClient(mlflow_uri)
    experiment = client.get_experiment_by_name(tracking.EXPERIMENT).experiment_id
    statuses = {r.info.run_name: r.info.status for r in client.search_runs([experiment])}
    assert statuses == {"train": "FAILED", "train/dual_pinn": "FAILED"}, statuses
    assert not (tmp_path / "models" / "dual_pinn.ckpt").exists()  # final weights only when done
