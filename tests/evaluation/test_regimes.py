"""Errors by regime: bins partition the wells, ties do not break them, outputs render."""

from __future__ import annotations

import matplotlib.figure
import matplotlib.pyplot as plt
import numpy as np
import pytest

from drillpinn.evaluation.regimes import (
    quantile_bins,
    regime_markdown,
    regime_plot,
    regime_table,
)
from drillpinn.evaluation.uncertainty import per_well_field_terms
from drillpinn.metrics import field_metrics

N_WELLS = 80


@pytest.fixture
def wells():
    """Synthetic wells: a third never stick (stuck fraction 0, a tie), μ error grows with μs/μk."""
    rng = np.random.default_rng(0)
    stuck = np.where(rng.uniform(size=N_WELLS) < 1 / 3, 0.0, rng.uniform(size=N_WELLS))
    ratio = rng.uniform(1.05, 2.0, size=N_WELLS)
    mu_k_err = 0.01 * ratio + 0.001 * rng.normal(size=N_WELLS) ** 2
    mu_s_err = rng.uniform(0.0, 0.05, size=N_WELLS)
    true = rng.normal(size=(N_WELLS, 6, 3))
    pred = true + 0.1 * rng.normal(size=true.shape)
    terms = per_well_field_terms(true, pred)
    return {
        "errors": {"mu_k_rel_err": mu_k_err, "mu_s_rel_err": mu_s_err},
        "stuck": stuck,
        "ratio": ratio,
        "field_terms": {"omega_rel_l2": (terms["sq_err"], terms["sq_ref"])},
        "fields": (true, pred),
    }


def _table(w, **kw):
    return regime_table(
        w["errors"], w["stuck"], w["ratio"], field_terms=w["field_terms"], n_boot=200, **kw
    )


def test_bins_partition_the_wells(wells):
    df = _table(wells)
    assert set(df["grouping"]) == {"stuck_fraction", "friction_ratio"}
    for _, g in df.groupby("grouping"):
        assert g["n"].sum() == N_WELLS
        assert (g["n"] > 0).all()
    ratio_bins = df[df["grouping"] == "friction_ratio"]
    assert list(ratio_bins["n"]) == [20, 20, 20, 20]  # no ties: equal quartiles
    assert ratio_bins["bin"].iloc[0].startswith("Q1 [1.")
    for masks in (quantile_bins(wells["stuck"]), quantile_bins(wells["ratio"])):
        assert (np.sum(masks, axis=0) == 1).all()  # every well in exactly one bin


def test_error_growing_with_the_ratio_shows_as_increasing_bin_means(wells):
    df = _table(wells)
    g = df[df["grouping"] == "friction_ratio"]
    assert np.all(np.diff(g["mu_k_rel_err"]) > 0)
    assert (g["mu_k_rel_err_low"] <= g["mu_k_rel_err"]).all()
    assert (g["mu_k_rel_err"] <= g["mu_k_rel_err_high"]).all()
    # the extreme quartiles are apart beyond their intervals
    assert g["mu_k_rel_err_high"].iloc[0] < g["mu_k_rel_err_low"].iloc[-1]


def test_pooled_field_error_per_bin_matches_field_metrics(wells):
    df = _table(wells, n_bins=1)  # one bin of every well: the whole-set pooled value
    expected = field_metrics(*wells["fields"], "omega")["omega_rel_l2"]
    assert df["omega_rel_l2"].tolist() == pytest.approx([expected, expected], rel=1e-12)


def test_ties_at_zero_get_their_own_bin_without_empty_bins(wells):
    masks = quantile_bins(wells["stuck"], 4)
    n = [int(m.sum()) for m in masks]
    assert 2 <= len(masks) <= 4 and min(n) > 0 and sum(n) == N_WELLS
    assert (masks[0] == (wells["stuck"] == 0)).all()  # the never-stuck wells, alone


def test_ties_at_both_ends_keep_four_bins():
    # 40 % never stuck, 30 % always stuck: quartile edges (0, 0, q50, 1, 1)
    x = np.concatenate([np.zeros(40), np.linspace(0.1, 0.9, 30), np.ones(30)])
    masks = quantile_bins(x, 4)
    assert [int(m.sum()) for m in masks] == [40, 10, 20, 30]
    assert (masks[0] == (x == 0)).all() and (masks[-1] == (x == 1)).all()


def test_all_equal_stuck_fraction_gives_one_bin_of_all_wells(wells):
    df = regime_table(wells["errors"], np.zeros(N_WELLS), wells["ratio"], n_boot=100)
    g = df[df["grouping"] == "stuck_fraction"]
    assert len(g) == 1 and g["n"].iloc[0] == N_WELLS
    assert g["bin"].iloc[0] == "Q1 [0.00, 0.00]"


def test_fewer_wells_than_bins_drops_empty_bins():
    masks = quantile_bins(np.array([0.0, 1.0, 2.0]), 4)  # interpolated edges leave a gap empty
    assert [int(m.sum()) for m in masks] == [1, 1, 1]


def test_deterministic_for_a_seed(wells):
    assert _table(wells, seed=5).equals(_table(wells, seed=5))


def test_markdown_lists_every_bin_and_its_n(wells):
    df = _table(wells)
    md = regime_markdown(df)
    lines = md.strip().splitlines()
    assert len(lines) == 2 + len(df)
    assert "| n |" in lines[0] and "mu_k_rel_err" in lines[0] and "omega_rel_l2" in lines[0]
    for line, (_, row) in zip(lines[2:], df.iterrows(), strict=True):
        assert f"| {row['n']} |" in line and row["bin"] in line
        assert f"{100 * row['mu_k_rel_err']:.2f} % [" in line


def test_plot_has_a_panel_per_grouping_and_error_kind(wells):
    df = _table(wells)  # μ errors and a field error: two rows of two groupings
    fig = regime_plot(df)
    assert isinstance(fig, matplotlib.figure.Figure)
    assert len(fig.axes) == 4
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert any(t.startswith("n=") for t in texts)
    mu_labels = fig.axes[0].get_legend_handles_labels()[1]
    field_labels = fig.axes[2].get_legend_handles_labels()[1]
    assert "mu_k_rel_err" in mu_labels and "omega_rel_l2" not in mu_labels
    assert field_labels == ["omega_rel_l2"]
    plt.close(fig)
    mu_only = df.drop(columns=[c for c in df.columns if c.startswith("omega_rel_l2")])
    fig = regime_plot(mu_only)
    assert len(fig.axes) == 2
    plt.close(fig)


def test_mismatched_inputs_raise_naming_the_shapes(wells):
    with pytest.raises(ValueError, match=r"\(79,\)"):
        regime_table(wells["errors"], wells["stuck"][:-1], wells["ratio"])
    with pytest.raises(ValueError, match="both"):
        regime_table(
            wells["errors"],
            wells["stuck"],
            wells["ratio"],
            field_terms={"mu_k_rel_err": wells["field_terms"]["omega_rel_l2"]},
        )
