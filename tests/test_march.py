"""The shared march (drillpinn.march): the sampled-record reading and the source-free march.

The march's physics (d'Alembert through pipe and collar, steady rotation, the simulator) is
checked through its two users in tests/physics/test_sideways.py and
tests/models/test_local_head.py; here are the pieces both rely on.
"""

from __future__ import annotations

import math

import torch

from drillpinn.march import lossless, read_linear


def test_read_linear_is_exact_on_a_ramp_and_held_outside():
    n = 11
    series = torch.stack([torch.linspace(0, 10, n), torch.linspace(5, -5, n)])  # (2 wells, n)
    u = torch.tensor([[0.0, 0.05, 0.5, 1.0, -0.3, 1.7], [0.25, 0.999, 0.0, 0.3, -1.0, 2.0]])
    value, slope = read_linear(series, u)
    inside = (u >= 0) & (u <= 1)
    expected = torch.where(
        torch.tensor([[True], [False]]), 10 * u.clamp(0, 1), 5 - 10 * u.clamp(0, 1)
    )
    torch.testing.assert_close(value, expected)
    expected_slope = torch.tensor([[10.0], [-10.0]]).expand_as(u) * inside
    torch.testing.assert_close(slope, expected_slope)
    assert (slope[~inside] == 0).all()
    # without the slope (a march without derivatives): the same values, no slope
    only, none = read_linear(series, u, slope=False)
    assert none is None
    torch.testing.assert_close(only, value, rtol=0, atol=0)
    only3, _ = read_linear(torch.stack([series, -series], dim=-1), u, slope=False)
    torch.testing.assert_close(only3[..., 1], -value, rtol=0, atol=0)


def test_read_linear_reads_channels_last_as_each_channel_alone():
    torch.manual_seed(0)
    series = torch.randn(3, 17, 2)
    u = torch.rand(3, 9) * 1.4 - 0.2
    value, slope = read_linear(series, u)
    assert value.shape == slope.shape == (3, 9, 2)
    for c in range(2):
        v, s = read_linear(series[..., c], u)
        torch.testing.assert_close(value[..., c], v)
        torch.testing.assert_close(slope[..., c], s)


def _smooth_reader(k: float = 3.0):
    """Analytic invariants α(t) = sin(k t), β(t) = cos(k t) and their slopes."""

    def read(channel: int, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if channel == 0:
            return torch.sin(k * t), k * torch.cos(k * t)
        return torch.cos(k * t), -k * torch.sin(k * t)

    return read


def test_a_uniform_string_is_dalembert():
    # r = 1 and the same wave speed in both sections: one section, ω = ½[α(t − kx) + β(t + kx)]
    t = torch.linspace(0, 1, 7, dtype=torch.float64)[:, None]
    x = torch.linspace(0, 1, 5, dtype=torch.float64)[None, :]
    k = torch.tensor(0.4, dtype=torch.float64)
    values, _, _ = lossless(
        _smooth_reader(), t, x, torch.tensor(0.8, dtype=torch.float64), k, k, 1.0, 2.0, 2.0
    )
    a, b = torch.sin(3 * (t - k * x)), torch.cos(3 * (t + k * x))
    torch.testing.assert_close(values[..., 0], 0.5 * (a + b))
    torch.testing.assert_close(values[..., 1], 0.5 * 2.0 * (a - b))


def test_the_interface_keeps_omega_and_tau_continuous_and_derivatives_are_exact():
    read = _smooth_reader()
    x_b, k_p, k_c = (torch.tensor(v, dtype=torch.float64) for v in (0.7, 0.3, 0.5))
    r, z_p, z_c = 0.4, 1.5, 1.5 / 0.4  # r = Z_p / Z_c
    t = torch.linspace(0.1, 0.9, 9, dtype=torch.float64)
    below, above = torch.nextafter(x_b, torch.tensor(0.0, dtype=torch.float64)), x_b
    v_below, _, _ = lossless(read, t, below.expand_as(t), x_b, k_p, k_c, r, z_p, z_c)
    v_above, _, _ = lossless(read, t, above.expand_as(t), x_b, k_p, k_c, r, z_p, z_c)
    torch.testing.assert_close(v_below, v_above, rtol=1e-12, atol=1e-12)

    # ∂/∂t and ∂/∂x against central differences, in the pipe and in the collar
    h = 1e-6
    for depth in (0.35, 0.85):
        x = torch.full_like(t, depth)
        _, d_dt, d_dx = lossless(read, t, x, x_b, k_p, k_c, r, z_p, z_c, derivatives=True)
        plus, _, _ = lossless(read, t + h, x, x_b, k_p, k_c, r, z_p, z_c)
        minus, _, _ = lossless(read, t - h, x, x_b, k_p, k_c, r, z_p, z_c)
        torch.testing.assert_close(d_dt, (plus - minus) / (2 * h), rtol=1e-6, atol=1e-6)
        plus, _, _ = lossless(read, t, x + h, x_b, k_p, k_c, r, z_p, z_c)
        minus, _, _ = lossless(read, t, x - h, x_b, k_p, k_c, r, z_p, z_c)
        torch.testing.assert_close(d_dx, (plus - minus) / (2 * h), rtol=1e-6, atol=1e-6)
        assert math.isfinite(float(d_dx.abs().max())) and float(d_dx.abs().max()) > 0.1
