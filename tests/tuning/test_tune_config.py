"""Bad `tune` params are refused before any work, each message naming the key."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from drillpinn.config import ConfigError, parse_params

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def raw() -> dict:
    return yaml.safe_load((ROOT / "params.yaml").read_text())


def test_real_tune_section_loads(raw):
    tune = parse_params(raw).tune
    assert tune.n_trials >= 1 and tune.max_epochs < parse_params(raw).train.epochs
    assert set(tune.space()) >= {"lr", "w_l2", "w_data", "w_pde", "w_bc", "balancing"}
    assert set(tune.space()) >= {"d_model", "n_heads", "n_layers", "patch_len"}
    # the default model's local state head (issue 18 item 1); the Fourier head's n_modes would
    # be a dead key while `state_head` is not in the space
    assert parse_params(raw).train.state_head == "local"
    assert set(tune.space()) >= {"lr_state", "n_basis", "knots_per_patch"}
    assert "n_modes" not in tune.space() or "state_head" in tune.space()
    assert "n_collocation" in tune.space()


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        ("n_trials", 0, "tune.n_trials = 0"),
        ("n_trials", -3, "tune.n_trials = -3"),
        ("n_trials", 2.5, "tune.n_trials = 2.5"),
        ("max_epochs", 0, "tune.max_epochs = 0"),
        ("max_wells", 0, "tune.max_wells = 0"),
        ("seed", -1, "tune.seed = -1"),
        ("study_name", "", "tune.study_name = ''"),
        ("log_uniform.lr", [], "tune.log_uniform.lr = []"),
        ("log_uniform.lr", [1e-3], "tune.log_uniform.lr = [0.001]"),
        ("log_uniform.w_pde", [1.0, 0.1], "tune.log_uniform.w_pde: low = 1.0 exceeds high = 0.1"),
        ("log_uniform.lr", [0.0, 1e-3], "tune.log_uniform.lr.0 = 0.0"),
        ("log_uniform.lr", ["a", 1e-3], "tune.log_uniform.lr.0 = 'a'"),
        (
            "log_uniform.w_pdee",
            [0.1, 1.0],
            "unknown parameter 'w_pdee'; allowed: lr, lr_state, w_l2",
        ),
        ("int_range.dim_ff", [16, 64], "tune.int_range: unknown parameter 'dim_ff'"),
        ("int_range.n_layers", [4, 1], "tune.int_range.n_layers: low = 4 exceeds high = 1"),
        ("int_range.n_layers", [0, 2], "tune.int_range.n_layers.0 = 0"),
        ("choices.d_model", [], "tune.choices.d_model = []"),
        ("choices.balancing", ["none", "gradnorm"], "tune.choices.balancing.1 = 'gradnorm'"),
        ("choices.optimizer", ["adam"], "tune.choices: unknown parameter 'optimizer'"),
        ("choices.n_heads", [3], "tune.choices.n_heads = 3 does not divide tune.choices.d_model"),
        ("choices.patch_len", [20, 5000], "tune.choices.patch_len = [20, 5000] reaches beyond"),
        ("int_range.n_basis", [8, 24], "n_basis given under both int_range and choices"),
    ],
)
def test_bad_tune_values_name_the_key(raw, path, value, expected):
    bad = copy.deepcopy(raw)
    *parents, key = ["tune", *path.split(".")]
    node = bad
    for p in parents:
        node = node[p]
    node[key] = value
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    assert expected in str(err.value)


def test_head_counts_must_divide_the_fixed_width(raw):
    bad = copy.deepcopy(raw)
    del bad["tune"]["choices"]["d_model"]
    bad["train"]["d_model"] = 128  # fixed here, so the test does not follow the defaults
    bad["tune"]["choices"]["n_heads"] = [4, 6]
    with pytest.raises(
        ConfigError, match=r"tune.choices.n_heads = 6 does not divide train.d_model"
    ):
        parse_params(bad)
    del bad["tune"]["choices"]["n_heads"]
    bad["train"]["n_heads"] = 4
    bad["tune"]["choices"]["d_model"] = [64, 66]
    with pytest.raises(
        ConfigError, match=r"train.n_heads = 4 does not divide tune.choices.d_model"
    ):
        parse_params(bad)


def test_empty_space_and_missing_keys_are_refused(raw):
    bad = copy.deepcopy(raw)
    for group in ("log_uniform", "int_range", "choices"):
        bad["tune"][group] = {}
    with pytest.raises(ConfigError, match="tune: the search space is empty"):
        parse_params(bad)
    del bad["tune"]["n_trials"]
    bad["tune"].pop("choices")
    with pytest.raises(ConfigError) as err:
        parse_params(bad)
    assert "tune.n_trials: missing key" in str(err.value)
    assert "tune.choices: missing key" in str(err.value)


def test_a_partial_space_keeps_the_other_train_keys(raw):
    small = copy.deepcopy(raw)
    small["tune"].update(log_uniform={"lr": [1e-4, 1e-3]}, int_range={}, choices={})
    small["tune"]["max_wells"] = None
    tune = parse_params(small).tune
    assert tune.space() == {"lr": ("log_uniform", [1e-4, 1e-3])} and tune.max_wells is None
