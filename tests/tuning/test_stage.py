"""stages/tune.py refuses bad input before any work (exit 2, nothing written)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def stage():
    spec = importlib.util.spec_from_file_location("tune_stage", ROOT / "stages" / "tune.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    "argv", [["--n-trials", "0"], ["--n-trials", "two"], ["--timeout", "-1"], ["--heartbeat", "0"]]
)
def test_bad_arguments_exit_2(stage, argv, capsys):
    with pytest.raises(SystemExit) as err:
        stage.main(argv)
    assert err.value.code == 2
    assert argv[0] in capsys.readouterr().err


def test_bad_tune_params_exit_2(stage, tiny_raw, tmp_path, monkeypatch, capsys):
    raw = {**tiny_raw, "tune": {**tiny_raw["tune"], "n_trials": 0}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(raw))
    monkeypatch.chdir(tmp_path)
    assert stage.main([]) == 2
    assert "tune.n_trials = 0" in capsys.readouterr().err
    assert not (tmp_path / "reports").exists()
