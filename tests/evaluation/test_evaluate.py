"""The evaluate stage on the shrunk pipeline, the open-loop replay's exactness and the
filter rows (model_based, hybrid) on the first test wells."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from drillpinn import driller
from drillpinn.data.dataset import read_dataset
from drillpinn.evaluation.evaluate import _coverages, evaluate
from drillpinn.evaluation.predict import (
    Prediction,
    feasible_mu,
    hybrid_prior,
    predict_assimilation,
    predict_replay,
)
from drillpinn.evaluation.robustness import FACTOR
from drillpinn.intervals import COMPANION, PAIR, Calibration, combine, sha256_of
from drillpinn.suites import suite_names

FULL_KEYS = {
    "dual_pinn": (
        "mu_k_rel_err",
        "mu_s_rel_err",
        "mu_k_err_std",
        "mu_s_err_std",
        "omega_mae",
        "tau_mae",
        "omega_rel_l2",
        "tau_rel_l2",
        "pde_residual",
        "bc_residual",
        "omega_mae_bit",
        "tau_mae_surface",
    ),
    "cnn": ("mu_k_rel_err", "mu_s_rel_err", "mu_k_err_std", "mu_s_err_std"),
    "torque_drag": ("mu_k_rel_err", "mu_s_rel_err"),
    "pinn_cnn": ("mu_k_rel_err", "mu_s_rel_err", "mu_k_err_std"),
    "replay": ("omega_mae", "tau_mae", "omega_rel_l2", "tau_rel_l2", "pde_residual"),
    "sideways": ("omega_rel_l2", "tau_rel_l2", "omega_rel_l2_bit", "bc_residual"),
}
FIELD_ESTIMATORS = ("dual_pinn", "replay", "replay_cnn", "replay_torque_drag", "sideways")
ESTIMATORS = {"dual_pinn", "cnn", "pinn_cnn", "torque_drag", *FIELD_ESTIMATORS}
FILTERS = ("model_based", "hybrid")


def test_replay_with_true_mu_reproduces_the_labels_of_windows_from_rest(shrunk_params):
    """Open-loop replay from rest re-creates a window that started from rest exactly (paper
    scenario), and not one that started mid-operation (field scenario: the string was already
    twisted, which a replay from rest does not know)."""
    from drillpinn.data.dataset import generate

    paper = shrunk_params.simulate.model_copy(update={"scenario": "paper"})
    ds = generate(paper)
    ids = list(range(ds.n_wells))
    mu = ds.manifest[["mu_k", "mu_s"]].to_numpy()
    est = predict_replay(paper, ds, ids, mu)
    np.testing.assert_array_equal(est.omega, ds.omega)
    np.testing.assert_array_equal(est.tau, ds.tau)
    wrong = predict_replay(paper, ds, ids, mu * [0.5, 1.0])
    assert np.abs(wrong.tau - ds.tau).max() > 100.0  # N m: the baseline depends on μ
    field = generate(shrunk_params.simulate)
    late = np.flatnonzero(field.manifest["window_start_s"].to_numpy() > 0).tolist()
    assert late
    mu = field.manifest[["mu_k", "mu_s"]].to_numpy()[late]
    replay = predict_replay(shrunk_params.simulate, field, late, mu)
    assert np.abs(replay.omega[:, 0] - field.omega[late][:, 0]).max() > 0.5  # rad/s at t = 0


def test_feasible_mu_clips_into_the_cone():
    out = feasible_mu(np.array([[0.5, 0.4], [-0.1, 0.3], [0.2, -1.0]]))
    assert np.all(out[:, 0] <= out[:, 1]) and np.all(out > 0)
    np.testing.assert_allclose(out[0], [0.4, 0.4])


def test_hybrid_with_a_tight_prior_at_the_truth_stays_near_it(shrunk_params, shrunk_test_set):
    """The evaluate stage's filter call on the shrunk test wells (4 s, 4 members): started at
    the true μ with a 1 % spread, the hybrid ends within 15 % of it on each coefficient
    (measured: at most 5 % with seed 0, 10 % over seeds 0-3; four members correlate spuriously),
    while from its default prior (μs 0.4, μk/μs 0.6) the filter is several times further off
    on these wells (measured: mean error 0.38 against 0.03 with seed 0)."""
    cfg = shrunk_params.evaluate.assimilation.model_copy(update={"prior_rel_std": [0.01, 0.01]})
    ds = read_dataset(shrunk_test_set)
    ids = list(range(cfg.n_wells))
    mu = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]
    prior = hybrid_prior(cfg, shrunk_params.simulate, mu)
    np.testing.assert_allclose(prior.mean, mu)  # inside the training range: unchanged
    sim = shrunk_params.simulate
    hybrid = predict_assimilation(cfg, sim, ds, ids, prior, progress=False)
    hybrid_err = np.abs(hybrid.mu / mu - 1)
    assert hybrid_err.max() < 0.15
    assert hybrid.omega.shape == ds.omega[ids].shape and np.all(np.isfinite(hybrid.omega))
    assert hybrid.latency_field_ms > 0
    own = predict_assimilation(cfg, sim, ds, ids, progress=False)
    assert np.abs(own.mu / mu - 1).mean() > 3 * hybrid_err.mean()


def test_hybrid_prior_clips_the_ratio_into_the_training_range(shrunk_params):
    cfg, sim = shrunk_params.evaluate.assimilation, shrunk_params.simulate
    prior = hybrid_prior(cfg, sim, np.array([[0.5, 0.4], [0.05, 0.5], [0.3, 0.5]]))
    ratio = prior.mean[:, 0] / prior.mean[:, 1]
    np.testing.assert_allclose(ratio, [sim.ratio_max, sim.ratio_min, 0.6])
    np.testing.assert_allclose(prior.std, np.asarray(cfg.prior_rel_std) * prior.mean)


def test_coverage_scores_each_mu_with_its_own_calibration():
    """The pair's μ is scored with the pair's bounds, the dual PINN's with its own, both in the
    regimes of the dual PINN's field. Each calibration covers its own μ on every well and the
    other's on none, so any crossed wiring scores 0."""
    rng = np.random.default_rng(0)
    n = 40
    mu_true = rng.uniform(0.2, 0.6, (n, 2))
    dual, cnn = mu_true * 1.1, mu_true / 1.1  # 10 % high and low: the pair is the truth
    regimes = np.array(["turns"] * n)
    # the dual PINN's residuals log(μ/μ̂) in [−0.12, −0.07]: its bounds take 1.1 μ back to
    # [0.976, 1.026] μ, which holds the truth, and the pair's exact μ to [0.89, 0.93] μ
    shift = np.exp(rng.uniform(0.07, 0.12, (n, 2)))
    cal = Calibration.fit(mu_true * shift, mu_true, regimes, "s", "t")
    # the pair's residuals within ±0.01: its bounds hold the truth for the pair's μ and miss
    # the dual PINN's 1.1 μ
    near = mu_true * np.exp(rng.uniform(-0.01, 0.01, (n, 2)))
    cal = cal.with_pair(near, mu_true, regimes, COMPANION, "c")
    omega = np.full((n, 5, 3), 5.0)  # the bit turns: regime `turns`
    est = {
        "dual_pinn": Prediction(dual, omega, omega, 1.0),
        PAIR: Prediction(combine([dual, cnn]), None, None, 1.0),
    }
    speed = np.full((n, 7), 5.0)
    speed[: n // 4, 0] = 0.0  # a quarter of the windows start from rest
    wells = SimpleNamespace(t=np.linspace(0.0, 100.0, 5), mu_true=mu_true, speed=speed)
    blocks = _coverages(cal, est, wells)
    for source in ("dual_pinn", PAIR):
        at = blocks[source]["levels"]["0.9"]
        assert at["mu_k"]["covered"] == at["mu_s"]["covered"] == 1.0, source
    crossed = cal.for_mu(PAIR).interval(dual, regimes, 0.9)
    assert not ((crossed[..., 0] <= mu_true) & (mu_true <= crossed[..., 1])).any()
    assert blocks[PAIR]["by_regime"]["turns"]["n"] == n
    assert blocks[PAIR]["by_start"]["from_rest"]["n"] == n // 4


@pytest.mark.slow
def test_evaluate_writes_every_key_and_figure(
    shrunk_params, shrunk_data, shrunk_test_set, shrunk_suites, shrunk_models, tmp_path
):
    data, split = shrunk_data
    models, _ = shrunk_models
    reports = tmp_path / "reports"
    suites = {name: shrunk_suites / name for name in suite_names(shrunk_params)}
    headline = evaluate(
        shrunk_params,
        data,
        shrunk_test_set,
        split,
        models,
        reports,
        {"simulate": 1.0},
        suites=suites,
    )
    metrics = json.loads((reports / "metrics.json").read_text())
    assert metrics == headline and set(metrics) == {"val", "test", "test_subset", "suites"}
    n = {"val": 2, "test": shrunk_params.test.n_wells}
    for split_name in ("val", "test"):
        block = metrics[split_name]
        assert set(block) == ESTIMATORS
        for values in block.values():  # headline: μk, μs, field, n only
            assert values["n_wells"] == n[split_name]
            assert set(values) <= {
                "mu_k_rel_err",
                "mu_s_rel_err",
                "omega_rel_l2",
                "tau_rel_l2",
                *driller.ERROR_KEYS,
                "n_wells",
                "mu_k_coverage_90",
                "mu_s_coverage_90",
            }
        # the μ intervals (the pair's, the product, and the dual PINN's own), calibrated on the
        # 4 calibration wells: unbounded at 90 % (too few wells for its tails), so every well
        # is covered
        for name in ("pinn_cnn", "dual_pinn"):
            assert block[name]["mu_k_coverage_90"] == block[name]["mu_s_coverage_90"] == 1
        for name in FIELD_ESTIMATORS:  # what a driller reads, for every estimate of a field
            for key in driller.ERROR_KEYS:
                assert np.isfinite(block[name][key]) and block[name][key] >= 0, (name, key)
    assert "omega_rel_l2" not in metrics["test"]["cnn"]
    assert "bit_rpm_mae" not in metrics["test"]["torque_drag"]
    assert "mu_k_rel_err" not in metrics["test"]["replay"]
    assert "mu_k_rel_err" not in metrics["test"]["sideways"]  # its μk is the dual PINN's
    for suite, block in metrics["suites"].items():  # the march's field on every suite
        assert np.isfinite(block["sideways"]["omega_rel_l2"]), suite
        assert "mu_k_rel_err" not in block["sideways"], suite
    # the filters: on the first n_wells test wells, beside every other estimator there
    n_sub = shrunk_params.evaluate.assimilation.n_wells
    assert n_sub < shrunk_params.test.n_wells  # a subset: its n is not the test set's
    subset = metrics["test_subset"]
    assert set(subset) == ESTIMATORS | set(FILTERS)
    assert not any(k.startswith("model_based_") for s in metrics.values() for k in s)
    for name, values in subset.items():
        assert values["n_wells"] == n_sub, name
    for name in FILTERS:
        for key in ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", "tau_rel_l2"):
            assert np.isfinite(subset[name][key]) and subset[name][key] >= 0, (name, key)

    full = json.loads((reports / "metrics_full.json").read_text())
    for split_name in ("val", "test"):
        for name, keys in FULL_KEYS.items():
            for key in keys:
                assert np.isfinite(full[split_name][name][key]), (split_name, name, key)
        iv = full[split_name]["dual_pinn"]["intervals"]["mu_k_rel_err"]
        assert iv["low"] <= iv["estimate"] <= iv["high"] and iv["n"] == n[split_name]
        assert iv["estimate"] == pytest.approx(full[split_name]["dual_pinn"]["mu_k_rel_err"])
        l2 = full[split_name]["dual_pinn"]["intervals"]["omega_rel_l2"]
        assert l2["estimate"] == pytest.approx(full[split_name]["dual_pinn"]["omega_rel_l2"])
        diff = full["paired"][split_name]["dual_pinn_vs_cnn"]["mu_s_rel_err"]
        assert diff["low"] <= diff["estimate"] <= diff["high"]
        assert diff["verdict"] in {"dual_pinn better", "cnn better", "no significant difference"}
        for member in ("dual_pinn", "cnn"):  # the two networks' μ together, against each
            diff = full["paired"][split_name][f"pinn_cnn_vs_{member}"]["mu_k_rel_err"]
            assert diff["low"] <= diff["estimate"] <= diff["high"], member
        assert full["truth"][split_name]["pde_residual"] > 0
        for name in FIELD_ESTIMATORS:
            for key in driller.ERROR_KEYS:
                iv = full[split_name][name]["intervals"][key]
                assert iv["low"] <= iv["estimate"] <= iv["high"] and iv["n"] == n[split_name]
                assert iv["estimate"] == pytest.approx(full[split_name][name][key])
        truth = full["truth"][split_name]
        assert 0 <= truth["stuck_fraction"] <= 1 and truth["peak_torque_Nm"] > 0
    # the truth's stuck fraction is the manifest's
    man = read_dataset(shrunk_test_set).manifest
    assert full["truth"]["test"]["stuck_fraction"] == pytest.approx(
        man["bit_stuck_fraction"].mean()
    )
    wells = full["example_wells"]
    assert set(wells) == set(list(driller.ROLES)[: shrunk_params.evaluate.n_example_wells])
    assert len({w["well_id"] for w in wells.values()}) == len(wells)
    assert wells["sticks"]["bit_stuck_fraction"] == pytest.approx(man["bit_stuck_fraction"].max())
    for name in FIELD_ESTIMATORS:
        for key in ("settling_omega_rel_l2", "settling_tau_rel_l2"):
            assert np.isfinite(full["test"][name][key]), (name, key)
    assert len(full["torque_drag_calibration"]) > 0
    # coverage of the μ intervals on val, test and every suite, at every calibrated level: the
    # pair's (`coverage`, what `estimate` returns) and the dual PINN's own
    assert set(full["coverage"]) == set(full["coverage_dual_pinn"]) == {"val", "test", *suites}
    pair = full["coverage_calibration"]["pair"]
    assert pair["companion"] == "cnn.estimator"
    assert pair["companion_sha256"] == sha256_of(models / "cnn.estimator")
    for where, block in [*full["coverage"].items(), *full["coverage_dual_pinn"].items()]:
        assert set(block["levels"]) == {"0.5", "0.8", "0.9", "0.95"}
        cov = block["levels"]["0.9"]["mu_s"]
        assert cov["low"] <= cov["covered"] <= cov["high"] and cov["mean_width_rel"] is None
        assert sum(r["n"] for r in block["by_regime"].values()) == cov["n"], where
    assert full["coverage"]["test"]["levels"]["0.9"]["mu_k"]["n"] == n["test"]
    # calibrated on the calibration wells, not on the validation wells
    n_cal = shrunk_params.calibration.n_wells
    assert n_cal != n["val"] and sum(full["coverage_calibration"]["n_wells"].values()) == n_cal
    for name in FILTERS:
        for key in ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", *driller.ERROR_KEYS):
            iv = full["test_subset"][name]["intervals"][key]
            assert iv["low"] <= iv["estimate"] <= iv["high"] and iv["n"] == n_sub, (name, key)
        diff = full["paired"]["test_subset"][f"{name}_vs_dual_pinn"]["mu_k_rel_err"]
        assert diff["low"] <= diff["estimate"] <= diff["high"] and diff["n"] == n_sub
    # the subset's dual PINN row is the test row's first wells, rescored
    test_mu = full["test"]["dual_pinn"]["mu_k_rel_err"]
    sub_mu = full["test_subset"]["dual_pinn"]["mu_k_rel_err"]
    est = np.loadtxt(reports / "plots" / "mu_estimates.csv", delimiter=",", skiprows=1)
    rel = np.abs(est[:, 3] - est[:, 1]) / est[:, 1]  # mu_k_dual_pinn vs mu_k_true
    assert test_mu == pytest.approx(rel.mean()) and sub_mu == pytest.approx(rel[:n_sub].mean())
    proto = full["subset_protocol"]
    assert proto["n_wells"] == n_sub and proto["omega_c"] == shrunk_params.simulate.omega_c
    members = shrunk_params.evaluate.assimilation.n_members
    assert proto["cost"]["model_based"]["simulations"] == members
    assert proto["cost"]["replay"]["simulations"] == 1
    assert proto["cost"]["sideways"]["simulations"] == 0  # no simulator run: a march
    for split_name in ("val", "test"):
        diff = full["paired"][split_name]["sideways_vs_dual_pinn"]["omega_rel_l2"]
        assert diff["low"] <= diff["estimate"] <= diff["high"], split_name

    timings = json.loads((reports / "timings.json").read_text())
    assert timings["stage_wall_s"] == {"simulate": 1.0}
    assert timings["latency_ms"]["test"]["dual_pinn"]["latency_field_ms"] > 0
    lat = timings["latency_ms"]["test"]
    # the march's latency holds the μ estimate it borrows
    assert lat["sideways"]["latency_field_ms"] > lat["dual_pinn"]["latency_ms"]
    wall = timings["subset_wall_s_per_well_window"]
    assert wall["model_based"] > 0 and wall["hybrid"] > 0 and wall["dual_pinn"] > 0

    figures = sorted(p.name for p in (reports / "figures").iterdir())
    assert {
        "mu_scatter.png",
        "surface_torque.png",
        "training_curves.png",
        "regimes.png",
        "intervals.png",
        "bit_speed.png",
        "coverage.png",
    } <= set(figures)
    maps = {f"state_test_well_{w['well_id']}.png" for w in wells.values()}
    assert maps == {f for f in figures if f.startswith("state_test_well_")}
    for f in figures:
        assert (reports / "figures" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (reports / "report.md").read_text()
    assert "| μk mean relative error |" in report and "2.30 %" in report
    assert "| bit speed MAE after start-up [RPM] |" in report
    assert "| peak torque along the string, rel. error |" in report
    assert "## What a driller reads (test wells)" in report and "settling well" in report
    assert "## Test wells (the claims)" in report and "latency" not in report.split("timings")[1]
    section = report.split("## Model-based estimation")[1].split("\n## ")[0]
    assert f"(first {n_sub} test wells)" in section and "hybrid − dual_pinn" in section
    assert f"| wells (n) | {n_sub} |" in section and "open-loop replay" in section
    assert "model_based_cnn" not in report
    assert "## μ intervals: 90 % coverage" in report and "figures/coverage.png" in report
    regimes = (reports / "regimes.md").read_text()
    assert "stuck_fraction" in regimes and "friction_ratio" in regimes
    rows = (reports / "plots" / "mu_estimates.csv").read_text().splitlines()
    assert rows[0].startswith("well_id,mu_k_true,mu_s_true")
    assert len(rows) == 1 + shrunk_params.test.n_wells  # the test wells
    table = pd.read_csv(reports / "plots" / "mu_estimates.csv")
    for c in ("mu_k", "mu_s"):  # the geometric mean of the two networks' μ
        np.testing.assert_allclose(
            table[f"{c}_pinn_cnn"], np.sqrt(table[f"{c}_dual_pinn"] * table[f"{c}_cnn"]), rtol=1e-12
        )

    # the out-of-distribution suites: headline keys in metrics.json, the rest in the full table
    assert set(metrics["suites"]) == set(suites)  # JSON keys are sorted
    for name in suites:
        block = metrics["suites"][name]
        assert set(block) == {"dual_pinn", "cnn", "pinn_cnn", "torque_drag", "sideways"}
        assert set(block["sideways"]) == {"omega_rel_l2", "tau_rel_l2", "n_wells"}
        assert set(block["dual_pinn"]) == {
            "mu_k_rel_err",
            "mu_s_rel_err",
            "omega_rel_l2",
            "tau_rel_l2",
            "n_wells",
        }
        assert (
            set(block["cnn"])
            == set(block["pinn_cnn"])
            == set(block["torque_drag"])
            == {
                "mu_k_rel_err",
                "mu_s_rel_err",
                "n_wells",
            }
        )
        for values in block.values():
            assert values["n_wells"] == shrunk_params.suites.n_wells
            assert all(np.isfinite(v) and v >= 0 for v in values.values())
        dual = full["suites"][name]["dual_pinn"]
        for key in ("mu_k_rel_err", "omega_rel_l2", *driller.ERROR_KEYS):
            iv = dual["intervals"][key]
            assert iv["low"] <= iv["estimate"] <= iv["high"], (name, key)
            assert iv["estimate"] == pytest.approx(dual[key]), (name, key)
        for est in ("dual_pinn", "cnn", "torque_drag"):
            ratio = full["suites"][name][est]["ratio_to_paper"]
            paper = full["suites"]["paper"][est]
            for key in ("mu_k_rel_err", "mu_s_rel_err"):
                assert ratio[key] == pytest.approx(full["suites"][name][est][key] / paper[key])
                assert full["suites"][name][est]["within_factor"][key] == (ratio[key] <= FACTOR)
    assert full["suites"]["paper"]["dual_pinn"]["ratio_to_paper"]["mu_k_rel_err"] == 1.0
    criterion = full["suites_criterion"]
    assert criterion["factor"] == FACTOR and criterion["exempt"] == ["omega_c", "unseen_shapes"]
    assert set(criterion["estimators"]) == {"dual_pinn", "cnn", "pinn_cnn", "torque_drag"}
    assert all("omega_c/" not in f for e in criterion["estimators"].values() for f in e["failing"])
    robustness = (reports / "robustness.md").read_text()
    assert "| mid_operation |" in robustness and "## dual_pinn" in robustness
    assert "(robustness.md)" in report and "figures/robustness.png" in report
    assert "robustness.png" in figures
