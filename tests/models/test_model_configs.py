"""Every model config rejects bad values with a ValueError naming the field."""

import dataclasses

import pytest

from drillpinn.models import (
    CNNBaselineConfig,
    DualPINNConfig,
    ParameterTransformerConfig,
    StateTransformerConfig,
)

ENCODER_CASES = [
    ("seq_len", 0),
    ("patch_len", 0),
    ("patch_len", 2002),  # longer than the default sequence
    ("d_model", 0),
    ("d_model", 30),  # not divisible by 4 heads
    ("n_heads", -1),
    ("n_layers", 0),
    ("n_layers", True),  # a YAML boolean is not a layer count
    ("dim_ff", 0),
    ("dim_ff", 2.5),
    ("dropout", -0.1),
    ("dropout", 1.0),
    ("n_scalars", -1),
]
STATE_CASES = [
    ("n_modes", 0),
    ("coord_hidden", 0),
    ("coord_layers", 0),
    ("max_freq_t", 0.0),
    ("max_freq_t", float("inf")),
    ("max_freq_x", -1.0),
]
CNN_CASES = [
    ("channels", ()),
    ("channels", (32, 0)),
    ("kernel_size", 0),
    ("kernel_size", 4),  # even
    ("mlp_hidden", 0),
    ("dropout", 1.5),
    ("n_scalars", -2),
]
CASES = (
    [(ParameterTransformerConfig, *case) for case in ENCODER_CASES]
    + [(StateTransformerConfig, *case) for case in ENCODER_CASES + STATE_CASES]
    + [(CNNBaselineConfig, *case) for case in CNN_CASES]
)


@pytest.mark.parametrize(("config_cls", "name", "value"), CASES)
def test_bad_value_raises_naming_the_field(config_cls, name, value):
    with pytest.raises(ValueError, match=rf"{config_cls.__name__}\.{name}\b"):
        config_cls(**{name: value})


@pytest.mark.parametrize(
    "config_cls", [ParameterTransformerConfig, StateTransformerConfig, CNNBaselineConfig]
)
def test_defaults_are_valid_and_frozen(config_cls):
    config = config_cls()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.dropout = 0.5


def test_patch_as_long_as_the_sequence_is_allowed():
    assert ParameterTransformerConfig(seq_len=40, patch_len=40).n_patches == 1


def test_cnn_channels_from_a_yaml_list_become_a_tuple():
    assert CNNBaselineConfig(channels=[8, 16]).channels == (8, 16)


@pytest.mark.parametrize("name", ["seq_len", "n_scalars"])
def test_dual_config_requires_matching_inputs(name):
    """The same window; network 2 reads at least network 1's scalars (more: the profile)."""
    if name == "seq_len":
        state, parameter = StateTransformerConfig(seq_len=1000), ParameterTransformerConfig()
    else:
        state, parameter = StateTransformerConfig(), ParameterTransformerConfig(n_scalars=2)
    with pytest.raises(ValueError, match=rf"DualPINNConfig\.state\.{name}"):
        DualPINNConfig(parameter=parameter, state=state)
    DualPINNConfig(state=StateTransformerConfig(n_scalars=3))  # wider state: allowed


def test_dual_config_detach_mu_must_be_a_bool():
    with pytest.raises(ValueError, match=r"DualPINNConfig\.detach_mu"):
        DualPINNConfig(detach_mu="yes")
