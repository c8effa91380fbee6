"""The driller's quantities on analytic fields, and the choice of example wells."""

from __future__ import annotations

import numpy as np
import pytest

from drillpinn import driller

OMEGA_C = 1.5  # [rad/s]
T = np.arange(0.0, 60.0 + 1e-9, 0.5)  # (time,) [s]: 40 s after the 20-s start-up


def bit_field(bit: np.ndarray, n_depths: int = 4, top: float = 6.0) -> np.ndarray:
    """(1, time, depth) ω [rad/s]: the top at `top`, linear down to the bit speed `bit`."""
    w = np.linspace(0.0, 1.0, n_depths)[None, :]
    return ((1 - w) * top + w * np.asarray(bit, dtype=float)[:, None])[None]


def test_bit_at_constant_speed_has_no_stick_slip():
    omega = bit_field(np.full(T.size, 2 * np.pi))  # 60 RPM
    assert driller.severity_index(omega, T, OMEGA_C) == pytest.approx([0.0], abs=1e-12)
    assert driller.stuck_fraction(omega, T, OMEGA_C) == pytest.approx([0.0])
    np.testing.assert_allclose(driller.bit_rpm(omega), 60.0)


def test_bit_stuck_half_the_time_after_startup():
    t = np.arange(400) * 0.1  # 200 samples after the 20-s start-up
    bit = np.where((np.arange(t.size) // 10) % 2 == 1, 4.0, 0.0)  # 1 s stuck, 1 s at 4 rad/s
    bit[t < driller.STARTUP_S] = 0.0  # stuck throughout the start-up: not counted
    omega = bit_field(bit)
    assert driller.after_startup(t).sum() == 200
    assert driller.stuck_fraction(omega, t, OMEGA_C) == pytest.approx([0.5], abs=1e-15)
    # (4 − 0) / (2 · mean), mean 2 rad/s: it stops once per cycle and peaks at twice its mean
    assert driller.severity_index(omega, t, OMEGA_C) == pytest.approx([1.0])


def test_severity_of_a_sine_that_touches_zero_is_one():
    t = np.arange(400) * 0.1
    omega = bit_field(3.0 + 3.0 * np.sin(2 * np.pi * t / 4.0))
    assert driller.severity_index(omega, t, OMEGA_C)[0] == pytest.approx(1.0, abs=1e-3)


def test_severity_of_a_bit_at_rest_is_finite():
    omega = bit_field(np.zeros(T.size))
    assert driller.severity_index(omega, T, OMEGA_C) == pytest.approx([0.0])
    assert driller.stuck_fraction(omega, T, OMEGA_C) == pytest.approx([1.0])


def test_short_record_uses_every_time():
    t = np.arange(0.0, 4.0, 0.2)
    assert driller.after_startup(t).all()
    bit = np.r_[np.zeros(5), np.full(t.size - 5, 3.0)]
    assert driller.stuck_fraction(bit_field(bit), t, OMEGA_C) == pytest.approx([5 / t.size])


def test_peak_torque_of_a_known_array():
    tau = np.zeros((2, 3, 4))
    tau[0, 1, 2] = -7.0e3  # |τ| counts: a negative peak is the peak
    tau[0, 2, 0] = 5.0e3
    tau[1, 0, 0] = 2.0e3
    x = np.array([[0.0, 1.0, 2.0, 3.0], [0.0, 10.0, 20.0, 30.0]])
    np.testing.assert_array_equal(driller.peak_torque(tau), [7.0e3, 2.0e3])
    np.testing.assert_array_equal(driller.peak_torque_depth(tau, x), [2.0, 0.0])
    np.testing.assert_array_equal(driller.peak_torque_depth(tau, x[0]), [2.0, 0.0])


def test_per_well_errors_of_a_known_estimate():
    t = T
    omega = bit_field(np.full(t.size, 2 * np.pi))
    tau = np.full((1, t.size, 4), 1.0e4)
    # estimate: 6 RPM slow at the bit, stuck on the first 20 % of the times after start-up
    bit_hat = np.full(t.size, 2 * np.pi * 0.9)
    after = np.flatnonzero(driller.after_startup(t))
    bit_hat[after[: len(after) // 5]] = 0.0
    omega_hat = bit_field(bit_hat)
    errors = driller.per_well_errors((omega, tau), (omega_hat, 1.1 * tau), t, OMEGA_C)
    assert set(errors) == set(driller.ERROR_KEYS)
    n, k = len(after), len(after) // 5
    assert errors["bit_rpm_mae"] == pytest.approx([(k * 60 + (n - k) * 6) / n])
    assert errors["stuck_fraction_err_pp"] == pytest.approx([100 * k / n])
    mean_hat = 2 * np.pi * 0.9 * (n - k) / n
    assert errors["severity_err"] == pytest.approx([2 * np.pi * 0.9 / (2 * mean_hat)])
    assert errors["peak_torque_rel_err"] == pytest.approx([0.1])
    same = driller.per_well_errors((omega, tau), (omega, tau), t, OMEGA_C)
    assert all(v == pytest.approx([0.0]) for v in same.values())


def test_rel_l2_over_the_last_seconds_only():
    true = np.ones((1, T.size, 3))
    est = true.copy()
    est[:, T < T[-1] - driller.SETTLE_S] = 5.0  # wrong early on, right over the tail
    assert driller.rel_l2_last(true, est, T) == pytest.approx([0.0])
    est[:, -1] = 2.0
    tail = driller.last_seconds(T).sum()
    assert driller.rel_l2_last(true, est, T) == pytest.approx([np.sqrt(1 / tail)])


def test_example_wells_take_distinct_wells_by_role():
    stuck = np.array([0.9, 0.0, 0.3, 0.5, 0.1])
    variation = np.array([0.0, 2.0, 0.5, 9.0, 0.4])  # the hardest sticker is also at rest
    picks = driller.example_wells(stuck, variation)
    assert picks == {"sticks": 0, "settles": 4, "between": 2}
    assert list(driller.example_wells(stuck, variation, n=1)) == ["sticks"]
    assert driller.example_wells(stuck[:2], variation[:2]) == {"sticks": 0, "settles": 1}


def test_bit_speed_variation_over_the_tail():
    bit = np.where(T < T[-1] - driller.SETTLE_S, 2 * np.pi * np.sin(T), 1.0)
    assert driller.bit_speed_variation(bit_field(bit), T) == pytest.approx([0.0])
