"""Drawn surveys (drillpinn.sim.surveys): deterministic, inside their ranges, covering each L,
simulated per well exactly as one well at a time, and the friction they give checked against
the soft-string values (none in a vertical well, ρ g A r per metre in a horizontal one)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from drillpinn.errors import InputError
from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import NumericsParams, StringParams
from drillpinn.sim.simulate import simulate
from drillpinn.sim.surveys import check_ranges, draw_surveys, steepest_survey
from drillpinn.sim.well import WellProfile, wellB

RANGES = SimpleNamespace(
    kickoff_m=[200.0, 1200.0],
    build_deg_per_30m=[1.0, 4.0],
    final_inc_deg=[0.0, 75.0],
    second_p=0.3,
    drop_p=0.5,
    tangent_m=[200.0, 1000.0],
    second_change_deg=[10.0, 30.0],
)


def _ranges(**update) -> SimpleNamespace:
    return SimpleNamespace(**{**vars(RANGES), **update})


def _draw(seed: int, n: int, ranges=RANGES, lengths=None):
    lengths = np.full(n, 3500.0) if lengths is None else lengths
    return draw_surveys(np.random.default_rng(seed), n, ranges, lengths)


def test_same_seed_same_surveys_other_seed_others():
    a, b, c = _draw(7, 20), _draw(7, 20), _draw(8, 20)
    assert a == b
    assert sum(x != y for x, y in zip(a, c, strict=True)) >= 19


def test_drawn_shapes_respect_their_ranges_and_cover_l():
    n = 400
    lengths = np.random.default_rng(1).uniform(1500.0, 6000.0, n)
    surveys = _draw(3, n, lengths=lengths)
    seconds = 0
    for w, length in zip(surveys, lengths, strict=True):
        md, inc = np.asarray(w.md), np.asarray(w.inclination_deg)
        assert md[0] == 0 and inc[0] == 0 and md[-1] >= length
        assert np.all((inc >= 0) & (inc <= 90))
        assert RANGES.kickoff_m[0] <= md[1] <= RANGES.kickoff_m[1] and inc[1] == 0
        rate = np.abs(np.diff(inc)) / np.diff(md) * 30.0  # deg/30 m per segment
        ramps = rate[rate > 0]
        assert np.all((ramps >= 1.0 - 1e-9) & (ramps <= 4.0 + 1e-9)), ramps
        changes = np.flatnonzero(np.diff(inc) != 0)
        if changes.size:
            first = inc[changes[0] + 1]
            assert 0 < first <= 75.0
        assert changes.size <= 2
        seconds += changes.size == 2
    # second segments on ~30 % of the wells (binomial sd 2.3 points; a build to 0 deg has none)
    assert 0.2 < seconds / n < 0.36, seconds / n


def test_second_segments_drop_into_s_shapes_or_build_further():
    surveys = _draw(5, 300, _ranges(second_p=1.0, final_inc_deg=[40.0, 60.0]))
    drops = builds = 0
    for w in surveys:
        inc = np.asarray(w.inclination_deg)
        steps = np.diff(inc)[np.diff(inc) != 0]
        assert steps.size == 2 and steps[0] > 0
        assert 10.0 - 1e-9 <= abs(steps[1]) <= 30.0 + 1e-9
        drops += steps[1] < 0
        builds += steps[1] > 0
    assert 100 < drops < 200 and drops + builds == 300


def test_a_build_never_passes_horizontal():
    surveys = _draw(2, 200, _ranges(final_inc_deg=[80.0, 90.0], second_p=1.0, drop_p=0.0))
    top = [max(w.inclination_deg) for w in surveys]
    assert max(top) == 90.0 and min(top) >= 80.0


def test_the_steepest_shape_bounds_every_drawn_inclination():
    surveys = _draw(4, 200)
    steep = steepest_survey(RANGES, 3500.0)
    x = np.linspace(0.0, 3500.0, 701)
    bound = steep.inclination(x)
    assert all(np.all(w.inclination(x) <= bound + 1e-12) for w in surveys)
    assert max(steep.inclination_deg) == 90.0  # 75 + a second build of 30, capped at 90


@pytest.mark.parametrize(
    ("update", "match"),
    [
        ({"kickoff_m": [900.0, 100.0]}, r"kickoff_m = \[900, 100\] is not allowed"),
        ({"final_inc_deg": [0.0, 120.0]}, r"final_inc_deg = \[0, 120\].*within \[0, 90\]"),
        ({"build_deg_per_30m": [0.0, 2.0]}, r"build_deg_per_30m = \[0, 2\]"),
        ({"second_p": 1.5}, r"second_p = 1.5 is not a probability; allowed: 0 to 1"),
    ],
)
def test_a_bad_range_is_refused_in_one_line(update, match):
    with pytest.raises(InputError, match=match) as err:
        check_ranges(_ranges(**update))
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match=match):
        _draw(0, 3, _ranges(**update))


def test_lengths_must_be_one_per_well():
    with pytest.raises(InputError, match="needs 3 finite positive lengths"):
        draw_surveys(np.random.default_rng(0), 3, RANGES, np.array([3000.0, 2000.0]))


def _params(n_cells: int = 60, variant: str = "reference") -> StringParams:
    return StringParams.for_variant(variant, numerics=NumericsParams(n_cells=n_cells))


def test_a_list_of_one_profile_is_bit_identical_to_the_profile():
    params = _params()
    lengths = np.array([2600.0, 3100.0, 3900.0])
    one = simulate(params, wellB(), lengths, 0.5, 0.3, 60.0, 3.0)
    many = simulate(params, [wellB()] * 3, lengths, 0.5, 0.3, 60.0, 3.0)
    for name in ("omega_td", "tau_m", "omega_sp", "omega", "tau", "n_sub"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), err_msg=name)


def test_each_well_is_simulated_on_its_own_survey():
    params = _params()
    surveys = _draw(11, 3, lengths=np.array([2600.0, 3100.0, 3900.0]))
    lengths = np.array([2600.0, 3100.0, 3900.0])
    batch = simulate(params, surveys, lengths, 0.5, 0.3, 60.0, 3.0)
    for i, w in enumerate(surveys):
        alone = simulate(params, w, lengths[i], 0.5, 0.3, 60.0, 3.0)
        np.testing.assert_array_equal(batch.tau_m[i], alone.tau_m[0])
        np.testing.assert_array_equal(batch.omega[i], alone.omega[0])
    with pytest.raises(InputError, match="need one WellProfile or 3 of them"):
        simulate(params, surveys[:2], lengths, 0.5, 0.3, 60.0, 3.0)
    # well 0 (3901 m) on survey 2, drawn to reach 3900 m
    with pytest.raises(InputError, match=r"length 3901\.0 m is beyond the survey 'drawn_2'"):
        simulate(params, surveys[::-1], lengths[::-1] + 1.0, 0.5, 0.3, 60.0, 3.0)


VERTICAL = WellProfile("vertical", (0.0, 6000.0), (0.0, 0.0))
HORIZONTAL = WellProfile("horizontal", (0.0, 6000.0), (90.0, 90.0))


@pytest.mark.parametrize("variant", ["reference", "corrected"])
def test_horizontal_friction_per_unit_mu_is_rho_g_a_r_times_length(variant):
    # soft-string: normal force per metre ρ g A on a horizontal string, torque arm r_o
    params = _params(80, variant)
    g = build_grid(params, 3000.0, HORIZONTAL)
    m = params.material
    lp, lc = g.lp, g.lc
    expected = (
        m.gravity
        * m.density
        * (
            params.pipe.area * params.pipe.outer_radius * lp
            + params.bha.area * params.bha.outer_radius * lc
        )
    )
    np.testing.assert_allclose(np.sum(g.fs_unit * g.dx), expected, rtol=1e-12)
    assert np.all(build_grid(params, 3000.0, VERTICAL).fs_unit == 0)


def _damping_torque(g, omega: float) -> float:
    """k·ω·Σ Jρ Δx/κ [N m] of a string turning uniformly at ω, κ = ρc²/G per cell (see
    tests/evaluation/test_torque_drag.py); k = 2·damp (the source d·(α+β) = 2d·ω)."""
    kappa = g.density * g.wave_speed**2 / g.shear_modulus
    return float(2 * g.damp * omega * np.sum(g.j * g.density * g.dx / kappa))


def _friction_unit(g) -> float:
    """T₁ = Σ fs_unit Δx / κ [N m]: the steady friction torque per unit μk."""
    return float(np.sum(g.fs_unit * g.dx * g.shear_modulus / (g.density * g.wave_speed**2)))


def test_a_vertical_string_turns_against_damping_only():
    # no normal force, no Coulomb friction: μ changes nothing (the same μk/μs ratio keeps the
    # kernel's one μ-dependent scalar) and the steady torque is the damping's; on wellB the
    # difference is μk·T₁
    params = _params(200)
    omega = 2 * np.pi  # 60 rpm
    low = simulate(params, VERTICAL, 3000.0, 0.3, 0.2, 60.0, 30.0)
    high = simulate(params, VERTICAL, 3000.0, 0.6, 0.4, 60.0, 30.0)
    np.testing.assert_array_equal(low.tau_m, high.tau_m)
    late = low.t >= 20.0
    np.testing.assert_allclose(low.omega_td[0, late], omega, rtol=1e-3)
    damping = _damping_torque(build_grid(params, 3000.0, VERTICAL), omega)
    # 0.5 %: the upwind scheme's O(Δx) error in the damping term (as in test_torque_drag)
    np.testing.assert_allclose(np.mean(low.tau_m[0, late]), damping, rtol=5e-3)
    inclined = simulate(params, wellB(), 3000.0, 0.3, 0.2, 60.0, 30.0)
    friction = 0.2 * _friction_unit(build_grid(params, 3000.0, wellB()))
    excess = np.mean(inclined.tau_m[0, late]) - np.mean(low.tau_m[0, late])
    np.testing.assert_allclose(excess, friction, rtol=5e-3)
