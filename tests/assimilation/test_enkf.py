"""The ensemble Kalman filter: the analysis against the Kalman filter on a linear Gaussian case,
convergence toward known friction on simulated windows (from rest and mid-operation), seeding,
the hybrid's prior, refusals. Truth and filter share a 100-cell grid (a twin experiment)."""

from __future__ import annotations

import numpy as np
import pytest

from drillpinn.assimilation import EnKFSettings, MuPrior, assimilate
from drillpinn.assimilation.enkf import analyse, to_physical, to_transformed
from drillpinn.config import SimulateConfig
from drillpinn.errors import InputError
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import wellB

MU_S, MU_K, LENGTH = 0.5, 0.3, 3000.0
# the prior is 30 % low on both coefficients (μk/μs = 0.6 is right)
OFF_PRIOR = {"prior_mu_s": 0.35, "prior_ratio": 0.6}
DEPTHS = np.linspace(0.0, 1.0, 6)[None, :] * LENGTH


@pytest.fixture(scope="module")
def sim_cfg(shrunk_params) -> SimulateConfig:
    """The shrunk params.yaml's simulate section: 100 cells, wellB, ω_c = 1.5 rad/s."""
    cfg = shrunk_params.simulate
    assert cfg.n_cells == 100 and cfg.omega_c == 1.5
    return cfg


@pytest.fixture(scope="module")
def record(sim_cfg) -> dict:
    """60 s at 60 rpm from rest, PI-controlled; surface at 20 Hz, fields every 0.5 s."""
    res = simulate(
        sim_cfg.string_params(), wellB(), LENGTH, MU_S, MU_K, 60.0, 60.0,
        t_field=np.arange(0, 60.01, 0.5), depths=DEPTHS,
    )  # fmt: skip
    surface = np.stack([res.omega_td[:, ::5], res.tau_m[:, ::5]], axis=-1)
    return {"surface": surface, "t": res.t[::5], "omega": res.omega, "t_field": res.t_field}


def _window(record, start: float, stop: float):
    keep = (record["t"] >= start - 1e-9) & (record["t"] <= stop + 1e-9)
    return record["surface"][:, keep], record["t"][keep]


def test_analysis_is_the_kalman_update_on_a_linear_gaussian_case():
    rng = np.random.default_rng(1)
    n_m, mean, cov = 2000, np.array([1.0, -2.0, 0.5]), np.diag([1.0, 0.5, 2.0])
    z = rng.multivariate_normal(mean, cov, n_m)[None]
    h = np.array([[1.0, 1.0, 0.0]])
    d, r = np.array([[0.3]]), 0.4
    z_a = analyse(z, z @ h.T, d, r, 1.0, rng)[0]
    gain = cov @ h.T / (h @ cov @ h.T + r**2)
    expected_mean = mean + (gain @ (d[0] - h @ mean)).ravel()
    expected_cov = (np.eye(3) - gain @ h) @ cov
    np.testing.assert_allclose(z_a.mean(0), expected_mean, atol=0.1)
    np.testing.assert_allclose(np.cov(z_a.T), expected_cov, atol=0.15)


def test_transforms_round_trip_and_keep_mu_k_below_mu_s():
    mu = np.array([[0.06, 0.2], [0.72, 0.8]])
    np.testing.assert_allclose(to_physical(to_transformed(mu)), mu)
    theta = np.random.default_rng(0).normal(0, 3, (1000, 2))
    phys = to_physical(theta)
    assert np.all(phys[:, 0] > 0) and np.all(phys[:, 0] < phys[:, 1])


@pytest.mark.parametrize("formulation", ["speed_input", "torque_input"])
def test_converges_from_a_prior_30_percent_low_on_a_window_from_rest(record, sim_cfg, formulation):
    """After 20 s μk is within 10 % of the truth (started 30 % low) in both formulations, and μs
    within 15 % in the torque-input one. The speed-input one (the default, the more robust on
    100-s validation windows, docs/assimilation.md) ends 30–40 % low on μs on this 100-cell
    twin (0.32 for 0.5 with seed 0; μk/μs near 1): imposing the 20-Hz speed at the top makes
    the top a speed source, which reflects the break-away waves differently from the rig's
    inertia. The test states that bias instead of hiding it."""
    surface, t = _window(record, 0.0, 20.0)
    settings = EnKFSettings(n_members=24, formulation=formulation, **OFF_PRIOR)
    res = assimilate(surface, t, [LENGTH], sim_cfg, settings, seed=0)
    assert abs(res.mu[0, 0] / MU_K - 1) < 0.10
    if formulation == "torque_input":
        assert abs(res.mu[0, 1] / MU_S - 1) < 0.15
    else:
        assert 0.25 < res.mu[0, 1] < 0.45
    assert res.mu_history.shape == (1, 40, 2)
    assert np.all(res.mu_std > 0)


def test_converges_on_a_window_that_does_not_start_from_rest(record, sim_cfg):
    """The last 30 s of the record: the string turns and is twisted at the window's start.
    After 30 s μk is within 10 % of the truth (measured: 4 % low), μs within 25 % (15 % low),
    and the field ω at six depths (ensemble mean every 0.5 s) has a relative L2 error below
    0.15 (0.062)."""
    surface, t = _window(record, 30.0, 60.0)
    assert surface[0, 0, 0] > 1.0 and surface[0, 0, 1] > 1e4  # turning, under load
    t_label = np.arange(0, 30.01, 0.5)
    res = assimilate(
        surface, t, [LENGTH], sim_cfg, EnKFSettings(n_members=24, **OFF_PRIOR), seed=0,
        t_label=t_label, x_label=DEPTHS,
    )  # fmt: skip
    assert abs(res.mu[0, 0] / MU_K - 1) < 0.10
    assert abs(res.mu[0, 1] / MU_S - 1) < 0.25
    truth = record["omega"][:, record["t_field"] >= 30.0 - 1e-9]
    assert res.omega.shape == truth.shape == (1, t_label.size, 6)
    rel = np.linalg.norm(res.omega - truth) / np.linalg.norm(truth)
    assert rel < 0.15


def test_same_seed_same_numbers_other_seed_other_numbers(record, sim_cfg):
    surface, t = _window(record, 10.0, 13.0)
    settings = EnKFSettings(n_members=8)
    done = []
    a = assimilate(surface, t, [LENGTH], sim_cfg, settings, seed=3, on_progress=done.append)
    b = assimilate(surface, t, [LENGTH], sim_cfg, settings, seed=3)
    np.testing.assert_allclose(done, np.arange(1, 7) / 6)
    c = assimilate(surface, t, [LENGTH], sim_cfg, settings, seed=4)
    np.testing.assert_array_equal(a.mu_history, b.mu_history)
    assert not np.array_equal(a.mu_history, c.mu_history)


def test_a_prior_at_the_truth_with_a_small_spread_stays_there(record, sim_cfg):
    """The hybrid's start: a network's μ and its spread replace the settings' prior."""
    surface, t = _window(record, 30.0, 35.0)
    prior = MuPrior(mean=np.array([[MU_K, MU_S]]), std=np.array([[0.01, 0.02]]))
    res = assimilate(surface, t, [LENGTH], sim_cfg, EnKFSettings(n_members=16), 0, prior=prior)
    np.testing.assert_allclose(res.mu[0], [MU_K, MU_S], rtol=0.1)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"surface": np.zeros((1, 10))}, r"surface must be \(well, time, 2\)"),
        ({"surface": np.full((1, 10, 2), np.nan)}, "non-finite"),
        ({"lengths": [3000.0, 3000.0]}, "1 wells but lengths 2"),
        ({"t": np.arange(10) * 0.033}, "evenly spaced by a multiple of 0.01 s"),
        ({"settings": EnKFSettings(update_s=0.12)}, "multiple of the surface interval"),
        ({"t_label": [0.2, 5.0]}, "t_label must be multiples of 0.01 s within the window"),
        ({"prior": MuPrior(np.array([[0.5, 0.4]]), np.ones((1, 2)))}, "0 < mu_k < mu_s"),
    ],
)
def test_bad_inputs_are_refused_in_one_line(sim_cfg, change, message):
    args = {
        "surface": np.ones((1, 10, 2)),
        "t": np.arange(10) * 0.05,
        "lengths": [3000.0],
        "settings": EnKFSettings(n_members=4),
        "t_label": None,
        "prior": None,
    } | change
    with pytest.raises(InputError, match=message) as info:
        assimilate(
            args["surface"], args["t"], args["lengths"], sim_cfg, args["settings"], 0,
            t_label=args["t_label"], prior=args["prior"],
        )  # fmt: skip
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_members": 1}, "at least 2"),
        ({"inflation": 0.9}, "must be >= 1"),
        ({"formulation": "kalman"}, "allowed: speed_input, torque_input"),
        ({"obs_std": 0.0}, "obs_std is 0.0; must be > 0"),
        ({"prior_ratio": 1.0}, r"must lie in \(0, 1\)"),
        ({"param_jitter": float("nan")}, "must be finite"),
    ],
)
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        EnKFSettings(**kwargs)


@pytest.fixture(scope="module")
def turning_record(sim_cfg) -> dict:
    """40 s at 150 rpm from rest with μk/μs = 0.9: past the start-up the bit never sticks."""
    res = simulate(
        sim_cfg.string_params(), wellB(), LENGTH, 0.4, 0.36, 150.0, 40.0,
        t_field=np.arange(0, 40.01, 0.5), depths=DEPTHS,
    )  # fmt: skip
    surface = np.stack([res.omega_td[:, ::5], res.tau_m[:, ::5]], axis=-1)
    bit = res.omega[0, res.t_field >= 20.0 - 1e-9, -1]
    assert bit.min() > 2 * sim_cfg.omega_c  # turning throughout the window below
    return {"surface": surface, "t": res.t[::5]}


@pytest.mark.parametrize("localise", [True, False])
def test_mu_s_is_held_where_no_member_sticks(turning_record, sim_cfg, localise):
    """On a window where the string turns throughout, μs does not act on the observations:
    localised, every analysis keeps it (the ensemble mean of μs never moves once no member
    sticks) while μk is still estimated; without localisation it follows the sampled (noise)
    correlations."""
    surface, t = _window(turning_record, 20.0, 40.0)
    settings = EnKFSettings(n_members=16, localise_mu_s=localise, prior_mu_s=0.5)
    res = assimilate(surface, t, [LENGTH], sim_cfg, settings, seed=0)
    late = res.mu_history[0, res.t_update >= 10.0]  # (update, 2) once the start has settled
    mu_s_moves = float(np.ptp(late[:, 1]))
    if localise:
        assert mu_s_moves == 0.0
        assert abs(res.mu[0, 0] / 0.36 - 1) < 0.15
    else:
        assert mu_s_moves > 1e-4
