"""The networks' configs: from the typed `train` section, and back from a saved config.

`model_configs` turns a `TrainConfig` (typed, validated) into the networks' frozen dataclasses;
the LightningModules are then handed networks built from them, and the `Estimator` stores
`asdict(network.config)`, which `dual_config_from_dict` / `cnn_config_from_dict` read back. So a
key means one thing in training and in inference, and no network is built from the raw section.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from drillpinn.models.cnn import CNNBaselineConfig
from drillpinn.models.dual import DualPINNConfig
from drillpinn.models.inputs import N_GEOMETRY_SCALARS, PhysicsInputs
from drillpinn.models.local import SurfaceLift
from drillpinn.models.parameter import ParameterTransformerConfig
from drillpinn.models.state import StateTransformerConfig

if TYPE_CHECKING:  # an annotation only: loading an estimator needs no params.yaml machinery
    from drillpinn.config import TrainConfig


def model_configs(
    train: TrainConfig,
    seq_len: int,
    lift: SurfaceLift | None = None,
    inputs: PhysicsInputs | None = None,
) -> tuple[DualPINNConfig, CNNBaselineConfig]:
    """(dual PINN config, CNN config) for `seq_len` surface samples per window.

    Args:
        train: the validated `train` section.
        seq_len: surface samples per window.
        lift: the physical constants of the local state head (required when
            `train.state_head` is "local"; see `models.local.SurfaceLift`).
        inputs: the physics-normalised inputs' constants (required when
            `train.physics_inputs`; both estimators get them, `models.inputs`).
    """
    if train.physics_inputs and inputs is None:
        raise ValueError("train.physics_inputs needs the inputs' constants (models.inputs)")
    inputs = inputs if train.physics_inputs else None
    # network 1 and the CNN: L̂ (and log T₁); network 2 also the inclination profile, which
    # follows in the scalars and which the μ estimators do not read
    n_scalars = 1 + (N_GEOMETRY_SCALARS if inputs is not None else 0)
    n_state_scalars = 1 + (inputs.n_geometry if inputs is not None else 0)
    enc = dict(
        seq_len=seq_len,
        patch_len=train.patch_len,
        d_model=train.d_model,
        n_heads=train.n_heads,
        n_layers=train.n_layers,
        dim_ff=train.dim_ff,
        n_scalars=n_scalars,
        inputs=inputs,
    )
    state = StateTransformerConfig(
        **{**enc, "n_scalars": n_state_scalars},
        n_modes=train.n_modes,
        head=train.state_head,
        n_basis=train.n_basis,
        knots_per_patch=train.knots_per_patch,
        lift=lift if train.state_head == "local" else None,
        trunk_geometry=train.trunk_geometry,
    )
    dual = DualPINNConfig(
        parameter=ParameterTransformerConfig(**enc),
        state=state,
        detach_mu=not train.physics_to_param_net,
    )
    cnn = CNNBaselineConfig(
        channels=tuple(train.cnn_channels),
        kernel_size=train.cnn_kernel,
        n_scalars=n_scalars,
        inputs=inputs,
    )
    return dual, cnn


def dual_config_from_dict(config: Mapping[str, Any]) -> DualPINNConfig:
    """`asdict(DualPINNConfig)` (e.g. from a saved estimator's JSON) → the config."""
    return DualPINNConfig(
        parameter=ParameterTransformerConfig(**config["parameter"]),
        state=StateTransformerConfig(**config["state"]),
        detach_mu=config["detach_mu"],
    )


def cnn_config_from_dict(config: Mapping[str, Any]) -> CNNBaselineConfig:
    """`asdict(CNNBaselineConfig)` → the config (JSON's list for the channel tuple)."""
    return CNNBaselineConfig(**{**config, "channels": tuple(config["channels"])})
