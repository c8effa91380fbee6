"""Nothing but evaluate reads the test wells: not training, not tuning, not the split.

An audit hook records every file the process opens while the train stage and a tuning trial
run in a project whose data/test holds a poisoned test set (garbage files: reading them would
crash); the test set's scenarios are disjoint from the development wells by construction.
"""

from __future__ import annotations

import shutil
import sys

import numpy as np
import pytest
import yaml

from drillpinn.config import ConfigError, parse_params
from drillpinn.data.dataset import sample_scenarios
from drillpinn.pipeline.simulate import held_out_scenario

_OPENED: list[str] = []
_RECORDING = [False]


def _audit(event: str, args: tuple) -> None:
    if _RECORDING[0] and event == "open" and args and isinstance(args[0], (str, bytes)):
        _OPENED.append(str(args[0]))


sys.addaudithook(_audit)  # hooks cannot be removed; this one records only while enabled


def test_test_seed_equal_to_the_development_seed_is_refused(shrunk_mapping):
    shrunk_mapping["test"]["seed"] = shrunk_mapping["simulate"]["seed"]
    with pytest.raises(ConfigError, match=r"test\.seed"):
        parse_params(shrunk_mapping)


@pytest.mark.parametrize("other", ["simulate", "test", "suites"])
def test_calibration_seed_equal_to_another_sets_seed_is_refused(shrunk_mapping, other):
    shrunk_mapping["calibration"]["seed"] = shrunk_mapping[other]["seed"]
    with pytest.raises(ConfigError, match=r"calibration\.seed"):
        parse_params(shrunk_mapping)


def test_default_calibration_wells_are_neither_development_nor_test_wells(repo_root):
    params = parse_params(yaml.safe_load((repo_root / "params.yaml").read_text()))
    draws = {}
    for section in ("simulate", "test", "calibration"):
        cfg = params.simulate if section == "simulate" else held_out_scenario(params, section)
        s = sample_scenarios(cfg, np.random.default_rng(cfg.seed))
        draws[section] = set(zip(s.length, s.mu_s, s.ratio, strict=True))
    assert len(draws["calibration"]) == params.calibration.n_wells >= 200
    assert not draws["calibration"] & (draws["simulate"] | draws["test"])


def test_default_test_wells_are_not_development_wells(repo_root):
    params = parse_params(yaml.safe_load((repo_root / "params.yaml").read_text()))
    assert params.test.n_wells >= 200
    dev = sample_scenarios(params.simulate, np.random.default_rng(params.simulate.seed))
    test_cfg = held_out_scenario(params)
    test = sample_scenarios(test_cfg, np.random.default_rng(test_cfg.seed))
    assert test_cfg.seed == params.test.seed != params.simulate.seed
    assert len(test.length) == params.test.n_wells
    dev_wells = set(zip(dev.length, dev.mu_s, dev.ratio, strict=True))
    test_wells = set(zip(test.length, test.mu_s, test.ratio, strict=True))
    assert not dev_wells & test_wells
    # the same scenario: only the seed and the count differ
    assert test_cfg.model_dump(exclude={"seed", "n_wells"}) == params.simulate.model_dump(
        exclude={"seed", "n_wells"}
    )


@pytest.mark.slow
def test_train_and_tune_never_open_the_test_set(shrunk_mapping, shrunk_data, tmp_path):
    from drillpinn.pipeline.run import run_stage
    from drillpinn.tuning.study import tune_project

    data, split = shrunk_data
    work = tmp_path / "proj"
    shutil.copytree(data, work / "data" / "sim")
    shutil.copytree(split, work / "data" / "split")
    poisoned = work / "data" / "test"
    poisoned.mkdir()
    for name in ("manifest.parquet", "meta.json", "surface.npy", "omega.npy", "tau.npy"):
        (poisoned / name).write_bytes(b"not a dataset")
    shrunk_mapping["tune"].update(n_trials=1, max_epochs=1, max_wells=None, pruner_startup_trials=5)
    (work / "params.yaml").write_text(yaml.safe_dump(shrunk_mapping, sort_keys=False))
    params = parse_params(shrunk_mapping)
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"

    _OPENED.clear()
    _RECORDING[0] = True
    try:
        run_stage("train", work, uri)
        tune_project(work, params, uri, tmp_path / "study.journal", n_trials=1)
    finally:
        _RECORDING[0] = False
    assert any("data/sim" in p for p in _OPENED)  # the hook does see the data being read
    leaked = [p for p in _OPENED if "data/test" in p]
    assert not leaked, f"training or tuning opened test-set files: {leaked}"
