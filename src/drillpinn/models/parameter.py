"""Network 1 of the dual architecture: surface signals + known scalars → friction M̂ = (μk, μs).

Paper §2.3.1: a transformer T_θ aggregates the sequence Y = (P, surface samples) and outputs
M̂ ∈ R², trained with an L2 loss against the true (μk, μs). Here the tokens are patches of the
surface sequence plus one token for the known scalars P (``encoder.SurfaceEncoder``); the CLS
token's output goes through a small MLP head. Outputs are in the data module's normalised units.
"""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor, nn

from drillpinn.models.encoder import EncoderConfig, SurfaceEncoder

N_FRICTION = 2  # (μk, μs), in this order


@dataclass(frozen=True)
class ParameterTransformerConfig(EncoderConfig):
    """Sizes of the parameter transformer; the fields are those of ``EncoderConfig``."""


class ParameterTransformer(nn.Module):
    """Estimate normalised (μk, μs) of each well from its surface window."""

    def __init__(self, config: ParameterTransformerConfig) -> None:
        super().__init__()
        self.config = config
        self.encoder = SurfaceEncoder(config)
        self.head = nn.Sequential(
            nn.Linear(config.d_model, config.d_model),
            nn.GELU(),
            nn.Linear(config.d_model, N_FRICTION),
        )

    def forward(self, surface: Tensor, scalars: Tensor) -> Tensor:
        """Args: surface (batch, seq_len, 2); scalars (batch, ≥ n_scalars): columns beyond
        n_scalars (network 2's inclination profile) are not read.

        Returns:
            (batch, 2) normalised (μk, μs).
        """
        # scalars beyond network 1's (the state network's inclination profile) are not read
        latent = self.encoder(surface, scalars[:, : self.encoder.n_scalars])[:, 0]
        return self.head(latent)
