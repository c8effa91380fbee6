"""Shared fixtures: numpy errors raise, and a shrunk copy of the real params.yaml."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from drillpinn.config import Params, parse_params

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_DIR = ROOT.parent / "shared" / "reference"

np.seterr(all="raise")

# Few wells, few seconds, a coarse grid: every stage in well under a second.
SHRINK = {
    "simulate": {"n_wells": 8, "duration": 4.0, "n_cells": 100, "label_dt": 0.2, "label_depths": 8},
    "split": {"val_fraction": 0.25},
    "train": {
        "epochs": 1,
        "batch_size": 3,
        "patch_len": 8,
        "d_model": 16,
        "n_heads": 2,
        "n_layers": 1,
        "dim_ff": 32,
        "n_modes": 4,
        "n_data_points": 64,
        "n_collocation": 64,
        "cnn_channels": [8, 8],
    },
}


def shrunk_raw() -> dict:
    """The real params.yaml with the SHRINK overrides (every other value kept)."""
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw = copy.deepcopy(raw)
    for section, values in SHRINK.items():
        raw[section].update(values)
    return raw


@pytest.fixture(scope="session")
def shrunk_params() -> Params:
    return parse_params(shrunk_raw())


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    return REFERENCE_DIR


@pytest.fixture(scope="session")
def shrunk_data(shrunk_params, tmp_path_factory) -> tuple[Path, Path]:
    """The shrunk dataset and split, built once: (data_dir, split_dir)."""
    from drillpinn.pipeline import run_simulate, run_split

    base = tmp_path_factory.mktemp("pipeline")
    data, split = base / "data" / "sim", base / "data" / "split"
    run_simulate(shrunk_params.simulate, data, progress=False)
    run_split(shrunk_params.split, data, split)
    return data, split
