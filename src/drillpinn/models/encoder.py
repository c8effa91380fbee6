"""Patch tokenizer + transformer encoder over the surface signals, shared by both transformers.

The surface sequence (top-drive speed, motor torque) is cut into non-overlapping patches of
``patch_len`` samples; each patch (``2 · patch_len`` values) is one token, so a 100 s window at
20 Hz (2001 samples) with 1 s patches is 101 tokens and self-attention stays cheap on a CPU.
When ``seq_len`` is not a multiple of ``patch_len`` the last patch is padded by repeating the last
sample (edge padding): the padded patch then looks like a steady signal rather than a jump to
zero, and no measured sample is thrown away (2001 = 100 · 20 + 1 would otherwise lose t = 100 s).

Token sequence fed to the encoder, in this order::

    [CLS] [scalars] [context]? [patch_1 … patch_N]

``CLS`` is a learned vector whose output is the pooled representation; ``scalars`` embeds the known
physical scalars (normalised L, …) with one linear map; ``context`` (optional, ``n_context`` > 0)
embeds an extra per-well vector such as the estimated friction M̂ = (μk, μs) for the state network.
Patch tokens get a learned positional embedding; the special tokens are told apart by their own
embeddings (each has its own linear map or parameter), so they need none.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from drillpinn.models.inputs import N_EXTRA_CHANNELS, N_GEOMETRY_SCALARS, PhysicsInputs
from drillpinn.models.validation import require_float, require_int

N_SURFACE_CHANNELS = 2  # top-drive speed ω(t, 0) and motor torque τ_m(t)


@dataclass(frozen=True)
class EncoderConfig:
    """Sizes of the patch tokenizer and transformer encoder.

    Attributes:
        seq_len: samples per surface sequence (2001 = 100 s at 20 Hz).
        patch_len: samples per token, in [1, seq_len]; the last patch is edge-padded.
        d_model: token width, divisible by ``n_heads``.
        n_heads: attention heads.
        n_layers: encoder layers (pre-norm).
        dim_ff: hidden width of each layer's feed-forward block.
        dropout: dropout probability in the encoder layers, in [0, 1).
        n_scalars: known physical scalars per well (0: no scalar token).
        inputs: physics-normalised input channels and the geometry scalar (``inputs.py``;
            None: the raw surface and L only, as the paper and estimators saved before).
    """

    seq_len: int = 2001
    patch_len: int = 20
    d_model: int = 64
    n_heads: int = 4
    n_layers: int = 2
    dim_ff: int = 128
    dropout: float = 0.0
    n_scalars: int = 1
    inputs: PhysicsInputs | None = None

    def __post_init__(self) -> None:
        require_int(self, "seq_len", self.seq_len, 1)
        require_int(self, "patch_len", self.patch_len, 1, self.seq_len)
        require_int(self, "d_model", self.d_model, 1)
        require_int(self, "n_heads", self.n_heads, 1)
        if self.d_model % self.n_heads:
            raise ValueError(
                f"{type(self).__name__}.d_model {self.d_model} must be divisible by "
                f"n_heads {self.n_heads}"
            )
        require_int(self, "n_layers", self.n_layers, 1)
        require_int(self, "dim_ff", self.dim_ff, 1)
        require_float(self, "dropout", self.dropout, 0.0, 1.0)
        require_int(self, "n_scalars", self.n_scalars, 0)
        check_inputs(self)

    @property
    def n_channels(self) -> int:
        """Channels per surface sample the tokens see: ω_TD, τ_m (+ the friction ratios)."""
        return N_SURFACE_CHANNELS + (N_EXTRA_CHANNELS if self.inputs is not None else 0)

    @property
    def n_patches(self) -> int:
        """Patch tokens per sequence: ceil(seq_len / patch_len)."""
        return math.ceil(self.seq_len / self.patch_len)


class PatchEmbedding(nn.Module):
    """(batch, time, 2) surface sequence → (batch, n_patches, d_model) patch tokens."""

    def __init__(self, config: EncoderConfig) -> None:
        super().__init__()
        self.seq_len = config.seq_len
        self.patch_len = config.patch_len
        self.n_patches = config.n_patches
        self.n_channels = config.n_channels
        self.proj = nn.Linear(config.n_channels * config.patch_len, config.d_model)
        self.pos = nn.Parameter(torch.empty(config.n_patches, config.d_model))
        nn.init.normal_(self.pos, std=0.02)

    def forward(self, surface: Tensor) -> Tensor:
        if surface.shape[1:] != (self.seq_len, self.n_channels):
            raise ValueError(
                f"surface must be (batch, {self.seq_len}, {self.n_channels}), "
                f"got {tuple(surface.shape)}"
            )
        batch, time, channels = surface.shape
        pad = self.n_patches * self.patch_len - time
        if pad:
            surface = torch.cat([surface, surface[:, -1:].expand(batch, pad, channels)], dim=1)
        # (batch, n_patches · patch_len, 2) -> (batch, n_patches, patch_len · 2)
        patches = surface.reshape(batch, self.n_patches, self.patch_len * channels)
        return self.proj(patches) + self.pos


class SurfaceEncoder(nn.Module):
    """Tokens of one well → encoded tokens; the CLS output (index 0) is the pooled latent.

    Args:
        config: encoder sizes.
        n_context: width of the optional per-well context vector embedded as one extra token
            (0: none; 2 for M̂ = (μk, μs) in the state network).
    """

    def __init__(self, config: EncoderConfig, n_context: int = 0) -> None:
        super().__init__()
        require_int(self, "n_context", n_context, 0)
        self.n_scalars = config.n_scalars
        self.n_context = n_context
        self.inputs = config.inputs
        self.patches = PatchEmbedding(config)
        self.cls = nn.Parameter(torch.empty(1, 1, config.d_model))
        nn.init.normal_(self.cls, std=0.02)
        self.scalars = nn.Linear(config.n_scalars, config.d_model) if config.n_scalars else None
        self.context = nn.Linear(n_context, config.d_model) if n_context else None
        layer = nn.TransformerEncoderLayer(
            d_model=config.d_model,
            nhead=config.n_heads,
            dim_feedforward=config.dim_ff,
            dropout=config.dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        # Pre-norm layers leave the residual stream un-normalised: one final LayerNorm.
        # Nested tensors only help with padding masks, which fixed-length windows never need.
        self.encoder = nn.TransformerEncoder(
            layer,
            num_layers=config.n_layers,
            norm=nn.LayerNorm(config.d_model),
            enable_nested_tensor=False,
        )

    @property
    def n_special(self) -> int:
        """Tokens before the patches: CLS, scalars (if any), context (if any)."""
        return 1 + (self.scalars is not None) + (self.context is not None)

    def forward(self, surface: Tensor, scalars: Tensor, context: Tensor | None = None) -> Tensor:
        """Encode one batch of wells.

        Args:
            surface: (batch, seq_len, 2) normalised top-drive speed and motor torque.
            scalars: (batch, n_scalars) normalised known physical scalars.
            context: (batch, n_context) extra per-well vector; required iff n_context > 0.

        Returns:
            (batch, n_special + n_patches, d_model) encoded tokens; [:, 0] is the CLS latent.
        """
        batch = surface.shape[0]
        _check_vector("scalars", scalars, batch, self.n_scalars)
        if self.inputs is not None:  # + the friction ratios of the raw surface
            surface = self.inputs.channels(surface, scalars)
        patches = self.patches(surface)  # checks the surface shape
        tokens = [self.cls.expand(batch, 1, -1)]
        if self.scalars is not None:
            tokens.append(self.scalars(scalars).unsqueeze(1))  # (batch, 1, d_model)
        if self.context is not None:
            if context is None:
                raise ValueError(f"context (batch, {self.n_context}) is required")
            _check_vector("context", context, batch, self.n_context)
            tokens.append(self.context(context).unsqueeze(1))  # (batch, 1, d_model)
        elif context is not None:
            raise ValueError("context given to an encoder built with n_context = 0")
        tokens.append(patches)
        return self.encoder(torch.cat(tokens, dim=1))


def _check_vector(name: str, value: Tensor, batch: int, width: int) -> None:
    if value.shape != (batch, width):
        raise ValueError(f"{name} must be ({batch}, {width}), got {tuple(value.shape)}")


def check_inputs(config) -> None:
    """Read a saved config's `inputs` mapping back, and check that a config with physics inputs
    has room for L̂ and the geometry scalar."""
    if isinstance(config.inputs, Mapping):  # from a saved estimator's JSON
        object.__setattr__(config, "inputs", PhysicsInputs(**config.inputs))
    if config.inputs is not None and config.n_scalars < 1 + N_GEOMETRY_SCALARS:
        raise ValueError(
            f"{type(config).__name__}.n_scalars {config.n_scalars} must be at least "
            f"{1 + N_GEOMETRY_SCALARS} (L̂ and log T₁) with physics inputs"
        )
