"""The evaluate stage: every estimator on the validation and the held-out test wells.

Writes into `reports/`:
    metrics.json       headline figures per split and estimator (μk, μs, field, what a driller
                       reads, n_wells): what `dvc metrics show/diff` prints
    metrics_full.json  every metric with its 95 % bootstrap interval over wells, the paired
                       differences between estimators, the engineer's calibration, the
                       coverage of the μ intervals (the calibrate stage's calibration) on
                       val, test and every suite: `coverage` the pair's (`pinn_cnn`, what
                       `drillpinn estimate` returns), `coverage_dual_pinn` the dual PINN's
    regimes.md         errors by quartile of stuck fraction and of friction ratio (test wells)
    robustness.md      the out-of-distribution suites (data/suites/, `drillpinn.suites`): μ,
                       field and driller's errors per suite and estimator, the ratio to the
                       paper suite (metrics.json `suites`: the headline keys only)
    timings.json       latencies, the filters' wall time per well and window and stage wall
                       times: not a DVC output (not hashed), so that
                       every hashed output of a rerun is reproducible to the bit
    figures/, plots/mu_estimates.csv (test wells), report.md
The ensemble Kalman filter rows (`model_based`, `hybrid`) run on the first
`evaluate.assimilation.n_wells` test wells only; every estimator is scored again on those wells
(`test_subset` in both JSON files) for a like-for-like comparison.
Relative errors are fractions. The claims are the `test` figures; `val` is shown beside them
because every choice was made on it.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from drillpinn import driller, files
from drillpinn.config import Params
from drillpinn.data.dataset import Dataset, read_dataset
from drillpinn.data.split import read_split
from drillpinn.evaluation import plots
from drillpinn.evaluation.coverage import (
    coverage_block,
    coverage_markdown,
    coverage_plot,
)
from drillpinn.evaluation.coverage import (
    headline as coverage_headline,
)
from drillpinn.evaluation.predict import (
    Prediction,
    hybrid_prior,
    predict_assimilation,
    predict_cnn,
    predict_dual,
    predict_replay,
    predict_sideways,
)
from drillpinn.evaluation.regimes import regime_markdown, regime_plot, regime_table
from drillpinn.evaluation.report import write_report
from drillpinn.evaluation.residual import grid_residuals
from drillpinn.evaluation.robustness import add_ratios, robustness_markdown, robustness_plot
from drillpinn.evaluation.uncertainty import (
    PerWell,
    bootstrap,
    paired_difference,
    per_well_field_terms,
    per_well_mu_errors,
    per_well_values,
    point,
)
from drillpinn.files import directory_hash
from drillpinn.intervals import COMPANION, PAIR, Calibration, combine, sha256_of, sidecar
from drillpinn.metrics import field_metrics, mu_metrics

SPLITS = ("val", "test")
HEADLINE = ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", "tau_rel_l2", *driller.ERROR_KEYS)
# the suites: μ and field in metrics.json, the rest in metrics_full.json; no re-simulations
# (the replay and filter rows) there, to keep the stage fast
SUITE_HEADLINE = ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", "tau_rel_l2")
# frozen dual PINNs of `reference_dir` evaluated beside the default (name = file stem), with
# their label in the figures: the paper's head (the pipeline of commit b3db0ab) and the local
# head trained on the paper scenario (the pipeline of commit fd2adb4), and the default before
# Optuna's trial 14 was promoted into `train` (the pipeline of commit b94091b; issue 18), and
# the default before the marched lift (`train.state_lift`; the pipeline of commit 27a682b)
REFERENCES = {
    "fourier_head": "dual PINN, Fourier head (paper)",
    "paper_scenario": "dual PINN trained on the paper scenario",
    "untuned": "dual PINN with the defaults before tuning",
    "surface_lift": "dual PINN with the rigid-body lift",
}
# same head as the default: no map column of their own
UNMAPPED = {"untuned", "surface_lift"}
# estimator -> whether its μ is its own (the replay rows borrow another estimator's μ; the
# filters estimate their own)
OWN_MU = {
    "dual_pinn": True,
    "cnn": True,
    "pinn_cnn": True,
    "torque_drag": True,
    "replay": False,
    "replay_cnn": False,
    "replay_torque_drag": False,
    "sideways": False,
    "model_based": True,
    "hybrid": True,
    **dict.fromkeys(REFERENCES, True),
}
# open-loop replay from rest -> the estimator whose μ it re-simulates with
REPLAY = {
    "replay": "dual_pinn",
    "replay_cnn": "cnn",
    "replay_torque_drag": "torque_drag",
}
# the state marched sideways from the surface -> the estimator whose μk gives its steady torque
SIDEWAYS = {"sideways": "dual_pinn"}
# μ borrowed from another estimator: its μ latency is part of theirs
BORROWED = {**REPLAY, **SIDEWAYS}
# μ-only rows that combine networks' μ: the geometric mean of the members' (docs/ensemble.md);
# their latency is the members' together
MEANS = {PAIR: ("dual_pinn", "cnn")}
SUBSET = "test_subset"  # the first evaluate.assimilation.n_wells test wells
FILTERS = ("model_based", "hybrid")
# label in the space-time maps -> dual-PINN estimator drawn (one column pair each)
STATE_MAPS = {
    "dual PINN (local head)": "dual_pinn",
    "sideways march (physics)": "sideways",
    **{v: k for k, v in REFERENCES.items() if k not in UNMAPPED},
}
# (a, b, keys): per-well paired differences a − b reported for each split
COMPARISONS = (
    ("dual_pinn", "cnn", ("mu_k_rel_err", "mu_s_rel_err")),
    ("dual_pinn", "torque_drag", ("mu_k_rel_err", "mu_s_rel_err")),
    ("cnn", "torque_drag", ("mu_k_rel_err", "mu_s_rel_err")),
    ("pinn_cnn", "dual_pinn", ("mu_k_rel_err", "mu_s_rel_err")),
    ("pinn_cnn", "cnn", ("mu_k_rel_err", "mu_s_rel_err")),
    ("dual_pinn", "replay", ("omega_rel_l2", "tau_rel_l2")),
    ("sideways", "dual_pinn", ("omega_rel_l2", "tau_rel_l2", *driller.ERROR_KEYS)),
    *(
        ("dual_pinn", r, ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", "tau_rel_l2"))
        for r in REFERENCES
    ),
)
# the filters against the dual PINN on the subset, a − b as in COMPARISONS
_FILTER_KEYS = ("mu_k_rel_err", "mu_s_rel_err", "omega_rel_l2", "tau_rel_l2", *driller.ERROR_KEYS)
SUBSET_COMPARISONS = (
    ("hybrid", "dual_pinn", _FILTER_KEYS),
    ("model_based", "dual_pinn", _FILTER_KEYS),
    ("hybrid", "model_based", _FILTER_KEYS),
)


@dataclass(frozen=True)
class Wells:
    """One split's wells and their truth."""

    name: str
    ds: Dataset
    ids: list[int]

    @property
    def manifest(self) -> pd.DataFrame:
        return self.ds.manifest.iloc[self.ids]

    @property
    def mu_true(self) -> np.ndarray:
        return self.manifest[["mu_k", "mu_s"]].to_numpy()

    def field(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self.ds, name)[self.ids], np.float64)

    @property
    def t(self) -> np.ndarray:
        """(label_time,) [s]."""
        return np.asarray(self.ds.t_label, np.float64)

    @property
    def speed(self) -> np.ndarray:
        """(well, time) the windows' top-drive speed ω_TD [rad/s], as the estimators read it
        (the intervals' start rule)."""
        return np.asarray(self.ds.surface[self.ids][:, :, 0], np.float64)

    @property
    def omega_c(self) -> float:
        """The stick threshold [rad/s] the wells were simulated (and their manifest counts) with."""
        return float(self.ds.meta["config"]["omega_c"])


def per_well(wells: Wells, est: Prediction, with_mu: bool) -> dict[str, PerWell]:
    """Per-well errors: arrays (well,) for means, (sq_err, sq_ref) pairs for pooled L2."""
    out: dict[str, Any] = {}
    if with_mu:
        rel = per_well_mu_errors(wells.mu_true, est.mu)
        out.update(mu_k_rel_err=rel[:, 0], mu_s_rel_err=rel[:, 1])
    if est.omega is not None:
        for name, pred in (("omega", est.omega), ("tau", est.tau)):
            t = per_well_field_terms(wells.field(name), pred)
            for part in ("", "_surface", "_bit"):
                out[f"{name}_rel_l2{part}"] = (t[f"sq_err{part}"], t[f"sq_ref{part}"])
            out[f"{name}_mae"] = t["abs_err_mean"]
        truth = (wells.field("omega"), wells.field("tau"))
        out.update(driller.per_well_errors(truth, (est.omega, est.tau), wells.t, wells.omega_c))
    return out


def intervals(values: dict[str, PerWell], n_boot: int, seed: int) -> dict[str, dict]:
    return {key: bootstrap(v, n_boot=n_boot, seed=seed).as_dict() for key, v in values.items()}


def comparisons(
    errors: dict[str, dict], n_boot: int, seed: int, pairs=COMPARISONS
) -> dict[str, dict]:
    out = {}
    for a, b, keys in pairs:
        if a not in errors or b not in errors:
            continue
        block = {}
        for key in keys:
            if key in errors[a] and key in errors[b]:
                d = paired_difference(
                    per_well_values(errors[a][key]),
                    per_well_values(errors[b][key]),
                    n_boot=n_boot,
                    seed=seed,
                )
                block[key] = {**d.as_dict(), "verdict": d.verdict(a, b)}
        out[f"{a}_vs_{b}"] = block
    return out


def _scored(
    wells: Wells,
    est: Prediction,
    errors: dict[str, PerWell],
    with_mu: bool,
    boot: dict,
    headline_keys: tuple[str, ...],
    residual=None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """One estimator on one set of wells: (its full block: every metric, n_wells and the
    intervals; its headline block: `headline_keys` and n_wells)."""
    block = _point_metrics(wells, est, with_mu, residual)
    block |= {k: point(errors[k]) for k in driller.ERROR_KEYS if k in errors}
    n = {"n_wells": len(wells.ids)}
    full = {**block, **n, "intervals": intervals(errors, **boot)}
    return full, {k: block[k] for k in headline_keys if k in block} | n


def _point_metrics(wells: Wells, est: Prediction, with_mu: bool, residual=None) -> dict[str, float]:
    out: dict[str, float] = {}
    if with_mu:
        out.update(mu_metrics(wells.mu_true, est.mu, prefix=""))
    if est.omega is not None:
        out.update(field_metrics(wells.field("omega"), est.omega, "omega"))
        out.update(field_metrics(wells.field("tau"), est.tau, "tau"))
        if residual is None:
            return out
        r = residual(est.omega, est.tau, est.mu)
        out.update(pde_residual=float(r["pde"].mean()), bc_residual=float(r["bc"].mean()))
    return out


def _residual_fn(params: Params, wells: Wells, norm):
    from drillpinn.physics.profile import StringProfile
    from drillpinn.physics.scaling import Scales

    man = wells.manifest
    profile = StringProfile.from_params(
        params.simulate.string_params(),
        man["length_m"].to_numpy(),
        wells.ds.wells(wells.ids),
        omega_c=man["omega_c"].to_numpy(),
    )
    scales = Scales.for_profile(
        profile, float(wells.ds.t_label[-1]), omega_ref=norm.omega_ref, tau_ref=norm.tau_ref
    )
    tau_m = np.asarray(wells.ds.tau_m_full[wells.ids])
    x_label = np.asarray(wells.ds.x_label[wells.ids])
    t_label = np.asarray(wells.ds.t_label)

    def residual(omega, tau, mu):
        return grid_residuals(omega, tau, t_label, x_label, mu, tau_m, profile, scales)

    return residual


def run_estimators(
    params: Params, wells: Wells, dual, cnn, engineer, references: dict | None = None
) -> dict[str, Prediction]:
    repeats = params.evaluate.latency_repeats
    est = {
        "dual_pinn": predict_dual(dual, wells.ds, wells.ids, repeats),
        "cnn": predict_cnn(cnn, wells.ds, wells.ids, repeats),
    }
    _add_means(est)
    for name, reference in (references or {}).items():
        est[name] = predict_dual(reference, wells.ds, wells.ids, repeats)
    est["torque_drag"] = _torque_drag(params, wells, engineer)
    for name, source in REPLAY.items():
        est[name] = predict_replay(params.simulate, wells.ds, wells.ids, est[source].mu)
    _add_sideways(params, wells, dual, est, repeats)
    return est


def _add_means(est: dict[str, Prediction]) -> None:
    """The `MEANS` rows: μ only, the geometric mean of the members' μ (`intervals.combine`, as
    `drillpinn estimate` and the calibrate stage form it), timed as the members one after the
    other."""
    for name, members in MEANS.items():
        mu = combine([est[m].mu for m in members])
        latency = float(sum(est[m].latency_ms for m in members))
        est[name] = Prediction(mu, None, None, latency)


def _add_sideways(params: Params, wells: Wells, dual, est: dict, repeats: int) -> None:
    """The sideways march with the μ of its `SIDEWAYS` source, the surface read on the dual
    PINN's ω_TD scale."""
    for name, source in SIDEWAYS.items():
        est[name] = predict_sideways(
            params.simulate,
            wells.ds,
            wells.ids,
            est[source].mu,
            float(dual.norm.surface_std[0]),
            repeats,
        )


def _torque_drag(params: Params, wells: Wells, engineer) -> Prediction:
    """The engineer's μ (no field; the formula is not timed)."""
    return Prediction(
        engineer.estimate(wells.ds, wells.ids, params.simulate), None, None, float("nan")
    )


def run_suite_estimators(
    params: Params, wells: Wells, dual, cnn, engineer, references: dict | None = None
) -> dict[str, Prediction]:
    """The dual PINN, the CNN, the frozen references, torque-and-drag and the sideways march on
    a suite's wells (latency is not a suite's question: one timed repeat). The engineer's
    calibration and turning threshold are the training scenario's: nothing tells an estimator
    which suite a record comes from."""
    est = {
        "dual_pinn": predict_dual(dual, wells.ds, wells.ids, repeats=1),
        "cnn": predict_cnn(cnn, wells.ds, wells.ids, repeats=1),
    }
    _add_means(est)
    for name, reference in (references or {}).items():
        est[name] = predict_dual(reference, wells.ds, wells.ids, repeats=1)
    est["torque_drag"] = _torque_drag(params, wells, engineer)
    _add_sideways(params, wells, dual, est, repeats=1)
    return est


def evaluate_suites(
    params: Params,
    suites: dict[str, Path],
    dual,
    cnn,
    engineer,
    boot: dict,
    references: dict | None = None,
    calibration: Calibration | None = None,
    coverage: dict[str, Any] | None = None,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], dict[str, Any]]:
    """Every estimator on every suite: (headline {suite: {estimator: SUITE_HEADLINE + n}},
    full {suite: {estimator: every metric, intervals, ratio_to_paper}}, the criterion's
    verdict (`robustness.add_ratios`), the paired differences {suite: `comparisons`}).
    With a `calibration`, the μ-interval coverage of each suite goes into `coverage` {μ
    source: {suite: `coverage.coverage_block`}} (`_coverages`)."""
    headline: dict[str, Any] = {}
    full: dict[str, Any] = {}
    paired: dict[str, Any] = {}
    for name, path in suites.items():
        ds = read_dataset(path)
        wells = Wells(name, ds, list(range(ds.n_wells)))
        estimates = run_suite_estimators(params, wells, dual, cnn, engineer, references)
        full[name], headline[name], errors = {}, {}, {}
        for e, est in estimates.items():
            errors[e] = per_well(wells, est, OWN_MU[e])
            full[name][e], headline[name][e] = _scored(
                wells, est, errors[e], OWN_MU[e], boot, SUITE_HEADLINE
            )
        paired[name] = comparisons(errors, **boot)
        if calibration is not None and coverage is not None:
            for source, block in _coverages(calibration, estimates, wells).items():
                coverage[source][name] = block
    verdict = add_ratios(full)
    return headline, full, verdict, paired


def _latencies(estimates: dict[str, Prediction]) -> dict[str, dict[str, float]]:
    out = {}
    for name, e in estimates.items():
        block = {}
        if np.isfinite(e.latency_ms):
            block["latency_ms"] = e.latency_ms
        if e.latency_field_ms is not None:
            block["latency_field_ms"] = e.latency_field_ms
        out[name] = block
    for name, source in BORROWED.items():
        # μ comes from the network: its latency is part of the replay's and the march's
        # (the torque-and-drag formula is not timed)
        out[name]["latency_field_ms"] += out[source].get("latency_ms", 0.0)
    return out


def _first(est: Prediction, n: int) -> Prediction:
    """The estimate of the first n wells."""
    field = (None, None) if est.omega is None else (est.omega[:n], est.tau[:n])
    return Prediction(est.mu[:n], *field, est.latency_ms, est.latency_field_ms)


def evaluate_subset(
    params: Params,
    wells: Wells,
    estimates: dict[str, Prediction],
    norm,
    boot: dict,
    progress: bool = True,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], dict[str, Any]]:
    """The filters (`FILTERS`) on the first `evaluate.assimilation.n_wells` of `wells`, and
    every estimator of `estimates` (on all of `wells`) scored again on those wells: (full
    blocks, headline blocks, paired differences, the protocol: the settings and the cost per
    well and window, deterministic work in `cost` and the wall time [s] in `wall_s`)."""
    cfg = params.evaluate.assimilation
    n = cfg.n_wells
    sub = Wells(SUBSET, wells.ds, wells.ids[:n])
    est = {e: _first(p, n) for e, p in estimates.items()}
    est["model_based"] = predict_assimilation(
        cfg, params.simulate, sub.ds, sub.ids, desc="model_based (EnKF)", progress=progress
    )
    prior = hybrid_prior(cfg, params.simulate, est["dual_pinn"].mu)
    est["hybrid"] = predict_assimilation(
        cfg, params.simulate, sub.ds, sub.ids, prior, "hybrid (EnKF)", progress
    )
    residual = _residual_fn(params, sub, norm)
    errors = {e: per_well(sub, p, OWN_MU[e]) for e, p in est.items()}
    full, headline = {}, {}
    for e, p in est.items():
        full[e], headline[e] = _scored(sub, p, errors[e], OWN_MU[e], boot, HEADLINE, residual)
    paired = comparisons(errors, **boot, pairs=SUBSET_COMPARISONS + COMPARISONS)
    return full, headline, paired, _subset_cost(params, est)


def _subset_cost(params: Params, est: dict[str, Prediction]) -> dict[str, Any]:
    """Per well and window: simulator runs of the window and filter analyses (deterministic,
    metrics_full.json), and the measured wall time [s] (timings.json)."""
    cfg = params.evaluate.assimilation
    analyses = round(params.simulate.duration / cfg.update_s)
    cost, wall = {}, {}
    for e, p in est.items():
        runs = cfg.n_members if e in FILTERS else int(e in REPLAY)
        cost[e] = {"simulations": runs, "analyses": analyses if e in FILTERS else 0}
        ms = p.latency_field_ms if p.latency_field_ms is not None else p.latency_ms
        if np.isfinite(ms):
            # the replays' μ comes from another estimator: its time is part of theirs
            source = BORROWED.get(e)
            wall[e] = 1e-3 * (ms + (est[source].latency_ms if source else 0.0))
    return {
        "window_s": params.simulate.duration,
        "n_wells": cfg.n_wells,
        "omega_c": params.simulate.omega_c,
        "settings": cfg.model_dump(),
        "cost": cost,
        "wall_s": {e: w for e, w in wall.items() if np.isfinite(w)},
    }


def _load(path: Path):
    from drillpinn.errors import InputError
    from drillpinn.estimator import Estimator

    if not path.is_file():
        raise InputError(
            f"model file {str(path)!r} does not exist; run the train stage (dvc repro train)"
        )
    return Estimator.load(path)


@torch.no_grad()
def evaluate(
    params: Params,
    data_dir: Path,
    test_dir: Path,
    split_dir: Path,
    models_dir: Path,
    reports_dir: Path,
    stage_times: dict[str, float] | None = None,
    reference_dir: Path | None = None,
    suites: dict[str, Path] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the comparison on both splits and write every report file; returns the headline
    metrics (metrics.json's content: {split: {estimator: {key: value, "n_wells": n}}}, and
    {"suites": {suite: {estimator: {...}}}} with suites).

    `reference_dir`: where the frozen `REFERENCES` estimators named in
    `params.evaluate.references` lie. `suites`: name -> directory of each out-of-distribution
    suite, in report order (the paper suite first); none: no robustness section.
    `progress`: progress bars over the filters."""
    from drillpinn.evaluation.torque_drag import TorqueDragBaseline

    cfg = params.evaluate
    boot = {"n_boot": cfg.bootstrap_resamples, "seed": cfg.bootstrap_seed}
    dev, test = read_dataset(data_dir), read_dataset(test_dir)
    split, norm = read_split(split_dir)
    splits = {
        "val": Wells("val", dev, split.val),
        "test": Wells("test", test, list(range(test.n_wells))),
    }
    dual, cnn = (_load(models_dir / f"{name}.estimator") for name in ("dual_pinn", "cnn"))
    calibration = _calibration(models_dir / "dual_pinn.estimator", models_dir / COMPANION)
    if cfg.references and reference_dir is None:
        raise ValueError(f"evaluate.references {cfg.references} need a reference_dir")
    references = {n: _load(Path(reference_dir) / f"{n}.estimator") for n in cfg.references}
    engineer = TorqueDragBaseline.from_dataset(dev, split.train, params.simulate)

    full: dict[str, Any] = {"paired": {}, "truth": {}}
    headline: dict[str, Any] = {}
    timings: dict[str, Any] = {"latency_ms": {}, "stage_wall_s": stage_times or {}}
    errors_by_split, estimates_by_split = {}, {}
    # μ source (the pair: what `estimate` returns; the dual PINN's own) -> split or suite ->
    # the coverage of its calibrated intervals
    coverage: dict[str, Any] = {PAIR: {}, "dual_pinn": {}}
    for name, wells in splits.items():
        estimates = run_estimators(params, wells, dual, cnn, engineer, references)
        residual = _residual_fn(params, wells, norm)
        errors = {e: per_well(wells, est, OWN_MU[e]) for e, est in estimates.items()}
        full[name] = {}
        headline[name] = {}
        for e, est in estimates.items():
            full[name][e], headline[name][e] = _scored(
                wells, est, errors[e], OWN_MU[e], boot, HEADLINE, residual
            )
        full["paired"][name] = comparisons(errors, **boot)
        r_true = residual(wells.field("omega"), wells.field("tau"), wells.mu_true)
        full["truth"][name] = {
            "pde_residual": float(r_true["pde"].mean()),
            "bc_residual": float(r_true["bc"].mean()),
            **_driller_truth(wells),
        }
        timings["latency_ms"][name] = _latencies(estimates)
        for source, block in _coverages(calibration, estimates, wells).items():
            coverage[source][name] = block
            headline[name][source] |= coverage_headline(block)
        errors_by_split[name], estimates_by_split[name] = errors, estimates
    full[SUBSET], headline[SUBSET], full["paired"][SUBSET], cost = evaluate_subset(
        params, splits["test"], estimates_by_split["test"], norm, boot, progress
    )
    timings["subset_wall_s_per_well_window"] = cost.pop("wall_s")
    full["subset_protocol"] = cost
    full["torque_drag_calibration"] = engineer.to_dict()
    robustness_md = None
    if suites:
        (
            headline["suites"],
            full["suites"],
            full["suites_criterion"],
            full["suites_paired"],
        ) = evaluate_suites(
            params, suites, dual, cnn, engineer, boot, references, calibration, coverage
        )
        robustness_md = robustness_markdown(
            full["suites"], full["suites_criterion"], full["suites_paired"]
        )

    regimes = _regimes(splits["test"], errors_by_split["test"], boot)
    figures = reports_dir / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    plots.save(regime_plot(regimes), figures / "regimes.png")
    plots.save(plots.estimator_intervals(_interval_view(full)), figures / "intervals.png")
    full["coverage"] = coverage[PAIR]  # the product's: the μ `drillpinn estimate` returns
    full["coverage_dual_pinn"] = coverage["dual_pinn"]
    full["coverage_calibration"] = calibration.to_json()
    plots.save(coverage_plot(coverage[PAIR]), figures / "coverage.png")
    if robustness_md is not None:
        plots.save(robustness_plot(full["suites"]), figures / "robustness.png")
        files.write_text(reports_dir / "robustness.md", robustness_md)
    test_wells = splits["test"]
    variation = driller.bit_speed_variation(test_wells.field("omega"), test_wells.t)
    picks = pick_example_wells(test_wells, cfg.n_example_wells, variation)
    full["example_wells"] = example_well_block(
        test_wells, estimates_by_split["test"], picks, full["test"], variation
    )
    state_figures = _figures(
        params, splits["test"], estimates_by_split["test"], full, picks, models_dir, figures
    )
    _write_estimates_csv(splits["test"], estimates_by_split["test"], reports_dir)

    files.write_json(reports_dir / "metrics.json", headline)
    files.write_json(reports_dir / "metrics_full.json", full)
    files.write_json(reports_dir / "timings.json", timings)
    files.write_text(reports_dir / "regimes.md", _regimes_doc(regimes))
    hashes = {
        "dataset (data/sim, sha256)": directory_hash(data_dir),
        "test set (data/test, sha256)": directory_hash(test_dir),
        "split (data/split, sha256)": directory_hash(split_dir),
        **{f"suite {n} (sha256)": directory_hash(p) for n, p in (suites or {}).items()},
        "params.yaml (sha256)": _params_hash(params),
    }
    write_report(
        reports_dir / "report.md",
        full,
        hashes,
        state_figures,
        regime_markdown(regimes) + "\n" + "\n".join(coverage_markdown(coverage, calibration)),
    )
    return headline


def _calibration(model_file: Path, companion_file: Path) -> Calibration:
    """The μ-interval calibration of the dual PINN and of its pair with `companion_file` (the
    calibrate stage's sidecar file), refused for any other model or CNN."""
    from drillpinn.errors import InputError

    path = sidecar(model_file)
    if not path.is_file():
        raise InputError(
            f"the interval calibration {str(path)!r} does not exist; run `dvc repro calibrate`"
        )
    cal = Calibration.load(path, sha256_of(model_file))
    if cal.pair is None:
        raise InputError(
            f"the interval calibration {str(path)!r} holds no pair (written before it); run "
            "`dvc repro calibrate`"
        )
    sha = sha256_of(companion_file)
    if cal.pair.companion_sha256 != sha:
        raise InputError(
            f"the interval calibration {str(path)!r} calibrates the pair with another CNN "
            f"(sha256 {cal.pair.companion_sha256[:12]}…, {str(companion_file)!r} is "
            f"{sha[:12]}…); run `dvc repro calibrate`"
        )
    return cal


def _coverages(
    cal: Calibration, estimates: dict[str, Prediction], wells: Wells
) -> dict[str, dict[str, Any]]:
    """{μ source: `coverage_block`} of the pair's and the dual PINN's own intervals; both
    regimes are read off the dual PINN's field, the start off the wells' surface speed."""
    omega = estimates["dual_pinn"].omega
    speed = wells.speed
    return {
        source: coverage_block(
            cal.for_mu(source), estimates[source].mu, omega, wells.t, wells.mu_true, speed
        )
        for source in (PAIR, "dual_pinn")
    }


def _interval_view(full: dict[str, Any]) -> dict[str, Any]:
    return {s: {e: b["intervals"] for e, b in full[s].items()} for s in SPLITS}


def _regimes(wells: Wells, errors: dict[str, dict], boot: dict) -> pd.DataFrame:
    man = wells.manifest
    mu_errors = {
        f"{e}/{k}": errors[e][k]
        for e in ("dual_pinn", "cnn", *MEANS, "torque_drag")
        for k in ("mu_k_rel_err", "mu_s_rel_err")
    }
    field_terms = {f"dual_pinn/{k}": errors["dual_pinn"][k] for k in ("omega_rel_l2", "tau_rel_l2")}
    return regime_table(
        mu_errors,
        man["bit_stuck_fraction"].to_numpy(),
        (man["mu_k"] / man["mu_s"]).to_numpy(),
        field_terms=field_terms,
        n_boot=boot["n_boot"],
        seed=boot["seed"],
    )


def _regimes_doc(regimes: pd.DataFrame) -> str:
    return "\n".join(
        [
            "# Error by regime (test wells)",
            "",
            "Written by the `evaluate` stage. Wells binned by quartile of the bit's stuck "
            "fraction (time after start-up with |ω_bit| < ω_c) and of the friction ratio μk/μs; "
            "ties share a bin, so a grouping may have fewer than four. Each cell: mean relative "
            "error (μ) or pooled relative L2 (fields) with its 95 % bootstrap interval, and n.",
            "",
            regime_markdown(regimes),
            "",
            "![errors by regime](figures/regimes.png)",
            "",
        ]
    )


def _driller_truth(wells: Wells) -> dict[str, float]:
    """Means over the wells of the true driller's quantities: the scale of their errors."""
    omega, t = wells.field("omega"), wells.t
    return {
        "stuck_fraction": float(driller.stuck_fraction(omega, t, wells.omega_c).mean()),
        "severity_index": float(driller.severity_index(omega, t, wells.omega_c).mean()),
        "peak_torque_Nm": float(driller.peak_torque(wells.field("tau")).mean()),
    }


def pick_example_wells(wells: Wells, n: int, variation: np.ndarray) -> dict[str, int]:
    """Role -> position (into wells.ids) of the wells drawn as maps (`driller.example_wells`);
    variation: (well,) `driller.bit_speed_variation` of the true field."""
    return driller.example_wells(wells.manifest["bit_stuck_fraction"].to_numpy(), variation, n)


def example_well_block(
    wells: Wells,
    estimates: dict[str, Prediction],
    picks: dict[str, int],
    split_block: dict,
    variation: np.ndarray,
) -> dict[str, dict]:
    """metrics_full.json's `example_wells`; adds the settling well's field error over its last
    `driller.SETTLE_S` seconds (`settling_omega_rel_l2`, `settling_tau_rel_l2`) to the block of
    every estimator with a field in `split_block`. variation: as `pick_example_wells`."""
    out = {}
    for role, p in picks.items():
        row = wells.manifest.iloc[p]
        out[role] = {
            "well_id": int(row.well_id),
            "bit_stuck_fraction": float(row.bit_stuck_fraction),
            "bit_rpm_variation_last_s": float(variation[p]),
            "last_s": driller.SETTLE_S,
        }
    if "settles" in picks:
        p = picks["settles"]
        for e, est in estimates.items():
            if est.omega is None:
                continue
            for name in ("omega", "tau"):
                err = driller.rel_l2_last(
                    wells.field(name)[p : p + 1], getattr(est, name)[p : p + 1], wells.t
                )
                split_block[e][f"settling_{name}_rel_l2"] = float(err[0])
    return out


def _figures(
    params, wells: Wells, estimates, full, picks: dict[str, int], models_dir: Path, figures: Path
) -> list[str]:
    man = wells.manifest
    mu_true = wells.mu_true
    test_full = full["test"]
    plots.save(
        plots.mu_scatter(
            mu_true,
            {n: estimates[n].mu for n in ("cnn", "torque_drag", "dual_pinn")},
            {n: test_full[n] for n in ("cnn", "torque_drag", "dual_pinn")},
        ),
        figures / "mu_scatter.png",
    )
    t_label = wells.t
    x_label = np.asarray(wells.ds.x_label[wells.ids])
    tau_m = np.asarray(wells.ds.tau_m_full[wells.ids])
    truth = {"omega": wells.field("omega"), "tau": wells.field("tau")}
    series, speeds, names = [], [], []
    for role, p in picks.items():
        row = man.iloc[p]
        title = (
            f"test well {int(row.well_id)} ({driller.ROLES[role]}): L = {row.length_m:.0f} m, "
            f"μs = {row.mu_s:.3f}, μk = {row.mu_k:.3f}, bit stuck "
            f"{100 * row.bit_stuck_fraction:.0f} % of the time after start-up"
        )
        fig = plots.state_maps(
            t_label,
            x_label[p],
            {k: v[p] for k, v in truth.items()},
            {
                label: {"omega": estimates[e].omega[p], "tau": estimates[e].tau[p]}
                for label, e in STATE_MAPS.items()
                if e in estimates
            },
            title,
            t_mark=t_label[-1] - driller.SETTLE_S if role == "settles" else None,
        )
        name = f"state_test_well_{int(row.well_id)}.png"
        plots.save(fig, figures / name)
        names.append(f"figures/{name}")
        est = estimates["dual_pinn"]
        series.append(
            {
                "title": title,
                "tau_m": tau_m[p],
                "series": {
                    "true": truth["tau"][p, :, 0],
                    "dual PINN": est.tau[p, :, 0],
                    "replay from rest (open loop)": estimates["replay"].tau[p, :, 0],
                },
            }
        )
        speeds.append(
            {
                "title": title,
                "surface": truth["omega"][p, :, 0],
                "series": {
                    "true": truth["omega"][p, :, -1],
                    **{
                        label: estimates[e].omega[p, :, -1]
                        for label, e in STATE_MAPS.items()
                        if e in estimates
                    },
                    "replay from rest (open loop)": estimates["replay"].omega[p, :, -1],
                },
            }
        )
    t_motor = np.arange(tau_m.shape[1]) * params.simulate.string_params().numerics.dt_out
    plots.save(plots.surface_torque(t_label, series, t_motor), figures / "surface_torque.png")
    plots.save(
        plots.bit_speed(t_label, speeds, wells.omega_c, t_label[driller.after_startup(t_label)][0]),
        figures / "bit_speed.png",
    )
    histories = {
        n: pd.read_csv(models_dir / n / "history.csv")
        for n in ("dual_pinn", "cnn")
        if (models_dir / n / "history.csv").is_file()
    }
    plots.save(plots.training_curves(histories), figures / "training_curves.png")
    return names


def _write_estimates_csv(wells: Wells, estimates, reports_dir: Path) -> None:
    mu_true = wells.mu_true
    table = pd.DataFrame(
        {
            "well_id": wells.manifest["well_id"].to_numpy(),
            "mu_k_true": mu_true[:, 0],
            "mu_s_true": mu_true[:, 1],
        }
    )
    for name in ("dual_pinn", "cnn", *MEANS, "torque_drag"):
        table[f"mu_k_{name}"] = estimates[name].mu[:, 0]
        table[f"mu_s_{name}"] = estimates[name].mu[:, 1]
    (reports_dir / "plots").mkdir(parents=True, exist_ok=True)
    files.write_text(reports_dir / "plots" / "mu_estimates.csv", table.to_csv(index=False))


def _params_hash(params: Params) -> str:
    return hashlib.sha256(params.model_dump_json().encode()).hexdigest()
