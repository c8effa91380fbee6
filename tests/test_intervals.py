"""Split-conformal μ intervals (drillpinn.intervals): coverage on exchangeable data, the
finite-sample ranks, the regime rule, the file and its refusals, the Wilson interval."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drillpinn import intervals as iv
from drillpinn.errors import InputError

SHA = "ab" * 32


def _draw(rng, n: int, scale_turns: float = 0.2, scale_sticks: float = 0.05):
    """n wells alternating between the regimes, log-normal errors of the regime's scale on μs
    (a quarter of it on μk) and a bias of +2 % on μs."""
    regimes = np.array(["turns", "sticks"] * (n // 2))
    scale = np.where(regimes == "turns", scale_turns, scale_sticks)
    mu_true = rng.uniform(0.1, 0.8, (n, 2))
    log_err = rng.normal(size=(n, 2)) * np.stack([scale / 4, scale], axis=1) + [0.0, 0.02]
    return mu_true * np.exp(log_err), mu_true, regimes


@pytest.mark.parametrize("level", iv.LEVELS)
def test_coverage_is_the_level_on_new_wells_of_the_same_kind(level):
    """The conformal guarantee: averaged over calibration sets, per regime and coefficient,
    1 − α ≤ P(covered) ≤ 1 − α + 2/(n + 1) (n = 250 wells per regime). 100 calibration sets,
    each scored on 4000 new wells: the mean rate lies in that band to within 0.012 (about 4
    Monte Carlo standard errors); a single set's rate scatters by ≈ sqrt(p(1 − p)/n)."""
    rng = np.random.default_rng(1)
    rates = []
    for _ in range(100):
        cal = iv.Calibration.fit(*_draw(rng, 500), SHA, "synthetic")
        mu_hat, mu_true, regimes = _draw(rng, 4000)
        bounds = cal.interval(mu_hat, regimes, level)
        assert np.all(bounds[..., 0] < bounds[..., 1])
        inside = (bounds[..., 0] <= mu_true) & (mu_true <= bounds[..., 1])  # (well, 2)
        rates.append([inside[regimes == name].mean(axis=0) for name in iv.REGIMES])
    mean = np.mean(rates, axis=0)  # (regime, coefficient)
    assert np.all(mean > level - 0.012), mean
    assert np.all(mean < level + 2 / 251 + 0.012), mean


def test_the_regimes_get_their_own_widths():
    rng = np.random.default_rng(2)
    cal = iv.Calibration.fit(*_draw(rng, 400), SHA, "synthetic")
    width = {n: np.diff(cal.bounds[n]["0.9"], axis=1)[:, 0] for n in iv.REGIMES}
    # μs: the true log-errors' 90 % widths are 2 · 1.645 · 0.2 = 0.66 and 0.16
    assert width["turns"][1] == pytest.approx(0.66, rel=0.2)
    assert width["sticks"][1] == pytest.approx(0.16, rel=0.2)
    assert width["turns"][0] == pytest.approx(0.66 / 4, rel=0.2)
    # the bias moves the μs interval: centred on log(μ/μ̂) = −0.02
    centre = np.mean(cal.bounds["sticks"]["0.9"][1])
    assert centre == pytest.approx(-0.02, abs=0.012)


def test_the_ranks_are_the_finite_sample_ones():
    r = np.arange(1.0, 20.0)[:, None].repeat(2, axis=1) / 100  # n = 19 residuals 0.01 … 0.19
    cal = iv.Calibration.fit(np.ones((19, 2)), np.exp(r), np.array(["turns"] * 19), SHA, "s")
    # 90 %: k_lo = ⌊20 · 0.05⌋ = 1, k_hi = ⌈20 · 0.95⌉ = 19: the extremes
    assert cal.bounds["turns"]["0.9"][1] == pytest.approx([0.01, 0.19])
    # 50 %: k_lo = ⌊20 · 0.25⌋ = 5, k_hi = ⌈20 · 0.75⌉ = 15
    assert cal.bounds["turns"]["0.5"][0] == pytest.approx([0.05, 0.15])
    # 95 % needs k_lo = ⌊20 · 0.025⌋ = 0: unbounded both sides
    assert cal.bounds["turns"]["0.95"][0] == [-math.inf, math.inf]


def test_too_few_wells_in_a_regime_use_the_pooled_residuals_and_unbounded_is_null():
    rng = np.random.default_rng(3)
    mu_hat, mu_true, _ = _draw(rng, 60)
    regimes = np.array(["turns"] * 50 + ["sticks"] * 10)
    cal = iv.Calibration.fit(mu_hat, mu_true, regimes, SHA, "s")
    assert cal.pooled == ("sticks",) and cal.n_wells == {"sticks": 10, "turns": 50}
    pooled = iv.Calibration.fit(mu_hat, mu_true, np.array(["turns"] * 60), SHA, "s")
    assert cal.bounds["sticks"] == pooled.bounds["turns"]
    tiny = iv.Calibration.fit(mu_hat[:2], mu_true[:2], regimes[:2], SHA, "s")
    doc = json.loads(json.dumps(tiny.to_json(), allow_nan=False))  # strict JSON: no Infinity
    assert doc["bounds"]["turns"]["0.9"] == [[None, None], [None, None]]
    bounds = tiny.interval(mu_hat[:1], np.array(["turns"]), 0.9)
    assert bounds[0, :, 0].tolist() == [0.0, 0.0] and np.isinf(bounds[0, :, 1]).all()


def test_the_file_round_trips_and_refuses_what_it_is_not(tmp_path):
    rng = np.random.default_rng(4)
    cal = iv.Calibration.fit(*_draw(rng, 100), SHA, "synthetic")
    path = tmp_path / "dual_pinn.intervals.json"
    path.write_text(json.dumps(cal.to_json()))
    assert iv.Calibration.load(path, SHA) == cal
    with pytest.raises(InputError, match="calibrates another estimator"):
        iv.Calibration.load(path, "cd" * 32)
    cases = {
        "not json": ("{", "cannot read"),
        "other format": (json.dumps({"format": "x"}), "is not a drillpinn interval calibration"),
        "other version": (json.dumps({**cal.to_json(), "version": 99}), "version 99"),
    }
    bad = cal.to_json()
    bad["bounds"]["turns"]["0.9"] = [[0.1, -0.1], [0.0, 0.1]]
    cases["unordered bounds"] = (json.dumps(bad), "malformed")
    for name, (text, expected) in cases.items():
        path.write_text(text)
        with pytest.raises(InputError, match=expected) as err:
            iv.Calibration.load(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value), name


def test_the_pairs_mu_is_the_geometric_mean_and_its_calibration_its_own(tmp_path):
    """`combine` is the mean of log μ̂ (floored); the pair's calibration holds the combined μ's
    residuals, round-trips with the companion's name and hash, and leaves the dual PINN's
    own bounds as they were."""
    a, b = np.array([[0.2, 0.4], [0.3, 1e-6]]), np.array([[0.8, 0.1], [0.3, 0.4]])
    np.testing.assert_allclose(iv.combine([a, b]), [[0.4, 0.2], [0.3, np.sqrt(iv.MU_FLOOR * 0.4)]])
    np.testing.assert_allclose(iv.combine([a]), np.maximum(a, iv.MU_FLOOR), rtol=1e-15)
    with pytest.raises(ValueError, match="at least one"):
        iv.combine([])
    rng = np.random.default_rng(5)
    mu_hat, mu_true, regimes = _draw(rng, 400)
    cal = iv.Calibration.fit(mu_hat, mu_true, regimes, SHA, "synthetic")
    # a second member with independent errors of the same size (the first's, shuffled within
    # each regime): the mean's residuals narrow by about 1/√2
    log_err = np.log(mu_hat / mu_true)
    shuffled = log_err.copy()
    for name in iv.REGIMES:
        idx = np.flatnonzero(regimes == name)
        shuffled[idx] = log_err[rng.permutation(idx)]
    other = mu_true * np.exp(shuffled)
    pair = cal.with_pair(iv.combine([mu_hat, other]), mu_true, regimes, iv.COMPANION, "ef" * 32)
    assert pair.bounds == cal.bounds and pair.for_mu("dual_pinn") is pair
    own = pair.for_mu(iv.PAIR)
    assert own.n_wells == cal.n_wells and pair.pair.companion_sha256 == "ef" * 32
    w_dual = np.diff(cal.bounds["turns"]["0.9"], axis=1)[1, 0]
    w_pair = np.diff(own.bounds["turns"]["0.9"], axis=1)[1, 0]
    assert w_pair == pytest.approx(w_dual / np.sqrt(2), rel=0.2)
    with pytest.raises(ValueError, match="holds no pair"):
        cal.for_mu(iv.PAIR)
    path = tmp_path / "dual_pinn.intervals.json"
    path.write_text(json.dumps(pair.to_json()))
    assert iv.Calibration.load(path, SHA) == pair
    # the format the pair first shipped in: version 1, regimes only, with a pair
    doc = pair.to_json()
    doc["version"] = 1
    del doc["rule"], doc["groups"]
    path.write_text(json.dumps(doc))
    assert iv.Calibration.load(path, SHA) == pair
    bad = {
        "no companion hash": lambda d: d["pair"].pop("companion_sha256"),
        "a companion path": lambda d: d["pair"].update(companion="../cnn.estimator"),
        "an infinite count": lambda d: d["n_wells"].update(turns=math.inf),
        "a negative count": lambda d: d["pair"]["n_wells"].update(turns=-1),
    }
    for name, spoil in bad.items():
        doc = pair.to_json()
        spoil(doc)
        path.write_text(json.dumps(doc))
        with pytest.raises(InputError, match="malformed") as err:
            iv.Calibration.load(path, SHA)
        assert "\n" not in str(err.value), name
    with pytest.raises(ValueError, match="must be a file name, not a path"):
        cal.with_pair(mu_hat, mu_true, regimes, "sub/cnn.estimator", "ef" * 32)
    with pytest.raises(ValueError, match="unknown μ source 'cnn'"):
        pair.for_mu("cnn")


def test_unknown_level_or_regime_is_refused():
    rng = np.random.default_rng(5)
    cal = iv.Calibration.fit(*_draw(rng, 100), SHA, "synthetic")
    with pytest.raises(ValueError, match="not calibrated"):
        cal.interval(np.ones((1, 2)), np.array(["turns"]), 0.99)
    with pytest.raises(ValueError, match="unknown group 'slides'; allowed: sticks, turns"):
        cal.interval(np.ones((1, 2)), np.array(["slides"]), 0.9)


def test_windows_from_rest_get_their_own_group(tmp_path):
    """The calibrate stage's rule: regime and start. A start-up (the top drive at rest at the
    window's first sample) is its own group, with its own quantiles: from-rest windows with
    errors twice as wide as the others' get intervals twice as wide, which the regime rule
    alone pools into one width that is too narrow for them."""
    # the first sample against a tenth of the window's median |ω_TD| (6 rad/s here): a start
    # from rest, with or without noise of 0.3 rad/s, and windows that start turning, slowly too
    speed = np.full((5, 50), 6.0)
    speed[:, 0] = [0.0, -0.3, 0.3, 1.0, -6.0]
    assert iv.start_of(speed).tolist() == ["from_rest"] * 3 + ["mid_operation"] * 2
    with pytest.raises(ValueError, match=r"need \(well, time\) top-drive speeds, got shape \(5,\)"):
        iv.start_of(speed[:, 0])
    t = np.linspace(0.0, 100.0, 501)
    omega = np.stack([np.full((501, 2), 5.0), np.zeros((501, 2))])  # the second bit is stuck
    found = iv.groups_of(omega, t, speed[[0, 3]])
    assert found.names.tolist() == ["turns/from_rest", "sticks/mid_operation"]
    assert found.regimes.tolist() == ["turns", "sticks"] and found.stuck.tolist() == [0.0, 1.0]
    assert found.starts.tolist() == ["from_rest", "mid_operation"]
    assert iv.groups_of(omega, t, speed[[0, 3]], "regime").names.tolist() == ["turns", "sticks"]
    with pytest.raises(ValueError, match="3 windows' speeds for 2 estimated fields"):
        iv.groups_of(omega, t, speed[:3])
    rng = np.random.default_rng(6)
    n = 800
    groups = rng.choice(iv.GROUP_RULES[iv.RULE], n)
    scale = np.where(np.char.endswith(groups.astype(str), "from_rest"), 0.2, 0.1)[:, None]
    mu_true = rng.uniform(0.2, 0.6, (n, 2))
    mu_hat = mu_true * np.exp(rng.normal(size=(n, 2)) * scale)
    cal = iv.Calibration.fit(mu_hat, mu_true, groups, SHA, "s", rule=iv.RULE)
    assert cal.groups == iv.GROUP_RULES[iv.RULE] and sum(cal.n_wells.values()) == n
    width = {g: np.diff(cal.bounds[g]["0.9"], axis=1)[:, 0] for g in cal.groups}
    for regime in iv.REGIMES:
        ratio = width[f"{regime}/from_rest"] / width[f"{regime}/mid_operation"]
        np.testing.assert_allclose(ratio, 2.0, rtol=0.3)
    with pytest.raises(ValueError, match="are not those of rule 'regime/start'"):
        iv.Calibration.fit(mu_hat, mu_true, np.array(["turns"] * n), SHA, "s", rule=iv.RULE)
    path = tmp_path / "dual_pinn.intervals.json"
    path.write_text(json.dumps(cal.to_json()))
    assert iv.Calibration.load(path, SHA) == cal
    # a version-2 file must name its rule; one drawn with another start threshold is refused
    for change, expected in (("rule", "'rule'"), ("rest_fraction", "rest_fraction is 0.2")):
        doc = cal.to_json()
        if change == "rule":
            del doc["rule"]
        else:
            doc["start_rule"]["rest_fraction"] = 0.2
        path.write_text(json.dumps(doc))
        with pytest.raises(InputError, match=expected):
            iv.Calibration.load(path, SHA)
    # a file of version 1 (no rule: the regimes alone) is still read, as the regime rule
    old = iv.Calibration.fit(
        mu_hat, mu_true, np.char.partition(groups.astype(str), "/")[:, 0], SHA, "s"
    )
    doc = old.to_json()
    doc["version"] = 1
    del doc["rule"], doc["groups"]
    path.write_text(json.dumps(doc))
    assert iv.Calibration.load(path, SHA) == old and old.rule == "regime"


def test_regime_rule_and_sidecar_name(tmp_path):
    got = iv.regime(np.array([0.0, 0.019, 0.02, 0.5]))
    assert got.tolist() == ["turns", "turns", "sticks", "sticks"]
    assert iv.sidecar(tmp_path / "dual_pinn.estimator") == tmp_path / "dual_pinn.intervals.json"


def test_wilson_interval_matches_the_formula_and_coverage_counts():
    lo, hi = iv.wilson(90, 100)
    assert (lo, hi) == pytest.approx((0.8256, 0.9448), abs=1e-4)  # Wilson (1927), z = 1.96
    assert iv.wilson(0, 10)[0] == 0.0 and iv.wilson(10, 10)[1] == pytest.approx(1.0)
    mu_true = np.array([[0.3, 0.5], [0.3, 0.5], [0.3, 0.5], [0.3, 0.5]])
    bounds = np.array([[[0.2, 0.4], [0.4, 0.6]]] * 3 + [[[0.31, 0.4], [0.4, 0.6]]])
    cov = iv.coverage(bounds, mu_true, 0.9)
    assert cov["mu_k"].covered == 0.75 and cov["mu_s"].covered == 1.0 and cov["mu_k"].n == 4
    assert cov["mu_s"].mean_width_rel == pytest.approx(0.4)
    assert cov["mu_s"].consistent  # 4 of 4 in a Wilson interval that holds 0.9
    assert not iv.coverage(bounds[3:], mu_true[3:], 0.9)["mu_k"].consistent  # 0 of 1
