"""The torque-and-drag baseline against the simulator's own torque balance.

At steady rotation the surface torque is the friction plus the viscous damping of the string,
τ = μ·T₁ + k·ω·Σ Jρ Δx/κ (both terms scaled by 1/κ, see `torque_drag`'s docstring). The steady
cases run the dataset's `reference` variant on 100–200-cell grids, where the reference damping
rate 2·k_t·Δt_inner is large (0.25–1 /s), so the damping term is quantified, not neglected.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from drillpinn.data.dataset import generate
from drillpinn.evaluation.torque_drag import (
    TorqueDragBaseline,
    peak_torque,
    raw_estimates,
    rotating_torque,
    unit_friction_torque,
)
from drillpinn.physics.profile import StringProfile
from drillpinn.sim.grid import build_grid
from drillpinn.sim.params import NumericsParams, StringParams
from drillpinn.sim.simulate import SimulationResult, simulate
from drillpinn.sim.well import resolve_well, wellB


def _surface(res: SimulationResult) -> np.ndarray:
    return np.stack([res.omega_td, res.tau_m], axis=-1)  # (well, time, 2) as in the dataset


def _damping_torque(profile: StringProfile, omega: np.ndarray) -> np.ndarray:
    """k·ω·Σ Jρ Δx/κ [N m] of a string turning uniformly at ω (well,) [rad/s]."""
    jrho_pipe = (profile.j_pipe * profile.density * profile.lp / profile.kappa_pipe).numpy()
    lc = (profile.length - profile.lp).numpy()
    jrho_collar = (profile.j_collar * profile.density / profile.kappa_collar).numpy() * lc
    return profile.k_damp.numpy() * omega * (jrho_pipe + jrho_collar)


def _setup(n_cells: int, lengths, mu_s, mu_k, rpm, duration: float):
    params = StringParams(numerics=NumericsParams(n_cells=n_cells))
    res = simulate(params, wellB(), np.asarray(lengths, float), mu_s, mu_k, rpm, duration)
    profile = StringProfile.from_params(params, lengths, wellB())
    return res, unit_friction_torque(profile), profile


@pytest.mark.parametrize("variant", ["reference", "corrected"])
def test_unit_torque_is_the_cell_sum_of_the_simulator_grid(variant):
    # Both node layouts: the reference repeats x = Lp, the corrected one uses cell centres.
    params = StringParams.for_variant(variant, numerics=NumericsParams(n_cells=40))
    lengths = [1500.0, 2500.0, 4000.0]
    grids = [build_grid(params, length, wellB()) for length in lengths]
    expected = [
        np.sum(g.fs_unit * g.dx * g.shear_modulus / (g.density * g.wave_speed**2)) for g in grids
    ]
    unit = unit_friction_torque(StringProfile.from_params(params, lengths, wellB()))
    np.testing.assert_allclose(unit, expected, rtol=1e-12)


def test_steady_rotation_torque_is_kinetic_friction_plus_damping():
    # μk = μs (no velocity weakening) leaves no stick-slip: the string settles to one speed.
    mu_k = np.array([0.3, 0.3])
    rpm = np.array([60.0, 120.0])
    res, unit, profile = _setup(200, [1500.0, 3000.0], 0.3, mu_k, rpm, 40.0)
    damping = _damping_torque(profile, rpm * 2 * np.pi / 60)
    torque = rotating_torque(_surface(res), res.t, startup_s=20.0, omega_c=1.5)
    # 0.5 %: the upwind scheme's O(Δx) error in the damping term (measured 0.02–0.2 %); the
    # collar's 1/κ alone is 5–8 % of T₁, so dropping it, or the damping, fails this.
    np.testing.assert_allclose(torque, mu_k * unit + damping, rtol=5e-3)
    raw = raw_estimates(_surface(res), res.t, unit, startup_s=20.0)
    # Before calibration μk_raw is off by exactly the damping, 0.046 and 0.11 here (0.011 on
    # the dataset's 1000-cell grid at 60 rpm), and by nothing else beyond 0.003.
    np.testing.assert_allclose(raw[:, 0] - mu_k, damping / unit, atol=3e-3)


def test_static_regime_torque_is_static_friction_and_peak_overshoots_it():
    # 9 rpm = 0.94 rad/s < ω_c: every cell is in the static branch, which slides at the limit
    # F_s; μk never enters, and the torque that turns the string is the break-away torque.
    res, unit, profile = _setup(100, [1500.0, 1500.0], 0.3, np.array([0.2, 0.3]), 9.0, 40.0)
    static = 0.3 * unit + _damping_torque(profile, np.full(2, 9.0 * 2 * np.pi / 60))
    settled = res.t >= 20.0
    np.testing.assert_allclose(res.tau_m[:, settled].mean(axis=1), static, rtol=5e-3)
    np.testing.assert_array_equal(res.tau_m[0], res.tau_m[1])
    # The peak overshoots the break-away torque: the PI integrator winds up while the string is
    # still at rest (measured +5.1 % of μs·T₁). Bias is upward and below 8 %.
    overshoot = (peak_torque(_surface(res)) - static) / (0.3 * unit)
    assert np.all(overshoot > 0) and np.all(overshoot < 0.08)
    with pytest.raises(ValueError, match=r"well 0 has no sample with t >= 20\.0 s"):
        rotating_torque(_surface(res), res.t, startup_s=20.0, omega_c=1.5)


def test_stick_slip_peak_mixes_kinetic_friction_into_mu_s():
    # The dataset's operating point (1000 cells, 60 rpm): the bit sticks, and the peak comes
    # when the lower string breaks free while the upper one slides at μk. Small μk/μs reads μs
    # low, μk/μs near 1 reads it high: the bias depends on μk/μs, a line cannot remove it all.
    mu_s, mu_k = np.array([0.7, 0.68]), np.array([0.21, 0.61])
    res, unit, _ = _setup(1000, [3000.0, 3000.0], mu_s, mu_k, 60.0, 40.0)
    raw = raw_estimates(_surface(res), res.t, unit, startup_s=20.0)
    assert mu_k[0] < raw[0, 1] < 0.9 * mu_s[0]
    assert raw[1, 1] > mu_s[1]


def test_calibration_recovers_a_linear_map_and_refuses_bad_input():
    rng = np.random.default_rng(0)
    raw = rng.uniform(0.1, 0.9, (6, 2))
    slope, intercept = np.array([0.97, 1.09]), np.array([-0.03, -0.08])
    model = TorqueDragBaseline.fit(raw, raw * slope + intercept)
    np.testing.assert_allclose(model.slope, slope, rtol=1e-12)
    np.testing.assert_allclose(model.intercept, intercept, rtol=1e-12)
    np.testing.assert_allclose(model.predict(raw[:2]), raw[:2] * slope + intercept, rtol=1e-12)
    assert TorqueDragBaseline.from_dict(json.loads(json.dumps(model.to_dict()))) == model
    with pytest.raises(ValueError, match="at least 2 wells, got 1"):
        TorqueDragBaseline.fit(raw[:1], raw[:1])
    same = raw.copy()
    same[:, 1] = 0.4
    with pytest.raises(ValueError, match=r"raw mu_s is the same in every well \(0.4\)"):
        TorqueDragBaseline.fit(same, raw)
    with pytest.raises(ValueError, match=r"must both be \(well, 2\)"):
        TorqueDragBaseline.fit(raw, raw[:, :1])


def test_calibrated_estimates_on_simulated_wells(paper_sim):
    # The paper scenario at its own 1000-cell grid, 60 s (two or more stick-slip cycles after
    # start-up); training and test wells in two datasets, as the evaluate stage has them.
    cfg = paper_sim.model_copy(
        update={
            "duration": 60.0,
            "n_cells": 1000,
            "label_depths": 2,
            "label_dt": 1.0,
        }
    )
    train = generate(cfg.model_copy(update={"n_wells": 8, "seed": 1}))
    test = generate(cfg.model_copy(update={"n_wells": 4, "seed": 2}))
    model = TorqueDragBaseline.from_dataset(train, range(8), cfg)
    mu = test.manifest[["mu_k", "mu_s"]].to_numpy()
    rel = np.mean(np.abs(model.estimate(test, range(4), cfg) - mu) / mu, axis=0)
    unit = unit_friction_torque(
        StringProfile.from_params(
            cfg.string_params(), test.manifest["length_m"], resolve_well(cfg.well)
        )
    )
    raw = raw_estimates(test.surface, test.t_surface, unit)
    rel_raw = np.mean(np.abs(raw - mu) / mu, axis=0)
    # Measured 3.3 % and 10.9 % (raw: 15 % and 13 %); 1000 wells give about 2.6 % and 10 %.
    # μk's calibration removes the damping/stick-slip offset; μs's mostly cannot (see above).
    assert rel[0] < 0.05 and rel[1] < 0.15, rel
    assert rel[0] < 0.5 * rel_raw[0], (rel, rel_raw)


def test_each_well_is_read_on_its_own_survey(shrunk_params):
    # drawn surveys: T₁ of each well from its own survey, not from simulate.well
    from drillpinn.evaluation.torque_drag import STARTUP_S, dataset_raw_estimates

    cfg = shrunk_params.simulate
    assert cfg.survey.mode == "drawn"  # the default
    ds = generate(cfg)
    all_lengths = ds.manifest["length_m"].to_numpy()
    ids = [int(i) for i in np.flatnonzero(all_lengths <= wellB().max_depth)[:3]]
    assert len(ids) >= 2  # wells wellB also reaches, to compare with
    lengths = all_lengths[ids]
    params = cfg.string_params()
    surface, t = np.asarray(ds.surface[ids]), np.asarray(ds.t_surface)
    startup = min(STARTUP_S, 0.5 * float(t[-1]))

    def raw(wells):
        unit = unit_friction_torque(StringProfile.from_params(params, lengths, wells))
        return raw_estimates(surface, t, unit, startup_s=startup, omega_c=cfg.omega_c)

    got = dataset_raw_estimates(ds, ids, cfg)
    np.testing.assert_allclose(got, raw([ds.surveys[i] for i in ids]), rtol=1e-12)
    assert not np.allclose(got, raw([wellB()] * len(ids)), rtol=1e-3)
