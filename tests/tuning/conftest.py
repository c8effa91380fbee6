"""A tiny search space on the shrunk config: trials of about a second."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from drillpinn.config import Params, parse_params

TINY_TUNE = {
    "n_trials": 3,
    "max_epochs": 2,
    "max_wells": None,
    "pruner_startup_trials": 10,  # the median pruner never prunes here; tests force it
    "pruner_warmup_epochs": 0,
    "log_uniform": {"lr": [1.0e-3, 1.0e-2], "w_pde": [0.01, 1.0]},
    "int_range": {"n_layers": [1, 2]},
    "choices": {
        "balancing": ["none", "relobralo"],
        "d_model": [8, 16],
        "n_heads": [2],
        "patch_len": [8, 16],
        "n_modes": [2, 4],
        "n_collocation": [32, 64],
    },
}


@pytest.fixture(scope="session")
def tiny_raw(shrunk_params) -> dict:
    """The shrunk params.yaml (as a mapping) with the tiny search space."""
    raw = shrunk_params.model_dump()
    raw["tune"].update(TINY_TUNE)
    return raw


@pytest.fixture(scope="session")
def tiny_params(tiny_raw) -> Params:
    return parse_params(tiny_raw)


@pytest.fixture(scope="session")
def _mlflow_template(tmp_path_factory) -> Path:
    """An initialised, empty MLflow database (creating one costs seconds of migrations)."""
    import mlflow

    path = tmp_path_factory.mktemp("mlflow") / "mlflow.db"
    mlflow.MlflowClient(f"sqlite:///{path}").search_experiments()
    return path


@pytest.fixture
def mlflow_uri(_mlflow_template, tmp_path) -> str:
    """A fresh MLflow store in `tmp_path` (a copy of the template)."""
    shutil.copy(_mlflow_template, tmp_path / "mlflow.db")
    return f"sqlite:///{tmp_path / 'mlflow.db'}"
