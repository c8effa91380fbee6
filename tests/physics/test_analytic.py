"""The closed-form states carry the derivatives they claim (checked by autograd)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from drillpinn.physics import StringProfile
from drillpinn.physics.analytic import static_twist, steady_rotation, travelling_wave
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import wellB

MU = torch.tensor([[0.3, 0.5], [0.2, 0.6]], dtype=torch.float64)


def _points(profile: StringProfile, n: int = 40, seed: int = 0) -> tuple[torch.Tensor, ...]:
    gen = torch.Generator().manual_seed(seed)
    u = torch.rand(len(profile), n, 2, generator=gen, dtype=torch.float64)
    return 3.0 * u[..., 0], u[..., 1] * profile.length[:, None]


def _autograd(fn, t: torch.Tensor, x: torch.Tensor) -> dict[str, torch.Tensor]:
    t, x = t.clone().requires_grad_(True), x.clone().requires_grad_(True)
    f = fn(t, x)
    out = {}
    for name in ("omega", "tau"):
        value = getattr(f, name)
        if not value.requires_grad:  # a constant field (steady or resting ω)
            out[f"{name}_t"] = out[f"{name}_x"] = torch.zeros_like(x)
            continue
        d_t, d_x = torch.autograd.grad(value.sum(), (t, x), retain_graph=True, allow_unused=True)
        out[f"{name}_t"] = torch.zeros_like(t) if d_t is None else d_t
        out[f"{name}_x"] = torch.zeros_like(x) if d_x is None else d_x
    return {"fields": f, **out}


@pytest.mark.parametrize("direction", [1, -1])
def test_travelling_wave_derivatives(profile, direction):
    t, x = _points(profile)
    got = _autograd(lambda t, x: travelling_wave(t, x, profile, direction), t, x)
    for name in ("omega_t", "omega_x", "tau_t", "tau_x"):
        np.testing.assert_allclose(
            getattr(got["fields"], name).detach().numpy(), got[name].numpy(), rtol=1e-10
        )


@pytest.mark.parametrize("state", ["steady", "static"])
def test_integrated_torque_derivative(profile, state):
    """∂τ/∂x of ∫_x^L q dξ is −q(x), including partial segments and the collar."""
    t, x = _points(profile, seed=3)
    if state == "steady":
        fn = lambda t, x: steady_rotation(x, profile, MU, 6.0)  # noqa: E731
    else:
        fn = lambda t, x: static_twist(x, profile, MU, 0.7)  # noqa: E731
    got = _autograd(fn, t, x)
    np.testing.assert_allclose(
        got["fields"].tau_x.detach().numpy(), got["tau_x"].numpy(), rtol=1e-9
    )
    assert torch.all(got["tau_t"] == 0) and torch.all(got["omega_x"] == 0)


def test_static_twist_is_breakaway_torque_when_kappa_is_one():
    """With c = √(G/ρ) in both sections, τ(0) = ∫F_s dx, MAIN.m's break-off torque."""
    base = StringParams()
    opts = dataclasses.replace(base.options, collar_wave_speed="collar")
    prof = StringProfile.from_params(dataclasses.replace(base, options=opts), 3000.0, wellB())
    top = static_twist(torch.zeros(1, 1, dtype=torch.float64), prof, MU[:1], 1.0)
    assert top.tau.item() == pytest.approx(prof.breakaway_torque(0.5).item(), rel=1e-12)


def test_reference_collar_twist_is_larger_by_one_over_kappa(profile):
    """Reference collar: ∂τ/∂x = −F_s/κ, so the collar's share of τ(0) grows by G_c/G_p."""
    well = profile.select([0])
    lp = well.lp[:, None]
    tau = static_twist(lp, well, MU[:1], 1.0).tau.item()
    fs_collar = well.at(lp).fs_unit.item() * 0.5  # constant 60° in the collar of wellB
    assert tau == pytest.approx(fs_collar * 230.0 * 67 / 61, rel=1e-12)
