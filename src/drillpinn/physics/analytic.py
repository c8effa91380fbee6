r"""Closed-form states of the torsional model, with exact derivatives (deepxde style).

Each function returns `PhysicalFields` (ω, τ and all first derivatives, SI units) at given
`(batch, point)` times and depths, for the coefficients of a `StringProfile`. Tests reuse them
for the residuals (~0 on them, clearly nonzero when perturbed), for the chain rule of
`physics.scaling`, and for comparisons with the simulator.

* `travelling_wave`: uniform, frictionless, undamped section. ω = ω₀ + A sin(k(x − s c t)) and
  τ = s (JG/c) A sin(k(x − s c t)), s = +1 down-going (α), −1 up-going (β). Then
  τ_t + JG ω_x = 0 and Jρ ω_t + κ τ_x = sJ g'(−ρc + κG/c) = 0 because κ = ρc²/G; this holds
  with the section's own c even where c ≠ √(G/ρ) (the reference collar).
* `steady_rotation`: ω ≡ Ω (|Ω| ≥ ω_c), τ(x) = ∫_x^L (sign(Ω) F_k + Jρ k Ω)/κ dξ, the torque
  that balances kinetic friction and damping; τ(L) = 0 and τ_m = τ(0).
* `static_twist`: ω ≡ 0, τ(x) = s ∫_x^L F_s/κ dξ; inside the friction cone for |s| ≤ 1
  (s = 1 is the break-away state: friction at its limit everywhere).

The integrals are exact: the integrand is linear on every node segment (F_s interpolates
linearly, J, κ are constant per section), so the midpoint rule per segment is exact.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import Tensor

from drillpinn.physics.profile import SectionCoefficients, StringProfile
from drillpinn.physics.residuals import MU_K, MU_S
from drillpinn.physics.scaling import PhysicalFields

Integrand = Callable[[SectionCoefficients], Tensor]


def integrate_to_bit(profile: StringProfile, integrand: Integrand, x: Tensor) -> Tensor:
    """∫_x^L q dξ at depths x (batch, point), q = integrand(profile.at(ξ)) linear per segment."""
    nodes = profile.nodes
    mid = 0.5 * (nodes[:, 1:] + nodes[:, :-1])
    seg = (nodes[:, 1:] - nodes[:, :-1]) * integrand(profile.at(mid))  # exact segment integrals
    cum = torch.cat([torch.zeros_like(seg[:, :1]), torch.cumsum(seg, dim=1)], dim=1)
    index = (torch.searchsorted(nodes, x.contiguous(), right=True) - 1).clamp(0, nodes.shape[1] - 2)
    left = torch.gather(nodes, 1, index)
    partial = (x - left) * integrand(profile.at(0.5 * (left + x)))
    from_top = torch.gather(cum, 1, index) + partial
    return cum[:, -1:] - from_top


def travelling_wave(
    t: Tensor,
    x: Tensor,
    profile: StringProfile,
    direction: int = 1,
    omega0: float = 5.0,
    amplitude: float = 2.0,
    wavelength: float = 500.0,
) -> PhysicalFields:
    """d'Alembert wave of each point's own section (exact where friction and damping are 0).

    Args:
        t, x: (batch, point) [s], [m]. direction: +1 down the string (α), −1 up (β).
        omega0, amplitude [rad/s], wavelength [m] of ω = ω₀ + A sin(k(x − s c t)).
    """
    coef = profile.at(x)
    c = torch.sqrt(coef.kappa * coef.shear_modulus / coef.density)  # the section's scheme c
    k = 2 * math.pi / wavelength
    phase = k * (x - direction * c * t)
    g, dg = amplitude * torch.sin(phase), amplitude * k * torch.cos(phase)
    z = direction * coef.jg / c
    return PhysicalFields(
        omega=omega0 + g,
        tau=z * g,
        omega_t=-direction * c * dg,
        tau_t=-direction * c * z * dg,
        omega_x=dg,
        tau_x=z * dg,
    )


def steady_rotation(
    x: Tensor, profile: StringProfile, mu: Tensor, omega: float | Tensor
) -> PhysicalFields:
    """Uniform rotation at Ω (batch,) or scalar [rad/s] under kinetic friction and damping."""
    omega = torch.as_tensor(omega, dtype=x.dtype, device=x.device)
    omega = torch.broadcast_to(omega, (x.shape[0],))[:, None]
    mu_k = mu[:, MU_K : MU_K + 1]

    def gradient(c: SectionCoefficients) -> Tensor:  # −∂τ/∂x
        return (torch.sign(omega) * mu_k * c.fs_unit + c.jrho * c.k_damp * omega) / c.kappa

    zeros = torch.zeros_like(x)
    return PhysicalFields(
        omega=omega.expand_as(x).clone(),
        tau=integrate_to_bit(profile, gradient, x),
        omega_t=zeros,
        tau_t=zeros,
        omega_x=zeros,
        tau_x=-gradient(profile.at(x)),
    )


def static_twist(
    x: Tensor, profile: StringProfile, mu: Tensor, fraction: float = 1.0
) -> PhysicalFields:
    """String at rest twisted to `fraction` of the break-away torque profile ∫_x^L F_s/κ."""
    mu_s = mu[:, MU_S : MU_S + 1]

    def gradient(c: SectionCoefficients) -> Tensor:
        return fraction * mu_s * c.fs_unit / c.kappa

    zeros = torch.zeros_like(x)
    return PhysicalFields(
        omega=zeros,
        tau=integrate_to_bit(profile, gradient, x),
        omega_t=zeros,
        tau_t=zeros,
        omega_x=zeros,
        tau_x=-gradient(profile.at(x)),
    )


def motor_torque(top: PhysicalFields, profile: StringProfile) -> Tensor:
    """τ_m that satisfies the top-drive equation for fields at x = 0: I_TD ω_t + τ(0)."""
    return profile.top_inertia[:, None] * top.omega_t + top.tau
