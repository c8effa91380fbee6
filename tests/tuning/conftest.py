"""A tiny search space on the shrunk config: trials of about a second."""

from __future__ import annotations

import pytest

from drillpinn.config import Params, parse_params

TINY_TUNE = {
    "n_trials": 3,
    "max_epochs": 2,
    "max_wells": None,
    "pruner_startup_trials": 0,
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
