"""The ensemble stepper advances interval by interval exactly as one `simulate()` call does."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drillpinn.assimilation.stepper import EnsembleStepper
from drillpinn.errors import InputError
from drillpinn.sim.params import NumericsParams, StringParams
from drillpinn.sim.simulate import StringState, simulate
from drillpinn.sim.well import wellB

PARAMS = StringParams(numerics=NumericsParams(n_cells=100))
LENGTHS = np.array([2600.0, 3400.0])
MU_S, MU_K = np.array([0.5, 0.4]), np.array([0.3, 0.35])
DEPTHS = np.linspace(0.0, 1.0, 5)[None, :] * LENGTHS[:, None]
INTERVALS = (37, 50, 50, 64)  # 201 outer steps: what simulate(duration=2) runs


def _chained(stepper: EnsembleStepper, run) -> tuple[np.ndarray, StringState, np.ndarray]:
    """Run the intervals; return ω_TD at every step, the final state, fields at step 40."""
    speeds, fields, k0 = [], None, 0
    for m in INTERVALS:
        local = np.array([40 - k0]) if k0 <= 40 < k0 + m else None
        out = run(k0, m, local)
        speeds.append(out.omega_td[:, :-1])
        if local is not None:
            fields = out.omega[:, 0]
        k0 += m
    return np.concatenate(speeds, axis=1), stepper.get_state(), fields


def test_open_loop_intervals_equal_one_simulate_call():
    rng = np.random.default_rng(0)
    torque = 3e4 + 5e3 * rng.standard_normal((2, 201))
    ref = simulate(
        PARAMS, wellB(), LENGTHS, MU_S, MU_K, 60.0, 2.0, motor_torque=torque,
        t_field=[0.4], depths=DEPTHS,
    )  # fmt: skip
    stepper = EnsembleStepper(PARAMS, wellB(), LENGTHS, 1, PARAMS.omega_c, DEPTHS)
    stepper.set_friction(MU_S, MU_K)
    speed, final, field = _chained(
        stepper, lambda k0, m, local: stepper.advance(torque[:, k0 : k0 + m], local)
    )
    np.testing.assert_allclose(speed, ref.omega_td, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(final.alpha, ref.final.alpha, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(final.beta, ref.final.beta, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(field, ref.omega[:, 0], rtol=1e-6, atol=1e-6)


def test_one_survey_per_well_equals_simulate_on_those_surveys():
    from drillpinn.sim.well import WellProfile

    wells = [WellProfile("flat", (0.0, 3000.0), (80.0, 80.0)), wellB()]
    torque = np.full((2, 201), 4e4)
    ref = simulate(PARAMS, wells, LENGTHS, MU_S, MU_K, 60.0, 2.0, motor_torque=torque)
    stepper = EnsembleStepper(PARAMS, wells, LENGTHS, 1, PARAMS.omega_c, DEPTHS)
    stepper.set_friction(MU_S, MU_K)
    speed, final, _ = _chained(
        stepper, lambda k0, m, local: stepper.advance(torque[:, k0 : k0 + m], local)
    )
    np.testing.assert_allclose(speed, ref.omega_td, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(final.alpha, ref.final.alpha, rtol=1e-13, atol=1e-12)
    on_b = simulate(PARAMS, wellB(), LENGTHS, MU_S, MU_K, 60.0, 2.0, motor_torque=torque)
    assert not np.allclose(speed[0], on_b.omega_td[0], rtol=1e-6)


def test_tracking_equals_simulate_with_an_immediate_set_point():
    """`track` is the kernel's PI controller with no set-point lag: simulate() with a set-point
    time constant of one step and the same gains, started from the same twisted state."""
    params = dataclasses.replace(
        PARAMS, top_drive=dataclasses.replace(PARAMS.top_drive, setpoint_time_constant=0.01)
    )
    speed = 6.0 + 0.5 * np.sin(np.arange(201) * 0.05)[None, :].repeat(2, 0)
    start = StringState(
        np.full((2, 100), 6.5), np.full((2, 100), 5.5), np.full(2, 6.0), np.zeros(2),
        np.full(2, 0.1),
    )  # fmt: skip
    kp, ki = 1.4e5, 2.9e6
    ref = simulate(
        params, wellB(), LENGTHS, MU_S, MU_K, speed * 60 / (2 * np.pi), 2.0, kp=kp, ki=ki,
        initial=start, t_field=[0.4], depths=DEPTHS,
    )  # fmt: skip
    stepper = EnsembleStepper(params, wellB(), LENGTHS, 1, params.omega_c, DEPTHS)
    stepper.set_friction(MU_S, MU_K)
    stepper.set_state(start)
    torques = []

    def run(k0, m, local):
        out = stepper.track(speed[:, k0 : k0 + m], kp, ki, local)
        torques.append(out.tau_m)
        return out

    omega_td, final, field = _chained(stepper, run)
    np.testing.assert_allclose(omega_td, ref.omega_td, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(np.concatenate(torques, 1), ref.tau_m, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(final.alpha, ref.final.alpha, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(field, ref.omega[:, 0], rtol=1e-6, atol=1e-6)


def test_members_of_a_well_share_its_grid_and_differ_by_friction():
    stepper = EnsembleStepper(PARAMS, wellB(), LENGTHS, 3, PARAMS.omega_c)
    assert stepper.n_total == 6
    stepper.set_friction(np.repeat(MU_S, 3), np.repeat(MU_K, 3))
    out = stepper.advance(np.full((2, 100), 4e4))
    np.testing.assert_array_equal(out.omega_td[0], out.omega_td[2])
    assert not np.allclose(out.omega_td[0], out.omega_td[3])


def test_bad_friction_and_state_are_refused():
    stepper = EnsembleStepper(PARAMS, wellB(), LENGTHS, 2, PARAMS.omega_c)
    with pytest.raises(InputError, match="mu_k <= mu_s"):
        stepper.set_friction(np.full(4, 0.3), np.full(4, 0.4))
    with pytest.raises(InputError, match=r"need \(4, 100\)"):
        stepper.set_state(StringState.at_rest(2, 100))
