r"""The state along the string marched sideways from the surface: ω(t, x), τ(t, x) from ω_TD, τ_m.

The torsional model is a wave equation in each section (``profile.py``):

    ∂τ/∂t + J G ∂ω/∂x = 0,    J ρ ∂ω/∂t + κ ∂τ/∂x = −J ρ k ω − F.

At the surface both boundary values are measured: ω(t, 0) = ω_TD and τ(t, 0) = τ_m − J_TD·dω_TD/dt
(the top drive's equation of motion). With the Riemann invariants α = ω + c τ/(JG) (travels down)
and β = ω − c τ/(JG) (travels up), a section without sources carries them unchanged along its
characteristics, so read *sideways* — with depth as the marching direction — the surface values
give the state at every depth (d'Alembert):

    ω(t, x) = ½ [α₀(t − x/c) + β₀(t + x/c)],    τ(t, x) = JG/(2c) · [α₀(t − x/c) − β₀(t + x/c)].

The state at depth x and time t is the surface record over [t − x/c, t + x/c] (≈ ±2 s for a
6-km string). At the pipe–collar interface ω and τ are continuous, which gives the collar's
invariants from the pipe's (the transmission and reflection of the impedance step); the collar
is then marched the same way. No initial state and no forward simulation enter, which is why
this does not drift the way an open-loop replay from rest does.

The sources. Friction F and damping J ρ k ω act on the torque gradient. A source constant in
time shifts α and β by opposite amounts and leaves ω unchanged (the steady torque-and-drag
profile), so ω is the lossless march; the torque then gets the steady part back,

    τ(t, x) = τ_lossless(t, x) − ∫₀ˣ [μk F_k(x′) + J ρ k ω(t, x′)] / κ dx′,

with F_k = fs_unit (the kinetic friction per unit μk of a string turning forwards: its sign is
taken as +, so a back-spinning section gets the wrong sign) and the damping of the marched ω at
each instant (its effect on the waves themselves is left out: 0.01 pp of ω on validation
wells, docs/sideways.md). What this leaves out is the time-varying part of the friction: a
section that sticks holds a static reaction in [−μs F_s, μs F_s] instead of μk F_k, so the
error sits where and when the string sticks. The window's edges lose the part of the record
they would need (the first and last x/c seconds are read from the edge samples).

Method: the sideways (non-characteristic) Cauchy problem of the wave equation is well posed,
unlike the heat equation's (e.g. Engl, Hanke & Neubauer 1996 on sideways problems); its use to
infer downhole drill-string motion from surface torque and speed goes back to the transfer-
function view of torsional waves (Tucker & Wang 1999, "On the effective control of torsional
vibrations in drilling systems"). Written for this project from the model's equations.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from drillpinn.march import lossless as march_lossless
from drillpinn.march import read_linear
from drillpinn.physics.profile import StringProfile

_INTEGRATION_POINTS = 129  # depths per well on which the source integral is taken


@dataclass(frozen=True)
class SidewaysField:
    """ω, τ (well, time, depth) [rad/s], [N m] on the requested grid."""

    omega: Tensor
    tau: Tensor


def _lossless(
    alpha0: Tensor, beta0: Tensor, dt: float, profile: StringProfile, t: Tensor, x: Tensor
) -> Tensor:
    """(ω, τ) (well, time, depth, 2) of the source-free march (``drillpinn.march``) at times t
    (time,) and depths x (well, depth), in SI units: k = 1/c, read from the samples every dt."""
    duration = dt * (alpha0.shape[1] - 1)

    def read(channel: int, times: Tensor) -> tuple[Tensor, Tensor | None]:
        return read_linear(alpha0 if channel == 0 else beta0, times / duration, slope=False)

    def per_well(v: Tensor) -> Tensor:
        return v[:, None, None]

    zp = profile.j_pipe * profile.g_pipe / profile.c_pipe  # impedances J G / c per section
    zc = profile.j_collar * profile.g_collar / profile.c_collar

    values, _, _ = march_lossless(
        read,
        t[None, :, None],
        x[:, None, :],
        per_well(profile.lp),
        per_well(1 / profile.c_pipe),
        per_well(1 / profile.c_collar),
        per_well(zp / zc),
        per_well(zp),
        per_well(zc),
    )
    return values


def sideways_field(
    omega_td: Tensor,
    tau_top: Tensor,
    dt: float,
    profile: StringProfile,
    mu_k: Tensor,
    t: Tensor,
    x: Tensor,
    n_integration: int = _INTEGRATION_POINTS,
) -> SidewaysField:
    """The state marched from the measured surface (module docstring).

    Args:
        omega_td: (well, n) top-drive speed [rad/s], every `dt` [s] from t = 0, as read
            (e.g. through ``models.boundary.boundary_signals``' filter).
        tau_top: (well, n) the torque the top drive transmits to the string, τ(t, 0) =
            τ_m − J_TD·dω_TD/dt [N m], on the same samples.
        profile: the wells' strings (`StringProfile`).
        mu_k: (well,) kinetic friction coefficient for the steady torque profile.
        n_integration: depths per section on which the source integral is taken (the march
            of ω there is most of the cost; `state_blend` takes fewer to fit a latency budget).
        t: (time,) output times [s]; x: (well, depth) output depths [m] within [0, L].
    """
    if omega_td.shape != tau_top.shape or omega_td.ndim != 2 or omega_td.shape[1] < 2:
        raise ValueError(
            f"omega_td and tau_top must be (well, n ≥ 2) alike, got {tuple(omega_td.shape)} and "
            f"{tuple(tau_top.shape)}"
        )
    dtype = profile.length.dtype
    w, tau0 = omega_td.to(dtype), tau_top.to(dtype)
    zp = (profile.j_pipe * profile.g_pipe / profile.c_pipe)[:, None]
    alpha0, beta0 = w + tau0 / zp, w - tau0 / zp
    t = t.to(dtype)
    x = x.to(dtype)
    omega, tau = _lossless(alpha0, beta0, dt, profile, t, x).unbind(-1)

    # the steady part of the sources, integrated on a depth grid with a node on each side of
    # the interface (the friction per metre jumps there) and read at x
    u = torch.linspace(0.0, 1.0, n_integration, dtype=dtype, device=x.device)[None, :]
    lp, length = profile.lp[:, None], profile.length[:, None]
    below = torch.nextafter(lp, torch.zeros_like(lp))  # the last pipe node, in any precision
    xg = torch.cat([below * u, lp + (length - lp) * u], dim=1)
    omega_g = _lossless(alpha0, beta0, dt, profile, t, xg)[..., 0]
    coef = profile.at(xg)
    rate = (coef.jrho * coef.k_damp / coef.kappa)[:, None, :] * omega_g
    rate = rate + (mu_k[:, None] * coef.fs_unit / coef.kappa)[:, None, :]
    step = torch.diff(xg, dim=1)[:, None, :]
    pieces = torch.cumsum(0.5 * (rate[..., 1:] + rate[..., :-1]) * step, dim=-1)
    cum = torch.cat([torch.zeros_like(rate[..., :1]), pieces], dim=-1)
    # linear interpolation of the integral from the grid to x
    right = torch.searchsorted(xg, x.contiguous()).clamp(1, xg.shape[1] - 1)
    x0, x1 = xg.gather(1, right - 1), xg.gather(1, right)
    frac = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0)[:, None, :]
    lo = (right - 1)[:, None, :].expand(-1, cum.shape[1], -1)
    integral = cum.gather(2, lo) * (1 - frac) + cum.gather(2, lo + 1) * frac
    return SidewaysField(omega, tau - integral)
