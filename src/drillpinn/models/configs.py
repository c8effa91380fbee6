"""The networks' configs from the `train` section of params.yaml (a plain mapping).

Both the LightningModules (training) and `Estimator.from_lightning_checkpoint` (inference,
which reads the section back from a checkpoint's hyper-parameters) build the networks from
here, so the two cannot disagree on what a key means.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from drillpinn.models.cnn import CNNBaselineConfig
from drillpinn.models.dual import DualPINNConfig
from drillpinn.models.parameter import ParameterTransformerConfig
from drillpinn.models.state import StateTransformerConfig


def model_configs(
    train: Mapping[str, Any], seq_len: int
) -> tuple[DualPINNConfig, CNNBaselineConfig]:
    """(dual PINN config, CNN config) for `seq_len` surface samples per window."""
    enc = dict(
        seq_len=seq_len,
        patch_len=train["patch_len"],
        d_model=train["d_model"],
        n_heads=train["n_heads"],
        n_layers=train["n_layers"],
        dim_ff=train["dim_ff"],
        n_scalars=1,
    )
    dual = DualPINNConfig(
        parameter=ParameterTransformerConfig(**enc),
        state=StateTransformerConfig(**enc, n_modes=train["n_modes"]),
        detach_mu=not train["physics_to_param_net"],
    )
    cnn = CNNBaselineConfig(
        channels=tuple(train["cnn_channels"]), kernel_size=train["cnn_kernel"], n_scalars=1
    )
    return dual, cnn
