"""Residuals vanish on closed-form solutions and not on perturbed ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from drillpinn.physics import (
    FieldSample,
    PhysicalFields,
    Scales,
    bit_residual,
    compat_residual,
    momentum_residual,
    physics_loss,
    to_normalised,
    top_residual,
)
from drillpinn.physics.analytic import motor_torque, static_twist, steady_rotation, travelling_wave

MU = torch.tensor([[0.3, 0.5], [0.2, 0.6]], dtype=torch.float64)
ZERO_MU = torch.zeros(1, 2, dtype=torch.float64)


def _depths(profile, n=200, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return torch.rand(len(profile), n, generator=gen, dtype=torch.float64) * profile.length[:, None]


def _scales(profile):
    return Scales.for_profile(profile, duration=10.0)


def _residuals(f, x, profile, mu):
    s = _scales(profile)
    coef = profile.at(x)
    return compat_residual(f, coef, s), momentum_residual(f, coef, mu, profile.omega_c, s)


@pytest.mark.parametrize("direction", [1, -1])
def test_travelling_wave_satisfies_both_equations(free_profile, direction):
    x = _depths(free_profile)
    t = torch.full_like(x, 0.37)
    f = travelling_wave(t, x, free_profile, direction)
    rc, rm = _residuals(f, x, free_profile, ZERO_MU)
    assert rc.abs().max() < 1e-12 and rm.abs().max() < 1e-12
    bad = dataclasses.replace(f, tau_t=1.1 * f.tau_t, tau_x=1.1 * f.tau_x)
    rc, rm = _residuals(bad, x, free_profile, ZERO_MU)
    assert rc.abs().mean() > 0.05 and rm.abs().mean() > 1e-3


def test_collar_needs_kappa(free_profile):
    """A wave the reference collar carries (c = c_pipe) violates the κ = 1 momentum equation."""
    lp, length = free_profile.lp.item(), free_profile.length.item()
    x = torch.linspace(lp + 1, length - 1, 50, dtype=torch.float64)[None]
    f = travelling_wave(torch.zeros_like(x), x, free_profile)
    s = _scales(free_profile)
    coef = free_profile.at(x)
    assert momentum_residual(f, coef, ZERO_MU, free_profile.omega_c, s).abs().max() < 1e-12
    unit = dataclasses.replace(coef, kappa=torch.ones_like(coef.kappa))
    assert momentum_residual(f, unit, ZERO_MU, free_profile.omega_c, s).abs().max() > 0.1


@pytest.mark.parametrize("omega", [6.0, -4.0, 1.5])
def test_steady_rotation(profile, omega):
    x = _depths(profile)
    f = steady_rotation(x, profile, MU, omega)
    rc, rm = _residuals(f, x, profile, MU)
    assert rc.abs().max() == 0 and rm.abs().max() < 1e-12
    # Kinetic friction 20 % off: the residual is 0.2 F_k / (τ_ref/L) where the well is inclined.
    _, rm_bad = _residuals(f, x, profile, MU * torch.tensor([1.2, 1.0], dtype=torch.float64))
    s = _scales(profile)
    expected = 0.2 * MU[:, :1] * profile.at(x).fs_unit / s.momentum[:, None]
    np.testing.assert_allclose(rm_bad.abs().numpy(), expected.numpy(), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("fraction", [0.0, 0.5, -1.0, 1.0])
def test_static_twist_inside_cone(profile, fraction):
    x = _depths(profile)
    f = static_twist(x, profile, MU, fraction)
    _, rm = _residuals(f, x, profile, MU)
    assert rm.abs().max() < 1e-12


def test_static_twist_outside_cone_gives_excess(profile):
    x = _depths(profile)
    f = static_twist(x, profile, MU, 1.25)
    _, rm = _residuals(f, x, profile, MU)
    expected = 0.25 * MU[:, 1:] * profile.at(x).fs_unit / _scales(profile).momentum[:, None]
    np.testing.assert_allclose(rm.numpy(), expected.numpy(), rtol=1e-9, atol=1e-12)


def test_gradients_reach_mu(profile):
    x = _depths(profile, n=50)
    mu = MU.clone().requires_grad_(True)
    slip = steady_rotation(x, profile, MU * torch.tensor([1.5, 1.0], dtype=torch.float64), 6.0)
    stuck = static_twist(x, profile, MU, 1.25)
    for f, column in ((slip, 0), (stuck, 1)):
        _, rm = _residuals(f, x, profile, mu)
        (grad,) = torch.autograd.grad(rm.square().mean(), mu)
        assert torch.all(grad[:, column] != 0) and torch.all(grad[:, 1 - column] == 0)


def test_boundary_residuals(free_profile):
    s = _scales(free_profile)
    t = torch.linspace(0, 10, 30, dtype=torch.float64)[None]
    top = travelling_wave(t, torch.zeros_like(t), free_profile)
    tau_m = motor_torque(top, free_profile)
    inertia = free_profile.top_inertia
    assert top_residual(top, tau_m, inertia, s).abs().max() < 1e-12
    off = top_residual(top, tau_m + 100.0, inertia, s)
    np.testing.assert_allclose(off.numpy(), -100.0 / s.tau_ref.item(), rtol=1e-9)
    bit = PhysicalFields(omega=torch.zeros_like(t), tau=torch.full_like(t, 50.0))
    np.testing.assert_allclose(bit_residual(bit, s).numpy(), 50.0 / s.tau_ref.item(), rtol=1e-12)


def _sample(f, x_hat, scales, space=True):
    values, d_dt, d_dx = to_normalised(f, scales)
    return FieldSample(x_hat, values, d_dt, d_dx if space else None)


def test_physics_loss_on_steady_rotation(profile):
    """The whole normalised path: zero on the exact state, each term sees its own defect."""
    s = Scales.for_profile(profile, duration=100.0)
    gen = torch.Generator().manual_seed(5)
    x_hat = torch.rand(2, 100, generator=gen, dtype=torch.float64)
    ends = torch.zeros(2, 10, dtype=torch.float64)
    interior = steady_rotation(x_hat * profile.length[:, None], profile, MU, 6.0)
    top = steady_rotation(ends, profile, MU, 6.0)
    bit = steady_rotation(ends + profile.length[:, None], profile, MU, 6.0)
    kw = dict(
        interior=_sample(interior, x_hat, s),
        top=_sample(top, ends, s, space=False),
        tau_m_top=top.tau,
        bit=_sample(bit, ends + 1, s, space=False),
    )
    losses = physics_loss(profile, s, MU, **kw)
    assert set(losses) == {"pde_compat", "pde_momentum", "bc_top", "bc_bit"}
    assert all(v.item() < 1e-24 for v in losses.values())
    wrong = physics_loss(profile, s, MU * 1.2, **{**kw, "tau_m_top": top.tau * 1.1})
    assert wrong["pde_momentum"] > 1e-4 and wrong["bc_top"] > 1e-4
    assert wrong["pde_compat"] < 1e-24 and wrong["bc_bit"] < 1e-24


def test_physics_loss_needs_motor_torque(profile):
    s = _scales(profile)
    v = torch.zeros(2, 3, 2, dtype=torch.float64)
    sample = FieldSample(torch.zeros(2, 3, dtype=torch.float64), v, v, v)
    with pytest.raises(ValueError, match="tau_m_top"):
        physics_loss(profile, s, MU, sample, top=sample)


def test_float32_matches_float64(profile):
    """Training runs in float32: the residuals keep ~1e-5 relative accuracy there."""
    s64 = Scales.for_profile(profile, duration=100.0)
    x_hat = torch.linspace(0.01, 0.99, 64, dtype=torch.float64)[None].repeat(2, 1)
    f = steady_rotation(x_hat * profile.length[:, None], profile, MU, 6.0)
    values, d_dt, d_dx = to_normalised(f, s64)
    mu = MU * 1.1
    out = {}
    for dtype in (torch.float64, torch.float32):
        p, s = profile.to(dtype=dtype), s64.to(dtype=dtype)
        sample = FieldSample(*(a.to(dtype) for a in (x_hat, values, d_dt, d_dx)))
        out[dtype] = physics_loss(p, s, mu.to(dtype), sample)
    for key, value in out[torch.float64].items():
        got = out[torch.float32][key]
        assert got.dtype == torch.float32
        assert got.item() == pytest.approx(value.item(), rel=1e-4, abs=1e-9)
