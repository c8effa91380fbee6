"""Which conformal score for the μ intervals (docs/intervals.md), chosen on validation wells only.

    python experiments/interval_scores.py [MODEL] [REPEATS]

On the 200 validation wells of data/sim, repeated random halves (REPEATS, 200): calibrate on one
half, score the other, per estimated regime as the calibrate stage does, for two scores:
`log` r = log(μ/μ̂) (the default; interval μ̂·exp([r_lo, r_hi])) and `abs` r = μ − μ̂
(interval μ̂ + [r_lo, r_hi]). Prints the mean coverage over the repeats at each level, its
spread (std over repeats) and the mean full width relative to the true μ, per coefficient.
Test wells are never read.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from drillpinn import intervals as iv

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))


def _bounds(r: np.ndarray, level: float) -> np.ndarray:
    """(2, 2) equal-tailed conformal bounds of residuals r (n, 2) (the stage's ranks,
    `intervals._ranks`), ∓inf when too few."""
    srt, n = np.sort(r, axis=0), len(r)
    k_lo, k_hi = iv._ranks(n, level)
    lo = srt[k_lo - 1] if k_lo >= 1 else np.full(2, -np.inf)
    hi = srt[k_hi - 1] if k_hi <= n else np.full(2, np.inf)
    return np.stack([lo, hi], axis=1)


def evaluate(mu_hat, mu_true, regimes, score: str, level: float, rng) -> tuple:
    n = len(mu_hat)
    perm = rng.permutation(n)
    cal, new = perm[: n // 2], perm[n // 2 :]
    r = np.log(mu_true / mu_hat) if score == "log" else mu_true - mu_hat
    covered, width = np.zeros(2), np.zeros(2)
    for regime in iv.REGIMES:
        c, t = cal[regimes[cal] == regime], new[regimes[new] == regime]
        if len(t) == 0:
            continue
        b = _bounds(r[c] if len(c) >= iv.MIN_WELLS else r[cal], level)
        if score == "log":
            lo, hi = mu_hat[t] * np.exp(b[:, 0]), mu_hat[t] * np.exp(b[:, 1])
        else:
            lo, hi = mu_hat[t] + b[:, 0], mu_hat[t] + b[:, 1]
        covered += ((lo <= mu_true[t]) & (mu_true[t] <= hi)).sum(axis=0)
        width += ((hi - lo) / mu_true[t]).sum(axis=0)
    return covered / len(new), width / len(new)


def main(model: str = str(ROOT / "models" / "dual_pinn.estimator"), repeats: str = "200") -> None:
    import torch
    from interval_residuals import residuals

    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.estimator import Estimator

    torch.set_num_threads(1)
    est = Estimator.load(model)
    ds = read_dataset(ROOT / "data/sim")
    split, _ = read_split(ROOT / "data/split")
    ids = list(split.val)
    r, regimes = residuals(est, ds, ids)
    mu_true = ds.manifest[["mu_k", "mu_s"]].to_numpy()[ids]
    mu_hat = mu_true / np.exp(r)
    for score in ("log", "abs"):
        for level in iv.LEVELS:
            rng = np.random.default_rng(0)
            runs = [
                evaluate(mu_hat, mu_true, regimes, score, level, rng) for _ in range(int(repeats))
            ]
            cov = np.array([c for c, _ in runs])
            wid = np.array([w for _, w in runs])
            print(
                f"{score} {level:g}: coverage μk {cov[:, 0].mean():.3f} (± {cov[:, 0].std():.3f}), "
                f"μs {cov[:, 1].mean():.3f} (± {cov[:, 1].std():.3f}); width μk "
                f"{wid[:, 0].mean():.3f}, μs {wid[:, 1].mean():.3f}"
            )


if __name__ == "__main__":
    main(*sys.argv[1:])
