"""Discretisation of one well: section properties, cell split, sub-steps, friction profile.

Expected numbers are those of `shared/reference/simulator-spec.md` (§2, §3, §5, §7), which were
read off the reference Matlab code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drillpinn.sim.grid import build_grid, interpolation_weights, round_half_away
from drillpinn.sim.params import ModelOptions, NumericsParams, StringParams
from drillpinn.sim.well import WellProfile, wellB


def test_matlab_round_sends_halves_away_from_zero():
    assert [round_half_away(v) for v in (0.5, 1.5, 2.5, 942.5, 942.49)] == [1, 2, 3, 943, 942]
    assert round(942.5) == 942  # the trap: Python rounds half to even


@pytest.mark.parametrize(
    ("length", "n_pipe", "n_collar", "n_sub", "cfl_pipe", "cfl_collar"),
    [
        (2500.0, 908, 92, 12, 0.929, 0.929),
        (3000.0, 923, 77, 10, 0.929, 0.933),
        (3500.0, 934, 66, 9, 0.885, 0.889),
        (4000.0, 943, 57, 8, 0.872, 0.864),  # 942.5 pipe cells, rounded up as Matlab does
    ],
)
def test_cell_split_and_substeps_match_the_reference_table(
    length, n_pipe, n_collar, n_sub, cfl_pipe, cfl_collar
):
    grid = build_grid(StringParams(), length, wellB())
    assert (grid.n_pipe, grid.n_collar, grid.n_sub) == (n_pipe, n_collar, n_sub)
    assert grid.dx_pipe == (length - 230.0) / n_pipe
    assert grid.dx_collar == 230.0 / n_collar
    assert grid.dt == 0.01 / n_sub
    assert grid.c_pipe * grid.dt / grid.dx_pipe == pytest.approx(cfl_pipe, abs=5e-4)
    assert grid.c_collar * grid.dt / grid.dx_collar == pytest.approx(cfl_collar, abs=5e-4)


def test_section_properties_match_the_reference_parameter_set():
    params = StringParams()
    grid = build_grid(params, 3000.0, wellB())
    rel = 1e-5  # the spec prints six significant digits
    assert params.j_pipe == pytest.approx(2.27694e-5, rel=rel)
    assert params.pipe.area == pytest.approx(4.97616e-3, rel=rel)
    assert params.bha.area == pytest.approx(0.0228662, rel=rel)
    assert params.bha.outer_radius == pytest.approx(0.0971289, rel=rel)
    assert params.j_collar == pytest.approx(4.70671e-4, rel=rel)  # with the extra π (quirk)
    assert params.bha.polar_moment(extra_pi=False) == pytest.approx(1.49819e-4, rel=rel)
    assert params.c_pipe == pytest.approx(2787.60, rel=rel)
    assert params.c_collar == params.c_pipe  # collar wave speed taken from the pipe (quirk)
    assert grid.impedance_ratio == pytest.approx(22.704, abs=5e-4)
    # Friction limit per metre at 60° for μs = 1.
    assert grid.fs_unit[: grid.n_pipe].max() == pytest.approx(24.314, rel=rel)
    assert grid.fs_unit[grid.n_pipe :].max() == pytest.approx(148.12, rel=rel)


def test_corrected_collar_has_its_own_wave_speed_and_no_extra_pi():
    params = StringParams.for_variant("corrected")
    grid = build_grid(params, 3000.0, wellB())
    assert params.c_collar == pytest.approx(math.sqrt(67e9 / 7850), rel=1e-14)
    assert params.j_collar == pytest.approx(1.49819e-4, rel=1e-5)
    # Impedance ratio of J G / c; 7.227 = Jc Gc / (Jp Gp) without the π, times c_p / c_c.
    assert grid.impedance_ratio == pytest.approx(7.227036 * 2787.5976 / 2921.4777, rel=1e-6)


@pytest.mark.parametrize(
    ("length", "mu_s", "kilo_newton_metre"),
    [(2500.0, 0.3, 19.53), (3000.0, 0.5, 38.63), (2500.0, 0.8, 52.08), (4000.0, 0.3, 30.47)],
)
def test_break_off_torque_matches_the_reference_analytics(length, mu_s, kilo_newton_metre):
    """MAIN.m integrates F_s with the trapezoid rule on the node grid (spec §4–5)."""
    grid = build_grid(StringParams(), length, wellB())
    torque = np.trapezoid(mu_s * grid.fs_unit, grid.x)
    assert torque / 1e3 == pytest.approx(kilo_newton_metre, abs=0.005)


@pytest.mark.parametrize(
    ("length", "rate"), [(2500.0, 0.0833), (3000.0, 0.100), (3500.0, 0.111), (4000.0, 0.125)]
)
def test_reference_damping_rate_is_two_kt_dt_and_depends_on_the_grid(length, rate):
    grid = build_grid(StringParams(), length, wellB())
    assert 2 * grid.damp == pytest.approx(2 * 50.0 * grid.dt, rel=1e-15)
    assert 2 * grid.damp == pytest.approx(rate, abs=5e-4)


def test_rate_damping_is_fixed_by_the_option():
    params = StringParams(options=ModelOptions(damping="rate", damping_rate=0.3))
    for length in (2500.0, 4000.0):
        assert build_grid(params, length, wellB()).damp == 0.15  # source (k/2)(α+β) = k ω


def test_node_grid_repeats_the_section_interface_and_ends_at_the_bit():
    grid = build_grid(StringParams(), 3000.0, wellB())
    assert grid.x[0] == 0.0 and grid.x[-1] == 3000.0
    assert grid.x[grid.n_pipe - 1] == grid.x[grid.n_pipe] == 2770.0
    assert np.all(np.diff(grid.x) >= 0)


def test_centres_grid_puts_nodes_mid_cell():
    params = StringParams(options=ModelOptions(profile_grid="centres"))
    grid = build_grid(params, 3000.0, wellB())
    assert grid.x[0] == pytest.approx(grid.dx_pipe / 2, rel=1e-15)
    assert grid.x[-1] == pytest.approx(3000.0 - grid.dx_collar / 2, rel=1e-15)
    assert np.all(np.diff(grid.x) > 0)


def test_friction_profile_follows_the_inclination():
    """F_s = g sinθ ρ A r_o: zero in the vertical section, constant on the 60° tangent."""
    grid = build_grid(StringParams(), 3000.0, wellB())
    vertical = grid.x <= 500.0
    tangent_pipe = (grid.x >= 1600.0) & (np.arange(grid.n_cells) < grid.n_pipe)
    assert np.all(grid.fs_unit[vertical] == 0.0)
    assert np.ptp(grid.fs_unit[tangent_pipe]) == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(grid.fs_unit[: grid.n_pipe]) >= -1e-12)


def test_interpolation_weights_reproduce_nodes_and_midpoints():
    nodes = np.array([0.0, 1.0, 2.0, 2.0, 4.0])  # x = 2 repeated, as at the pipe/collar interface
    index, weight = interpolation_weights(nodes, np.array([0.0, 0.5, 2.0, 3.0, 4.0]))
    values = np.array([10.0, 20.0, 30.0, 40.0, 60.0])  # jump at the repeated node
    interpolated = (1 - weight) * values[index] + weight * values[np.minimum(index + 1, 4)]
    np.testing.assert_allclose(interpolated, [10.0, 15.0, 40.0, 50.0, 60.0], rtol=1e-15)


def test_interpolation_outside_the_string_raises():
    with pytest.raises(ValueError, match="outside the string"):
        interpolation_weights(np.array([0.0, 1.0, 2.0]), np.array([2.5]))


def test_each_section_needs_two_cells():
    params = StringParams(numerics=NumericsParams(n_cells=10))
    with pytest.raises(ValueError, match=r"n_cells 10 leaves 9 pipe and 1 collar"):
        build_grid(params, 4000.0, WellProfile("deep", (0.0, 4000.0), (60.0, 60.0)))
