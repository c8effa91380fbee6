r"""Nondimensionalisation: normalised network outputs ↔ physical fields, by the chain rule.

The state network works in normalised coordinates and values

    t̂ = t / T,   x̂ = x / L,   ω̂ = ω / ω_ref,   τ̂ = τ / τ_ref,

so that ∂ω/∂t = (ω_ref/T) ∂ω̂/∂t̂, ∂ω/∂x = (ω_ref/L) ∂ω̂/∂x̂, and likewise for τ.

Default scales (`Scales.for_profile`):
    * T: the window duration [s] (the caller's, e.g. 100 s).
    * L: the well's measured depth [m].
    * ω_ref = 2π·rpm/60 [rad/s], the speed target (60 RPM → 6.283 rad/s).
    * τ_ref = μ_ref·∫_0^L fs_unit dx [N m], the break-away torque at μs = μ_ref (default 0.5,
      the middle of the paper's μs range; 38.6 kN m at L = 3000 m on wellB).
Any of them can be passed in instead.

Residual scales (each residual is divided by the natural size of its leading term):
    * compatibility ∂τ/∂t + JG ∂ω/∂x: by J(x)G(x)·ω_ref/L, i.e. the residual is
      (L/ω_ref)(∂f/∂t + ∂ω/∂x) with strain f = τ/(JG), the equation the scheme solves exactly;
    * momentum J ρ ∂ω/∂t + κ ∂τ/∂x + J ρ k ω + F: by τ_ref/L (mean friction per metre);
    * top drive I_TD ∂ω/∂t(t,0) − (τ_m − τ(t,0)) and bit τ(t,L): by τ_ref.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import torch
from torch import Tensor

from drillpinn.physics.profile import StringProfile

OMEGA, TAU = 0, 1  # channel order of network values and derivatives: (..., 2) = (ω̂, τ̂)


@dataclass(frozen=True)
class Scales:
    """Reference scales per well; every field is `(batch,)`.

    Attributes:
        length: L [m]. duration: T [s]. omega_ref: ω_ref [rad/s]. tau_ref: τ_ref [N m].
    """

    length: Tensor
    duration: Tensor
    omega_ref: Tensor
    tau_ref: Tensor

    @classmethod
    def for_profile(
        cls,
        profile: StringProfile,
        duration: float | Tensor,
        rpm: float | Tensor = 60.0,
        mu_ref: float = 0.5,
        omega_ref: float | Tensor | None = None,
        tau_ref: float | Tensor | None = None,
    ) -> Scales:
        """Default scales for the wells of `profile` (see module docstring); overrides win."""
        like = profile.length

        def batch(value: float | Tensor) -> Tensor:
            value = torch.as_tensor(value, dtype=like.dtype, device=like.device)
            return torch.broadcast_to(value, like.shape).clone()

        if omega_ref is None:
            omega_ref = batch(rpm) * (2 * math.pi / 60)
        if tau_ref is None:
            tau_ref = profile.breakaway_torque(mu_ref)
        return cls(like.clone(), batch(duration), batch(omega_ref), batch(tau_ref))

    def select(self, index: Tensor | slice) -> Scales:
        """The wells at `index`."""
        return replace(self, **{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def to(
        self, device: torch.device | str | None = None, dtype: torch.dtype | None = None
    ) -> Scales:
        """Copy onto `device` and/or cast to floating `dtype`."""
        moved = {f.name: getattr(self, f.name).to(device=device, dtype=dtype) for f in fields(self)}
        return replace(self, **moved)

    @property
    def momentum(self) -> Tensor:
        """Scale of the momentum residual τ_ref/L [N m/m], (batch,)."""
        return self.tau_ref / self.length


@dataclass(frozen=True)
class PhysicalFields:
    """ω, τ and their first derivatives in SI units; every field is `(batch, point)`.

    `omega_x` and `tau_x` are None where only time derivatives were given (boundaries).
    Units: ω [rad/s], τ [N m], ∂/∂t per s, ∂/∂x per m.
    """

    omega: Tensor
    tau: Tensor
    omega_t: Tensor | None = None
    tau_t: Tensor | None = None
    omega_x: Tensor | None = None
    tau_x: Tensor | None = None


def to_physical(
    values: Tensor, d_dt: Tensor | None, d_dx: Tensor | None, scales: Scales
) -> PhysicalFields:
    """Network outputs in normalised coordinates → physical fields and derivatives.

    Args:
        values: (batch, point, 2) normalised (ω̂, τ̂).
        d_dt: (batch, point, 2) ∂(ω̂, τ̂)/∂t̂, or None.
        d_dx: (batch, point, 2) ∂(ω̂, τ̂)/∂x̂, or None.
        scales: per-well reference scales.
    """
    w_ref = scales.omega_ref[:, None]
    t_ref = scales.tau_ref[:, None]
    inv_t = 1 / scales.duration[:, None]
    inv_l = 1 / scales.length[:, None]
    out = {"omega": values[..., OMEGA] * w_ref, "tau": values[..., TAU] * t_ref}
    if d_dt is not None:
        out["omega_t"] = d_dt[..., OMEGA] * (w_ref * inv_t)
        out["tau_t"] = d_dt[..., TAU] * (t_ref * inv_t)
    if d_dx is not None:
        out["omega_x"] = d_dx[..., OMEGA] * (w_ref * inv_l)
        out["tau_x"] = d_dx[..., TAU] * (t_ref * inv_l)
    return PhysicalFields(**out)


def to_normalised(
    state: PhysicalFields, scales: Scales
) -> tuple[Tensor, Tensor | None, Tensor | None]:
    """Inverse of `to_physical`: (values, d_dt, d_dx), each (batch, point, 2) or None."""
    w_ref = scales.omega_ref[:, None]
    t_ref = scales.tau_ref[:, None]
    dur = scales.duration[:, None]
    length = scales.length[:, None]
    values = torch.stack([state.omega / w_ref, state.tau / t_ref], dim=-1)
    d_dt = d_dx = None
    if state.omega_t is not None:
        d_dt = torch.stack([state.omega_t * dur / w_ref, state.tau_t * dur / t_ref], dim=-1)
    if state.omega_x is not None:
        d_dx = torch.stack([state.omega_x * length / w_ref, state.tau_x * length / t_ref], dim=-1)
    return values, d_dt, d_dx


def depths(x_hat: Tensor, scales: Scales) -> Tensor:
    """Normalised depths x̂ (batch, point) → x [m]."""
    return x_hat * scales.length[:, None]
