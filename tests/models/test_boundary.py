"""The measured boundary's reading: Savitzky–Golay filters, the noise estimate, the pick."""

import math

import numpy as np
import pytest
import torch

from drillpinn.models.boundary import (
    ADAPTIVE_FILTERS,
    boundary_signals,
    measured_boundary,
    noise_level,
    savgol,
)


@pytest.mark.parametrize(("order", "window"), [(2, 5), (2, 33), (3, 5), (3, 9)])
def test_savgol_reproduces_polynomials_of_its_order_everywhere(order, window):
    """A least-squares polynomial of order p over the window is exact on a polynomial of
    degree p, at the interior and at both ends (no padding): value and slope."""
    n = 60
    i = torch.arange(n, dtype=torch.float64)
    coef = (0.3, -1.2, 0.05, 0.002)[: order + 1]
    x = sum(c * i**k for k, c in enumerate(coef))
    slope = sum(k * c * i ** (k - 1) for k, c in enumerate(coef) if k)
    value, d = savgol(x[None].repeat(2, 1), order, window)
    torch.testing.assert_close(value[0], x)
    torch.testing.assert_close(d[1], slope)


def test_savgol_window_is_capped_by_a_short_record():
    x = torch.linspace(0, 1, 7, dtype=torch.float64)[None]
    value, d = savgol(x, 2, 33)  # a 33-sample window on 7 samples: the whole record
    torch.testing.assert_close(value, x)
    torch.testing.assert_close(d, torch.full_like(x, 1 / 6))


def test_savgol_attenuates_white_noise_by_its_weights():
    rng = np.random.default_rng(0)
    noise = torch.from_numpy(rng.standard_normal((400, 300)))
    value, _ = savgol(noise, 2, 21)
    # the centre weight of a quadratic fit over 2m + 1 points is 3(3m² + 3m − 1) / ((2m − 1)
    # (2m + 1)(2m + 3)), and it equals the squared sum of the weights (a projection's diagonal)
    m = 10
    gain = 3 * (3 * m**2 + 3 * m - 1) / ((2 * m - 1) * (2 * m + 1) * (2 * m + 3))
    assert float(value[:, 15:-15].std()) == pytest.approx(math.sqrt(gain), rel=0.03)


def test_noise_level_recovers_white_noise_on_a_smooth_signal():
    t = torch.linspace(0, 100, 2001, dtype=torch.float64)
    smooth = 6 + 2 * torch.sin(2 * math.pi * t / 7)  # a 7-s stick-slip-like oscillation
    rng = np.random.default_rng(1)
    for sigma in (0.0, 0.01, 0.3):
        noisy = smooth + sigma * torch.from_numpy(rng.standard_normal(t.shape))
        est = float(noise_level(noisy[None])[0])
        if sigma == 0:
            assert est < 0.003  # the sine's own second differences, far below 0.01
        else:
            assert est == pytest.approx(sigma, rel=0.06)


def _record(sigma: float, seed: int = 2):
    t = torch.linspace(0, 100, 2001, dtype=torch.float64)
    dt = float(t[1] - t[0])
    omega = 6 + 2 * torch.sin(2 * math.pi * t / 7)
    d_omega = 2 * (2 * math.pi / 7) * torch.cos(2 * math.pi * t / 7)
    tau = 1e4 + 3e3 * torch.cos(2 * math.pi * t / 7)
    rng = np.random.default_rng(seed)
    noisy_w = omega + sigma * torch.from_numpy(rng.standard_normal(t.shape))
    noisy_tau = tau + sigma * 1e3 * torch.from_numpy(rng.standard_normal(t.shape))
    return dt, omega, d_omega, tau, noisy_w[None], noisy_tau[None]


def test_central_is_the_raw_samples_and_their_central_difference():
    dt, *_, w, tau = _record(0.05)
    out_w, out_tau, dw = boundary_signals(w, tau, dt, "central", 2.0)
    torch.testing.assert_close(out_w, w)
    torch.testing.assert_close(out_tau, tau)
    torch.testing.assert_close(dw, torch.gradient(w, spacing=dt, dim=1)[0])


def test_adaptive_reads_a_noisy_boundary_far_better_and_a_clean_one_as_well():
    inertia = 2900.0
    for sigma, gain in ((0.0, None), (0.02, 3.0), (0.2, 8.0)):
        dt, _, d_omega, tau, w, t_m = _record(sigma)
        truth = tau - inertia * d_omega
        errors = {}
        for mode in ("central", "adaptive"):
            _, tau_s, dw = boundary_signals(w, t_m, dt, mode, 2.0)
            errors[mode] = float(torch.linalg.norm(tau_s[0] - inertia * dw[0] - truth))
        # clean: no worse than half again the central difference's (tiny) error; noisy: the
        # adaptive filter removes most of the noise the difference amplifies
        if sigma == 0:
            assert errors["adaptive"] <= 1.5 * errors["central"] + 1e-6 * float(
                torch.linalg.norm(truth)
            )
        else:
            assert errors["adaptive"] * gain < errors["central"], (sigma, errors)


def test_adaptive_picks_wider_filters_for_more_noise_and_rows_independently():
    dt, *_, clean_w, clean_tau = _record(0.0)
    _, *_, noisy_w, noisy_tau = _record(0.2)
    w = torch.cat([clean_w, noisy_w])
    tau = torch.cat([clean_tau, noisy_tau])
    both = boundary_signals(w, tau, dt, "adaptive", 2.0)
    alone = [boundary_signals(w[i : i + 1], tau[i : i + 1], dt, "adaptive", 2.0) for i in (0, 1)]
    for k in range(3):  # a well's reading does not depend on the other wells of its batch
        torch.testing.assert_close(both[k], torch.cat([alone[0][k], alone[1][k]]))
    level = noise_level(w) / 2.0
    bounds = torch.tensor([b for b, _, _ in ADAPTIVE_FILTERS[:-1]], dtype=w.dtype)
    assert torch.bucketize(level, bounds).tolist() == [0, len(ADAPTIVE_FILTERS) - 1]


def test_unknown_smoothing_is_refused():
    dt, *_, w, tau = _record(0.0)
    with pytest.raises(ValueError, match="smoothing must be one of central, adaptive"):
        boundary_signals(w, tau, dt, "median", 2.0)


def test_measured_boundary_is_the_top_drive_equation_of_motion():
    """τ(t, 0) = τ_m − J_TD·dω_TD/dt: on a clean analytic record it is the transmitted torque
    to 0.1 % in either reading, and ω(t, 0) is the speed as read."""
    inertia = 2900.0
    dt, _, d_omega, tau, w, t_m = _record(0.0)
    truth = tau - inertia * d_omega
    inner = slice(20, -20)  # the filters' end rows are one-sided
    for mode in ("central", "adaptive"):
        w0, tau0 = measured_boundary(w, t_m, dt, mode, 2.0, inertia)
        read_w, *_ = boundary_signals(w, t_m, dt, mode, 2.0)
        torch.testing.assert_close(w0, read_w)
        err = torch.linalg.norm(tau0[0, inner] - truth[inner]) / torch.linalg.norm(truth[inner])
        assert float(err) < 1e-3, (mode, float(err))
        # J_TD matters: the motor torque alone is off by the inertial term (tens of % here)
        bare = torch.linalg.norm(t_m[0, inner] - truth[inner]) / torch.linalg.norm(truth[inner])
        assert float(bare) > 100 * float(err)
