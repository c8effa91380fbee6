r"""Residuals of the torsional model in the simulator's own terms (design decision 6).

Per section, with the coefficients of `StringProfile` (κ = ρc²/G, see `physics.profile`):

    compatibility   r_c = ∂τ/∂t + J G ∂ω/∂x                                   = 0
    momentum        m   = J ρ ∂ω/∂t + κ ∂τ/∂x + J ρ k ω,   m + F = 0, with the Coulomb inclusion
                    |ω| ≥ ω_c: F = sign(ω)·μk·fs_unit      → r_m = m + sign(ω) F_k
                    |ω| < ω_c: F ∈ [−F_s, F_s], F_s = μs·fs_unit → r_m = relu(|m| − F_s)
    top drive       r_top = I_TD ∂ω/∂t(t, 0) − (τ_m(t) − τ(t, 0))                = 0
    free bit        r_bit = τ(t, L)                                             = 0

The paper's printed loss has ∂ω/∂t for ∂ω/∂x and ∂τ/∂t in the top-drive term; these are the
model's equations, not the typo. Both kinetic-friction options of the simulator have the same
continuum residual: with |ω| ≥ ω_c the stopping friction F̃ ≈ Jρω/Δt dwarfs F_k, so the clipped
law sign(F̃)·min(|F̃|, F_k) is sign(ω)·F_k too. The stick/slip branch is chosen from ω̂ itself
(no gradient through the threshold); gradients reach μ through F_k and through F_s where the
excess is positive. Every residual is returned dimensionless (divided by the scale documented in
`physics.scaling`), shape `(batch, point)`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from drillpinn.physics.profile import SectionCoefficients, StringProfile
from drillpinn.physics.scaling import PhysicalFields, Scales, depths, to_physical

MU_K, MU_S = 0, 1  # column order of μ: (batch, 2) = (μk, μs), as network 1 estimates it


def compat_residual(f: PhysicalFields, coef: SectionCoefficients, scales: Scales) -> Tensor:
    """(∂τ/∂t + JG ∂ω/∂x) / (JG ω_ref/L), (batch, point)."""
    scale = coef.jg * (scales.omega_ref / scales.length)[:, None]
    return (f.tau_t + coef.jg * f.omega_x) / scale


def momentum_term(f: PhysicalFields, coef: SectionCoefficients) -> Tensor:
    """m = Jρ ∂ω/∂t + κ ∂τ/∂x + Jρ k ω [N m/m], everything but friction, (batch, point)."""
    return coef.jrho * (f.omega_t + coef.k_damp * f.omega) + coef.kappa * f.tau_x


def momentum_residual(
    f: PhysicalFields,
    coef: SectionCoefficients,
    mu: Tensor,
    omega_c: Tensor,
    scales: Scales,
) -> Tensor:
    """Momentum residual with the Coulomb inclusion, divided by τ_ref/L, (batch, point).

    Args:
        mu: (batch, 2) friction coefficients (μk, μs); gradients flow into it.
        omega_c: (batch,) stick/slip threshold [rad/s].
    """
    m = momentum_term(f, coef)
    f_k = mu[:, MU_K : MU_K + 1] * coef.fs_unit
    f_s = mu[:, MU_S : MU_S + 1] * coef.fs_unit
    slipping = f.omega.detach().abs() >= omega_c[:, None]
    r = torch.where(slipping, m + torch.sign(f.omega.detach()) * f_k, torch.relu(m.abs() - f_s))
    return r / scales.momentum[:, None]


def top_residual(f: PhysicalFields, tau_m: Tensor, inertia: Tensor, scales: Scales) -> Tensor:
    """(I_TD ∂ω/∂t − (τ_m − τ)) / τ_ref at x = 0, (batch, point).

    Args:
        f: fields at x = 0 (needs omega_t and tau).
        tau_m: motor torque at the same times (batch, point) [N m].
        inertia: I_TD (batch,) [kg m²].
    """
    r = inertia[:, None] * f.omega_t - (tau_m - f.tau)
    return r / scales.tau_ref[:, None]


def bit_residual(f: PhysicalFields, scales: Scales) -> Tensor:
    """τ(t, L) / τ_ref, (batch, point)."""
    return f.tau / scales.tau_ref[:, None]


@dataclass(frozen=True)
class FieldSample:
    """Network output at collocation points, in normalised coordinates.

    Attributes:
        x_hat: normalised depths x/L (batch, point).
        values: (batch, point, 2) = (ω̂, τ̂).
        d_dt: (batch, point, 2) derivatives w.r.t. t̂ (None where not needed: bit).
        d_dx: (batch, point, 2) derivatives w.r.t. x̂ (None where not needed: boundaries).
    """

    x_hat: Tensor
    values: Tensor
    d_dt: Tensor | None = None
    d_dx: Tensor | None = None


def physics_loss(
    profile: StringProfile,
    scales: Scales,
    mu: Tensor,
    interior: FieldSample,
    top: FieldSample | None = None,
    tau_m_top: Tensor | None = None,
    bit: FieldSample | None = None,
) -> dict[str, Tensor]:
    """Mean-squared dimensionless residuals of one batch.

    Args:
        profile, scales: the batch's wells (same batch order as every tensor below).
        mu: (batch, 2) (μk, μs), e.g. network 1's estimate.
        interior: network output at interior points (needs d_dt and d_dx).
        top: output at x̂ = 0 (needs d_dt); `tau_m_top` (batch, point) τ_m at those times [N m].
        bit: output at x̂ = 1.

    Returns:
        {'pde_compat', 'pde_momentum'} and, when given, 'bc_top', 'bc_bit': scalar tensors.
    """
    fi = to_physical(interior.values, interior.d_dt, interior.d_dx, scales)
    coef = profile.at(depths(interior.x_hat, scales))
    losses = {
        "pde_compat": compat_residual(fi, coef, scales).square().mean(),
        "pde_momentum": momentum_residual(fi, coef, mu, profile.omega_c, scales).square().mean(),
    }
    if top is not None:
        if tau_m_top is None:
            raise ValueError("the top-drive residual needs tau_m_top")
        ft = to_physical(top.values, top.d_dt, None, scales)
        losses["bc_top"] = top_residual(ft, tau_m_top, profile.top_inertia, scales).square().mean()
    if bit is not None:
        fb = to_physical(bit.values, None, None, scales)
        losses["bc_bit"] = bit_residual(fb, scales).square().mean()
    return losses
