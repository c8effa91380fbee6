"""`drillpinn split|train|evaluate` run the pipeline's stages outside DVC, same code."""

from __future__ import annotations

import shutil

import yaml

from drillpinn import cli


def test_split_command_in_a_project_dir(tmp_path, monkeypatch, shrunk_mapping, shrunk_data, capsys):
    data, _ = shrunk_data
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    shutil.copytree(data, tmp_path / "data" / "sim")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert cli.main(["split"]) == 0
    assert (tmp_path / "data" / "split" / "indices.json").is_file()
    assert "n_val: 2" in capsys.readouterr().out


def test_stage_command_refuses_bad_params_before_work(
    tmp_path, monkeypatch, shrunk_mapping, capsys
):
    shrunk_mapping["train"]["lr"] = -1.0
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    monkeypatch.chdir(tmp_path)
    assert cli.main(["train"]) == 2
    err = capsys.readouterr().err
    assert "train.lr = -1.0" in err and "Traceback" not in err
    assert not (tmp_path / "models").exists() and not (tmp_path / "mlflow.db").exists()


def test_evaluate_without_models_is_a_clear_error(
    tmp_path, monkeypatch, shrunk_mapping, shrunk_data, shrunk_test_set, shrunk_suites, capsys
):
    data, split = shrunk_data
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    shutil.copytree(data, tmp_path / "data" / "sim")
    shutil.copytree(split, tmp_path / "data" / "split")
    shutil.copytree(shrunk_test_set, tmp_path / "data" / "test")
    shutil.copytree(shrunk_suites, tmp_path / "data" / "suites")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert cli.main(["evaluate"]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert "dual_pinn.estimator" in err and "dvc repro train" in err


def test_train_or_evaluate_before_split_is_one_line(
    tmp_path, monkeypatch, shrunk_mapping, shrunk_data, shrunk_test_set, shrunk_suites, capsys
):
    """Issue 19: `drillpinn train` / `evaluate` with simulated wells but no split: exit 2, one
    line naming the missing split and the command that makes it, no traceback."""
    data, _ = shrunk_data
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping))
    shutil.copytree(data, tmp_path / "data" / "sim")
    shutil.copytree(shrunk_test_set, tmp_path / "data" / "test")
    shutil.copytree(shrunk_suites, tmp_path / "data" / "suites")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    for command in ("train", "evaluate"):
        assert cli.main([command]) == 2
        err = capsys.readouterr().err
        lines = [line for line in err.splitlines() if "mlflow.store.db.utils" not in line]
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith("drillpinn: error: split ") and "dvc repro split" in lines[0]
    assert not (tmp_path / "data" / "split").exists()
    assert not (tmp_path / "models").exists()  # refused before train wrote anything
