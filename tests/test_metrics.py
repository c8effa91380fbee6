"""Metric definitions against values computed by hand."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drillpinn.metrics import (
    field_errors,
    field_metrics,
    mu_metrics,
    partitioned_mu_metrics,
    score,
)


def test_mu_metrics_by_hand():
    true = np.array([[0.1, 0.2], [0.2, 0.4]])
    pred = np.array([[0.11, 0.18], [0.2, 0.5]])
    m = mu_metrics(true, pred, prefix="val")
    assert m["val/mu_k_rel_err"] == pytest.approx((0.01 / 0.1 + 0.0) / 2)  # 5 %
    assert m["val/mu_s_rel_err"] == pytest.approx((0.02 / 0.2 + 0.1 / 0.4) / 2)  # 17.5 %
    # std of the signed errors (0.01, 0) and (−0.02, 0.1), population (ddof 0)
    assert m["val/mu_k_err_std"] == pytest.approx(0.005)
    assert m["val/mu_s_err_std"] == pytest.approx(0.06)
    assert m["val/mu_s_max_err"] == pytest.approx(0.1)
    bare = mu_metrics(true, pred, prefix="")
    assert bare["mu_k_rel_err"] == m["val/mu_k_rel_err"]


def test_mu_metrics_torch_and_numpy_agree():
    true = np.array([[0.1, 0.2], [0.2, 0.4], [0.3, 0.5]])
    pred = true * np.array([[1.1, 0.9], [0.95, 1.2], [1.0, 1.0]])
    a = mu_metrics(true, pred)
    b = mu_metrics(torch.tensor(true), torch.tensor(pred))
    assert a == pytest.approx(b)


def test_stuck_partition():
    true = np.array([[0.1, 0.2], [0.2, 0.4], [0.3, 0.6]])
    pred = np.array([[0.2, 0.2], [0.2, 0.5], [0.3, 0.3]])
    m = partitioned_mu_metrics(true, pred, np.array([True, False, True]))
    assert m["n_stuck"] == 2 and m["n_not_stuck"] == 1
    assert m["mu_k_rel_err_stuck"] == pytest.approx((1.0 + 0.0) / 2)
    assert m["mu_s_rel_err_stuck"] == pytest.approx((0.0 + 0.5) / 2)
    assert m["mu_s_rel_err_not_stuck"] == pytest.approx(0.25)
    only = partitioned_mu_metrics(true, pred, np.zeros(3, bool))
    assert "mu_k_rel_err_stuck" not in only and only["n_stuck"] == 0


def test_field_errors_and_metrics():
    true = np.zeros((2, 2, 3))
    true[0] = [[3.0, 0.0, 4.0], [0.0, 0.0, 0.0]]  # ‖·‖ = 5
    true[1] = 1.0  # ‖·‖ = √6
    pred = true.copy()
    pred[0, 0, 0] += 1.0  # error norm 1 in well 0
    rel, mae = field_errors(true, pred)
    np.testing.assert_allclose(rel, [0.2, 0.0])
    np.testing.assert_allclose(mae, [1 / 6, 0.0])
    m = field_metrics(true, pred, "omega")
    assert m["omega_rel_l2"] == pytest.approx(1 / np.sqrt(25 + 6))  # pooled over wells
    assert m["omega_mae"] == pytest.approx(1 / 12)
    assert m["omega_mae_surface"] == pytest.approx(1 / 4)  # first depth: one error of 1 in 4
    assert m["omega_mae_bit"] == 0.0 and m["omega_rel_l2_bit"] == 0.0


def test_score_weights_mu_and_fields():
    m = {
        "val/mu_k_rel_err": 0.02,
        "val/mu_s_rel_err": 0.04,
        "val/omega_rel_l2": 0.1,
        "val/tau_rel_l2": 0.3,
    }
    assert score(m) == pytest.approx(0.03 + 0.5 * 0.2)
    assert score({"val/mu_k_rel_err": 0.02, "val/mu_s_rel_err": 0.04}) == pytest.approx(0.03)
