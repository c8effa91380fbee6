"""Neural networks of the dual physics-informed estimator and the CNN baseline.

Inputs (float32, normalised by the data module):
    surface (batch, seq_len, 2): top-drive speed and motor torque;
    scalars (batch, n_scalars): known physical scalars (normalised L, …);
    coords (batch or 1, points, 2): normalised (t/T, x/L) in [0, 1].

Networks, each owning a frozen, validated config dataclass:
    ParameterTransformer(surface, scalars) -> (batch, 2) normalised (μk, μs)
    StateTransformer.encode(surface, scalars, mu_hat) -> StateField
        StateField(coords) -> (batch, points, 2) normalised (ω̂, τ̂)
        StateField.with_derivatives(coords) -> values, ∂/∂(t/T), ∂/∂(x/L)
    CNNBaseline(surface, scalars) -> (batch, 2)
    DualPINN(surface, scalars) -> DualOutput(mu_hat, state)
"""

from drillpinn.models.cnn import CNNBaseline, CNNBaselineConfig
from drillpinn.models.dual import DualOutput, DualPINN, DualPINNConfig
from drillpinn.models.encoder import EncoderConfig, SurfaceEncoder
from drillpinn.models.fourier import FourierCoefficients, FourierHead, StateField
from drillpinn.models.parameter import ParameterTransformer, ParameterTransformerConfig
from drillpinn.models.state import StateTransformer, StateTransformerConfig

__all__ = [
    "CNNBaseline",
    "CNNBaselineConfig",
    "DualOutput",
    "DualPINN",
    "DualPINNConfig",
    "EncoderConfig",
    "FourierCoefficients",
    "FourierHead",
    "ParameterTransformer",
    "ParameterTransformerConfig",
    "StateField",
    "StateTransformer",
    "StateTransformerConfig",
    "SurfaceEncoder",
]
