"""Model variants: `reference` keeps every quirk of the Matlab code, `corrected` fixes each one
behind its own switch (simulator-spec §7–8), and every switch on its own changes the result."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import VARIANTS, ModelOptions, NumericsParams, StringParams
from drillpinn.sim.scheme import SchemeState, inner_step
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import WellProfile, wellB

QUIRKS = {
    "damping": "rate",
    "collar_wave_speed": "collar",
    "jc_extra_pi": False,
    "kinetic_friction": "clipped",
    "profile_grid": "centres",
}


def test_reference_variant_is_the_default():
    assert ModelOptions.for_variant("reference") == ModelOptions()
    assert StringParams.for_variant("reference") == StringParams()


def test_corrected_variant_flips_every_quirk():
    reference, corrected = ModelOptions(), ModelOptions.for_variant("corrected")
    for name, value in QUIRKS.items():
        assert getattr(corrected, name) == value != getattr(reference, name), name
    quirk_fields = {f.name for f in dataclasses.fields(ModelOptions)} - {"damping_rate"}
    assert quirk_fields == set(QUIRKS)  # a new switch needs a line in QUIRKS


def test_string_params_for_variant_keeps_overrides():
    params = StringParams.for_variant("corrected", omega_c=1.0)
    assert params.omega_c == 1.0 and params.options == ModelOptions.for_variant("corrected")


@pytest.mark.parametrize("variant", ["Corrected", "paper", ""])
def test_unknown_variant_raises_naming_it(variant):
    with pytest.raises(ValueError, match=f"unknown variant '{variant}'; allowed: reference"):
        ModelOptions.for_variant(variant)
    with pytest.raises(ValueError, match=f"unknown variant '{variant}'"):
        StringParams.for_variant(variant)
    assert variant not in VARIANTS


@pytest.fixture(scope="module")
def reference_run():
    # L = 2500 m: 12 sub-steps, so the reference damping rate 2 k_t Δt = 0.083/s differs from
    # the `rate` default 0.1/s (at L = 3000 m they coincide to the last bit).
    return simulate(StringParams(), wellB(), 2500.0, 0.8, 0.3, 60.0, 10.0)


@pytest.mark.parametrize("name", [n for n in QUIRKS if n != "kinetic_friction"])
def test_each_switch_alone_changes_the_result(reference_run, name):
    options = dataclasses.replace(ModelOptions(), **{name: QUIRKS[name]})
    run = simulate(StringParams(options=options), wellB(), 2500.0, 0.8, 0.3, 60.0, 10.0)
    change = np.max(np.abs(run.tau_m - reference_run.tau_m)) / np.max(reference_run.tau_m)
    assert change > 1e-4  # far above round-off (1e-14)


def test_kinetic_friction_switch_changes_a_cell_that_stops_within_one_step():
    """Reference: sign(ω)·F_k, which overshoots through zero; paper eq. 22 clips to the
    friction that stops the cell. (In closed-loop runs cells enter the static branch before
    they can overshoot, so this switch is tested on one step; tests/sim/test_kernel.py also
    compares both laws between scheme and kernel in an open-loop case where it matters.)"""
    slant = WellProfile("slant", (0.0, 4000.0), (60.0, 60.0))
    omega = {}
    for law in ("unclipped", "clipped"):
        options = ModelOptions(kinetic_friction=law, damping="rate", damping_rate=0.0)
        params = StringParams(numerics=NumericsParams(n_cells=20), options=options)
        grid = build_grid(params, 1000.0, slant)
        state = SchemeState(np.full(20, 1.6), np.full(20, 1.6), 1.6)  # |ω| ≥ ω_c: kinetic
        fs = 5.0 * grid.fs_unit
        kick = fs * grid.dt / (grid.j * grid.density)  # speed that F_k removes in one step
        assert np.all(kick > 1.6)
        inner_step(state, 0.0, grid, fs, 1.0, params)
        omega[law] = state.omega()
    # A uniform state is not advected (the ghosts copy it), so only friction acts.
    np.testing.assert_allclose(omega["unclipped"], 1.6 - kick, rtol=1e-14)  # through zero
    np.testing.assert_allclose(omega["clipped"], 0.0, rtol=0, atol=1e-12)
