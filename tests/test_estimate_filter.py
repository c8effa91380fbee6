"""The filter methods of `drillpinn estimate` (drillpinn.estimate_filter) on a simulated record:
the filter on the network's window moves μk to the truth, its fields come on the network's
grid, the hybrid's prior and every bad value of it."""

from __future__ import annotations

import re

import numpy as np
import pytest

from drillpinn import estimate as est
from drillpinn import estimate_filter as ef
from drillpinn.errors import InputError
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import wellB

LENGTH, MU_S, MU_K, RPM, SPAN = 3000.0, 0.5, 0.3, 60.0, 20.0


@pytest.fixture(scope="module")
def window() -> est.Window:
    """20 s from rest of the simulate defaults' string (reference, 1000 cells, wellB) at 20 Hz,
    the last 20 s of the record: the window `estimate` would cut for a 20-s model."""
    run = simulate(StringParams(), wellB(), LENGTH, MU_S, MU_K, RPM, SPAN)
    keep = slice(None, None, 5)  # 100 Hz → 20 Hz
    record = est.surface_record(run.t[keep], run.omega_td[0, keep], run.tau_m[0, keep])
    return est.select_window(record, 401, SPAN)


def test_the_filter_moves_mu_k_from_its_prior_to_the_truth(window):
    t_hat = np.linspace(0.0, 1.0, 41)
    seen = []
    fe = ef.assimilate_window(
        window, LENGTH, ef.FilterString(wellB()), t_hat, 6, seed=0, on_progress=seen.append
    )
    prior_mu_k = ef.filter_settings().prior_mu_s * ef.filter_settings().prior_ratio  # 0.24
    error = abs(fe.estimate.mu_k - MU_K) / MU_K
    # the prior's median is 20 % off; after 20 s within 8 % (measured 2.0 %, seed 1: 1.8 %)
    assert abs(prior_mu_k - MU_K) / MU_K == pytest.approx(0.2)
    assert error < 0.08, fe.estimate.mu_k
    # μs from rest ends 30-40 % low in the speed-input filter (docs/assimilation.md, Tests):
    # only its order is checked here
    assert fe.estimate.mu_k < fe.estimate.mu_s < 0.6
    assert all(0 < s < 0.1 for s in fe.mu_std) and fe.cost_s > 0
    assert seen[-1] == pytest.approx(1.0) and seen == sorted(seen)
    # the fields on the network's grid, on the record's clock, and finite everywhere
    e = fe.estimate
    assert e.omega.shape == e.tau.shape == (41, 6) and e.omega.dtype == np.float64
    np.testing.assert_allclose(e.t, window.t_start + t_hat * SPAN, atol=1e-9)
    np.testing.assert_allclose(e.x, np.linspace(0.0, LENGTH, 6))
    assert np.all(np.isfinite(e.omega)) and np.all(np.isfinite(e.tau))
    # the top turns as the rig did: the filter's ω(t, 0) follows the measured speed
    measured = np.interp(e.t, window.t, window.surface[:, 0])
    assert np.abs(e.omega[5:, 0] - measured[5:]).max() < 0.1 * RPM * 2 * np.pi / 60
    assert fe.info["prior"]["kind"] == "default" and fe.info["seed"] == 0
    assert fe.info["string"] == {
        "variant": "reference",
        "n_cells": 1000,
        "omega_c_rad_per_s": 1.5,
        "well": "wellB",
    }


def test_the_hybrid_prior_is_the_network_mu_with_its_relative_spread():
    prior = ef.hybrid_prior(0.3, 0.5)
    np.testing.assert_allclose(prior.mean, [[0.3, 0.5]])
    np.testing.assert_allclose(prior.std, [[0.3 * 0.03, 0.5 * 0.11]])
    np.testing.assert_allclose(ef.hybrid_prior(0.2, 0.4, (1.0, 0.5)).std, [[0.2, 0.2]])


@pytest.mark.parametrize(
    ("mu_k", "mu_s", "rel", "expected"),
    [
        (0.5, 0.4, (0.03, 0.11), "μk = 0.5, μs = 0.4 violates 0 < μk < μs"),
        (-0.1, 0.4, (0.03, 0.11), "violates 0 < μk < μs"),
        (0.3, 0.5, (0.0, 0.11), "relative std of μk is 0; allowed: 0 < value <= 1"),
        (0.3, 0.5, (0.03, 1.5), "relative std of μs is 1.5; allowed: 0 < value <= 1"),
        (0.3, 0.5, (float("nan"), 0.1), "relative std of μk is nan"),
        (0.3, 0.5, (0.03,), "needs 2 values (μk, μs), got 1"),
    ],
)
def test_a_bad_hybrid_prior_is_refused(mu_k, mu_s, rel, expected):
    with pytest.raises(InputError, match=re.escape(expected)):
        ef.hybrid_prior(mu_k, mu_s, rel)


def test_a_window_off_the_simulator_steps_is_refused(window):
    t = np.arange(300) * 0.035  # 28.6 Hz: 0.035 s is no whole number of 0.01-s steps
    bad = est.Window(t, np.ones((t.size, 2)), 28.6, 28.6, t.size)
    with pytest.raises(InputError, match=re.escape("sample interval 0.035 s is not a multiple")):
        ef.assimilate_window(bad, LENGTH, ef.FilterString(wellB()), np.linspace(0, 1, 3), 3)


def test_label_offsets_land_on_simulator_steps():
    t_hat = np.array([0.0, 0.2 / 100.0 + 1e-9, 0.5, 1.0])  # float32 label times are near, not on
    np.testing.assert_allclose(ef.label_offsets(t_hat, 100.0), [0.0, 0.2, 50.0, 100.0], atol=1e-12)


@pytest.mark.parametrize(
    ("start_speed", "bit_min", "warned"),
    [(6.0, 3.0, True), (0.0, 3.0, False), (6.0, 0.5, False)],
)
def test_a_window_that_says_nothing_on_mu_s_is_warned(start_speed, bit_min, warned):
    t = np.linspace(0.0, 10.0, 11)
    surface = np.column_stack([np.full(t.size, start_speed), np.full(t.size, 2e4)])
    window = est.Window(t, surface, 1.0, 1.0, t.size)
    omega = np.full((t.size, 3), 6.0)
    omega[4, -1] = bit_min  # the bit's slowest moment: stuck below ω_c = 1.5 rad/s or not
    e = est.Estimate(0.3, 0.5, t, np.linspace(0, 3000, 3), omega, np.zeros_like(omega))
    fe = ef.FilterEstimate(e, (0.01, 0.02), 1.0, {})
    found = ef.filter_warnings(fe, window, 1.5)
    assert bool(found) == warned
    assert all("μs is hardly observed" in w for w in found)
