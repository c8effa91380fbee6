"""`drillpinn tune`: one worker of the study from the command line."""

from __future__ import annotations

import csv

import mlflow
import pytest
import yaml

from drillpinn.cli import main
from drillpinn.tuning.plots import HISTORY_FILE, IMPORTANCE_FILE


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--n-trials", "0"], "--n-trials: '0' is not allowed"),
        (["--n-trials", "x"], "--n-trials: 'x' is not a whole number"),
        (["--timeout", "-5"], "--timeout: '-5' is not allowed"),
        (["--heartbeat", "0"], "--heartbeat: '0' is not allowed"),
    ],
)
def test_bad_arguments_exit_2(argv, expected, capsys):
    with pytest.raises(SystemExit) as err:
        main(["tune", *argv])
    assert err.value.code == 2
    assert expected in capsys.readouterr().err


def test_bad_params_exit_2(tiny_raw, tmp_path, monkeypatch, capsys):
    raw = {**tiny_raw, "tune": {**tiny_raw["tune"], "log_uniform": {"lr": [1e-2, 1e-3]}}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(raw))
    monkeypatch.chdir(tmp_path)
    assert main(["tune"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drillpinn: error: ") and "tune.log_uniform.lr: low = 0.01" in err


def test_missing_data_exit_2(tiny_raw, tmp_path, monkeypatch, capsys):
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(tiny_raw))
    (tmp_path / "dvc.yaml").write_text("stages: {}\n")
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--storage", str(tmp_path / "s.journal")]) == 2
    assert "data/sim not found; run `dvc repro split` first" in capsys.readouterr().err


@pytest.mark.slow
def test_tune_runs_a_trial_and_writes_results(
    tiny_raw, shrunk_data, tmp_path, monkeypatch, mlflow_uri, capsys
):
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(tiny_raw))
    (tmp_path / "dvc.yaml").write_text("stages: {}\n")
    (tmp_path / "data").symlink_to(shrunk_data[0].parent)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", mlflow_uri)
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"  # any database URL Optuna supports
    argv = [
        "tune",
        "--n-trials",
        "1",
        "--storage",
        storage,
        "--study-name",
        "cli",
        "--timeout",
        "600",
    ]
    assert main(argv) == 0
    assert "tune/n_complete: 1" in capsys.readouterr().out
    best = yaml.safe_load((tmp_path / "reports" / "tuning" / "best_params.yaml").read_text())
    assert best["study"]["name"] == "cli" and set(best["train"]) <= set(tiny_raw["train"])
    rows = list(csv.DictReader((tmp_path / "reports" / "tuning" / "trials.csv").open()))
    assert [(r["number"], r["state"]) for r in rows] == [("0", "COMPLETE")]
    # the figures beside them and on the study's parent run (one trial: no importances yet)
    assert (tmp_path / "reports" / "tuning" / HISTORY_FILE).is_file()
    assert not (tmp_path / "reports" / "tuning" / IMPORTANCE_FILE).exists()
    client = mlflow.MlflowClient(mlflow_uri)
    (parent,) = mlflow.search_runs(
        experiment_names=["drillpinn"], filter_string="run_name = 'tune/cli'", output_format="list"
    )
    logged = [a.path for a in client.list_artifacts(parent.info.run_id, "plots")]
    assert logged == [f"plots/{HISTORY_FILE}"]


def test_bad_storage_is_refused_before_any_work(
    tiny_raw, shrunk_data, tmp_path, monkeypatch, capsys
):
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(tiny_raw))
    (tmp_path / "dvc.yaml").write_text("stages: {}\n")
    (tmp_path / "data").symlink_to(shrunk_data[0].parent)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert main(["tune", "--storage", "postgres://user:pw@db.example/optuna"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drillpinn: error: storage 'postgres://user:***@db.example/optuna'")
    assert "allowed: a journal file path" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "dvc.yaml", "params.yaml"]
