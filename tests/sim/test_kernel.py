"""The fast batched kernel (`simulate`) equals the readable scheme and is batch-independent.

`scheme.simulate_well` is the specification in code; `kernel.run_batch` fuses it per cell and
multiplies by reciprocals, so the two agree to round-off, not bitwise. Batching is exact: each
well runs its own loop, so a well gives the same bits alone or inside any batch.
"""

from __future__ import annotations

import numpy as np
import pytest

from drillpinn.sim import scheme
from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import ModelOptions, NumericsParams, StringParams
from drillpinn.sim.simulate import simulate, steps_for
from drillpinn.sim.well import WellProfile, wellB

ROUND_OFF = 1e-12  # relative to the signal's maximum
FLOAT32 = 1e-6


def _assert_same_run(run, result, i=0):
    """Scheme run vs kernel well `i`: surface signals to round-off, fields to float32."""
    n = run.tau_m.size
    for ours, theirs in ((run.tau_m, result.tau_m[i, :n]), (run.omega_td, result.omega_td[i, :n])):
        assert np.max(np.abs(ours - theirs)) <= ROUND_OFF * np.max(np.abs(ours))
    np.testing.assert_array_equal(run.omega_sp, result.omega_sp[i, :n])
    n_field = run.omega.shape[0]
    for ours, theirs in (
        (run.omega, result.omega[i, :n_field]),
        (run.tau, result.tau[i, :n_field]),
    ):
        np.testing.assert_allclose(
            ours.astype(np.float32), theirs, rtol=FLOAT32, atol=FLOAT32 * np.max(np.abs(ours))
        )


@pytest.mark.parametrize(
    ("length", "n_sub", "n_pipe"), [(2500.0, 12, 908), (3000.0, 10, 923), (4000.0, 8, 943)]
)
def test_scheme_and_kernel_agree_to_round_off(length, n_sub, n_pipe):
    params = StringParams()
    grid = build_grid(params, length, wellB())
    assert (grid.n_sub, grid.n_pipe) == (n_sub, n_pipe)
    duration = 5.0
    run = scheme.simulate_well(params, grid, 0.5, 0.3, 60.0, steps_for(duration, 0.01))
    result = simulate(params, wellB(), length, 0.5, 0.3, 60.0, duration)
    assert result.n_sub[0] == n_sub
    _assert_same_run(run, result)


@pytest.mark.parametrize("variant", ["reference", "corrected"])
def test_scheme_and_kernel_agree_through_stick_slip(variant):
    """50 s of strong stick-slip on a 100-cell grid (cheap for the numpy scheme)."""
    params = StringParams.for_variant(variant, numerics=NumericsParams(n_cells=100))
    grid = build_grid(params, 2500.0, wellB())
    run = scheme.simulate_well(params, grid, 0.8, 0.3, 40.0, steps_for(50.0, 0.01))
    result = simulate(params, wellB(), 2500.0, 0.8, 0.3, 40.0, 50.0)
    stuck = np.abs(run.omega[:, -1]) < 1e-9
    assert np.count_nonzero(np.diff(stuck.astype(int)) == 1) >= 2  # slips, then sticks again
    assert np.max(run.omega[:, -1]) > 10 * params.omega_c
    _assert_same_run(run, result)


@pytest.mark.parametrize("kinetic_friction", ["unclipped", "clipped"])
def test_scheme_and_kernel_agree_on_both_kinetic_friction_laws(kinetic_friction):
    """Open loop ±5× break-away torque on a coarse grid: cells stop within one sub-step, the
    only case in which clipping the kinetic friction (paper eq. 22) changes anything."""
    well = WellProfile("slant", (0.0, 4000.0), (60.0, 60.0))
    params = StringParams(
        numerics=NumericsParams(n_cells=20),
        options=ModelOptions(kinetic_friction=kinetic_friction),
    )
    grid = build_grid(params, 1000.0, well)
    break_away = np.sum(3.0 * grid.fs_unit * grid.dx)
    t = np.arange(steps_for(5.0, 0.01)) * 0.01
    torque = np.where(t < 2.0, 5 * break_away, -5 * break_away)
    run = scheme.simulate_well(params, grid, 3.0, 3.0, 60.0, t.size, motor_torque=torque)
    result = simulate(params, well, 1000.0, 3.0, 3.0, 60.0, 5.0, motor_torque=torque[None])
    _assert_same_run(run, result)


def test_kinetic_friction_law_matters_in_the_open_loop_case():
    well = WellProfile("slant", (0.0, 4000.0), (60.0, 60.0))
    runs = []
    for law in ("unclipped", "clipped"):
        params = StringParams(
            numerics=NumericsParams(n_cells=20), options=ModelOptions(kinetic_friction=law)
        )
        grid = build_grid(params, 1000.0, well)
        break_away = np.sum(3.0 * grid.fs_unit * grid.dx)
        t = np.arange(steps_for(5.0, 0.01)) * 0.01
        torque = np.where(t < 2.0, 5 * break_away, -5 * break_away)
        runs.append(simulate(params, well, 1000.0, 3.0, 3.0, 60.0, 5.0, motor_torque=torque[None]))
    assert np.max(np.abs(runs[0].omega_td - runs[1].omega_td)) > 0.1  # rad/s


# A batch of mixed depths (mixed sub-step counts), friction, targets and durations.
BATCH = {
    "lengths": np.array([2500.0, 4000.0, 3000.0, 3333.0]),
    "mu_s": np.array([0.8, 0.3, 0.5, 0.6]),
    "mu_k": np.array([0.3, 0.1, 0.3, 0.6]),
    "rpm": np.array([40.0, 80.0, 60.0, 50.0]),
    "duration": np.array([3.0, 2.0, 3.0, 1.55]),
}


@pytest.fixture(scope="module")
def batch():
    return simulate(StringParams(), wellB(), **BATCH)


@pytest.mark.parametrize("i", range(4))
def test_a_well_alone_equals_the_same_well_in_a_mixed_batch(batch, i):
    alone = simulate(StringParams(), wellB(), **{k: v[i] for k, v in BATCH.items()})
    n = alone.t.size
    assert n == steps_for(BATCH["duration"][i], 0.01)
    for name in ("omega_td", "tau_m", "omega_sp"):
        np.testing.assert_array_equal(getattr(batch, name)[i, :n], getattr(alone, name)[0])
        assert np.all(np.isnan(getattr(batch, name)[i, n:]))  # padding after its duration
    n_field = alone.t_field.size
    for name in ("omega", "tau"):
        np.testing.assert_array_equal(getattr(batch, name)[i, :n_field], getattr(alone, name)[0])
        assert np.all(np.isnan(getattr(batch, name)[i, n_field:]))
    np.testing.assert_array_equal(batch.x[i], alone.x[0])
    assert batch.n_sub[i] == alone.n_sub[0]


def test_batch_covers_several_substep_counts_and_pads_with_nan(batch):
    assert sorted(set(batch.n_sub.tolist())) == [8, 9, 10, 12]
    assert batch.t.size == 301 and batch.t_field.size == 31
    assert np.isnan(batch.tau_m[3, 156]) and np.isfinite(batch.tau_m[3, 155])
    assert batch.cell_updates == 1000 * sum(
        steps_for(d, 0.01) * n for d, n in zip(BATCH["duration"], batch.n_sub, strict=True)
    )


def test_chunking_does_not_change_the_bits(batch):
    progress = []
    chunked = simulate(StringParams(), wellB(), **BATCH, chunk_size=1, on_progress=progress.append)
    assert progress == [1, 1, 1, 1]
    for name in ("omega_td", "tau_m", "omega", "tau"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(batch, name))


def test_prescribed_torque_per_well_in_a_batch():
    t = np.arange(steps_for(2.0, 0.01)) * 0.01
    torque = np.stack([20e3 * np.minimum(t, 1.0), 30e3 * np.minimum(t, 1.0)])
    lengths = np.array([2500.0, 3500.0])
    both = simulate(StringParams(), wellB(), lengths, 0.5, 0.3, 60.0, 2.0, motor_torque=torque)
    np.testing.assert_array_equal(both.tau_m, torque)
    for i in range(2):
        alone = simulate(
            StringParams(), wellB(), lengths[i], 0.5, 0.3, 60.0, 2.0, motor_torque=torque[i]
        )
        np.testing.assert_array_equal(both.omega_td[i], alone.omega_td[0])


def test_fields_at_requested_depths_interpolate_the_node_values():
    full = simulate(StringParams(), wellB(), 3000.0, 0.5, 0.3, 60.0, 2.0)
    x = full.x[0]
    depths = np.array([[0.0, x[10], 0.5 * (x[10] + x[11]), 3000.0]])
    some = simulate(StringParams(), wellB(), 3000.0, 0.5, 0.3, 60.0, 2.0, depths=depths)
    np.testing.assert_array_equal(some.x, depths)
    for name in ("omega", "tau"):
        field, picked = getattr(full, name)[0], getattr(some, name)[0]
        scale = FLOAT32 * np.max(np.abs(field))
        np.testing.assert_array_equal(picked[:, [0, 1, 3]], field[:, [0, 10, -1]])
        np.testing.assert_allclose(
            picked[:, 2], 0.5 * (field[:, 10] + field[:, 11]), rtol=FLOAT32, atol=scale
        )
