"""The dual architecture (paper §2.3, Fig. 2): network 1 estimates M̂, network 2 the state field.

``DualPINN`` runs both transformers on the same inputs and hands the state network M̂. The
``detach_mu`` switch (design.md, decision 5) decides whether losses on the state field
back-propagate into network 1 *through the state network's input*: with ``detach_mu`` the state
network receives ``mu_hat.detach()``. The physics residual also uses M̂ directly (friction F_k,
F_s); whether that path reaches network 1 is the caller's choice (``out.mu_hat`` or
``out.mu_hat.detach()``), not this module's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from torch import Tensor, nn

from drillpinn.models.fourier import StateField
from drillpinn.models.parameter import ParameterTransformer, ParameterTransformerConfig
from drillpinn.models.state import StateTransformer, StateTransformerConfig


@dataclass(frozen=True)
class DualPINNConfig:
    """Both networks' configs and the gradient switch.

    Attributes:
        parameter: network 1 (μ estimator).
        state: network 2 (state field); seq_len and n_scalars must match network 1's.
        detach_mu: if True, losses on the state field do not reach network 1 through M̂.
    """

    parameter: ParameterTransformerConfig = field(default_factory=ParameterTransformerConfig)
    state: StateTransformerConfig = field(default_factory=StateTransformerConfig)
    detach_mu: bool = False

    def __post_init__(self) -> None:
        a, b = self.parameter.seq_len, self.state.seq_len
        if a != b:
            raise ValueError(
                f"DualPINNConfig.state.seq_len {b} must equal DualPINNConfig.parameter.seq_len {a}"
            )
        a, b = self.parameter.n_scalars, self.state.n_scalars
        if b < a:
            raise ValueError(
                f"DualPINNConfig.state.n_scalars {b} must be at least "
                f"DualPINNConfig.parameter.n_scalars {a} (network 2 reads network 1's and more)"
            )
        if not isinstance(self.detach_mu, bool):
            raise ValueError(f"DualPINNConfig.detach_mu must be a bool, got {self.detach_mu!r}")


class DualOutput(NamedTuple):
    """mu_hat: (batch, 2) normalised (μk, μs); state: the wells' field, call it on coordinates."""

    mu_hat: Tensor
    state: StateField


class DualPINN(nn.Module):
    """Parameter transformer + state transformer, trained together."""

    def __init__(self, config: DualPINNConfig) -> None:
        super().__init__()
        self.config = config
        self.parameter = ParameterTransformer(config.parameter)
        self.state = StateTransformer(config.state)

    def forward(self, surface: Tensor, scalars: Tensor) -> DualOutput:
        """Args: surface (batch, seq_len, 2); scalars (batch, n_scalars).

        Returns:
            ``DualOutput``: mu_hat (batch, 2) and the ``StateField``; evaluate it with
            ``out.state(coords)`` or ``out.state.with_derivatives(coords)``, coords
            (batch or 1, points, 2) normalised (t/T, x/L).
        """
        mu_hat = self.parameter(surface, scalars)
        mu_in = mu_hat.detach() if self.config.detach_mu else mu_hat
        return DualOutput(mu_hat, self.state.encode(surface, scalars, mu_in))
