"""StringProfile restates the simulator's grid coefficients exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from drillpinn.errors import InputError
from drillpinn.physics import StringProfile
from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import wellB


def test_friction_profile_equals_grid_on_nodes(params, profile):
    grid = build_grid(params, 3000.0, wellB())
    x = torch.as_tensor(grid.x)[None]
    fs = profile.select([0]).at(x).fs_unit[0].numpy()
    # The node grid repeats x = Lp; a depth there reads the collar node (as the simulator's
    # interpolation_weights does), so only the last pipe node differs.
    last_pipe = grid.n_pipe - 1
    np.testing.assert_array_equal(np.delete(fs, last_pipe), np.delete(grid.fs_unit, last_pipe))
    assert fs[last_pipe] == grid.fs_unit[grid.n_pipe]


def test_friction_interpolates_linearly_between_nodes(profile):
    nodes, fs = profile.nodes, profile.fs_unit
    mid = 0.5 * (nodes[:, 600:601] + nodes[:, 601:602])
    got = profile.at(mid).fs_unit
    expected = 0.5 * (fs[:, 600:601] + fs[:, 601:602])
    np.testing.assert_allclose(got.numpy(), expected.numpy(), rtol=1e-14)


def test_sections_are_piecewise_constant(params, profile):
    lp = profile.lp[:, None]
    x = torch.cat([lp - 1e-6, lp, lp + 1.0, profile.length[:, None]], dim=1)
    coef = profile.at(x)
    assert torch.all(coef.j[:, 0] == params.j_pipe)
    assert torch.all(coef.j[:, 1:] == params.j_collar)
    assert torch.all(coef.shear_modulus[:, 0] == params.material.shear_modulus_pipe)
    assert torch.all(coef.shear_modulus[:, 1:] == params.material.shear_modulus_collar)
    assert torch.all(coef.density == params.material.density)


def test_kappa_reference_and_corrected():
    ref = StringProfile.from_params(StringParams(), 3000.0, wellB())
    fixed = StringProfile.from_params(StringParams.for_variant("corrected"), 3000.0, wellB())
    # Reference collar uses c_pipe: κ = ρ c_p²/G_c = G_p/G_c.
    assert ref.kappa_collar.item() == pytest.approx(61 / 67, rel=1e-14)
    assert ref.kappa_pipe.item() == pytest.approx(1.0, rel=1e-14)
    assert fixed.kappa_collar.item() == pytest.approx(1.0, rel=1e-14)


def test_damping_rate_matches_scheme(params):
    ref = StringProfile.from_params(params, [2500.0, 3000.0, 4000.0], wellB())
    # Reference k_eff = 2 k_t Δt_inner (spec §7 item 1): 0.0833, 0.100, 0.125 1/s.
    expected = [2 * 50 * 0.01 / n for n in (12, 10, 8)]
    np.testing.assert_allclose(ref.k_damp.numpy(), expected, rtol=1e-14)
    rate = StringProfile.from_params(StringParams.for_variant("corrected"), 3000.0, wellB())
    assert rate.k_damp.item() == pytest.approx(0.1, rel=1e-14)


def test_breakaway_torque_matches_spec(profile):
    # simulator-spec §5: τ̄(0) = 38.63 kN m at L = 3000 m, μs = 0.5.
    assert profile.breakaway_torque(0.5)[0].item() == pytest.approx(38.63e3, rel=1e-3)


def test_batch_select_and_cast(params, profile):
    assert len(profile) == 2
    one = profile.select([1])
    assert one.length.item() == 2500.0 and one.nodes.shape == (1, params.numerics.n_cells)
    f32 = profile.to(dtype=torch.float32)
    assert f32.fs_unit.dtype == torch.float32 and f32.top_inertia.dtype == torch.float32
    assert profile.top_inertia[0].item() == params.top_drive.inertia
    assert profile.omega_c[0].item() == params.omega_c
    assert math.isclose(profile.lp[1].item(), 2500.0 - params.bha.length)


def test_depth_outside_string_raises(profile):
    with pytest.raises(ValueError, match="outside"):
        profile.at(profile.length[:, None] * 1.01)


def test_grids_of_different_size_raise():
    small = StringParams(numerics=StringParams().numerics.__class__(n_cells=100))
    grids = [build_grid(StringParams(), 3000.0, wellB()), build_grid(small, 3000.0, wellB())]
    with pytest.raises(ValueError, match="same number of nodes"):
        StringProfile.from_grids(StringParams(), grids)


def test_one_profile_per_well_is_each_well_on_its_own():
    from drillpinn.sim.params import StringParams
    from drillpinn.sim.well import WellProfile, wellB

    params = StringParams.for_variant("reference")
    flat = WellProfile("flat", (0.0, 5000.0), (30.0, 30.0))
    both = StringProfile.from_params(params, [3000.0, 4000.0], [flat, wellB()])
    for i, (length, well) in enumerate(((3000.0, flat), (4000.0, wellB()))):
        alone = StringProfile.from_params(params, [length], well)
        torch.testing.assert_close(both.fs_unit[i], alone.fs_unit[0], rtol=0, atol=0)
    assert not torch.equal(
        both.fs_unit[0], StringProfile.from_params(params, [3000.0], wellB()).fs_unit[0]
    )
    with pytest.raises(InputError, match="need one WellProfile or 2 of them"):
        StringProfile.from_params(params, [3000.0, 4000.0], [flat])
