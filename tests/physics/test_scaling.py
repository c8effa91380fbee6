"""Chain rule between normalised network outputs and physical derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from drillpinn.physics import Scales, to_normalised, to_physical


def _scales(profile) -> Scales:
    return Scales.for_profile(profile, duration=100.0, rpm=60.0)


def test_default_scales(profile):
    s = _scales(profile)
    assert torch.allclose(s.omega_ref, torch.full((2,), 2 * math.pi, dtype=torch.float64))
    assert torch.equal(s.tau_ref, profile.breakaway_torque(0.5))
    assert torch.equal(s.length, profile.length) and torch.all(s.duration == 100.0)
    assert torch.allclose(s.momentum, s.tau_ref / s.length)
    custom = Scales.for_profile(profile, 60.0, omega_ref=3.0, tau_ref=torch.tensor([1e4, 2e4]))
    assert custom.omega_ref.tolist() == [3.0, 3.0] and custom.tau_ref.tolist() == [1e4, 2e4]


def test_chain_rule_matches_closed_form(profile):
    """ω̂ = sin(a t̂ + b x̂), τ̂ = cos(c t̂) x̂² with autograd in normalised coordinates."""
    s = _scales(profile)
    gen = torch.Generator().manual_seed(0)
    coords = torch.rand(2, 50, 2, generator=gen, dtype=torch.float64).requires_grad_(True)
    t_hat, x_hat = coords[..., 0], coords[..., 1]
    a, b, c = 3.0, 5.0, 7.0
    values = torch.stack([torch.sin(a * t_hat + b * x_hat), torch.cos(c * t_hat) * x_hat**2], -1)
    grads = [
        torch.autograd.grad(values[..., i].sum(), coords, retain_graph=True)[0] for i in (0, 1)
    ]
    d_dt = torch.stack([g[..., 0] for g in grads], -1)
    d_dx = torch.stack([g[..., 1] for g in grads], -1)
    f = to_physical(values.detach(), d_dt, d_dx, s)

    # Closed form in physical units: ω = ω_ref sin(a t/T + b x/L), τ = τ_ref cos(c t/T)(x/L)².
    T, L = s.duration[:, None], s.length[:, None]
    w_ref, t_ref = s.omega_ref[:, None], s.tau_ref[:, None]
    th, xh = t_hat.detach(), x_hat.detach()
    phase = a * th + b * xh
    expected = {
        "omega": w_ref * torch.sin(phase),
        "tau": t_ref * torch.cos(c * th) * xh**2,
        "omega_t": w_ref * a / T * torch.cos(phase),
        "omega_x": w_ref * b / L * torch.cos(phase),
        "tau_t": -t_ref * c / T * torch.sin(c * th) * xh**2,
        "tau_x": t_ref * torch.cos(c * th) * 2 * xh / L,
    }
    for name, want in expected.items():
        np.testing.assert_allclose(getattr(f, name).numpy(), want.numpy(), rtol=1e-12, atol=0)


def test_round_trip(profile):
    s = _scales(profile)
    gen = torch.Generator().manual_seed(1)
    v, dt, dx = (torch.randn(2, 7, 2, generator=gen, dtype=torch.float64) for _ in range(3))
    back = to_normalised(to_physical(v, dt, dx, s), s)
    for got, want in zip(back, (v, dt, dx), strict=True):
        np.testing.assert_allclose(got.numpy(), want.numpy(), rtol=1e-14)


def test_boundary_fields_without_space_derivatives(profile):
    s = _scales(profile)
    v = torch.ones(2, 3, 2, dtype=torch.float64)
    f = to_physical(v, v, None, s)
    assert f.omega_x is None and f.tau_x is None
    assert f.omega_t[0, 0].item() == pytest.approx(2 * math.pi / 100.0)
