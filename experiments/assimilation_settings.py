"""The validation experiment behind docs/assimilation.md: the EnKF's settings on validation wells.

    python experiments/assimilation_settings.py DATA SPLIT WELLS SECONDS '{"n_members": 32}' ...
        runs `assimilate` on the first WELLS (a count, or START:STOP positions) validation
        wells of the dataset DATA (its split in SPLIT), on the first SECONDS of each window
        (all: 0), once per settings JSON (a key "prior_rel_std": r starts the filter from the
        shipped dual PINN's μ with std r·μ: the hybrid), and prints per setting the mean
        relative error of μk and μs (the last analysis, and the mean of the analyses over the
        window's second half), the mean ensemble std, the field relative L2 (ω, τ, pooled) and
        the cost per well and per 100 s.
    python experiments/assimilation_settings.py simulate DIR N_WELLS SEED
        a field-scenario dataset of N_WELLS wells (the params.yaml `simulate` section with its
        own SEED) into DIR, with a split whose validation side is every well, for development
        while data/sim is absent.

Validation wells only (never data/test). Not part of the pipeline: a record of how the defaults
were chosen.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _sim_config(raw_overrides: dict | None = None):
    from drillpinn.config import parse_params

    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["simulate"].update(raw_overrides or {})
    return parse_params(raw).simulate


def simulate_dev(directory: str, n_wells: int, seed: int) -> None:
    from drillpinn.data.dataset import generate, write_dataset
    from drillpinn.data.split import SplitIndices

    ds = generate(_sim_config({"n_wells": n_wells, "seed": seed}))
    out = Path(directory)
    (out / "sim").mkdir(parents=True, exist_ok=True)
    (out / "split").mkdir(parents=True, exist_ok=True)
    write_dataset(ds, out / "sim")
    split = SplitIndices(train=[], val=list(range(n_wells)), seed=seed)
    (out / "split" / "indices.json").write_text(split.to_json())
    print(f"{n_wells} wells into {out / 'sim'}")


def _val_wells(data: str, split: str, wells: str):
    """`wells` is a count N (the first N validation wells) or START:STOP (positions)."""
    from drillpinn.data.dataset import read_dataset

    ds = read_dataset(data)
    indices = json.loads((Path(split) / "indices.json").read_text())
    start, _, stop = wells.rpartition(":")
    return ds, np.asarray(indices["val"][int(start or 0) : int(stop)])


def _network_prior(ds, wells, rel_std: float | list[float]):
    """The hybrid's prior: the shipped dual PINN's (μk, μs) on these wells, std = rel_std × μ."""
    from drillpinn.assimilation import MuPrior
    from drillpinn.estimator import Estimator
    from drillpinn.shipped import ESTIMATOR

    est = Estimator.load(ESTIMATOR)
    mu = est.mu(np.asarray(ds.surface[wells]), ds.manifest["length_m"].to_numpy()[wells])
    mu[:, 0] = np.minimum(mu[:, 0], 0.98 * mu[:, 1])  # the prior needs μk < μs
    return MuPrior(mean=mu, std=np.asarray(rel_std, dtype=float) * mu)


def run(data: str, split: str, wells: str, seconds: float, settings_json: list[str]) -> None:
    from drillpinn.assimilation import EnKFSettings, assimilate

    ds, wells = _val_wells(data, split, wells)
    cfg = _sim_config(ds.meta["config"])
    t = np.asarray(ds.t_surface)
    keep = t <= (seconds if seconds > 0 else t[-1]) + 1e-9
    t_label = np.asarray(ds.t_label)
    t_label = t_label[t_label <= t[keep][-1] + 1e-9]
    truth = ds.manifest.iloc[wells]
    mu_true = truth[["mu_k", "mu_s"]].to_numpy()
    print(
        f"{wells.size} validation wells, {t[keep][-1]:g} s each, stuck fraction "
        f"{truth['bit_stuck_fraction'].mean():.2f}"
    )
    for text in settings_json:
        kwargs = json.loads(text)
        prior = (
            _network_prior(ds, wells, kwargs.pop("prior_rel_std"))
            if "prior_rel_std" in kwargs
            else None
        )
        settings = EnKFSettings(**kwargs)
        if prior is not None:
            err_net = np.abs(prior.mean / mu_true - 1)
            print(
                f"   network alone: mu_k {err_net[:, 0].mean():.3f} mu_s {err_net[:, 1].mean():.3f}"
                f" (median {np.median(err_net[:, 0]):.3f}, {np.median(err_net[:, 1]):.3f})"
            )
        res = assimilate(
            np.asarray(ds.surface[wells][:, keep]),
            t[keep],
            truth["length_m"].to_numpy(),
            cfg,
            settings,
            seed=0,
            t_label=t_label,
            x_label=np.asarray(ds.x_label[wells]),
            prior=prior,
        )
        late = res.t_update >= res.t_update[-1] / 2
        mu_avg = res.mu_history[:, late].mean(axis=1)
        err_last = np.abs(res.mu / mu_true - 1)
        err_avg = np.abs(mu_avg / mu_true - 1)
        n_t = t_label.size
        w_true = np.asarray(ds.omega[wells][:, :n_t], dtype=float)
        tau_true = np.asarray(ds.tau[wells][:, :n_t], dtype=float)
        rel = [
            float(np.sqrt(np.sum((est - tr) ** 2) / np.sum(tr**2)))
            for est, tr in ((res.omega, w_true), (res.tau, tau_true))
        ]
        per_100 = res.cost_s / wells.size * 100 / t[keep][-1]
        print(
            f"{text}: mu_k {err_last[:, 0].mean():.3f} mu_s {err_last[:, 1].mean():.3f} | "
            f"second-half mean: mu_k {err_avg[:, 0].mean():.3f} mu_s {err_avg[:, 1].mean():.3f}"
            f" | std {res.mu_std.mean(axis=0).round(3).tolist()} | omega L2 {rel[0]:.3f} "
            f"tau L2 {rel[1]:.3f} | {res.cost_s:.1f} s, {per_100:.1f} s per well-100 s"
        )
        print(
            f"   median |err| (last) mu_k {np.median(err_last[:, 0]):.3f} "
            f"mu_s {np.median(err_last[:, 1]):.3f}; wells {wells.tolist()}"
        )
        print("   per well |err| (last) mu_k:", err_last[:, 0].round(2).tolist())
        print("   per well |err| (last) mu_s:", err_last[:, 1].round(2).tolist())


if __name__ == "__main__":
    if sys.argv[1] == "simulate":
        simulate_dev(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    else:
        run(sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5:])
