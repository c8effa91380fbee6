"""Bootstrap intervals over wells: coverage, agreement with metrics.py, pairing and refusals."""

from __future__ import annotations

import numpy as np
import pytest

from drillpinn.evaluation.uncertainty import (
    Interval,
    bootstrap_mean,
    bootstrap_pooled_ratio,
    paired_difference,
    per_well_field_terms,
    per_well_mu_errors,
)
from drillpinn.metrics import field_metrics, mu_metrics


def test_mu_errors_match_mu_metrics():
    rng = np.random.default_rng(1)
    true = rng.uniform(0.1, 0.6, size=(20, 2))
    pred = true * rng.uniform(0.9, 1.1, size=(20, 2))
    rel = per_well_mu_errors(true, pred)
    m = mu_metrics(true, pred, prefix="")
    assert rel.shape == (20, 2)
    assert rel[:, 0].mean() == pytest.approx(m["mu_k_rel_err"], rel=1e-12)
    assert rel[:, 1].mean() == pytest.approx(m["mu_s_rel_err"], rel=1e-12)


def test_mean_interval_covers_known_mean_in_seeded_check():
    rng = np.random.default_rng(2)
    hits = []
    for _ in range(200):
        iv = bootstrap_mean(rng.normal(3.0, 1.0, 50), n_boot=500, seed=rng)
        hits.append(iv.low <= 3.0 <= iv.high)
    # a percentile bootstrap at n = 50 covers slightly under 95 %; 200 draws add ±1.5 % noise
    assert 0.88 <= np.mean(hits) <= 0.99


def test_mean_interval_width_shrinks_like_one_over_sqrt_n():
    rng = np.random.default_rng(3)
    small = bootstrap_mean(rng.normal(0.0, 1.0, 100), seed=0)
    large = bootstrap_mean(rng.normal(0.0, 1.0, 400), seed=0)
    # 1.96 · 2 · σ/√n: width 0.39 at n = 100, halved at 4× the wells
    assert small.high - small.low == pytest.approx(2 * 1.96 / 10, rel=0.2)
    assert (small.high - small.low) / (large.high - large.low) == pytest.approx(2.0, rel=0.25)
    assert small.n == 100 and large.n == 400


def test_pooled_ratio_equals_field_metrics():
    rng = np.random.default_rng(4)
    true = rng.normal(size=(12, 30, 5))
    pred = true + 0.1 * rng.normal(size=true.shape)
    terms = per_well_field_terms(true, pred)
    m = field_metrics(true, pred, "omega")
    for part in ("", "_surface", "_bit"):
        iv = bootstrap_pooled_ratio(terms[f"sq_err{part}"], terms[f"sq_ref{part}"], n_boot=200)
        assert iv.estimate == pytest.approx(m[f"omega_rel_l2{part}"], rel=1e-12)
        assert iv.low <= iv.estimate <= iv.high
        assert terms[f"abs_err_mean{part}"].mean() == pytest.approx(m[f"omega_mae{part}"])


def test_pooled_ratio_of_zero_reference_is_zero_like_field_metrics():
    iv = bootstrap_pooled_ratio(np.array([0.0, 1.0]), np.zeros(2), n_boot=50)
    assert (iv.estimate, iv.low, iv.high) == (0.0, 0.0, 0.0)


def test_paired_difference_of_identical_arrays_is_exactly_zero():
    a = np.random.default_rng(5).uniform(size=40)
    d = paired_difference(a, a.copy())
    assert (d.estimate, d.low, d.high) == (0.0, 0.0, 0.0)
    assert not d.is_significant
    assert d.verdict("PINN", "CNN") == "no significant difference"


def test_paired_difference_detects_a_clear_shift():
    rng = np.random.default_rng(6)
    # large between-well spread, small consistent gap: only a paired test sees it
    base = rng.uniform(0.0, 1.0, size=60)
    a, b = base, base + 0.02 + 0.005 * rng.normal(size=60)
    d = paired_difference(a, b)
    assert d.is_significant and d.high < 0
    assert d.estimate == pytest.approx(-0.02, abs=0.003)
    assert d.verdict("PINN", "CNN") == "PINN better"
    assert d.verdict("PINN", "CNN", lower_is_better=False) == "CNN better"
    assert paired_difference(b, a).verdict("CNN", "PINN") == "PINN better"
    assert d.as_dict()["is_significant"] is True


def test_same_seed_same_interval_and_generator_accepted():
    x = np.random.default_rng(7).exponential(size=200)
    assert bootstrap_mean(x, seed=11) == bootstrap_mean(x, seed=11)
    assert bootstrap_mean(x, seed=11) != bootstrap_mean(x, seed=12)
    assert bootstrap_mean(x, seed=np.random.default_rng(11)) == bootstrap_mean(x, seed=11)
    assert paired_difference(x, x[::-1], seed=3) == paired_difference(x, x[::-1], seed=3)
    iv = bootstrap_mean(x, seed=11)
    assert isinstance(iv, Interval)
    assert iv.as_dict() == {
        "estimate": iv.estimate,
        "low": iv.low,
        "high": iv.high,
        "n": 200,
        "level": 0.95,
    }


@pytest.mark.parametrize(
    ("call", "shapes"),
    [
        (lambda: bootstrap_mean(np.array([])), "(0,)"),
        (lambda: bootstrap_mean(np.ones((3, 2))), "(3, 2)"),
        (lambda: bootstrap_pooled_ratio(np.ones(3), np.ones(4)), "(3,) vs (4,)"),
        (lambda: paired_difference(np.ones(5), np.ones(6)), "(5,) vs (6,)"),
        (lambda: per_well_mu_errors(np.ones((4, 2)), np.ones((3, 2))), "(4, 2) vs (3, 2)"),
        (lambda: per_well_mu_errors(np.ones((4, 3)), np.ones((4, 3))), "(4, 3)"),
        (lambda: per_well_field_terms(np.ones((2, 5)), np.ones((2, 5))), "(2, 5)"),
        (lambda: per_well_field_terms(np.ones((0, 5, 3)), np.ones((0, 5, 3))), "(0, 5, 3)"),
    ],
)
def test_bad_shapes_raise_one_line_naming_them(call, shapes):
    with pytest.raises(ValueError, match=r"shape") as err:
        call()
    assert shapes in str(err.value)
    assert "\n" not in str(err.value)


def test_bad_settings_raise():
    with pytest.raises(ValueError, match="level"):
        bootstrap_mean(np.ones(3), level=1.0)
    with pytest.raises(ValueError, match="n_boot"):
        bootstrap_mean(np.ones(3), n_boot=0)
    with pytest.raises(ValueError, match="non-finite"):
        bootstrap_mean(np.array([1.0, np.nan]))


def test_fast_for_200_wells_and_2000_resamples():
    import time

    x = np.random.default_rng(8).uniform(size=200)
    start = time.perf_counter()
    bootstrap_mean(x)
    bootstrap_pooled_ratio(x, x + 1)
    paired_difference(x, x[::-1])
    assert time.perf_counter() - start < 1.0  # ~20 ms; margin for a shared CPU
