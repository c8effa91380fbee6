"""The log ratios log(μ/μ̂) behind the μ-interval calibration (docs/intervals.md), per estimated
regime, on the validation wells (the calibration set) and on the test wells.

    python experiments/interval_residuals.py [MODEL]

Prints, per set and regime, the wells, the median and the interquartile range of the log ratio
of (μk, μs) in percent, and the mean μk, μs of each set. MODEL: models/dual_pinn.estimator.
A diagnostic of a calibration already scored on test (why a level missed there), not a way to
choose one: choices are made on the validation wells alone.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from drillpinn import driller
from drillpinn import intervals as iv
from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.estimator import Estimator

ROOT = Path(__file__).resolve().parents[1]


def residuals(est: Estimator, ds, ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(well, 2) log(μ/μ̂) and (well,) estimated regimes, as the calibrate stage reads them."""
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    parts = [
        est.field(surface[i : i + 16], length[i : i + 16], None, 2) for i in range(0, len(ids), 16)
    ]
    mu = np.concatenate([p.mu for p in parts])
    omega = np.concatenate([p.omega for p in parts])
    regimes = iv.regime(driller.stuck_fraction(omega, np.asarray(ds.t_label), iv.OMEGA_C))
    return iv.log_ratio(mu, ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]), regimes


def main(model: str = str(ROOT / "models" / "dual_pinn.estimator")) -> None:
    torch.set_num_threads(1)
    est = Estimator.load(model)
    dev, test = read_dataset(ROOT / "data/sim"), read_dataset(ROOT / "data/test")
    split, _ = read_split(ROOT / "data/split")
    sets = {"val": (dev, list(split.val)), "test": (test, list(range(test.n_wells)))}
    for name, (ds, ids) in sets.items():
        r, regimes = residuals(est, ds, ids)
        for regime in iv.REGIMES:
            x = r[regimes == regime]
            iqr = np.percentile(x, 75, axis=0) - np.percentile(x, 25, axis=0)
            print(
                f"{name} {regime}: n {len(x)}, median {np.round(100 * np.median(x, 0), 2)} %, "
                f"IQR {np.round(100 * iqr, 2)} %"
            )
        mu = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids].mean(axis=0)
        print(f"{name}: mean μk {mu[0]:.3f}, μs {mu[1]:.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:])
