"""The sideways march against physics: d'Alembert waves, steady rotation, the simulator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from drillpinn.models.boundary import measured_boundary
from drillpinn.physics import StringProfile
from drillpinn.physics.analytic import steady_rotation
from drillpinn.physics.sideways import sideways_field
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import wellB

DT = 0.01  # [s] surface sampling of the analytic cases


def _surface_of(profile: StringProfile, omega: np.ndarray, tau0: np.ndarray) -> tuple:
    """(ω_TD, τ(t, 0)) tensors (1, n): the surface speed and the torque it transmits."""
    return torch.as_tensor(omega)[None], torch.as_tensor(tau0)[None]


def _march_without_friction(profile, w, tau0, t_out: np.ndarray, depths: np.ndarray):
    """ω, τ (time, depth) of the first well marched from (w, tau0) with μk = 0."""
    out = sideways_field(
        w,
        tau0,
        DT,
        profile,
        torch.zeros(len(profile), dtype=torch.float64),
        torch.as_tensor(t_out),
        torch.as_tensor(depths)[None],
    )
    return out.omega[0].numpy(), out.tau[0].numpy()


def test_dalembert_waves_are_carried_to_depth(free_profile):
    """ω = f(t − x/c) + g(t + x/c), τ = (JG/c)(f − g) in the pipe: the march reads it back."""
    c = float(free_profile.c_pipe[0])
    z = float(free_profile.j_pipe[0] * free_profile.g_pipe[0]) / c
    t = np.arange(0.0, 20.0, DT)

    def f(s):
        return 5.0 + 2.0 * np.sin(2 * np.pi * 0.3 * s) + np.exp(-((s - 8.0) ** 2))

    def g(s):
        return 0.8 * np.cos(2 * np.pi * 0.5 * s + 1.0)

    w, tm = _surface_of(free_profile, f(t) + g(t), z * (f(t) - g(t)))
    depths = np.array([0.0, 600.0, 1500.0, float(free_profile.lp[0]) * 0.99])
    t_out = np.arange(2.0, 17.0, 0.1)  # away from the edges by more than x/c
    om, ta = _march_without_friction(free_profile, w, tm, t_out, depths)
    tt, xx = t_out[:, None], depths[None, :]
    omega = f(tt - xx / c) + g(tt + xx / c)
    tau = z * (f(tt - xx / c) - g(tt + xx / c))
    np.testing.assert_allclose(om, omega, atol=2e-3 * np.abs(omega).max())
    np.testing.assert_allclose(ta, tau, atol=2e-3 * np.abs(tau).max())
    assert abs(c - 2788.0) < 5.0  # the delays above are those of √(G/ρ) of the steel


@pytest.mark.parametrize("variant", ["reference", "corrected"])
def test_waves_in_the_collar_are_carried_through_the_interface(variant):
    """An exact two-section solution: waves A(t − (x − Lp)/c_c) + B(t + (x − Lp)/c_c) in the
    collar, carried up through the interface (continuity of ω and τ) and the pipe to the
    surface; the march from that surface returns them in the collar. The corrected variant has
    its own collar wave speed, so a march that used the pipe's there would fail it."""
    params = StringParams.for_variant(variant)
    free = dataclasses.replace(params.options, damping="rate", damping_rate=0.0)
    profile = StringProfile.from_params(
        dataclasses.replace(params, options=free), [3000.0], wellB()
    )
    cp, cc = float(profile.c_pipe[0]), float(profile.c_collar[0])
    zp = float(profile.j_pipe[0] * profile.g_pipe[0]) / cp
    zc = float(profile.j_collar[0] * profile.g_collar[0]) / cc
    lp = float(profile.lp[0])

    def down(s):
        return 5.0 + 2.0 * np.sin(2 * np.pi * 0.3 * s) + np.exp(-((s - 8.0) ** 2))

    def up(s):
        return 0.8 * np.cos(2 * np.pi * 0.5 * s + 1.0) + 0.5 * np.exp(-((s - 11.0) ** 2) / 0.3)

    def at_interface(u):  # ω, τ at x = Lp
        return 0.5 * (down(u) + up(u)), 0.5 * zc * (down(u) - up(u))

    def pipe_invariants(u):
        om, ta = at_interface(u)
        return om + ta / zp, om - ta / zp

    t = np.arange(0.0, 20.0, DT)
    a0, _ = pipe_invariants(t + lp / cp)  # α reaches Lp a time Lp/c_p after the surface
    _, b0 = pipe_invariants(t - lp / cp)  # β left Lp a time Lp/c_p before
    w, tm = _surface_of(profile, 0.5 * (a0 + b0), 0.5 * zp * (a0 - b0))
    x = np.array([lp, lp + 50.0, lp + 150.0, 3000.0])
    t_out = np.arange(3.0, 16.0, 0.05)
    om, ta = _march_without_friction(profile, w, tm, t_out, x)
    tt, xx = t_out[:, None], x[None, :]
    a, b = down(tt - (xx - lp) / cc), up(tt + (xx - lp) / cc)
    omega, tau = 0.5 * (a + b), 0.5 * zc * (a - b)
    # measured 1e-5 / 7e-5 of the amplitude (the surface's finite-difference dω/dt)
    np.testing.assert_allclose(om, omega, atol=1e-3 * np.abs(omega).max())
    np.testing.assert_allclose(ta, tau, atol=1e-3 * np.abs(tau).max())


def test_the_interface_keeps_speed_and_torque_continuous(free_profile):
    t = np.arange(0.0, 20.0, DT)
    w = 6.0 + np.sin(2 * np.pi * 0.4 * t)
    tau0 = 2e4 + 5e3 * np.cos(2 * np.pi * 0.7 * t)
    w_t, tm = _surface_of(free_profile, w, tau0)
    lp = float(free_profile.lp[0])
    depths = torch.tensor([[lp - 1e-6, lp + 1e-6, lp + 50.0]], dtype=torch.float64)
    out = sideways_field(
        w_t,
        tm,
        DT,
        free_profile,
        torch.zeros(1, dtype=torch.float64),
        torch.arange(3.0, 15.0, 0.1, dtype=torch.float64),
        depths,
    )
    om, ta = out.omega[0].numpy(), out.tau[0].numpy()
    np.testing.assert_allclose(om[:, 0], om[:, 1], rtol=0, atol=1e-6)
    np.testing.assert_allclose(ta[:, 0], ta[:, 1], rtol=0, atol=1e-3)


def test_steady_rotation_gives_the_torque_and_drag_profile(profile):
    """Uniform rotation at Ω: the surface torque of the steady profile, marched down, returns
    that profile (kinetic friction and damping, κ of the collar) and τ(L) = 0 at the bit."""
    mu = torch.tensor([[0.3, 0.5], [0.2, 0.4]], dtype=torch.float64)
    big_omega = 60 * 2 * math.pi / 60
    x = torch.stack(
        [torch.linspace(0.0, float(L), 60, dtype=torch.float64) for L in profile.length]
    )
    steady = steady_rotation(x, profile, mu, big_omega)
    n = 2000
    w = torch.full((2, n), big_omega, dtype=torch.float64)
    tm = steady.tau[:, :1].expand(2, n).clone()  # dω/dt = 0: τ_m is the top torque
    out = sideways_field(
        w, tm, DT, profile, mu[:, 0], torch.arange(2.0, 18.0, 1.0, dtype=torch.float64), x
    )
    np.testing.assert_allclose(out.omega.numpy(), big_omega, rtol=1e-12)
    expected = steady.tau[:, None, :].expand_as(out.tau).numpy()
    scale = float(steady.tau.abs().max())
    np.testing.assert_allclose(out.tau.numpy(), expected, atol=2e-4 * scale)
    assert np.abs(out.tau[..., -1].numpy()).max() < 2e-4 * scale  # free bit
    # the state blend's coarser source integral (state_blend.N_INTEGRATION): the same profile
    # to 0.1 % of the surface torque (trapezoids of ~90 m over the build's curvature)
    coarse = sideways_field(
        w,
        tm,
        DT,
        profile,
        mu[:, 0],
        torch.arange(2.0, 18.0, 1.0, dtype=torch.float64),
        x,
        n_integration=33,
    )
    np.testing.assert_allclose(coarse.tau.numpy(), expected, atol=1e-3 * scale)
    assert not np.allclose(coarse.tau.numpy(), expected, atol=2e-4 * scale)  # coarser indeed
    # without the friction term the bit would carry the whole surface torque
    lossless = sideways_field(
        w, tm, DT, profile, torch.zeros(2, dtype=torch.float64), torch.tensor([5.0]), x
    )
    assert float(lossless.tau[..., -1].abs().min()) > 0.5 * float(steady.tau[:, 0].min())
    # the same in single precision: the interface node of the integral stays on the pipe side
    single = sideways_field(
        w.float(),
        tm.float(),
        DT,
        profile.to(dtype=torch.float32),
        mu[:, 0].float(),
        torch.arange(2.0, 18.0, 1.0),
        x.float(),
    )
    np.testing.assert_allclose(single.tau.numpy(), expected, atol=2e-4 * scale)


def simulated_pair(params):
    """Two wells of the simulator (wellB, 3000 m), recorded every 0.05 s at 60 depths: one that
    slips throughout (μk/μs = 0.9 at 120 RPM), one in stick-slip (μs 0.5, μk 0.3, 60 RPM),
    and the march of their surface: (simulation, marched field, times kept). Also read by
    `python experiments/sideways_checks.py simulator`, which reports the figures below."""
    depths = np.stack([np.linspace(0.0, 3000.0, 60)] * 2)
    t = np.round(np.arange(0.0, 40.0, 0.05), 2)
    res = simulate(
        params,
        wellB(),
        np.array([3000.0, 3000.0]),
        np.array([0.3, 0.5]),
        np.array([0.27, 0.3]),
        np.array([120.0, 60.0]),
        40.0,
        t_field=t,
        depths=depths,
    )
    profile = StringProfile.from_params(params, [3000.0, 3000.0], wellB())
    k = slice(None, None, 5)  # the surface at 20 Hz, as the datasets store it
    # read as the evaluate stage reads it: the adaptive filter, τ(t, 0) from the top drive
    w, tau_top = measured_boundary(
        torch.as_tensor(res.omega_td[:, k]),
        torch.as_tensor(res.tau_m[:, k]),
        0.05,
        "adaptive",
        3.5,
        params.top_drive.inertia,
    )
    out = sideways_field(
        w,
        tau_top,
        0.05,
        profile,
        torch.tensor([0.27, 0.3], dtype=torch.float64),
        torch.as_tensor(t),
        torch.as_tensor(depths),
    )
    return res, out, (t >= 10.0) & (t <= 37.0)


@pytest.fixture(scope="module")
def simulated(params):
    return simulated_pair(params)


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_matches_the_simulator_where_the_string_slips(simulated):
    res, out, keep = simulated
    omega, tau = res.omega[0][keep], res.tau[0][keep]
    assert omega.min() > 1.5  # the premise: no depth sticks (ω_c = 1.5 rad/s) in the window
    # measured 0.18 % and 0.12 %: the upwind scheme's numerical diffusion and 20-Hz sampling
    assert _rel(out.omega[0].numpy()[keep], omega) < 0.01
    assert _rel(out.tau[0].numpy()[keep], tau) < 0.01


def test_stick_slip_is_drawn_where_the_surface_speed_is_not(simulated):
    """In stick-slip the bit stops and races while the top drive turns near the set point;
    the march puts the stops and slips at the bit, within the stated error of sticking."""
    res, out, keep = simulated
    omega = res.omega[1][keep]
    bit = omega[:, -1]
    assert (bit < 1.5).mean() > 0.1  # the premise: the bit sticks for part of the window
    est = out.omega[1].numpy()[keep]
    surface_only = np.broadcast_to(res.omega[1][keep][:, :1], omega.shape)
    assert _rel(est, omega) < 0.15  # measured 7.9 % (τ 6.1 %)
    assert _rel(est, omega) < 0.3 * _rel(surface_only, omega)  # surface speed alone: 65 %
    # the bit's stuck fraction to a few per cent
    assert abs((est[:, -1] < 1.5).mean() - (bit < 1.5).mean()) < 0.1  # measured 5.9 pp


def test_bad_arguments_are_refused(profile):
    w = torch.ones(2, 10, dtype=torch.float64)
    t = torch.tensor([1.0], dtype=torch.float64)
    x = torch.zeros(2, 3, dtype=torch.float64)
    mu = torch.zeros(2, dtype=torch.float64)
    with pytest.raises(ValueError, match=r"omega_td and tau_top must be \(well, n ≥ 2\) alike"):
        sideways_field(w, w[:, :5], DT, profile, mu, t, x)
