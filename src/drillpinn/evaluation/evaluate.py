"""The evaluate stage: every estimator on the validation wells, same data, same metrics.

Writes into `reports/`: metrics.json (`{"dual_pinn": {...}, "cnn": {...}, "model_based": {...},
"model_based_cnn": {...}, "truth": {...}, "n_val": N}`; relative errors as fractions), figures/
(PNG), plots/mu_estimates.csv (DVC plot of the paper's Fig. 4), and report.md.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from drillpinn import io as dio
from drillpinn.config import Params
from drillpinn.data.dataset import directory_hash, read_dataset
from drillpinn.data.split import read_split
from drillpinn.evaluation import plots
from drillpinn.evaluation.metrics import field_metrics, mu_metrics, partitioned_mu_metrics
from drillpinn.evaluation.predict import (
    Estimate,
    predict_cnn,
    predict_dual,
    predict_model_based,
)
from drillpinn.evaluation.report import write_report
from drillpinn.evaluation.residual import grid_residuals

FIGURES = ("mu_scatter.png", "surface_torque.png", "training_curves.png")


def _block(
    est: Estimate, mu_true, stuck, fields_true, residual, with_mu: bool = True
) -> dict[str, float]:
    out = {}
    if with_mu:  # the model-based baseline borrows its μ: its μ metrics are the network's
        out.update(mu_metrics(mu_true, est.mu, prefix=""))
        out.update(partitioned_mu_metrics(mu_true, est.mu, stuck))
    if est.omega is not None:
        out.update(field_metrics(fields_true["omega"], est.omega, "omega"))
        out.update(field_metrics(fields_true["tau"], est.tau, "tau"))
        r = residual(est.omega, est.tau, est.mu)
        out.update(pde_residual=float(r["pde"].mean()), bc_residual=float(r["bc"].mean()))
        out["latency_field_ms"] = est.latency_field_ms
    if np.isfinite(est.latency_ms):
        out["latency_ms"] = est.latency_ms
    return out


def example_wells(val: list[int], stuck: np.ndarray, n: int) -> list[int]:
    """Positions (into val) of up to n wells for the maps: stuck and not-stuck ones mixed."""
    order = np.r_[np.flatnonzero(stuck), np.flatnonzero(~stuck)]
    picks = [
        int(order[i])
        for i in np.linspace(0, len(order) - 1, min(n, len(order))).round().astype(int)
    ]
    return sorted(set(picks))


@torch.no_grad()
def evaluate(
    params: Params,
    data_dir: Path,
    split_dir: Path,
    models_dir: Path,
    reports_dir: Path,
    stage_times: dict[str, float] | None = None,
) -> dict[str, Any]:
    """Run the comparison and write every report file; returns metrics.json's content."""
    from drillpinn.physics.profile import StringProfile
    from drillpinn.physics.scaling import Scales
    from drillpinn.serving import load_estimator
    from drillpinn.sim.well import resolve_well

    cfg = params.evaluate
    ds = read_dataset(data_dir)
    split, norm = read_split(split_dir)
    ids = split.val
    man = ds.manifest.iloc[ids]
    mu_true = man[["mu_k", "mu_s"]].to_numpy()
    stuck = man["bit_stuck_fraction"].to_numpy() > 0
    truth = {
        "omega": np.asarray(ds.omega[ids], np.float64),
        "tau": np.asarray(ds.tau[ids], np.float64),
    }
    dual = load_estimator(models_dir / "dual_pinn.ckpt")
    cnn = load_estimator(models_dir / "cnn.ckpt")
    estimates = {
        "dual_pinn": predict_dual(dual, ds, ids, cfg.latency_repeats),
        "cnn": predict_cnn(cnn, ds, ids, cfg.latency_repeats),
    }
    estimates["model_based"] = predict_model_based(
        params.simulate, ds, ids, estimates["dual_pinn"].mu
    )
    estimates["model_based_cnn"] = predict_model_based(
        params.simulate, ds, ids, estimates["cnn"].mu
    )
    profile = StringProfile.from_params(
        params.simulate.string_params(),
        man["length_m"].to_numpy(),
        resolve_well(params.simulate.well),
    )
    scales = Scales.for_profile(
        profile, float(ds.t_label[-1]), omega_ref=norm.omega_ref, tau_ref=norm.tau_ref
    )
    tau_m = np.asarray(ds.tau_m_full[ids])
    x_label = np.asarray(ds.x_label[ids])
    t_label = np.asarray(ds.t_label)

    def residual(omega, tau, mu):
        return grid_residuals(omega, tau, t_label, x_label, mu, tau_m, profile, scales)

    metrics: dict[str, Any] = {
        name: _block(est, mu_true, stuck, truth, residual, not name.startswith("model_based"))
        for name, est in estimates.items()
    }
    for name in ("model_based", "model_based_cnn"):  # μ comes from the network: its latency
        source = "dual_pinn" if name == "model_based" else "cnn"
        metrics[name]["latency_field_ms"] += metrics[source]["latency_ms"]
    r_true = residual(truth["omega"], truth["tau"], mu_true)
    metrics["truth"] = {
        "pde_residual": float(r_true["pde"].mean()),
        "bc_residual": float(r_true["bc"].mean()),
    }
    metrics["n_val"] = len(ids)

    figures = reports_dir / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    plots.save(
        plots.mu_scatter(
            mu_true,
            {"cnn": estimates["cnn"].mu, "dual PINN": estimates["dual_pinn"].mu},
            {"cnn": metrics["cnn"], "dual PINN": metrics["dual_pinn"]},
        ),
        figures / "mu_scatter.png",
    )
    picks = example_wells(ids, stuck, cfg.n_example_wells)
    wells = []
    for p in picks:
        row = man.iloc[p]
        title = (
            f"validation well {int(row.well_id)}: L = {row.length_m:.0f} m, "
            f"μs = {row.mu_s:.3f}, μk = {row.mu_k:.3f}, bit stuck "
            f"{100 * row.bit_stuck_fraction:.0f} % of the time"
        )
        est = estimates["dual_pinn"]
        fig = plots.state_maps(
            t_label,
            x_label[p],
            {k: v[p] for k, v in truth.items()},
            {"omega": est.omega[p], "tau": est.tau[p]},
            title,
        )
        plots.save(fig, figures / f"state_well_{int(row.well_id)}.png")
        wells.append(
            {
                "title": title,
                "tau_m": tau_m[p],
                "series": {
                    "true": truth["tau"][p, :, 0],
                    "dual PINN": est.tau[p, :, 0],
                    "model-based (re-simulated)": estimates["model_based"].tau[p, :, 0],
                },
            }
        )
    t_motor = np.arange(tau_m.shape[1]) * params.simulate.string_params().numerics.dt_out
    plots.save(plots.surface_torque(t_label, wells, t_motor), figures / "surface_torque.png")
    histories = {
        n: pd.read_csv(models_dir / n / "history.csv")
        for n in ("dual_pinn", "cnn")
        if (models_dir / n / "history.csv").is_file()
    }
    plots.save(plots.training_curves(histories), figures / "training_curves.png")

    table = pd.DataFrame(
        {
            "well_id": man["well_id"].to_numpy(),
            "mu_k_true": mu_true[:, 0],
            "mu_s_true": mu_true[:, 1],
        }
    )
    for name in ("dual_pinn", "cnn"):
        table[f"mu_k_{name}"] = estimates[name].mu[:, 0]
        table[f"mu_s_{name}"] = estimates[name].mu[:, 1]
    (reports_dir / "plots").mkdir(parents=True, exist_ok=True)
    dio.write_text(reports_dir / "plots" / "mu_estimates.csv", table.to_csv(index=False))
    dio.write_json(reports_dir / "metrics.json", metrics)
    hashes = {
        "dataset (data/sim, sha256)": directory_hash(data_dir),
        "split (data/split, sha256)": directory_hash(split_dir),
        "params.yaml (sha256)": _params_hash(params),
    }
    write_report(
        reports_dir / "report.md",
        metrics,
        hashes,
        stage_times or {},
        [f"figures/state_well_{int(man.iloc[p].well_id)}.png" for p in picks],
    )
    return metrics


def _params_hash(params: Params) -> str:
    return hashlib.sha256(params.model_dump_json().encode()).hexdigest()
