"""Collocation points in normalised coordinates and surface signals at arbitrary times.

Coordinates are (t̂, x̂) = (t/T, x/L) ∈ [0, 1]², stored last-axis-first as `(..., 2)` with
column 0 = t̂ and column 1 = x̂.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor

T_HAT, X_HAT = 0, 1  # column order of coordinates


@dataclass(frozen=True)
class Collocation:
    """Points for one batch of wells.

    Attributes:
        interior: (batch, point, 2) uniform in [0, 1]².
        top: (batch, boundary, 2) with x̂ = 0 and uniform t̂.
        bit: (batch, boundary, 2) with x̂ = 1 and uniform t̂.
    """

    interior: Tensor
    top: Tensor
    bit: Tensor


def sample_collocation(
    batch: int,
    n_points: int,
    generator: torch.Generator,
    n_boundary: int | None = None,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
) -> Collocation:
    """Uniform interior points and boundary points at x̂ = 0 and x̂ = 1.

    Args:
        batch: wells. n_points: interior points per well.
        generator: seeds every draw (on `device`).
        n_boundary: points per boundary per well (default max(1, n_points // 8)).
    """
    if batch < 1 or n_points < 1:
        raise ValueError(f"batch ({batch}) and n_points ({n_points}) must be positive")
    n_boundary = max(1, n_points // 8) if n_boundary is None else n_boundary
    if n_boundary < 1:
        raise ValueError(f"n_boundary must be positive, got {n_boundary}")
    interior = torch.rand(batch, n_points, 2, generator=generator, dtype=dtype, device=device)
    t_top, t_bit = torch.rand(2, batch, n_boundary, generator=generator, dtype=dtype, device=device)
    top = torch.stack([t_top, torch.zeros_like(t_top)], dim=-1)
    bit = torch.stack([t_bit, torch.ones_like(t_bit)], dim=-1)
    return Collocation(interior, top, bit)


def interpolate_signal(
    signal: Tensor, t_hat: Tensor, mode: Literal["linear", "hold"] = "linear"
) -> Tensor:
    """A uniformly sampled signal at normalised times.

    Args:
        signal: (batch, time) samples at t̂ = k/(time − 1), k = 0 … time − 1 (e.g. τ_m at 20 Hz
            over the window).
        t_hat: (batch, point) in [0, 1].
        mode: "linear" interpolation, or "hold": the sample at or before t̂ (the simulator
            applies τ_m[k] over [t_k, t_k + Δt_out), a zero-order hold).

    Returns:
        (batch, point).
    """
    if mode not in ("linear", "hold"):
        raise ValueError(f"unknown mode {mode!r}; allowed: linear, hold")
    n = signal.shape[1]
    pos = t_hat.clamp(0, 1) * (n - 1)
    if mode == "hold":
        return torch.gather(signal, 1, pos.floor().long().clamp(0, n - 1))
    index = pos.floor().long().clamp(0, n - 2)
    weight = pos - index.to(pos.dtype)
    v0 = torch.gather(signal, 1, index)
    v1 = torch.gather(signal, 1, index + 1)
    return (1 - weight) * v0 + weight * v1
