r"""The source-free march of the torsional wave equation down a two-section string.

One implementation for the two places that march the measured surface down the string: the
sideways estimate (``physics/sideways.py``, SI units, no derivatives) and the marched lift of the
local state head (``models/local.py``, normalised units, with the derivatives its PDE residual
needs). The layers keep physics and models from importing each other, so it lives below both.

With α = ω + τ/Z_p and β = ω − τ/Z_p the surface's Riemann invariants (Z = J G / c, the
section's impedance), a source-free section carries α down and β up unchanged along its
characteristics. In the pipe (x < x_b) the state at (t, x) is

    down = α(t − s_p),  up = β(t + s_p),  s_p = x·k_p,

with k = 1/c (or L/(c T) in normalised units). Beyond the interface x_b, continuity of ω and τ
gives the collar's invariants from the pipe's (r = Z_p/Z_c: the transmission and reflection of
the impedance step), delayed by s_c = (x − x_b)·k_c more:

    down = ½[(1 + r) α(t − s_c − s_p) + (1 − r) β(t − s_c + s_p)],   s_p = x_b·k_p,
    up   = ½[(1 − r) α(t + s_c − s_p) + (1 + r) β(t + s_c + s_p)],

and ω = ½ (down + up), τ = ½ Z (down − up) with the section's Z. The derivatives are exact for
the piecewise-linear reading of the samples (their slopes), through the shifts for ∂/∂x.

Written for this project from the model's equations (d'Alembert's solution per section and the
impedance-step conditions); see ``physics/sideways.py`` for the method and its references.
"""

from __future__ import annotations

from typing import Protocol

import torch
from torch import Tensor


def read_linear(series: Tensor, u: Tensor, slope: bool = True) -> tuple[Tensor, Tensor | None]:
    """A uniformly sampled record read between its samples.

    Args:
        series: (well, n) or (well, n, channel), sample i at u = i / (n − 1).
        u: (well, ...) where to read it, as a fraction of the record.
        slope: also return the slope (else None: a march without derivatives skips it).

    Returns:
        The linear interpolant at u and its slope d/du, shaped u.shape (+ (channel,)). Outside
        [0, 1] the record is held at its first / last sample and the slope is zero.
    """
    n = series.shape[1]
    flat = u.reshape(u.shape[0], -1)
    pos = flat.clamp(0, 1) * (n - 1)
    index = pos.floor().long().clamp(0, n - 2)
    frac = pos - index.to(pos.dtype)
    if series.ndim == 3:  # channels last
        index = index.unsqueeze(-1).expand(-1, -1, series.shape[2])
        frac = frac.unsqueeze(-1)
    v0 = torch.gather(series, 1, index)
    v1 = torch.gather(series, 1, index + 1)
    shape = (*u.shape, *series.shape[2:])
    value = (v0 + frac * (v1 - v0)).reshape(shape)
    if not slope:
        return value, None
    inside = ((flat >= 0) & (flat <= 1)).to(flat.dtype)
    if series.ndim == 3:
        inside = inside.unsqueeze(-1)
    return value, ((v1 - v0) * (n - 1) * inside).reshape(shape)


class Reader(Protocol):
    def __call__(self, channel: int, u: Tensor) -> tuple[Tensor, Tensor]:
        """Invariant `channel` (0: α, 1: β) and its slope at times u."""
        ...


def lossless(
    read: Reader,
    t: Tensor,
    x: Tensor,
    x_b: Tensor,
    k_pipe: Tensor,
    k_collar: Tensor,
    r: Tensor | float,
    z_pipe: Tensor | float,
    z_collar: Tensor | float,
    derivatives: bool = False,
) -> tuple[Tensor, Tensor | None, Tensor | None]:
    """(ω, τ) of the source-free march (module docstring), stacked on a last axis of 2.

    Args:
        read: the surface invariants α, β as functions of time (`Reader`).
        t, x: times and depths, broadcastable against each other and against x_b, k_*, r, z_*
            (per-well constants); units as the reader's and k's (SI, or normalised).
        derivatives: also return ∂/∂t and ∂/∂x (else None, None).
    """
    collar = x >= x_b
    zero = torch.zeros_like(x)
    s_p = torch.where(collar, x_b * k_pipe, x * k_pipe)
    s_c = torch.where(collar, (x - x_b) * k_collar, zero)
    a1, da1 = read(0, t - s_c - s_p)
    b1, db1 = read(1, t - s_c + s_p)
    a2, da2 = read(0, t + s_c - s_p)
    b2, db2 = read(1, t + s_c + s_p)
    r = torch.where(collar, torch.as_tensor(r, dtype=x.dtype), torch.ones_like(x))
    z = torch.where(
        collar, torch.as_tensor(z_collar, dtype=x.dtype), torch.as_tensor(z_pipe, dtype=x.dtype)
    )

    def combine(a1: Tensor, b1: Tensor, a2: Tensor, b2: Tensor) -> Tensor:
        down = 0.5 * ((1 + r) * a1 + (1 - r) * b1)
        up = 0.5 * ((1 - r) * a2 + (1 + r) * b2)
        return torch.stack([0.5 * (down + up), 0.5 * z * (down - up)], dim=-1)

    values = combine(a1, b1, a2, b2)
    if not derivatives:
        return values, None, None
    ds_p = torch.where(collar, zero, k_pipe.expand_as(x))
    ds_c = torch.where(collar, k_collar.expand_as(x), zero)
    d_dt = combine(da1, db1, da2, db2)
    # ∂/∂x through the shifts: a1 at t − s_c − s_p, b1 at t − s_c + s_p, a2 at t + s_c − s_p,
    # b2 at t + s_c + s_p
    d_dx = combine(
        -(ds_c + ds_p) * da1, (ds_p - ds_c) * db1, (ds_c - ds_p) * da2, (ds_c + ds_p) * db2
    )
    return values, d_dt, d_dx
