"""CNN baseline: a 1-D convolutional estimator of (μk, μs) from the same inputs as network 1.

The paper compares its parameter transformer with the convolutional estimator of its ref. [16],
whose architecture is not published (design.md, decision 7). This is a plain, tunable design in
that spirit, same inputs, same outputs, same normalisation:

    surface (batch, time, 2) → (batch, 2, time)
    → len(channels) blocks [Conv1d(kernel, stride 2, padding kernel // 2, no bias)
                            → BatchNorm1d → GELU]
    → global average pooling over time                    (batch, channels[-1])
    → concat known scalars                                (batch, channels[-1] + n_scalars)
    → Linear → GELU → Dropout → Linear                    (batch, 2) = normalised (μk, μs)

Each block halves the time axis (2001 → 1001 → 501 → 251 → 126 with the defaults); with kernel 7
and four blocks one output sees 1 + 6·(1 + 2 + 4 + 8) = 91 samples (4.5 s at 20 Hz), and the
global pooling aggregates over the whole window, so the network does not depend on seq_len. The
conv has no bias because BatchNorm's shift replaces it. With the defaults it has ~0.1 M weights,
the size of the default parameter transformer, so the comparison is at equal capacity.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import torch
from torch import Tensor, nn

from drillpinn.models.encoder import N_SURFACE_CHANNELS, check_inputs
from drillpinn.models.inputs import N_EXTRA_CHANNELS, PhysicsInputs
from drillpinn.models.parameter import N_FRICTION
from drillpinn.models.validation import require_float, require_int


@dataclass(frozen=True)
class CNNBaselineConfig:
    """Sizes of the CNN baseline.

    Attributes:
        channels: output channels of each stride-2 conv block (at least one block).
        kernel_size: odd kernel length of every conv (odd: padding kernel // 2 is symmetric).
        mlp_hidden: hidden width of the head.
        dropout: dropout before the last layer, in [0, 1).
        n_scalars: known physical scalars per well (0: none).
        inputs: physics-normalised input channels (``inputs.py``), as the dual PINN gets them.
    """

    channels: tuple[int, ...] = (32, 64, 64, 128)
    kernel_size: int = 7
    mlp_hidden: int = 64
    dropout: float = 0.0
    n_scalars: int = 1
    inputs: PhysicsInputs | None = None

    def __post_init__(self) -> None:
        # YAML gives lists; a frozen config wants the immutable (and hashable) tuple.
        object.__setattr__(self, "channels", tuple(self.channels))
        if not self.channels:
            raise ValueError(f"{type(self).__name__}.channels must name at least one block")
        for i, c in enumerate(self.channels):
            require_int(self, f"channels[{i}]", c, 1)
        require_int(self, "kernel_size", self.kernel_size, 1)
        if self.kernel_size % 2 == 0:
            raise ValueError(
                f"{type(self).__name__}.kernel_size must be odd, got {self.kernel_size}"
            )
        require_int(self, "mlp_hidden", self.mlp_hidden, 1)
        require_float(self, "dropout", self.dropout, 0.0, 1.0)
        require_int(self, "n_scalars", self.n_scalars, 0)
        check_inputs(self)


class ConvBlock(nn.Module):
    """(batch, c_in, time) → (batch, c_out, ceil(time / 2))."""

    def __init__(self, c_in: int, c_out: int, kernel_size: int) -> None:
        super().__init__()
        self.conv = nn.Conv1d(
            c_in, c_out, kernel_size, stride=2, padding=kernel_size // 2, bias=False
        )
        self.norm = nn.BatchNorm1d(c_out)
        self.act = nn.GELU()

    def forward(self, x: Tensor) -> Tensor:
        return self.act(self.norm(self.conv(x)))


class CNNBaseline(nn.Module):
    """Estimate normalised (μk, μs) with a 1-D CNN (see module docstring)."""

    def __init__(self, config: CNNBaselineConfig) -> None:
        super().__init__()
        self.config = config
        extra = N_EXTRA_CHANNELS if config.inputs is not None else 0
        widths = (N_SURFACE_CHANNELS + extra, *config.channels)
        blocks = (ConvBlock(a, b, config.kernel_size) for a, b in pairwise(widths))
        self.blocks = nn.Sequential(*blocks)
        self.head = nn.Sequential(
            nn.Linear(config.channels[-1] + config.n_scalars, config.mlp_hidden),
            nn.GELU(),
            nn.Dropout(config.dropout),
            nn.Linear(config.mlp_hidden, N_FRICTION),
        )

    def forward(self, surface: Tensor, scalars: Tensor) -> Tensor:
        """Args: surface (batch, time, 2); scalars (batch, ≥ n_scalars): columns beyond
        n_scalars (the state network's inclination profile) are not read.

        Returns:
            (batch, 2) normalised (μk, μs).
        """
        if surface.ndim != 3 or surface.shape[-1] != N_SURFACE_CHANNELS:
            raise ValueError(f"surface must be (batch, time, 2), got {tuple(surface.shape)}")
        if scalars.ndim == 2 and scalars.shape[1] > self.config.n_scalars:
            scalars = scalars[:, : self.config.n_scalars]  # the state network's profile
        if scalars.shape != (surface.shape[0], self.config.n_scalars):
            raise ValueError(
                f"scalars must be ({surface.shape[0]}, {self.config.n_scalars}), "
                f"got {tuple(scalars.shape)}"
            )
        if self.config.inputs is not None:  # + the friction ratios of the raw surface
            surface = self.config.inputs.channels(surface, scalars)
        channels_first = surface.transpose(1, 2)  # (batch, time, c) -> (batch, c, time)
        features = self.blocks(channels_first)  # (batch, channels[-1], ceil(time / 2^blocks))
        pooled = features.mean(dim=-1)  # (batch, C)
        return self.head(torch.cat([pooled, scalars], dim=-1))
